"""The paper's Table 2 (its detailed Leaderboard results) for our agents, beside the paper's own numbers.

    idvs repro table2 [--agent interfuser_dvs[,interfuser,...]] [--suite town_long] [--seeds 7001,7002,7003]
                      [--quick] [--workers 2] [--out runs/repro/table2]
    idvs repro table2 --from docs/results/closed_loop/town_long_interfuser_dvs_tiny.json [--from ...] --out DIR

Each agent drives the suite closed loop (``idvs.eval.run``, resumable: the run lives in
``OUT/runs/<agent>_<suite>[_seeds..]`` and a rerun of the same command only tabulates), or ``--from`` reads
recorded runs (a results.json with its ``.manifest.json`` / ``run_manifest.json`` beside it) without
driving. ``--quick`` is ``--suite town_short``. Writes ``OUT/table2.md``, ``table2.csv`` and ``table2.json``:
the Table 2 rows (DS, RC, IS, then every infraction per km, the paper's order) with one column per run
labelled "ours: <suite> (<agent>)" and the paper's column labelled "paper: CARLA Town05 Long". DS / RC / IS
are means over the run's routes with the sample std (each route is its own seed: with ``--seeds`` the std is
over those seeds); per-km rates are the Leaderboard's (all infractions over all km, no std). Every column
records where it came from: the run's commit, command, agent-config / world-config / sensor hashes, the
checkpoint's sha256 and the seeds.
"""

from __future__ import annotations

import csv
import io
import json
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

from idvs.configio import ConfigError
from idvs.eval.table import TABLE2_INFRACTION_ROWS, Table2Reference, load_paper_table2

QUICK_SUITE = "town_short"  # --quick: the short suite (Table 2 of the README's main job)
DEFAULT_SUITE = "town_long"  # the paper's Town05 Long analogue
DEFAULT_AGENT = "interfuser_dvs"


@dataclass(frozen=True)
class Column:
    """One measured column of Table 2: a run's suite block and where it came from."""

    label: str  # "ours: town_long (interfuser_dvs)"
    agent: str
    suite: str
    seeds: list[int]
    n_routes: int
    DS: float
    RC: float
    IS: float
    DS_std: float | None
    RC_std: float | None
    IS_std: float | None
    per_km: dict[str, float]
    counts: dict[str, int]
    source: str  # the results.json it was read from
    provenance: dict = field(default_factory=dict)


def _manifest_for(results: Path) -> Path | None:
    """The run manifest beside a results file: <dir>/run_manifest.json, or <name>.manifest.json for records."""
    for p in (results.parent / "run_manifest.json", results.with_suffix(".manifest.json")):
        if p.exists():
            return p
    return None


def resolve_results(source: str | Path) -> Path:
    """A run directory or a results JSON file -> the results JSON (ConfigError, one line)."""
    p = Path(source)
    p = p / "results.json" if p.is_dir() else p
    if not p.is_file():
        raise ConfigError(f"{source}: no results.json (an `idvs eval --out` directory or a results JSON)")
    return p


def column_from_results(source: str | Path) -> Column:
    """Read a finished run's Table 2 block (results.json + its manifest, when there is one)."""
    path = resolve_results(source)
    d = json.loads(path.read_text())
    try:
        meta, s = d["meta"], d["suite"]
    except KeyError as e:
        raise ConfigError(f"{path}: not an idvs eval results file (no {e} block)") from None
    if meta.get("pending"):
        raise ConfigError(f"{path}: the run is not finished ({len(meta['pending'])} routes pending); rerun its "
                         f"`idvs eval` with the same --out to finish it")
    prov: dict = {}
    man_path = _manifest_for(path)
    if man_path is not None:
        man = json.loads(man_path.read_text())
        ident = man.get("identity", {})
        prov = {"manifest": str(man_path), **{k: ident.get(k) for k in (
            "checkpoint", "agent_config", "world_config", "sensors", "criteria", "scoring", "suite_routes",
            "faults", "max_steps")}, "commit": man.get("provenance", {}).get("commit"),
            "command": man.get("provenance", {}).get("command")}
    agent, suite = str(meta.get("agent")), str(meta.get("suite"))
    return Column(
        label=f"ours: {Path(suite).stem} ({agent})", agent=agent, suite=suite, seeds=list(meta.get("seeds") or []),
        n_routes=int(s["n_routes"]), DS=float(s["DS"]), RC=float(s["RC"]), IS=float(s["IS"]),
        DS_std=s.get("DS_std"), RC_std=s.get("RC_std"), IS_std=s.get("IS_std"),
        per_km={k: float(s["per_km"].get(k, 0.0)) for _, k in TABLE2_INFRACTION_ROWS},
        counts={k: int(s.get("counts", {}).get(k, 0)) for _, k in TABLE2_INFRACTION_ROWS},
        source=str(path), provenance=prov)


# ------------------------------------------------------------------------------------------------ the table
ROW_LABELS = ("Driving Score (DS)", "Route Completion (RC)", "Infraction Score (IS)",
              *(lab for lab, _ in TABLE2_INFRACTION_ROWS))


def _cells(DS, RC, IS, per_km, stds=(None, None, None)) -> list[str]:
    def pm(x: float, s: float | None, fmt: str, unit: str = "") -> str:
        return f"{x:{fmt}}" + ("" if s is None else f" ± {s:{fmt}}") + unit

    return [pm(DS, stds[0], ".2f"), pm(RC, stds[1], ".1f", " %"), pm(IS, stds[2], ".3f"),
            *(f"{per_km.get(k, 0.0):.3f} /km" for _, k in TABLE2_INFRACTION_ROWS)]


def markdown(columns: Sequence[Column], paper: Table2Reference) -> str:
    """Table 2 as markdown: Metric | every measured column | the paper's column."""
    cols = [_cells(c.DS, c.RC, c.IS, c.per_km, (c.DS_std, c.RC_std, c.IS_std)) for c in columns]
    cols.append(_cells(paper.DS, paper.RC, paper.IS, paper.per_km.as_dict()))
    header = ["Metric", *(c.label for c in columns), paper.label]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join([lab, *(c[i] for c in cols)]) + " |" for i, lab in enumerate(ROW_LABELS)]
    notes = [f"- {c.label}: {c.n_routes} routes (seeds {', '.join(map(str, c.seeds))}); ± is the sample std over "
             f"them; checkpoint {str(c.provenance.get('checkpoint') or 'none')[:12]}, commit "
             f"{c.provenance.get('commit', 'unknown')}; source {c.source}" for c in columns]
    notes.append(f"- {paper.label}: the paper's Table 2 (InterFuserDVS on CARLA's Town05 Long), reference only: "
                 "another simulator and route set than ours")
    return "\n".join(lines) + "\n\n" + "\n".join(notes) + "\n"


def csv_text(columns: Sequence[Column], paper: Table2Reference) -> str:
    """Long form: metric, column, value, std (blank where there is none), unit."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["metric", "column", "value", "std", "unit"])
    keys = [("DS", ""), ("RC", "%"), ("IS", "")]
    for label, vals, stds in [(c.label, c, (c.DS_std, c.RC_std, c.IS_std)) for c in columns] + [
            (paper.label, paper, (None, None, None))]:
        per_km = vals.per_km if isinstance(vals.per_km, dict) else vals.per_km.as_dict()
        for (k, unit), s in zip(keys, stds, strict=True):
            w.writerow([k, label, f"{getattr(vals, k):.6g}", "" if s is None else f"{s:.6g}", unit])
        for _, k in TABLE2_INFRACTION_ROWS:
            w.writerow([k, label, f"{per_km.get(k, 0.0):.6g}", "", "1/km"])
    return buf.getvalue()


def write_table2(columns: Sequence[Column], out_dir: str | Path, paper: Table2Reference | None = None,
                 command: str | None = None) -> dict[str, Path]:
    """Write table2.md / .csv / .json into `out_dir`; the paths written."""
    from idvs.eval.results import atomic_write_json
    from idvs.eval.run_manifest import _git_commit
    from idvs.fsio import atomic_write_text

    if not columns:
        raise ConfigError("table2: no measured column (give --agent or --from)")
    paper = paper or load_paper_table2()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"md": out / "table2.md", "csv": out / "table2.csv", "json": out / "table2.json"}
    atomic_write_text(paths["md"], markdown(columns, paper))
    atomic_write_text(paths["csv"], csv_text(columns, paper))
    atomic_write_json(paths["json"], {
        "table": "table2",
        "rows": list(ROW_LABELS),
        "columns": [asdict(c) for c in columns],
        "paper": {"label": paper.label, "DS": paper.DS, "RC": paper.RC, "IS": paper.IS,
                  "per_km": paper.per_km.as_dict()},
        "generated": {"commit": _git_commit(), "command": command,
                      "created": time.strftime("%Y-%m-%dT%H:%M:%S%z")},
    })
    return paths


# ---------------------------------------------------------------------------------------------- the command
def run_dir_for(out_dir: str | Path, agent: str, suite: str, seeds: Sequence[int] | None,
                max_steps: int | None = None) -> Path:
    """Where `idvs repro table2` keeps an agent's run (so a rerun resumes it, then only tabulates)."""
    from idvs.eval.run import EvalRequest, default_out

    name = Path(default_out(EvalRequest(agent, suite, tuple(seeds) if seeds else None))).name
    return Path(out_dir) / "runs" / (name + (f"_steps{max_steps}" if max_steps else ""))


def table2(agents: Sequence[str] = (DEFAULT_AGENT,), suite: str | None = None, seeds: Sequence[int] | None = None,
           quick: bool = False, workers: int = 1, out_dir: str | Path = "runs/repro/table2",
           sources: Sequence[str | Path] = (), checkpoint: str | None = None, max_routes: int | None = None,
           max_steps: int | None = None, progress: bool = True, command: str | None = None,
           say=print) -> dict[str, Path]:
    """Drive each of `agents` on the suite (``--quick``: town_short) and / or read `sources`; write the tables.

    ``checkpoint`` applies to a single agent only (which weights it loads); with several agents each loads
    its shipped checkpoint."""
    from idvs.eval.run import EvalRequest, run_eval

    if quick and suite not in (None, QUICK_SUITE):
        raise ConfigError(f"--quick runs {QUICK_SUITE}; it does not combine with --suite {suite}")
    if checkpoint is not None and len(agents) != 1:
        raise ConfigError("--checkpoint needs exactly one --agent")
    suite = QUICK_SUITE if quick else (suite or DEFAULT_SUITE)
    columns = [column_from_results(s) for s in sources]  # a bad --from fails before anything drives
    for agent in agents:
        run = run_dir_for(out_dir, agent, suite, seeds, max_steps)
        say(f"table2: {agent} on {suite}{' seeds ' + ','.join(map(str, seeds)) if seeds else ''} -> {run}")
        outcome = run_eval(EvalRequest(agent, suite, tuple(seeds) if seeds else None, workers, str(run),
                                       checkpoint=checkpoint, max_routes=max_routes, max_steps=max_steps,
                                       progress=progress), say=say)
        columns.append(column_from_results(outcome.out))
    paths = write_table2(columns, out_dir, command=command)
    say(paths["md"].read_text())
    return paths
