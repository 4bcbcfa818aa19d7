"""Route jobs as Ray tasks: ``idvs eval --backend ray [--address HOST:PORT]`` (the optional ``cluster`` extra).

The same jobs, the same guarded runner (``evaluator.run_guarded``) and the same bookkeeping as the local
process pool: each finished route comes back to the driver as its record and its log text, and the driver
(this process) scores it and writes the atomic per-route file and results.json -- so no node needs the run
directory, a rerun with the same ``--out`` resumes, and a crash is recorded as one. Each task takes one CPU
(``num_cpus=1``) and is never retried by Ray (``max_retries=0``): the evaluator's resume policy decides
retries. A task whose worker process dies (``WorkerCrashedError``, a node lost) is recorded as crashed with
status ``Crashed - WorkerDied: ...``, like a dead pool worker.

Without ``--address`` a local Ray is started with ``workers`` CPUs (its workers at nice 0, as the pool's: Ray's
default 15 starves them next to any other job) and stopped at the end; with one, the
driver joins that cluster (``ray.init(address=...)``) and the cluster's CPUs bound the parallelism. Every node
must have this repository installed at the same commit (``bash scripts/setup.sh`` with the cluster extra) --
the tasks import ``idvs`` there; nothing is shipped with the task but the job (route spec, agent name,
config paths relative to the repository, which must exist on the node).

Interrupting the driver (Ctrl-C / SIGTERM) cancels the tasks in flight (force) and leaves their routes
without a record: cut short, rerun on resume -- the pool's semantics.
"""

from __future__ import annotations

import os
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from idvs.configio import ConfigError
from idvs.eval.records import RouteRecord

CLUSTER_HINT = "pip install -e '.[cluster]' (ray), or run without --backend ray"


def import_ray() -> Any:
    """The ray module, or ConfigError (one line) saying how to get it."""
    try:
        import ray
    except ImportError:
        raise ConfigError(f"--backend ray: ray is not installed; {CLUSTER_HINT}") from None
    return ray


def check_address(address: str, timeout_s: float = 5.0) -> None:
    """ConfigError (one line) unless something listens at the cluster address (``HOST:PORT``, ``ray://HOST:PORT``;
    ``auto`` -- the cluster this node belongs to -- is left to Ray). Ray itself would retry for minutes."""
    import socket

    if address == "auto":
        return
    hostport = address.split("://", 1)[-1]
    host, sep, port = hostport.rpartition(":")
    if not sep or not host or not port.isdigit():
        raise ConfigError(f"--address {address}: expected HOST:PORT (the head node's `ray start --head` port), "
                          f"ray://HOST:PORT or auto")
    try:
        with socket.create_connection((host, int(port)), timeout=timeout_s):
            pass
    except OSError as e:
        raise ConfigError(f"--address {address}: no Ray cluster there ({e.strerror or e})") from None


def _ray_task(run_fn: Callable, job: Any, job_key: tuple[str, int]) -> tuple[dict, str]:
    """Body of one Ray task (on any node): the guarded record as JSON and the route's log text."""
    from idvs.eval.evaluator import run_guarded
    from idvs.eval.pool import append_log

    with tempfile.TemporaryDirectory(prefix="idvs-route-") as tmp:
        log_file = Path(tmp) / "route.log"
        append_log(log_file, f"[idvs.eval] route {job_key} in ray worker pid {os.getpid()} on "
                             f"{os.uname().nodename}")
        rec = run_guarded(job, run_fn, log_file)
        text = log_file.read_text(encoding="utf-8", errors="replace") if log_file.exists() else ""
    return rec.to_json(), text


def run_ray(todo: Sequence[Any], run_fn: Callable, log_path: Callable[[Any], Path], workers: int,
            finish: Callable[[RouteRecord], None], died: Callable[[Any, str, float], None],
            address: str | None = None) -> None:
    """Run `todo` as Ray tasks; ``finish(record)`` per returned record (its log text appended to
    ``log_path(job)`` first), ``died(job, description, elapsed_s)`` per task whose worker died."""
    from idvs.eval.evaluator import _job_key
    from idvs.eval.pool import append_log

    ray = import_ray()
    if not todo:
        return
    started_here = not ray.is_initialized()
    if started_here:
        kw: dict[str, Any] = dict(include_dashboard=False, log_to_driver=False, configure_logging=False)
        if address:
            check_address(address)
            ray.init(address=address, **kw)
        else:
            # Ray renices its workers to 15; a local route job should compete for the CPU like the pool's
            # workers (nice 0), so --backend ray and --workers compare on a shared machine (RAY_* wins if set)
            os.environ.setdefault("RAY_worker_niceness", "0")
            ray.init(num_cpus=workers, **kw)
    task = ray.remote(num_cpus=1, max_retries=0)(_ray_task)
    pending: dict[Any, tuple[Any, float]] = {}
    try:
        for job in todo:
            pending[task.remote(run_fn, job, _job_key(job))] = (job, time.perf_counter())
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                job, t0 = pending.pop(ref)
                try:
                    data, text = ray.get(ref)
                except (ray.exceptions.WorkerCrashedError, ray.exceptions.NodeDiedError,
                        ray.exceptions.OutOfMemoryError, ray.exceptions.TaskCancelledError) as e:
                    died(job, f"ray {type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}",
                         time.perf_counter() - t0)
                    continue
                if text:
                    append_log(log_path(job), text.rstrip("\n"))
                finish(RouteRecord.from_json(data))
    except BaseException:
        for ref in pending:
            ray.cancel(ref, force=True)
        raise
    finally:
        if started_here:
            ray.shutdown()
