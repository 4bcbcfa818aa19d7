"""A fake route runner for the evaluator tests; the route id's prefix selects what it does.

    ok_*     returns a finished record at once (2 vehicle collisions on seed 1, else clean)
    slow_*   sleeps IDVS_FAKE_SLOW_S seconds (default 1.0), then returns like ok_*
    crash_*  raises RuntimeError("boom in <route_id>")
    flaky_*  raises RuntimeError("flaky <route_id>") on its first call (no earlier call in its log), then like ok_*
    vary_*   raises RuntimeError("boom <n>"), n = its earlier calls: a crash that differs every time
    partial_* raises RouteCrash with a partial record (250 of 1000 m completed)
    die_*    kills its own process with SIGKILL (only ever run it with workers > 1)

Every call appends "pid=<pid> start=<t> end=<t>" to the route's log, so tests can count calls and
check which process ran a route and when.
"""

from __future__ import annotations

import os
import signal
import time
from dataclasses import dataclass
from pathlib import Path

from idvs.eval.evaluator import RouteCrash
from idvs.eval.records import Infraction, RouteRecord


@dataclass(frozen=True)
class FakeJob:
    route_id: str
    seed: int
    length_m: float = 1000.0  # [m]


def _call_line(log_path: Path, start: float, end: float | None) -> None:
    with open(log_path, "a", encoding="utf-8") as fh:
        fh.write(f"pid={os.getpid()} start={start:.6f} end={'' if end is None else f'{end:.6f}'}\n")


def calls(log_path: Path) -> list[dict[str, float]]:
    """The calls recorded in one route's log: pid, start, end (end missing if it never returned)."""
    if not log_path.exists():
        return []
    out = []
    for line in log_path.read_text().splitlines():
        if line.startswith("pid="):
            kv = dict(p.split("=", 1) for p in line.split())
            out.append({k: float(v) for k, v in kv.items() if v})
    return out


def run_route(job: FakeJob, log_path: Path) -> RouteRecord:
    start = time.time()
    name = job.route_id
    earlier = len(calls(log_path))
    if name.startswith("crash_"):
        _call_line(log_path, start, None)
        raise RuntimeError(f"boom in {name}")
    if name.startswith("vary_"):
        _call_line(log_path, start, None)
        raise RuntimeError(f"boom {earlier}")
    if name.startswith("flaky_") and earlier == 0:
        _call_line(log_path, start, None)
        raise RuntimeError(f"flaky {name}")
    if name.startswith("partial_"):
        _call_line(log_path, start, None)
        part = RouteRecord(
            route_id=name,
            seed=job.seed,
            length_m=job.length_m,
            completed_m=250.0,
            infractions=[Infraction("collision_layout", t=3.0, x=1.0, y=2.0)],
        )
        raise RouteCrash("simulator lost", partial=part)
    if name.startswith("die_"):
        _call_line(log_path, start, None)
        os.kill(os.getpid(), signal.SIGKILL)
    if name.startswith("slow_"):
        time.sleep(float(os.environ.get("IDVS_FAKE_SLOW_S", "1.0")))
    elif not name.startswith(("ok_", "flaky_")):
        raise ValueError(f"fake runner does not know route {name!r}")
    infractions = [
        Infraction("collision_vehicle", t=1.0 + i, x=0.0, y=0.0) for i in range(2 if job.seed == 1 else 0)
    ]
    _call_line(log_path, start, time.time())
    return RouteRecord(
        route_id=name,
        seed=job.seed,
        length_m=job.length_m,
        completed_m=job.length_m,
        driven_km=job.length_m / 1000.0,
        infractions=infractions,
        reached_end=True,
        status="Completed",
        sim_steps=100,
        sim_s=5.0,
    )
