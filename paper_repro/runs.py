"""Columns of the paper's tables from our closed-loop runs: drive an agent (resumable) or read a recorded run.

    col = column_from_results("docs/results/closed_loop/town_long_expert.json")   # a recorded run
    cols = drive_columns(["interfuser_dvs"], "town_short", None, workers=2, out_dir="runs/repro/table2")

A recorded run is an ``idvs eval`` results.json with its run manifest beside it (``<dir>/run_manifest.json``
or, for the records committed under docs/results, ``<name>.manifest.json``); a driven run lives in
``OUT/runs/<agent>_<suite>[_seeds..]`` so a rerun of the same command resumes it, then only tabulates.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from idvs.configio import ConfigError
from idvs.eval.table import TABLE2_INFRACTION_ROWS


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


def default_drive_difference(col: Column) -> str | None:
    """Whether a recorded column is what today's default drive of it would be: None when the run's whole identity
    (its manifest's) is that of ``idvs eval --agent A --suite S [--seeds ...]`` with today's shipped checkpoint and
    configs -- the same check the evaluator makes before it resumes a run; else one line naming the first field
    that differs, and for the agent config the keys whose values differ (a key added since the run reads "absent
    there": an option the code of that run did not have). No manifest: "no run manifest"."""
    from idvs.control.agent import AgentError
    from idvs.eval.run import EvalRequest, request_manifest
    from idvs.eval.run_manifest import FIELD_LABELS, first_difference
    from idvs.sensors.faults import parse_fault

    man_path = col.provenance.get("manifest")
    if not man_path or not Path(man_path).is_file():
        return "no run manifest"
    man = json.loads(Path(man_path).read_text())
    ident = man.get("identity", {})
    try:
        req = EvalRequest(str(ident.get("agent")), str(ident.get("suite")),
                          None if ident.get("seeds") is None else tuple(ident["seeds"]),
                          max_steps=ident.get("max_steps"),
                          faults=tuple(parse_fault(f) for f in ident.get("faults") or ()),
                          action_delay_ms=float(ident.get("action_delay_ms") or 0.0))
        now = request_manifest(req)
    except (ConfigError, AgentError) as e:
        return f"today's default drive cannot be resolved here ({str(e).splitlines()[0][:120]})"
    diff = first_difference(ident, now["identity"])
    if diff is None:
        return None
    key, have, want = diff
    line = f"{FIELD_LABELS.get(key, key)} {str(have)[:16]} there, {str(want)[:16]} today"
    if key == "agent_config":
        a, b = _flat(man.get("configs", {}).get("agent", {})), _flat(now["configs"]["agent"])
        keys = [k for k in sorted(set(a) | set(b)) if a.get(k, "absent") != b.get(k, "absent")]
        shown = ", ".join(f"{k} {a.get(k, 'absent')} -> {b.get(k, 'absent')}" for k in keys[:6])
        line += f" ({len(keys)} keys: {shown}{', ...' if len(keys) > 6 else ''})"
    return line


def default_drive_note(col: Column) -> str:
    """The tables' note on ``default_drive_difference``: "today's default drive" or "not today's default drive:
    ..." (a record made before an option was added stays the record of that run; rerun it to get today's)."""
    why = default_drive_difference(col)
    return "today's default drive" if why is None else f"not today's default drive: {why}"


def _flat(d: Any, prefix: str = "") -> dict:
    """{"a.b": leaf} of a nested dict."""
    if not isinstance(d, dict):
        return {prefix: d}
    out: dict = {}
    for k, v in d.items():
        out.update(_flat(v, f"{prefix}.{k}" if prefix else str(k)))
    return out


def finished_run(run_dir: str | Path) -> bool:
    """Whether `run_dir` holds a finished ``idvs eval`` run (a results.json with no route pending)."""
    p = Path(run_dir) / "results.json"
    return p.is_file() and not json.loads(p.read_text())["meta"].get("pending")


def record_run(run_dir: str | Path, record: str | Path) -> bool:
    """Record a finished ``idvs eval --out`` directory as ``<record>`` (its results.json) and
    ``<record stem>.manifest.json`` (its run manifest) -- the form of the records under docs/results, small
    enough to commit, from which ``restore_run`` rebuilds the directory. Writes only what changed (atomic);
    True when it wrote. ConfigError (one line) for an unfinished run."""
    from idvs.fsio import atomic_write_text

    run, rec = Path(run_dir), Path(record)
    res_path, man_path = run / "results.json", run / "run_manifest.json"
    if not res_path.is_file() or not man_path.is_file():
        raise ConfigError(f"{run}: no results.json and run_manifest.json to record")
    if not finished_run(run):
        raise ConfigError(f"{run}: the run is not finished; it is not recorded")
    wrote = False
    for src, dst in ((res_path, rec), (man_path, rec.with_suffix(".manifest.json"))):
        text = src.read_text()
        if not dst.is_file() or dst.read_text() != text:
            dst.parent.mkdir(parents=True, exist_ok=True)
            atomic_write_text(dst, text)
            wrote = True
    return wrote


def restore_run(record: str | Path, run_dir: str | Path, suite: str | None = None) -> bool:
    """Rebuild an ``idvs eval --out`` directory from a record (``record_run``): its run manifest, results.json
    and one route file per route, so that ``idvs eval`` with that --out checks the record's identity against its
    own (another checkpoint, config or suite is refused, one line) and resumes: a finished record drives nothing.
    Only into a directory without a run manifest (an existing run is never overwritten); True when it restored.
    `suite`: the path of a generated suite file of the same name as the record's in another folder (``idvs repro
    ablation``'s OUT/suites/) -- the identity's ``suite`` is set to it; its ``suite_routes`` hash still checks
    that the routes are the recorded ones."""
    from idvs.eval.results import atomic_write_json, route_path

    rec, run = Path(record), Path(run_dir)
    man = rec.with_suffix(".manifest.json")
    if (run / "run_manifest.json").exists():
        return False
    if not rec.is_file() or not man.is_file():
        raise ConfigError(f"{rec}: a record needs its results JSON and {man.name} beside it")
    d = json.loads(rec.read_text())
    for r in d.get("routes", []):  # the route files' own content (results.json lists them verbatim)
        p = route_path(run, r["route_id"], r["seed"])
        p.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_json(p, r)
    m = json.loads(man.read_text())
    if suite is not None and Path(str(m["identity"].get("suite"))).name == Path(suite).name:
        m["identity"]["suite"] = suite
    atomic_write_json(run / "results.json", d)  # as recorded (a resume rebuilds it from routes/)
    atomic_write_json(run / "run_manifest.json", m)
    return True


def eval_recorded(req: Any, record: str | Path | None, say: Callable[[str], Any] = print,
                  suite: str | None = None, copy_from: str | Path | None = None) -> Any:
    """``run_eval(req)`` with a committed record: restore `record` into ``req.out`` first (``restore_run``; `suite`
    as there), so a recorded run is checked and tabulated, not driven again; record the finished run there after.
    `copy_from`: a finished run of another command (``idvs repro delay --zero-from``: the same plain run ``repro
    scenarios`` drives), copied into ``req.out`` without its figure strips when neither ``req.out`` nor the record
    holds the run (the record comes first). A restored record or a copy the evaluator refuses as another run's
    (another checkpoint, agent config, world ...: it is stale) is dropped with a line saying why, the run driven
    afresh and recorded in its place. A finished run (restored finished, or finished before in ``req.out`` with
    the record's routes) leaves the record as it is: the resume drives nothing, and a rewrite would only add this
    session to the manifest's ``runs`` and touch ``updated``. `record` None: no record read or written. Returns
    the EvalOutcome."""
    import shutil

    from idvs.eval.run import run_eval
    from idvs.eval.run_manifest import RunIdentityError

    run = Path(req.out)
    rec = Path(record) if record is not None else None
    restored = rec is not None and rec.is_file() and restore_run(rec, run, suite)
    if restored:
        say(f"{run.name}: restored from the record {rec}")
    copied = not restored and copy_from is not None and _copy_run(Path(copy_from), run)
    if copied:
        say(f"{run.name}: copied from {copy_from} (checked by the evaluator, not driven again)")
    # a finished run (restored, or this OUT's own from before) resumes with nothing to drive: its record is left as
    # it is when it holds the same routes (a rewrite would only add this session to the manifest and touch a stamp)
    complete = finished_run(run)
    try:
        outcome = run_eval(req, say=say)
    except RunIdentityError as e:
        if not (restored or copied):
            raise
        source = f"the record {rec}" if restored else f"the run copied from {copy_from}"
        say(f"{run.name}: {source} is another run's, dropped and driven afresh ({str(e).split(';')[0]})")
        shutil.rmtree(run)
        restored = complete = False
        outcome = run_eval(req, say=say)
    if rec is not None and complete and not restored and not _same_routes(run, rec):
        complete = False  # this OUT's own finished run (or a copy) is not what the record holds: record it
    if rec is not None and not complete and record_run(run, rec):
        say(f"{run.name}: recorded -> {rec}")
    return outcome


def _copy_run(src: Path, run: Path) -> bool:
    """Copy the finished run `src` to `run` (its scenes/ left out) when `run` holds no run yet; True when it
    copied."""
    import shutil

    if (run / "run_manifest.json").exists() or not finished_run(src):
        return False
    shutil.copytree(src, run, ignore=shutil.ignore_patterns("scenes"), dirs_exist_ok=True)
    return True


def _same_routes(run_dir: Path, record: Path) -> bool:
    """Whether the record holds the run's per-route results (results.json's, its stamps aside)."""
    if not record.is_file():
        return False
    return json.loads(record.read_text()).get("routes") == json.loads((run_dir / "results.json").read_text()).get(
        "routes")


def dict_csv(rows: Sequence[dict], keys: Sequence[str] | None = None) -> str:
    """CSV text of `rows` (a header of `keys`, default the first row's; other keys of a row ignored)."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, list(keys) if keys is not None else list(rows[0]), extrasaction="ignore",
                       lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue()


def run_dir_for(out_dir: str | Path, agent: str, suite: str, seeds: Sequence[int] | None,
                max_steps: int | None = None, action_delay_ms: float = 0.0) -> Path:
    """Where `idvs repro table2` keeps an agent's run (so a rerun resumes it, then only tabulates)."""
    from idvs.eval.run import EvalRequest, default_out

    name = Path(default_out(EvalRequest(agent, suite, tuple(seeds) if seeds else None,
                                        action_delay_ms=action_delay_ms))).name
    return Path(out_dir) / "runs" / (name + (f"_steps{max_steps}" if max_steps else ""))


def drive_columns(agents: Sequence[str], suite: str, seeds: Sequence[int] | None, workers: int = 1,
                  out_dir: str | Path = "runs/repro", checkpoint: str | None = None, max_routes: int | None = None,
                  max_steps: int | None = None, progress: bool = True, say: Callable[[str], Any] = print,
                  action_delay_ms: float = 0.0, scenes: bool = False,
                  records: str | Path | None = None, copy_from: str | Path | None = None) -> list[Column]:
    """Drive each agent on `suite` (on `seeds`) closed loop, each run resumable in ``run_dir_for``; a column
    each. ``checkpoint`` is for a single agent only; ``action_delay_ms`` as ``idvs eval --action-delay-ms``;
    ``scenes``: figure strips of the scenarios into the run's scenes/ (idvs.eval.casestudy; a run restored from a
    record has none); ``records``: a folder of committed records, ``<run name>.json`` + ``.manifest.json``, each
    run restored from there and recorded there (``eval_recorded``; not with ``checkpoint``: the name does not
    carry it); ``copy_from``: a folder of finished runs of another command, the run of the same name copied from
    there when neither OUT nor the records hold it (``eval_recorded``)."""
    from idvs.eval.run import EvalRequest

    if checkpoint is not None and len(agents) != 1:
        raise ConfigError("--checkpoint needs exactly one --agent")
    cols = []
    for agent in agents:
        run = run_dir_for(out_dir, agent, suite, seeds, max_steps, action_delay_ms)
        say(f"{agent} on {suite}{' seeds ' + ','.join(map(str, seeds)) if seeds else ''}"
            f"{f' delay {action_delay_ms:g} ms' if action_delay_ms else ''} -> {run}")
        req = EvalRequest(agent, suite, tuple(seeds) if seeds else None, workers, str(run), checkpoint=checkpoint,
                          max_routes=max_routes, max_steps=max_steps, progress=progress,
                          action_delay_ms=action_delay_ms, scenes=scenes)
        rec = Path(records) / f"{run.name}.json" if records is not None and checkpoint is None else None
        outcome = eval_recorded(req, rec, say, copy_from=None if copy_from is None else Path(copy_from) / run.name)
        cols.append(column_from_results(outcome.out))
    return cols
