"""Run a suite of (route, seed) jobs, score each by Leaderboard 1.0 rules, resumable and crash-safe.

    suite = evaluate(jobs, run_fn, out_dir, workers=4, meta={"agent": "interfuser_dvs", ...})

``run_fn(job, log_path) -> RouteRecord`` is an importable top-level callable (it is pickled into worker
processes); ``job`` has ``.route_id: str`` and ``.seed: int`` and is picklable. Each finished route is
scored (``scoring.score_route``), written to ``routes/<route_id>__s<seed>.json`` and ``results.json``
is rebuilt (``results.write_results``), so a SIGKILL loses at most the routes in flight, and a rerun
with the same ``out_dir`` skips every route already recorded.

A route whose ``run_fn`` raises, or whose worker process dies, is recorded as crashed: status
``"Crashed - <ExcType: msg>"``, RC from what it completed (0 unless the runner raised ``RouteCrash``
with a partial record), the traceback appended to ``logs/<route_id>__s<seed>.log``; the suite goes on.
The worker processes are ``idvs.eval.pool.run_isolated``'s (data collection uses the same pool).

Resume (``plan_resume``): a rerun retries every crashed route, and every route that was started but left
no record (cut short: the run was interrupted or killed while it ran), and says so through ``say``. A
route whose last ``max_identical_crashes`` attempts (``configs/eval/evaluator.yaml``, default 2) all
crashed with the same status stays crashed; every crashed attempt's status is kept in the record's
``crash_history``. An interrupted run (``Interrupted``, KeyboardInterrupt) records nothing for the routes
it stops: they are cut short, not crashed.

Which agent, configs and step limits produced ``out_dir`` is the caller's to check before resuming
(``idvs.eval.run_manifest``); this module only keys routes by (route_id, seed).
"""

from __future__ import annotations

import logging
import os
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from functools import partial
from pathlib import Path
from typing import Any, Protocol

from tqdm import tqdm

from idvs.configio import CONFIG_DIR, load, require
from idvs.eval import results as res
from idvs.eval.pool import WorkerDeath, append_log, run_isolated
from idvs.eval.records import RouteRecord
from idvs.eval.scoring import ScoringConfig, SuiteScore, load_scoring_config, score_route

log = logging.getLogger(__name__)

BACKENDS = ("local", "ray")  # where route jobs run: spawn processes here, or Ray tasks (idvs.eval.ray_backend)
STATUS_MAX_CHARS = 300  # a crash message longer than this is cut in the status (the log has it all)
EVALUATOR_YAML = CONFIG_DIR / "eval" / "evaluator.yaml"
CRASHED = "Crashed"  # status prefix of a crashed route


@dataclass(frozen=True)
class EvaluatorConfig:
    """The resume policy (``configs/eval/evaluator.yaml``)."""

    max_identical_crashes: int = 2  # a route that crashed this many times in a row the same way is not retried

    def __post_init__(self) -> None:
        require(self.max_identical_crashes >= 1, "max_identical_crashes must be >= 1")


def load_evaluator_config(path: str | Path | None = None) -> EvaluatorConfig:
    """EvaluatorConfig from ``configs/eval/evaluator.yaml`` (or `path`); defaults if the default file is absent."""
    if path is None and not EVALUATOR_YAML.is_file():
        return EvaluatorConfig()
    return load(EvaluatorConfig, path or EVALUATOR_YAML)


class Job(Protocol):
    """What ``evaluate`` needs of a job; anything else on it is for ``run_fn``."""

    route_id: str
    seed: int


RunFn = Callable[[Any, Path], RouteRecord]


class RouteCrash(RuntimeError):
    """Raise from ``run_fn`` to crash a route while keeping what it measured before the crash.

    ``partial`` (e.g. completed_m, infractions so far) is recorded with status "Crashed - ...".
    """

    def __init__(self, message: str, partial: RouteRecord | None = None) -> None:
        super().__init__(message)
        self.partial = partial


def _job_key(job: Any) -> res.RouteKey:
    return (str(job.route_id), int(job.seed))


def crash_status(exc_type: str, message: str) -> str:
    """``"Crashed - <ExcType>: <first line of message>"``, cut to STATUS_MAX_CHARS."""
    first = message.strip().splitlines()[0] if message.strip() else ""
    status = f"Crashed - {exc_type}: {first}" if first else f"Crashed - {exc_type}"
    return status if len(status) <= STATUS_MAX_CHARS else status[: STATUS_MAX_CHARS - 3] + "..."


def _crashed_record(job: Any, status: str, partial: RouteRecord | None) -> RouteRecord:
    """The record of a crashed route: the runner's partial record if any, else nothing completed."""
    route_id, seed = _job_key(job)
    if isinstance(partial, RouteRecord) and (partial.route_id, partial.seed) == (route_id, seed):
        return replace(partial, status=status, reached_end=False)
    return RouteRecord(
        route_id=route_id, seed=seed, length_m=float(getattr(job, "length_m", 0.0) or 0.0), status=status,
        faults=list(getattr(job, "faults", ())),
    )


def is_crashed(rec: RouteRecord) -> bool:
    return rec.status.startswith(CRASHED)


def crash_streak(rec: RouteRecord) -> int:
    """How many of the route's last attempts crashed with its current status (0 if it did not crash)."""
    if not is_crashed(rec):
        return 0
    history = rec.crash_history or [rec.status]  # a record from before crash_history existed
    n = 0
    for status in reversed(history):
        if status != rec.status:
            break
        n += 1
    return max(n, 1)


@dataclass
class ResumePlan:
    """What a (re)run of ``keys`` in a results directory does with each route."""

    keep: list[res.RouteKey] = field(default_factory=list)  # recorded and finished: not rerun
    retry: list[RouteRecord] = field(default_factory=list)  # crashed before: rerun (the last record)
    stuck: list[RouteRecord] = field(default_factory=list)  # crashed the same way too often: kept crashed
    cut_short: list[res.RouteKey] = field(default_factory=list)  # started by an earlier run, never recorded
    new: list[res.RouteKey] = field(default_factory=list)  # never started
    max_identical_crashes: int = 2

    @property
    def todo(self) -> set[res.RouteKey]:
        return {(r.route_id, r.seed) for r in self.retry} | set(self.cut_short) | set(self.new)

    def summary(self, out_dir: Path | str) -> str | None:
        """One line for a resumed run (None for a fresh one): what is kept, retried and left crashed."""
        n = len(self.keep) + len(self.retry) + len(self.stuck) + len(self.cut_short) + len(self.new)
        if len(self.new) == n:
            return None
        parts = [f"resuming {out_dir}: {len(self.keep) + len(self.stuck)} of {n} routes recorded"]
        if self.retry:
            parts.append(f"retrying {len(self.retry)} crashed (" + "; ".join(
                f"{r.route_id} seed {r.seed}: {r.status} [crash {crash_streak(r)} of "
                f"{self.max_identical_crashes}]" for r in self.retry[:3]) + (", ..." if len(self.retry) > 3 else "")
                + ")")
        if self.cut_short:
            parts.append(f"rerunning {len(self.cut_short)} cut short by an interrupted run")
        if self.new:
            parts.append(f"{len(self.new)} not run yet")
        if self.stuck:
            parts.append(f"{len(self.stuck)} stay crashed after {self.max_identical_crashes} identical crashes ("
                         + "; ".join(f"{r.route_id} seed {r.seed}: {r.status}" for r in self.stuck[:3])
                         + (", ..." if len(self.stuck) > 3 else "") + "; a fresh --out runs them again)")
        return "; ".join(parts)


def plan_resume(out_dir: Path | str, keys: Sequence[res.RouteKey], records: dict[res.RouteKey, RouteRecord],
                max_identical_crashes: int) -> ResumePlan:
    """Sort `keys` by what the results directory holds: kept, crashed (retried or stuck), cut short, new.

    records: the readable route records of `out_dir` (``results.scan_routes``). A route counts as started
    when its log exists (the evaluator writes a line there before running it).
    """
    plan = ResumePlan(max_identical_crashes=max_identical_crashes)
    for k in keys:
        rec = records.get(k)
        if rec is None:
            (plan.cut_short if res.log_path(out_dir, *k).exists() else plan.new).append(k)
        elif not is_crashed(rec):
            plan.keep.append(k)
        elif crash_streak(rec) >= max_identical_crashes:
            plan.stuck.append(rec)
        else:
            plan.retry.append(rec)
    return plan


def run_guarded(job: Any, run_fn: RunFn, log_file: Path) -> RouteRecord:
    """``run_fn(job, log_file)``, turning an exception into a crashed record (traceback -> log_file).

    The record is not scored yet. ``wall_s`` is filled with the measured time if the runner left it 0.
    """
    t0 = time.perf_counter()
    try:
        rec = run_fn(job, log_file)
        if not isinstance(rec, RouteRecord):
            raise TypeError(f"run_fn returned {type(rec).__name__}, expected RouteRecord")
        if (rec.route_id, rec.seed) != _job_key(job):
            raise ValueError(
                f"run_fn returned the record of {(rec.route_id, rec.seed)} for job {_job_key(job)}"
            )
    except (Exception, SystemExit) as e:
        append_log(
            log_file,
            f"[idvs.eval] route {_job_key(job)} crashed after {time.perf_counter() - t0:.1f} s:\n"
            + traceback.format_exc(),
        )
        rec = _crashed_record(job, crash_status(type(e).__name__, str(e)), getattr(e, "partial", None))
    if rec.wall_s == 0:
        rec = replace(rec, wall_s=time.perf_counter() - t0)
    return rec


def _route_worker(run_fn: RunFn, out_dir: Path, job: Any) -> dict:
    """Worker process body (its output already goes to the route's log): the guarded record, as JSON."""
    log_file = res.log_path(out_dir, *_job_key(job))
    append_log(log_file, f"[idvs.eval] route {_job_key(job)} in worker pid {os.getpid()}")
    return run_guarded(job, run_fn, log_file).to_json()


def _route_inprocess(job: Any, run_fn: RunFn, out_dir: Path) -> RouteRecord:
    """One route in this process (workers = 1), its start logged like a worker's."""
    log_file = res.log_path(out_dir, *_job_key(job))
    append_log(log_file, f"[idvs.eval] route {_job_key(job)} in process pid {os.getpid()}")
    return run_guarded(job, run_fn, log_file)


def _run_parallel(
    todo: Sequence[Any], run_fn: RunFn, out_dir: Path, workers: int, finish: Callable[[RouteRecord], None]
) -> None:
    """Each job in its own 'spawn' process, at most ``workers`` alive at once; ``finish`` per record."""

    def died(job: Any, death: WorkerDeath) -> None:
        append_log(
            res.log_path(out_dir, *_job_key(job)),
            f"[idvs.eval] worker pid {death.pid} for route {_job_key(job)} died ({death.description}) "
            f"after {death.elapsed_s:.1f} s without returning a record",
        )
        rec = _crashed_record(job, crash_status("WorkerDied", f"worker process {death.description}"), None)
        finish(replace(rec, wall_s=death.elapsed_s))

    run_isolated(
        todo, partial(_route_worker, run_fn, out_dir), workers,
        on_result=lambda job, data: finish(RouteRecord.from_json(data)), on_death=died,
        log_file=lambda job: res.log_path(out_dir, *_job_key(job)),
        name=lambda job: f"idvs-route-{res.route_stem(*_job_key(job))}",
    )


def evaluate(
    jobs: Sequence[Job],
    run_fn: RunFn,
    out_dir: Path | str,
    workers: int = 1,
    progress: bool = True,
    meta: dict[str, Any] | None = None,
    *,
    scoring: ScoringConfig | None = None,
    config: EvaluatorConfig | None = None,
    say: Callable[[str], None] | None = None,
    backend: str = "local",
    address: str | None = None,
) -> SuiteScore:
    """Run every job not yet recorded in ``out_dir`` (and retry the crashed and cut-short ones, see the
    module doc), record and score it, return the suite score.

    jobs: (route_id, seed) must be unique. run_fn: importable top-level ``run_fn(job, log_path)``.
    workers: 1 runs in this process; > 1 runs each route in its own 'spawn' process, at most
    ``workers`` at once. meta: written to ``results.json`` ``meta`` (e.g. agent, suite, config); its
    "agent"/"suite" fill records that leave them empty, and its "config" is saved as ``config.yaml``.
    scoring: penalties (default: ``configs/eval/leaderboard.yaml``). config: the resume policy (default
    ``configs/eval/evaluator.yaml``). say(line): told what a resumed run keeps, retries and leaves crashed
    (one line). Prints nothing itself (besides the tqdm bar on stderr); the caller prints
    ``table.format_table2(suite, ...)``. backend: "local" (this process / spawn processes) or "ray" (each
    route a Ray task, ``idvs.eval.ray_backend``: a local Ray of ``workers`` CPUs, or the cluster at
    ``address``); the records, files and resume are the same.
    """
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if address is not None and backend != "ray":
        raise ValueError("address is for backend 'ray'")
    out_dir = Path(out_dir)
    jobs = list(jobs)
    keys = [_job_key(j) for j in jobs]
    if len(set(keys)) != len(keys):
        dup = sorted({k for k in keys if keys.count(k) > 1})
        raise ValueError(f"duplicate (route_id, seed) jobs: {dup}")
    for k in keys:
        res.route_stem(*k)  # validates route ids as file names before anything runs
    scoring = scoring or load_scoring_config()
    config = config or load_evaluator_config()
    meta = dict(meta or {})
    (out_dir / res.ROUTES_DIR).mkdir(parents=True, exist_ok=True)
    (out_dir / res.LOGS_DIR).mkdir(parents=True, exist_ok=True)
    full_meta: dict[str, Any] = {"seeds": sorted({s for _, s in keys}), "workers": workers, **meta}
    if "config" in meta:
        res.save_config(out_dir, meta["config"])

    scan = res.scan_routes(out_dir)
    for c in scan.corrupt:
        log.warning("corrupt route file %s (%s): rerunning that route", c.path, c.reason)
    plan = plan_resume(out_dir, keys, scan.records, config.max_identical_crashes)
    line = plan.summary(out_dir)
    if line and say is not None:
        say(line)
    todo_keys = plan.todo
    todo = [j for j, k in zip(jobs, keys, strict=True) if k in todo_keys]
    history = {k: list(r.crash_history or [r.status]) for k, r in scan.records.items() if is_crashed(r)}
    suite = res.write_results(out_dir, full_meta, keys, scoring)

    bar = tqdm(
        total=len(jobs),
        initial=len(jobs) - len(todo),
        disable=not progress,
        unit="route",
        desc=str(meta.get("agent") or "routes"),
        dynamic_ncols=True,
    )

    def finish(rec: RouteRecord) -> None:
        nonlocal suite
        key = (rec.route_id, rec.seed)
        crashes = history.get(key, []) + ([rec.status] if is_crashed(rec) else [])
        rec = replace(
            rec, agent=rec.agent or str(meta.get("agent", "")), suite=rec.suite or str(meta.get("suite", "")),
            crash_history=crashes,
        )
        scored = score_route(rec, scoring)
        res.write_route(out_dir, scored)
        suite = res.write_results(out_dir, full_meta, keys, scoring)
        if is_crashed(scored):
            log.warning(
                "route %s seed %d %s (log: %s)",
                scored.route_id,
                scored.seed,
                scored.status,
                res.log_path(out_dir, scored.route_id, scored.seed),
            )
        bar.update(1)
        bar.set_postfix(DS=f"{suite.DS:.1f}", last=f"{scored.route_id}:{scored.DS:.1f}")

    try:
        if backend == "ray":
            from idvs.eval.ray_backend import run_ray

            def died(job: Any, description: str, elapsed_s: float) -> None:
                append_log(res.log_path(out_dir, *_job_key(job)),
                           f"[idvs.eval] ray task for route {_job_key(job)} died ({description}) after "
                           f"{elapsed_s:.1f} s without returning a record")
                rec = _crashed_record(job, crash_status("WorkerDied", description), None)
                finish(replace(rec, wall_s=elapsed_s))

            run_ray(todo, run_fn, lambda job: res.log_path(out_dir, *_job_key(job)), workers, finish, died,
                    address)
        elif workers == 1:
            for job in todo:
                finish(_route_inprocess(job, run_fn, out_dir))
        else:
            _run_parallel(todo, run_fn, out_dir, workers, finish)
    finally:
        bar.close()
    return suite
