"""One process per job, at most `workers` alive at once; a dying worker fails only its own job.

    run_isolated(jobs, target, workers, on_result, on_death, log_file=lambda j: ..., name=lambda j: ...)

Used by the evaluator (one route per process) and by data collection (one episode per process).
Each job runs in a fresh 'spawn' process: ``target(job)`` (an importable top-level callable or a
``functools.partial`` of one; job and target are pickled) and its return value goes back through a
pipe to ``on_result(job, value)`` in the parent. The worker's stdout and stderr (file descriptors 1 and
2, so C extensions' output too) go to ``log_file(job)`` when given. A worker that exits without
sending a value (killed by a signal, ``os._exit``, an exception escaping ``target``) is reported to
``on_death(job, WorkerDeath)``; the other jobs go on. A worker that sent its value but has not exited
``EXIT_GRACE_S`` later is terminated. ``target`` should catch its own exceptions and return them as a
value (the evaluator's ``run_guarded`` does), so that only real deaths reach ``on_death``.
``stop()`` (optional), polled before each start, ends the queue: jobs not yet started are dropped.
``tick()`` (optional) is called at least every ``tick_s`` while jobs run (e.g. a progress bar).

Stopping: the workers stay in the parent's process group (a group-wide ``kill -9`` takes them all) but
ignore SIGINT, so a Ctrl-C in the terminal reaches them only through the parent. If the parent raises
(``Interrupted`` from ``stop_on_signals``, any other exception), every live worker gets SIGTERM, then
SIGKILL after ``STOP_GRACE_S``, and is joined before the exception goes on; its job is not reported to
``on_result`` / ``on_death`` (it was cut short, not failed). On Linux a worker also dies with its parent
(``PR_SET_PDEATHSIG``), so a SIGKILL-ed parent leaves no orphan to compete with the rerun; this is tied to
the thread that started it, so call ``run_isolated`` from a thread that outlives its jobs (the main one).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import logging
import multiprocessing as mp
import multiprocessing.connection as mpc
import os
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

log = logging.getLogger(__name__)

EXIT_GRACE_S = 60.0  # [s] a worker that sent its result but has not exited after this is terminated
STOP_GRACE_S = 5.0  # [s] on a stop, a worker that has not exited this long after SIGTERM gets SIGKILL
PR_SET_PDEATHSIG = 1  # linux/prctl.h
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM reached the parent (``stop_on_signals``); ``signum`` says which."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum

    @property
    def exit_code(self) -> int:
        """The shell's code for a process ended by this signal (128 + signum: 130 SIGINT, 143 SIGTERM)."""
        return 128 + self.signum


@contextmanager
def stop_on_signals() -> Iterator[None]:
    """Within the block, SIGINT and SIGTERM raise ``Interrupted`` in the main thread (once: a second signal
    while the first one unwinds, e.g. while the workers are being stopped, is ignored). The previous
    handlers are restored on exit. Only in the main thread; elsewhere a no-op."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    fired: list[int] = []

    def handler(signum: int, frame: Any) -> None:
        if fired:
            return
        fired.append(signum)
        raise Interrupted(signum)

    previous = {s: signal.signal(s, handler) for s in STOP_SIGNALS}
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


def _mask(how: str, signals: Any) -> Any:
    """``signal.pthread_sigmask(signal.<how>, signals)`` where the platform has it (POSIX); elsewhere a no-op."""
    if not hasattr(signal, "pthread_sigmask"):
        return set()
    return signal.pthread_sigmask(getattr(signal, how), signals)


def _die_with_parent(parent_pid: int) -> None:
    """Linux: SIGKILL this process when its parent dies (no orphans); elsewhere nothing."""
    if not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    except (OSError, AttributeError):
        return
    if os.getppid() != parent_pid:  # the parent died before prctl took effect
        os._exit(1)


@dataclass(frozen=True)
class WorkerDeath:
    """Why a worker returned nothing: its pid, exit code (< 0: killed by that signal), wall time [s]."""

    pid: int | None
    exitcode: int | None
    elapsed_s: float

    @property
    def description(self) -> str:
        """e.g. "killed by signal SIGKILL" or "exit code 1"."""
        return exit_description(self.exitcode)


def exit_description(code: int | None) -> str:
    """A process exit code in words ("killed by signal SIGKILL", "exit code 1")."""
    if code is not None and code < 0:
        try:
            return f"killed by signal {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit code {code}"


def append_log(path: Path, text: str) -> None:
    """Append `text` (one line break added if missing) to the log file `path`, creating its folder."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a", encoding="utf-8") as fh:
        fh.write(text if text.endswith("\n") else text + "\n")


def _child_main(target: Callable[[Any], Any], job: Any, log_file: Path | None, conn: mpc.Connection,
                parent_pid: int) -> None:
    """Worker process body: output goes to the job's log; the value goes back through ``conn``.

    SIGINT is ignored (the parent owns the interrupt and stops the workers); the worker dies with its parent.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _mask("SIG_UNBLOCK", STOP_SIGNALS)  # blocked by the parent around start()
    _die_with_parent(parent_pid)
    if log_file is not None:
        log_file.parent.mkdir(parents=True, exist_ok=True)
        with open(log_file, "ab") as fh:  # fd-level, so C extensions' output lands there too
            sys.stdout.flush()
            sys.stderr.flush()
            os.dup2(fh.fileno(), 1)
            os.dup2(fh.fileno(), 2)
    value = target(job)
    conn.send(value)
    conn.close()


@dataclass
class _Worker:
    job: Any
    proc: Any  # multiprocessing.context.SpawnProcess
    conn: mpc.Connection
    t0: float  # [s] perf_counter at start
    result: Any = None
    has_result: bool = False
    reported: bool = False
    eof: bool = False
    sent_at: float | None = None  # [s] perf_counter when the value arrived


def run_isolated(
    jobs: Sequence[Any],
    target: Callable[[Any], Any],
    workers: int,
    on_result: Callable[[Any, Any], None],
    on_death: Callable[[Any, WorkerDeath], None],
    *,
    log_file: Callable[[Any], Path] | None = None,
    name: Callable[[Any], str] | None = None,
    stop: Callable[[], bool] | None = None,
    tick: Callable[[], None] | None = None,
    tick_s: float = 0.2,
) -> None:
    """Run ``target(job)`` for every job, each in its own 'spawn' process, at most `workers` at once.

    on_result(job, value) / on_death(job, WorkerDeath) are called in the parent, once per started job, in
    the order the jobs finish. log_file(job): the worker's stdout / stderr file. name(job): the process
    name. stop(): polled before each start; once true no further job starts (the running ones finish).
    tick(): called after every wake-up, which happens at least every `tick_s` [s] when `tick` is given.
    """
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    ctx = mp.get_context("spawn")
    queue = deque(jobs)
    active: list[_Worker] = []
    try:
        while queue or active:
            while queue and len(active) < workers:
                if stop is not None and stop():
                    queue.clear()
                    break
                job = queue.popleft()
                lf = log_file(job) if log_file is not None else None
                recv, send = ctx.Pipe(duplex=False)
                proc = ctx.Process(target=_child_main, args=(target, job, lf, send, os.getpid()),
                                   name=name(job) if name is not None else None)
                # a stop signal between start() and append() would leave a worker nobody stops: hold
                # them until it is listed (the child unblocks them first thing)
                blocked = _mask("SIG_BLOCK", STOP_SIGNALS)
                try:
                    proc.start()
                    active.append(_Worker(job, proc, recv, time.perf_counter()))
                finally:
                    _mask("SIG_SETMASK", blocked)
                send.close()  # the child holds the only write end: EOF on recv means it is gone
            if not active:
                break

            waitables: list[Any] = [w.proc.sentinel for w in active]
            waitables += [w.conn for w in active if not w.has_result and not w.eof]
            graces = [w.sent_at + EXIT_GRACE_S - time.perf_counter() for w in active if w.sent_at]
            if tick is not None:
                graces.append(tick_s)
            ready = mpc.wait(waitables, timeout=max(min(graces), 0.0) if graces else None)
            if tick is not None:
                tick()

            for w in list(active):
                if not w.has_result and not w.eof and (w.conn in ready or w.proc.sentinel in ready):
                    try:
                        if w.conn.poll():
                            w.result = w.conn.recv()
                            w.has_result = True
                            w.sent_at = time.perf_counter()
                    except (EOFError, OSError):
                        w.eof = True
                if w.has_result and not w.reported:
                    w.reported = True
                    on_result(w.job, w.result)
                exited = w.proc.sentinel in ready or not w.proc.is_alive()
                if w.sent_at and not exited and time.perf_counter() - w.sent_at > EXIT_GRACE_S:
                    log.warning("worker %s sent its result but did not exit; terminating", w.proc.name)
                    w.proc.terminate()
                    w.proc.join(5.0)
                    exited = True
                if not exited:
                    continue
                w.proc.join()
                w.conn.close()
                active.remove(w)
                if not w.reported:
                    on_death(w.job, WorkerDeath(w.proc.pid, w.proc.exitcode, time.perf_counter() - w.t0))
    finally:
        _stop_workers(active)  # only non-empty on an exception in the parent (e.g. Interrupted)


def _stop_workers(active: list[_Worker], grace_s: float = STOP_GRACE_S) -> None:
    """SIGTERM every live worker, SIGKILL those still alive `grace_s` later; join them all."""
    for w in active:
        if w.proc.is_alive():
            w.proc.terminate()
    deadline = time.perf_counter() + grace_s
    for w in active:
        w.proc.join(max(deadline - time.perf_counter(), 0.0))
        if w.proc.is_alive():
            log.warning("worker %s ignored SIGTERM for %.0f s; killing it", w.proc.name, grace_s)
            w.proc.kill()
            w.proc.join()
        w.conn.close()
