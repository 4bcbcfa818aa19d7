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
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import multiprocessing.connection as mpc
import os
import signal
import sys
import time
import traceback
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Protocol

from tqdm import tqdm

from idvs.eval import results as res
from idvs.eval.records import RouteRecord
from idvs.eval.scoring import ScoringConfig, SuiteScore, load_scoring_config, score_route

log = logging.getLogger(__name__)

EXIT_GRACE_S = 60.0  # [s] a worker that sent its record but has not exited after this is terminated
STATUS_MAX_CHARS = 300  # a crash message longer than this is cut in the status (the log has it all)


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


def _append_log(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a", encoding="utf-8") as fh:
        fh.write(text if text.endswith("\n") else text + "\n")


def _crash_status(exc_type: str, message: str) -> str:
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
        _append_log(
            log_file,
            f"[idvs.eval] route {_job_key(job)} crashed after {time.perf_counter() - t0:.1f} s:\n"
            + traceback.format_exc(),
        )
        rec = _crashed_record(job, _crash_status(type(e).__name__, str(e)), getattr(e, "partial", None))
    if rec.wall_s == 0:
        rec = replace(rec, wall_s=time.perf_counter() - t0)
    return rec


def _child_main(job: Any, run_fn: RunFn, log_file: Path, conn: mpc.Connection) -> None:
    """Worker process body: output goes to the route's log; the record goes back through ``conn``."""
    log_file.parent.mkdir(parents=True, exist_ok=True)
    with open(log_file, "ab") as fh:  # fd-level, so C extensions' output lands there too
        sys.stdout.flush()
        sys.stderr.flush()
        os.dup2(fh.fileno(), 1)
        os.dup2(fh.fileno(), 2)
    _append_log(log_file, f"[idvs.eval] route {_job_key(job)} in worker pid {os.getpid()}")
    rec = run_guarded(job, run_fn, log_file)
    conn.send(rec.to_json())
    conn.close()


def _exit_description(code: int | None) -> str:
    if code is not None and code < 0:
        try:
            return f"killed by signal {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit code {code}"


@dataclass
class _Worker:
    job: Any
    proc: Any  # multiprocessing.context.SpawnProcess
    conn: mpc.Connection
    log_file: Path
    t0: float
    result: dict | None = None
    reported: bool = False
    eof: bool = False
    sent_at: float | None = field(default=None)


def _run_parallel(
    todo: Sequence[Any], run_fn: RunFn, out_dir: Path, workers: int, finish: Callable[[RouteRecord], None]
) -> None:
    """Each job in its own 'spawn' process, at most ``workers`` alive at once; ``finish`` per record."""
    ctx = mp.get_context("spawn")
    queue = deque(todo)
    active: list[_Worker] = []
    try:
        while queue or active:
            while queue and len(active) < workers:
                job = queue.popleft()
                lf = res.log_path(out_dir, *_job_key(job))
                recv, send = ctx.Pipe(duplex=False)
                proc = ctx.Process(
                    target=_child_main, args=(job, run_fn, lf, send), name=f"idvs-route-{lf.stem}"
                )
                proc.start()
                send.close()  # the child holds the only write end: EOF on recv means it is gone
                active.append(_Worker(job, proc, recv, lf, time.perf_counter()))

            waitables: list[Any] = [w.proc.sentinel for w in active]
            waitables += [w.conn for w in active if w.result is None and not w.eof]
            graces = [w.sent_at + EXIT_GRACE_S - time.perf_counter() for w in active if w.sent_at]
            ready = mpc.wait(waitables, timeout=max(min(graces), 0.0) if graces else None)

            for w in list(active):
                if w.result is None and not w.eof and (w.conn in ready or w.proc.sentinel in ready):
                    try:
                        if w.conn.poll():
                            w.result = w.conn.recv()
                            w.sent_at = time.perf_counter()
                    except (EOFError, OSError):
                        w.eof = True
                if w.result is not None and not w.reported:
                    w.reported = True
                    finish(RouteRecord.from_json(w.result))
                exited = w.proc.sentinel in ready or not w.proc.is_alive()
                if w.sent_at and not exited and time.perf_counter() - w.sent_at > EXIT_GRACE_S:
                    log.warning("worker %s sent its record but did not exit; terminating", w.proc.name)
                    w.proc.terminate()
                    w.proc.join(5.0)
                    exited = True
                if not exited:
                    continue
                w.proc.join()
                w.conn.close()
                active.remove(w)
                if not w.reported:
                    why = _exit_description(w.proc.exitcode)
                    _append_log(
                        w.log_file,
                        f"[idvs.eval] worker pid {w.proc.pid} for route {_job_key(w.job)} died ({why}) "
                        f"after {time.perf_counter() - w.t0:.1f} s without returning a record",
                    )
                    status = _crash_status("WorkerDied", f"worker process {why}")
                    rec = _crashed_record(w.job, status, None)
                    finish(replace(rec, wall_s=time.perf_counter() - w.t0))
    finally:
        for w in active:  # only on an exception in the parent (e.g. KeyboardInterrupt)
            if w.proc.is_alive():
                w.proc.terminate()
            w.proc.join(5.0)
            w.conn.close()


def evaluate(
    jobs: Sequence[Job],
    run_fn: RunFn,
    out_dir: Path | str,
    workers: int = 1,
    progress: bool = True,
    meta: dict[str, Any] | None = None,
    *,
    scoring: ScoringConfig | None = None,
    rerun_crashed: bool = False,
) -> SuiteScore:
    """Run every job not yet recorded in ``out_dir``, record and score it, return the suite score.

    jobs: (route_id, seed) must be unique. run_fn: importable top-level ``run_fn(job, log_path)``.
    workers: 1 runs in this process; > 1 runs each route in its own 'spawn' process, at most
    ``workers`` at once. meta: written to ``results.json`` ``meta`` (e.g. agent, suite, config); its
    "agent"/"suite" fill records that leave them empty, and its "config" is saved as ``config.yaml``.
    scoring: penalties (default: ``configs/eval/leaderboard.yaml``). rerun_crashed: also rerun routes
    recorded as "Crashed - ...". Prints nothing (besides the tqdm bar on stderr); the caller prints
    ``table.format_table2(suite, ...)``.
    """
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    out_dir = Path(out_dir)
    jobs = list(jobs)
    keys = [_job_key(j) for j in jobs]
    if len(set(keys)) != len(keys):
        dup = sorted({k for k in keys if keys.count(k) > 1})
        raise ValueError(f"duplicate (route_id, seed) jobs: {dup}")
    for k in keys:
        res.route_stem(*k)  # validates route ids as file names before anything runs
    scoring = scoring or load_scoring_config()
    meta = dict(meta or {})
    (out_dir / res.ROUTES_DIR).mkdir(parents=True, exist_ok=True)
    (out_dir / res.LOGS_DIR).mkdir(parents=True, exist_ok=True)
    full_meta: dict[str, Any] = {"seeds": sorted({s for _, s in keys}), "workers": workers, **meta}
    if "config" in meta:
        res.save_config(out_dir, meta["config"])

    scan = res.scan_routes(out_dir)
    for c in scan.corrupt:
        log.warning("corrupt route file %s (%s): rerunning that route", c.path, c.reason)
    done = {k for k, r in scan.records.items() if not (rerun_crashed and r.status.startswith("Crashed"))}
    todo = [j for j, k in zip(jobs, keys, strict=True) if k not in done]
    if len(todo) < len(jobs):
        log.info("resuming %s: %d of %d routes already recorded", out_dir, len(jobs) - len(todo), len(jobs))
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
        rec = replace(
            rec, agent=rec.agent or str(meta.get("agent", "")), suite=rec.suite or str(meta.get("suite", ""))
        )
        scored = score_route(rec, scoring)
        res.write_route(out_dir, scored)
        suite = res.write_results(out_dir, full_meta, keys, scoring)
        if scored.status.startswith("Crashed"):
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
        if workers == 1:
            for job in todo:
                finish(run_guarded(job, run_fn, res.log_path(out_dir, *_job_key(job))))
        else:
            _run_parallel(todo, run_fn, out_dir, workers, finish)
    finally:
        bar.close()
    return suite
