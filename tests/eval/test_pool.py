"""The process pool shared by the evaluator and collection: one job per process, deaths fail only their job."""

from __future__ import annotations

import os
import signal
import time
from functools import partial
from pathlib import Path

import pytest

from idvs.eval.pool import WorkerDeath, exit_description, run_isolated


def _job(log_dir: Path, name: str) -> dict:
    """Top-level (picklable) target: ok_* returns, die_* SIGKILLs itself, raise_* lets an exception escape."""
    print(f"hello from {name}")  # lands in the job's log (fd 1 redirected)
    if name.startswith("die_"):
        os.kill(os.getpid(), signal.SIGKILL)
    if name.startswith("raise_"):
        raise RuntimeError(f"escaped from {name}")
    time.sleep(0.3)
    return {"name": name, "pid": os.getpid()}


def test_a_dying_worker_fails_only_its_job(tmp_path: Path):
    jobs = ["ok_a", "die_b", "ok_c", "raise_d", "ok_e"]
    results: dict[str, dict] = {}
    deaths: dict[str, WorkerDeath] = {}
    ticks = []
    run_isolated(jobs, partial(_job, tmp_path), 2, on_result=lambda j, v: results.__setitem__(j, v),
                 on_death=lambda j, d: deaths.__setitem__(j, d), log_file=lambda j: tmp_path / f"{j}.log",
                 name=lambda j: f"test-{j}", tick=lambda: ticks.append(1), tick_s=0.05)
    assert set(results) == {"ok_a", "ok_c", "ok_e"} and all(results[j]["name"] == j for j in results)
    assert len({r["pid"] for r in results.values()} | {os.getpid()}) == 4  # one fresh process per job
    assert set(deaths) == {"die_b", "raise_d"}
    assert deaths["die_b"].description == "killed by signal SIGKILL" and deaths["die_b"].exitcode == -9
    assert deaths["raise_d"].description == "exit code 1"
    assert "RuntimeError: escaped from raise_d" in (tmp_path / "raise_d.log").read_text()
    assert "hello from ok_a" in (tmp_path / "ok_a.log").read_text()
    assert ticks  # the parent woke up while jobs ran


def test_stop_drops_jobs_not_started(tmp_path: Path):
    started: list[str] = []
    run_isolated(["ok_1", "ok_2", "ok_3", "ok_4"], partial(_job, tmp_path), 1,
                 on_result=lambda j, v: started.append(j), on_death=lambda j, d: started.append(j),
                 stop=lambda: len(started) >= 2)
    assert started == ["ok_1", "ok_2"]


def test_exit_description_and_bad_workers():
    assert exit_description(-15) == "killed by signal SIGTERM" and exit_description(3) == "exit code 3"
    with pytest.raises(ValueError, match="workers"):
        run_isolated([], _job, 0, on_result=print, on_death=print)
