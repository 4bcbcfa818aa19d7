"""Resume under faults (fake runner): crashed and cut-short routes are retried, a route that crashes the same
way N times stays crashed with its history; an interrupt stops the workers and records nothing for them."""

from __future__ import annotations

import os
import signal
import time
from functools import partial
from pathlib import Path

import pytest

from idvs.eval import results as res
from idvs.eval.evaluator import EvaluatorConfig, evaluate, load_evaluator_config, plan_resume
from idvs.eval.pool import Interrupted, run_isolated, stop_on_signals
from tests.procs import alive

from . import _fake_runner as fake
from ._fake_runner import FakeJob

TWO = EvaluatorConfig(max_identical_crashes=2)


def _run(tmp: Path, jobs: list[FakeJob], workers: int = 1) -> tuple[dict, list[str]]:
    said: list[str] = []
    evaluate(jobs, fake.run_route, tmp, workers=workers, progress=False, config=TWO, say=said.append)
    return {(r.route_id, r.seed): r for r in res.load_route_records(tmp)}, said


def _n_calls(tmp: Path, route_id: str) -> int:
    return len(fake.calls(res.log_path(tmp, route_id, 0)))


def test_crashed_route_is_retried_until_it_crashes_the_same_way_twice(tmp_path: Path):
    jobs = [FakeJob("ok_a", 0), FakeJob("crash_b", 0), FakeJob("flaky_c", 0), FakeJob("vary_d", 0)]
    recs, said = _run(tmp_path, jobs)
    assert said == []  # a fresh run says nothing about resuming
    assert recs[("crash_b", 0)].crash_history == ["Crashed - RuntimeError: boom in crash_b"]
    assert recs[("flaky_c", 0)].status.startswith("Crashed")

    recs, said = _run(tmp_path, jobs)  # resume: the three crashed routes are retried, ok_a is not
    assert len(said) == 1 and "retrying 3 crashed" in said[0] and "[crash 1 of 2]" in said[0]
    assert [_n_calls(tmp_path, r) for r in ("ok_a", "crash_b", "flaky_c", "vary_d")] == [1, 2, 2, 2]
    assert recs[("flaky_c", 0)].status == "Completed"  # a retry that succeeds keeps the earlier crash
    assert recs[("flaky_c", 0)].crash_history == ["Crashed - RuntimeError: flaky flaky_c"]
    assert recs[("crash_b", 0)].crash_history == ["Crashed - RuntimeError: boom in crash_b"] * 2

    recs, said = _run(tmp_path, jobs)  # crash_b crashed the same way twice: it stays crashed
    assert "1 stay crashed after 2 identical crashes (crash_b seed 0: Crashed - RuntimeError: boom in crash_b" \
        in said[0]
    assert "retrying 1 crashed (vary_d seed 0: Crashed - RuntimeError: boom 1" in said[0]  # differs every time
    assert [_n_calls(tmp_path, r) for r in ("ok_a", "crash_b", "flaky_c", "vary_d")] == [1, 2, 2, 3]
    assert recs[("crash_b", 0)].status == "Crashed - RuntimeError: boom in crash_b"
    assert recs[("crash_b", 0)].DS == 0.0 and len(recs) == 4


def test_worker_death_is_retried_on_resume(tmp_path: Path):
    jobs = [FakeJob("ok_a", 0), FakeJob("die_b", 0)]
    recs, _ = _run(tmp_path, jobs, workers=2)
    assert recs[("die_b", 0)].status == "Crashed - WorkerDied: worker process killed by signal SIGKILL"
    _, said = _run(tmp_path, jobs, workers=2)
    assert "retrying 1 crashed (die_b seed 0: Crashed - WorkerDied" in said[0]
    recs, said = _run(tmp_path, jobs, workers=2)
    assert "1 stay crashed after 2 identical crashes" in said[0] and _n_calls(tmp_path, "die_b") == 2
    assert len(recs[("die_b", 0)].crash_history) == 2


def test_cut_short_routes_are_rerun_and_said(tmp_path: Path):
    evaluate([FakeJob("ok_a", 0)], fake.run_route, tmp_path, progress=False)
    res.log_path(tmp_path, "ok_b", 0).write_text("[idvs.eval] route ('ok_b', 0) in worker pid 1\n")  # killed
    jobs = [FakeJob("ok_a", 0), FakeJob("ok_b", 0), FakeJob("ok_c", 0)]
    plan = plan_resume(tmp_path, [(j.route_id, j.seed) for j in jobs], res.scan_routes(tmp_path).records, 2)
    assert (plan.keep, plan.cut_short, plan.new) == ([("ok_a", 0)], [("ok_b", 0)], [("ok_c", 0)])
    recs, said = _run(tmp_path, jobs)
    assert said == [f"resuming {tmp_path}: 1 of 3 routes recorded; rerunning 1 cut short by an interrupted run; "
                    "1 not run yet"]
    assert all(r.status == "Completed" for r in recs.values()) and len(recs) == 3


def test_evaluator_config_default_and_bad_value(tmp_path: Path):
    assert load_evaluator_config().max_identical_crashes == 2
    bad = tmp_path / "e.yaml"
    bad.write_text("max_identical_crashes: 0\n")
    with pytest.raises(ValueError, match="max_identical_crashes must be >= 1"):
        load_evaluator_config(bad)


def _sleeper(log_dir: Path, name: str) -> int:
    (log_dir / f"{name}.pid").write_text(str(os.getpid()))
    time.sleep(30.0)
    return os.getpid()


def test_interrupt_stops_every_worker_and_reports_none(tmp_path: Path):
    """The parent raising Interrupted (SIGTERM) mid-run: SIGTERM to the workers, joined, nothing reported."""
    reported: list[str] = []
    t0 = time.perf_counter()

    def tick() -> None:
        if len(list(tmp_path.glob("*.pid"))) == 2:
            raise Interrupted(signal.SIGTERM)
        if time.perf_counter() - t0 > 60:
            raise TimeoutError("workers did not start")

    with pytest.raises(Interrupted) as e:
        run_isolated(["a", "b", "c"], partial(_sleeper, tmp_path), 2, on_result=lambda j, v: reported.append(j),
                     on_death=lambda j, d: reported.append(j), tick=tick, tick_s=0.05)
    assert e.value.exit_code == 143 and reported == []
    pids = [int(p.read_text()) for p in tmp_path.glob("*.pid")]
    assert len(pids) == 2 and not any(alive(p) for p in pids)  # stopped and reaped, job "c" never started
    assert time.perf_counter() - t0 < 30.0


def test_stop_on_signals_raises_once_and_restores_handlers():
    before = signal.getsignal(signal.SIGTERM)
    with pytest.raises(Interrupted) as e:
        with stop_on_signals():
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(5.0)  # the handler raises at once
    assert e.value.signum == signal.SIGTERM and signal.getsignal(signal.SIGTERM) is before
    with pytest.raises(KeyboardInterrupt):
        with stop_on_signals():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(5.0)
