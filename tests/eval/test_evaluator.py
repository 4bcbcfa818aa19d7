"""The evaluator with a fake runner: resume, crashes, worker processes, SIGKILL safety."""

from __future__ import annotations

import json
import logging
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
import yaml

from idvs.eval import results as res
from idvs.eval.evaluator import evaluate

from . import _fake_runner as fake
from ._fake_runner import FakeJob

ROUTE_FILES = "routes/*.json"


def _routes_by_key(out: Path) -> dict[tuple[str, int], dict]:
    data = res.load_results(out)
    keys = [(r["route_id"], r["seed"]) for r in data["routes"]]
    assert len(keys) == len(set(keys)), f"a route is recorded twice: {keys}"
    return {(r["route_id"], r["seed"]): r for r in data["routes"]}


def test_inprocess_records_scores_and_writes_results(tmp_path: Path):
    jobs = [FakeJob("ok_a", 0), FakeJob("ok_a", 1), FakeJob("ok_b", 0, length_m=2000.0)]
    meta = {"agent": "fake", "suite": "unit", "config": {"town": {"lanes": 2}, "out": Path("x")}}
    suite = evaluate(jobs, fake.run_route, tmp_path, workers=1, progress=False, meta=meta)

    assert suite.n_routes == 3 and suite.RC == 100.0
    # seed 1 has 2 vehicle collisions: IS = 0.36; per-km = 2 / 1.0 km
    assert suite.DS == pytest.approx((100.0 + 36.0 + 100.0) / 3)
    assert suite.per_km.collision_vehicle == pytest.approx(2.0)
    data = res.load_results(tmp_path)
    assert data["meta"]["agent"] == "fake" and data["meta"]["seeds"] == [0, 1]
    assert data["meta"]["n_finished"] == 3 and data["meta"]["pending"] == []
    assert data["meta"]["scoring"]["collision_vehicle"] == 0.60 and "version" in data["meta"]
    assert [(r["route_id"], r["seed"]) for r in data["routes"]] == [("ok_a", 0), ("ok_a", 1), ("ok_b", 0)]
    r1 = data["routes"][1]
    assert r1["IS"] == pytest.approx(0.36) and r1["agent"] == "fake" and r1["status"] == "Completed"
    assert [i["type"] for i in r1["infractions"]] == ["collision_vehicle"] * 2
    assert data["suite"]["DS"] == pytest.approx(suite.DS)
    assert len(list(tmp_path.glob(ROUTE_FILES))) == 3
    assert yaml.safe_load((tmp_path / "config.yaml").read_text()) == {"town": {"lanes": 2}, "out": "x"}
    assert all(
        c["pid"] == os.getpid() for j in jobs for c in fake.calls(res.log_path(tmp_path, j.route_id, j.seed))
    )


def test_crash_is_recorded_with_traceback_and_suite_continues(tmp_path: Path, caplog):
    jobs = [FakeJob("ok_a", 0), FakeJob("crash_b", 0), FakeJob("partial_c", 0), FakeJob("ok_d", 0)]
    with caplog.at_level(logging.WARNING, logger="idvs.eval.evaluator"):
        suite = evaluate(jobs, fake.run_route, tmp_path, workers=1, progress=False)
    routes = _routes_by_key(tmp_path)
    assert routes[("ok_a", 0)]["status"] == "Completed" and routes[("ok_d", 0)]["status"] == "Completed"
    crash = routes[("crash_b", 0)]
    assert crash["status"] == "Crashed - RuntimeError: boom in crash_b"
    assert crash["RC"] == 0.0 and crash["DS"] == 0.0 and crash["length_m"] == 1000.0
    log_text = res.log_path(tmp_path, "crash_b", 0).read_text()
    assert "Traceback (most recent call last)" in log_text and "RuntimeError: boom in crash_b" in log_text
    assert "_fake_runner.py" in log_text  # the full traceback, down to the raising frame
    # RouteCrash keeps the partial record: 250 / 1000 m and one layout collision
    part = routes[("partial_c", 0)]
    assert part["status"] == "Crashed - RouteCrash: simulator lost"
    assert part["RC"] == pytest.approx(25.0) and part["IS"] == pytest.approx(0.65)
    assert suite.n_crashed == 2 and {f.route_id for f in suite.failed} == {"crash_b", "partial_c"}
    assert any("crash_b" in r.getMessage() for r in caplog.records)


def test_resume_skips_finished_routes(tmp_path: Path):
    evaluate([FakeJob("ok_a", 0), FakeJob("ok_b", 0)], fake.run_route, tmp_path, progress=False)
    jobs = [FakeJob("ok_a", 0), FakeJob("ok_b", 0), FakeJob("ok_c", 0)]
    suite = evaluate(jobs, fake.run_route, tmp_path, progress=False)
    assert suite.n_routes == 3
    for rid in ("ok_a", "ok_b", "ok_c"):
        assert len(fake.calls(res.log_path(tmp_path, rid, 0))) == 1, rid
    assert set(_routes_by_key(tmp_path)) == {("ok_a", 0), ("ok_b", 0), ("ok_c", 0)}
    assert res.finished_keys(tmp_path) == {("ok_a", 0), ("ok_b", 0), ("ok_c", 0)}


def test_corrupt_route_file_is_reported_and_rerun(tmp_path: Path, caplog):
    evaluate([FakeJob("ok_a", 0), FakeJob("ok_b", 0)], fake.run_route, tmp_path, progress=False)
    bad = res.route_path(tmp_path, "ok_a", 0)
    bad.write_text('{"route_id": "ok_a", "se')  # a torn write (cannot happen with atomic writes)
    with caplog.at_level(logging.WARNING):
        assert res.finished_keys(tmp_path) == {("ok_b", 0)}
    assert str(bad) in caplog.text
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="idvs.eval.evaluator"):
        evaluate([FakeJob("ok_a", 0), FakeJob("ok_b", 0)], fake.run_route, tmp_path, progress=False)
    assert str(bad) in caplog.text and "rerunning" in caplog.text
    assert len(fake.calls(res.log_path(tmp_path, "ok_a", 0))) == 2
    assert len(fake.calls(res.log_path(tmp_path, "ok_b", 0))) == 1
    assert res.read_route(bad).status == "Completed"


def test_rejects_duplicate_jobs_and_bad_workers(tmp_path: Path):
    with pytest.raises(ValueError, match="duplicate"):
        evaluate([FakeJob("ok_a", 0), FakeJob("ok_a", 0)], fake.run_route, tmp_path, progress=False)
    with pytest.raises(ValueError, match="workers"):
        evaluate([FakeJob("ok_a", 0)], fake.run_route, tmp_path, workers=0, progress=False)


def test_workers_run_routes_in_separate_processes(tmp_path: Path, monkeypatch):
    monkeypatch.setenv("IDVS_FAKE_SLOW_S", "0.6")
    jobs = [FakeJob(f"slow_{i}", 0) for i in range(4)] + [FakeJob("crash_x", 0), FakeJob("die_y", 0)]
    suite = evaluate(jobs, fake.run_route, tmp_path, workers=2, progress=False)
    assert suite.n_routes == 6
    routes = _routes_by_key(tmp_path)
    calls = {j.route_id: fake.calls(res.log_path(tmp_path, j.route_id, 0)) for j in jobs}
    assert all(len(c) == 1 for c in calls.values()), calls
    pids = [c[0]["pid"] for c in calls.values()]
    assert os.getpid() not in pids
    assert len(set(pids)) == len(jobs)  # one fresh process per route
    # never more than 2 routes at once: at any route's start, at most one other route is running
    spans = [(c[0]["start"], c[0].get("end", c[0]["start"] + 0.01)) for c in calls.values()]
    for s0, _ in spans:
        assert sum(1 for a, b in spans if a <= s0 < b) <= 2
    assert routes[("crash_x", 0)]["status"] == "Crashed - RuntimeError: boom in crash_x"
    assert "Traceback" in res.log_path(tmp_path, "crash_x", 0).read_text()
    died = routes[("die_y", 0)]
    assert died["status"].startswith("Crashed - WorkerDied: worker process killed by signal SIGKILL")
    assert "died" in res.log_path(tmp_path, "die_y", 0).read_text()
    assert all(routes[(f"slow_{i}", 0)]["status"] == "Completed" for i in range(4))


def test_sigkill_loses_at_most_the_route_in_flight(tmp_path: Path, monkeypatch):
    n_jobs = 6
    script = textwrap.dedent(
        f"""
        import importlib
        from idvs.eval.evaluator import evaluate
        fake = importlib.import_module({fake.__name__!r})
        jobs = [fake.FakeJob(f"slow_{{i}}", 0) for i in range({n_jobs})]
        evaluate(jobs, fake.run_route, {str(tmp_path)!r}, workers=1, progress=False)
        """
    )
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p), IDVS_FAKE_SLOW_S="0.5")
    proc = subprocess.Popen([sys.executable, "-c", script], env=env)
    results_file = tmp_path / res.RESULTS_FILE
    deadline = time.monotonic() + 30.0
    try:
        while len(list(tmp_path.glob(ROUTE_FILES))) < 2:
            assert proc.poll() is None, "evaluator exited before it could be killed"
            assert time.monotonic() < deadline, "no 2 routes finished within 30 s"
            if results_file.exists():
                json.loads(results_file.read_text())  # never half-written
            time.sleep(0.02)
        time.sleep(0.2)  # land inside the third route
        os.kill(proc.pid, signal.SIGKILL)
        assert proc.wait(10) == -signal.SIGKILL
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()

    n_done = len(list(tmp_path.glob(ROUTE_FILES)))
    assert 2 <= n_done < n_jobs
    # rebuilt after each route: complete, and at most the one route behind that the kill may have landed
    # between (its route file written, results.json not yet rebuilt; a loaded machine makes that window wide)
    assert n_done - 1 <= len(json.loads(results_file.read_text())["routes"]) <= n_done

    monkeypatch.setenv("IDVS_FAKE_SLOW_S", "0.01")
    jobs = [FakeJob(f"slow_{i}", 0) for i in range(n_jobs)]
    suite = evaluate(jobs, fake.run_route, tmp_path, workers=1, progress=False)
    assert suite.n_routes == n_jobs and suite.RC == 100.0
    routes = _routes_by_key(tmp_path)  # asserts each route is recorded exactly once
    assert set(routes) == {(j.route_id, 0) for j in jobs}
    assert res.load_results(tmp_path)["meta"]["pending"] == []
    # the routes finished before the kill were not rerun; each route returned exactly once
    finished_calls = [
        len([c for c in fake.calls(res.log_path(tmp_path, j.route_id, 0)) if "end" in c]) for j in jobs
    ]
    assert finished_calls == [1] * n_jobs
    assert not list((tmp_path / res.ROUTES_DIR).glob(".*.tmp"))
