"""Why DVS matters, measured: ``idvs repro ablation`` (issue 15) -- DS per lighting condition and sensor fault.

    idvs repro ablation [--config configs/eval/ablation.yaml] [--agent interfuser,interfuser_dvs] [--suite S]
                        [--seeds ...] [--workers 2] [--out runs/repro/ablation] [--max-routes K] [--max-steps N]
                        [--records]

Rows are conditions: each lighting condition of the config (noon, dusk, night, glare on the suite's own routes
through a ``lighting_override`` suite; ``tunnel``: the suite's recipe on the same seeds with every route through
a tunnel) and each sensor fault (``idvs eval --fault``) on the config's ``fault_condition``. Columns are the
config's variants (default: ``interfuser`` without DVS, ``interfuser_dvs`` with it; ``--agent`` replaces them
by agents on their shipped checkpoints), each on its own ``checkpoint`` if it names one and on every row or only
its ``rows``; ``pairs`` name the difference columns (default: the last variant minus the first).
configs/eval/ablation_models.yaml is the ablation of models trained by one recipe (``idvs repro models``,
paper_repro/ablation_models.py): without / with DVS, DVS from RGB vs from scratch, the camera-only pair.
Every cell is one closed-loop run in ``OUT/runs/<variant>_<row>``, so a rerun of the same command resumes, then
only tabulates; a fault on a sensor the agent does not have (a DVS fault for ``interfuser``) is no cell, with the
reason in the table.

The config's ``records`` folder (committed, under docs/results/) keeps every finished cell as
``<variant>_<row>.json`` + ``.manifest.json`` (paper_repro.runs.record_run): a rerun in a fresh OUT -- on another
machine, in a later session -- restores each recorded cell into OUT/runs (paper_repro.runs.eval_recorded; the
evaluator checks its identity: a record of another checkpoint or config is stale, dropped with a line saying so,
and the cell driven afresh) instead of driving it, so the hours of driving can be spread over sessions;
``--records`` drives nothing and tabulates the recorded and finished cells whose whole identity is the one the
cell would drive with today (``stale_record``: the evaluator's own check; the others "stale record", naming the
field), the cells not yet finished "not yet driven";
``--records-dir DIR`` replaces the config's folder. A cell keeps the CPU fingerprint of the machine that drove it in
its manifest (a drive reproduces only per fingerprint).

Writes ``ablation.md``, ``ablation.csv``, ``ablation.json`` (every cell's DS / RC / IS with their std over the
routes, its run directory, commit, checkpoint and fault) and ``ablation.png`` (DS per row, one bar per variant),
and the generated suites under ``OUT/suites/``; the config's ``pending`` notes end the table.
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from idvs.configio import CONFIG_DIR, ConfigError, load, read_yaml, require
from paper_repro.runs import dict_csv

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_CONFIG = CONFIG_DIR / "eval" / "ablation.yaml"
LIGHTING_CONDITIONS = ("noon", "dusk", "night", "glare")  # idvs.sim.routes.LIGHTING_PRESETS
TUNNEL = "tunnel"


@dataclass(frozen=True)
class Variant:
    """One column: an agent on its shipped checkpoint or on `checkpoint`."""

    name: str
    agent: str
    checkpoint: str | None = None
    rows: list[str] | None = None  # only these rows (condition / fault names); None = every row


@dataclass(frozen=True)
class AblationConfig:
    suite: str = "town_short"
    conditions: list[str] = field(default_factory=lambda: [*LIGHTING_CONDITIONS, TUNNEL])
    fault_condition: str = "noon"
    faults: list[str] = field(default_factory=list)  # idvs.sensors.faults.parse_fault strings
    variants: list[Variant] = field(default_factory=list)
    # difference columns [a, b]: a's DS minus b's per row (None: the last variant minus the first)
    pairs: list[list[str]] | None = None
    pending: list[str] = field(default_factory=list)  # what this config does not measure (the table's last line)
    # a folder (relative to the repository root) of committed cell records, <variant>_<row>.json + .manifest.json:
    # a cell recorded there is restored into OUT/runs (and so checked and resumed, not driven again), and every
    # finished cell is recorded there -- an ablation of many hours can be driven over several sessions / machines
    records: str | None = None

    def __post_init__(self) -> None:
        known = (*LIGHTING_CONDITIONS, TUNNEL)
        for c in self.conditions:
            require(c in known, f"ablation: condition {c!r} not in {known}")
        require(len(set(self.conditions)) == len(self.conditions), "ablation: a condition is listed twice")
        require(self.fault_condition in LIGHTING_CONDITIONS,
                f"ablation: fault_condition {self.fault_condition!r} not in {LIGHTING_CONDITIONS}")
        names = [v.name for v in self.variants]
        require(len(set(names)) == len(names), f"ablation: variant names repeat: {names}")
        require(bool(self.conditions) or bool(self.faults), "ablation: no condition and no fault")
        for pair in self.pairs or []:
            require(len(pair) == 2 and all(n in names for n in pair),
                    f"ablation: pair {pair} must name two of the variants {names}")


def load_ablation_config(path: str | Path | None = None) -> AblationConfig:
    """The ``ablation:`` section of `path` (default configs/eval/ablation.yaml); faults parsed to check them."""
    from idvs.sensors.faults import parse_fault

    p = Path(path) if path else DEFAULT_CONFIG
    cfg = load(AblationConfig, p, "ablation")
    for f in cfg.faults:
        parse_fault(f)
    known = [r.name for r in rows_of(cfg)]
    for v in cfg.variants:
        for r in v.rows or []:
            require(r in known, f"{p}: variant {v.name!r} lists row {r!r}, not one of {known}")
    return cfg


def condition_suite(base: str, condition: str, folder: str | Path) -> Path:
    """Write the suite of one condition into `folder`: `base`'s routes under one lighting preset, or (tunnel)
    `base`'s recipe on its seeds with every route through a tunnel. Returns the YAML's path."""
    from idvs.sim.routegen import load_suite_file, suite_path

    sf, path = load_suite_file(base)
    if sf.base_suite or sf.routes or sf.lighting_override:
        raise ConfigError(f"repro ablation: suite {base} must be a plain recipe suite (no base_suite, routes or "
                          f"lighting_override), like town_short")
    stem = f"{sf.suite}_{condition}"
    if condition == TUNNEL:
        raw = read_yaml(path)
        doc = {"suite": stem, "recipe": {**raw.get("recipe", {}), "require_tunnel": True},
               "seeds": list(raw.get("seeds", []))}
    elif condition in LIGHTING_CONDITIONS:
        doc = {"suite": stem, "base_suite": str(suite_path(base).resolve()), "lighting_override": [condition]}
    else:
        raise ConfigError(f"repro ablation: unknown condition {condition!r}")
    out = Path(folder) / f"{stem}.yaml"
    out.parent.mkdir(parents=True, exist_ok=True)
    import yaml

    text = f"# generated by idvs repro ablation (paper_repro/ablation.py) from {path}\n" + yaml.safe_dump(doc)
    if not out.exists() or out.read_text() != text:
        out.write_text(text)
    return out


@dataclass(frozen=True)
class Row:
    """One table row: a condition's suite, with at most one fault."""

    name: str  # "night", "rgb_black"
    condition: str
    fault: str | None = None


def rows_of(cfg: AblationConfig) -> list[Row]:
    from idvs.sensors.faults import parse_fault

    rows = [Row(c, c) for c in cfg.conditions]
    names = set(cfg.conditions)
    for f in cfg.faults:
        name = parse_fault(f).kind
        name = name if name not in names else f.replace(":", "-")
        names.add(name)
        rows.append(Row(name, cfg.fault_condition, f))
    return rows


def _cell(variant: Variant, row: Row, run: Path, col) -> dict:
    return {"row": row.name, "condition": row.condition, "fault": row.fault, "variant": variant.name,
            "agent": variant.agent, "DS": col.DS, "DS_std": col.DS_std, "RC": col.RC, "RC_std": col.RC_std,
            "IS": col.IS, "IS_std": col.IS_std, "n_routes": col.n_routes, "run": str(run), "source": col.source,
            "commit": col.provenance.get("commit"), "checkpoint": col.provenance.get("checkpoint"), "skipped": None}


def stale_record(req, run: Path) -> str | None:
    """Why the finished run in `run` is not the one `req` (an EvalRequest) would drive today: "stale record: ..."
    naming the first identity field of its manifest that differs from ``request_manifest(req)``'s -- the same check
    the evaluator makes before it resumes a run (another checkpoint, agent config, world, sensors, routes, faults
    ...). None when they agree; a request that cannot be resolved here is unverifiable, so stale too. Driving checks
    this in ``eval_recorded``; ``--records`` drives nothing, so it checks here."""
    from idvs.control.agent import AgentError
    from idvs.eval.run import request_manifest
    from idvs.eval.run_manifest import FIELD_LABELS, first_difference

    man = run / "run_manifest.json"
    if not man.is_file():
        return "stale record: no run manifest"
    try:
        want = request_manifest(req)["identity"]
    except (ConfigError, AgentError) as e:
        return f"stale record: its identity cannot be checked here ({str(e).splitlines()[0][:120]})"
    diff = first_difference(json.loads(man.read_text()).get("identity", {}), want)
    if diff is None:
        return None
    field, have, now = diff
    show = (lambda v: str(v)[:12]) if field == "checkpoint" else (lambda v: str(v)[:40])
    return f"stale record: {FIELD_LABELS.get(field, field)} {show(have)} there, {show(now)} now"


def _recorded_cell(variant: Variant, row: Row, run: Path, req) -> dict:
    """A cell without driving (``--records``): the finished run in `run` if its identity is `req`'s today, or
    "not yet driven" / "no sensor" / "stale record" (``stale_record``)."""
    from paper_repro.runs import column_from_results, finished_run

    why = "not yet driven"
    if finished_run(run):
        why = stale_record(req, run)
        if why is None:
            return _cell(variant, row, run, column_from_results(run))
    elif req.faults:  # a fault on a sensor the agent lacks is no cell at all, driven or not
        from idvs.control.agent import AgentError
        from idvs.eval.run_manifest import inspect_agent
        from idvs.sensors.faults import check_faults

        try:  # (an agent that cannot be set up here, e.g. its checkpoint not yet made, is "not yet driven")
            check_faults(list(req.faults), list(inspect_agent(variant.agent, None, variant.checkpoint).sensors))
        except (ConfigError, AgentError) as e:
            why = f"no sensor {req.faults[0].sensor}" if "has no sensor" in str(e) else why
    return {"row": row.name, "condition": row.condition, "fault": row.fault, "variant": variant.name,
            "agent": variant.agent, "skipped": why}


def markdown(cells: list[dict], suite: str, pairs: Sequence[Sequence[str]] | None = None,
             pending: Sequence[str] = ()) -> str:
    """The DS table: one column per variant, one per difference pair (default: the last variant minus the first)."""
    variants = list(dict.fromkeys(c["variant"] for c in cells))
    rows = list(dict.fromkeys(c["row"] for c in cells))
    by = {(c["row"], c["variant"]): c for c in cells}
    pairs = [tuple(p) for p in pairs] if pairs is not None else \
        ([(variants[-1], variants[0])] if len(variants) >= 2 else [])
    head = ["condition", *variants] + [f"{a} - {b}" for a, b in pairs]
    lines = [f"DS +- std over routes per condition, ours: {suite} (idvs repro ablation)", "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        first = next(c for c in cells if c["row"] == r)
        label = r if first["fault"] is None else f"{r} ({first['fault']}, {first['condition']})"
        out = []
        for v in variants:
            c = by.get((r, v))
            if c is None:
                out.append("-")
            elif c["skipped"]:
                out.append(f"n/a ({c['skipped']})")
            else:
                out.append(f"{c['DS']:.1f}" + (f" +- {c['DS_std']:.1f}" if c["DS_std"] is not None else ""))
        for va, vb in pairs:
            a, b = by.get((r, va)), by.get((r, vb))
            ok = a and b and not a["skipped"] and not b["skipped"]
            out.append(f"{a['DS'] - b['DS']:+.1f}" if ok else "-")
        lines.append(f"| {label} | " + " | ".join(out) + " |")
    lines += ["", "RC % / IS per cell: ablation.csv. The tunnel row drives other routes (each through a tunnel) than "
              "the lighting rows; faults act from onset for the given seconds (idvs.sensors.faults). '-': a row "
              "the variant does not drive (its `rows` in the config)."]
    if pending:
        lines.append("Not yet measured: " + "; ".join(pending) + ".")
    return "\n".join(lines) + "\n"


def csv_text(cells: list[dict]) -> str:
    return dict_csv(cells, ["row", "condition", "fault", "variant", "agent", "DS", "DS_std", "RC", "RC_std", "IS",
                            "IS_std", "n_routes", "skipped", "source"])


def plot(cells: list[dict], path: Path, suite: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    variants = list(dict.fromkeys(c["variant"] for c in cells))
    rows = list(dict.fromkeys(c["row"] for c in cells))
    by = {(c["row"], c["variant"]): c for c in cells if not c["skipped"]}
    x = np.arange(len(rows))
    w = 0.8 / max(len(variants), 1)
    fig, ax = plt.subplots(figsize=(max(6.4, 0.9 * len(rows) + 3), 4.0), dpi=110)
    for k, v in enumerate(variants):
        ds = [by[(r, v)]["DS"] if (r, v) in by else np.nan for r in rows]
        err = [(by[(r, v)]["DS_std"] or 0.0) if (r, v) in by else 0.0 for r in rows]
        ax.bar(x + (k - (len(variants) - 1) / 2) * w, ds, w, yerr=err, capsize=2, label=v)
    ax.set_xticks(x, rows, rotation=20, ha="right")
    ax.set_ylabel("driving score (mean +- std over routes)")
    ax.set_ylim(0, 105)
    ax.set_title(f"DS per lighting condition and sensor fault, {suite}")
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))  # beside the bars, never over one
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def ablation(config: str | Path | None = None, agents: Sequence[str] | None = None, suite: str | None = None,
             seeds: Sequence[int] | None = None, workers: int = 2, out_dir: str | Path = "runs/repro/ablation",
             max_routes: int | None = None, max_steps: int | None = None, progress: bool = True,
             command: str | None = None, say=print, records_only: bool = False,
             records_dir: str | Path | None = None) -> dict[str, Path]:
    """Drive every (variant, row) cell (module doc); write the table, CSV, JSON and plot; their paths.
    `records_only`: drive nothing -- tabulate the cells finished in OUT/runs or recorded in the config's
    ``records``, the others marked "not yet driven"; `records_dir` replaces the config's ``records``."""
    from idvs.eval.run import EvalRequest
    from idvs.sensors.faults import parse_fault
    from paper_repro.runs import column_from_results, eval_recorded, restore_run

    cfg = load_ablation_config(config)
    if records_only and agents:
        raise ConfigError("repro ablation --records: the config's cells as recorded (not --agent)")
    # --records-dir as given; the config's folder is the repository's (an absolute one stays as it is); none for
    # shipped agents in place of the config's variants (not the config's cells)
    records = None if agents else Path(records_dir) if records_dir is not None else \
        ROOT / cfg.records if cfg.records else None
    # a record carries the limits that are part of a run's identity in its name (a smoke test's --max-steps cell
    # is never restored into a full run); --max-routes is not (a run of more routes resumes the record's)
    limits = (f"_seeds{'-'.join(map(str, seeds))}" if seeds else "") + (f"_steps{max_steps}" if max_steps else "")
    variants = [Variant(a, a) for a in agents] if agents else list(cfg.variants)
    if not variants:
        raise ConfigError("repro ablation: no variant (the config's `variants` or --agent)")
    base = suite or cfg.suite
    out = Path(out_dir)
    suites = {c: condition_suite(base, c, out / "suites") for c in dict.fromkeys(
        [*cfg.conditions, *([cfg.fault_condition] if cfg.faults else [])])}
    cells: list[dict] = []
    for row in rows_of(cfg):
        for v in variants:
            if v.rows is not None and row.name not in v.rows:
                continue
            run = out / "runs" / f"{v.name}_{row.name}"
            faults = (parse_fault(row.fault),) if row.fault else ()
            rec = records / f"{v.name}_{row.name}{limits}.json" if records is not None else None
            req = EvalRequest(v.agent, str(suites[row.condition]), tuple(seeds) if seeds else None, workers,
                              str(run), checkpoint=v.checkpoint, max_routes=max_routes, max_steps=max_steps,
                              faults=faults, progress=progress)
            if records_only:
                if rec is not None and rec.is_file() and restore_run(rec, run, str(suites[row.condition])):
                    say(f"{v.name}_{row.name}: restored from the record {rec}")
                cells.append(_recorded_cell(v, row, run, req))
                continue
            say(f"{v.name} ({v.agent}) on {suites[row.condition].stem}"
                f"{' with ' + row.fault if row.fault else ''} -> {run}")
            try:
                outcome = eval_recorded(req, rec, say, str(suites[row.condition]))
            except ConfigError as e:
                if not row.fault or "has no sensor" not in str(e):
                    raise
                say(f"  no cell: {e}")
                cells.append({"row": row.name, "condition": row.condition, "fault": row.fault, "variant": v.name,
                              "agent": v.agent, "skipped": f"no sensor {faults[0].sensor}"})
                continue
            cells.append(_cell(v, row, run, column_from_results(outcome.out)))
    out.mkdir(parents=True, exist_ok=True)
    paths = {"md": out / "ablation.md", "csv": out / "ablation.csv", "json": out / "ablation.json",
             "png": out / "ablation.png"}
    pairs = cfg.pairs if not agents else None
    pending = list(cfg.pending)
    paths["md"].write_text(markdown(cells, base, pairs, pending))
    paths["csv"].write_text(csv_text(cells))
    from idvs.eval.run_manifest import _git_commit

    paths["json"].write_text(json.dumps({
        "suite": base, "seeds": list(seeds) if seeds else None, "config": str(Path(config) if config else
                                                                               DEFAULT_CONFIG),
        "variants": [vars(v) for v in variants], "pairs": pairs, "cells": cells, "pending": pending,
        "records": str(records) if records is not None else None, "records_only": records_only,
        "generated": {"commit": _git_commit(), "command": command, "created": time.strftime("%Y-%m-%dT%H:%M:%S%z")}},
        indent=1))
    plot(cells, paths["png"], base)
    say(paths["md"].read_text())
    return paths


__all__ = ["AblationConfig", "Variant", "ablation", "condition_suite", "load_ablation_config", "rows_of"]

