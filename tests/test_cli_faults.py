"""Issue 11: `idvs eval` / `collect` under faults and bad input (the probe's commands are the cases).

A resumed --out never mixes agents or step limits, a route whose worker was killed is retried, a bad agent
config fails up front, SIGTERM / SIGINT stop the workers and print one line, and every bad input is one
line on stderr with exit 2.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from idvs.cli import main
from idvs.data import shards as sh
from idvs.eval import results as res
from idvs.eval.evaluator import plan_resume
from idvs.eval.run_manifest import RUN_MANIFEST
from tests.procs import alive

EVAL = ["eval", "--suite", "town_short", "--max-routes", "1", "--quiet"]
REPO = Path(__file__).resolve().parent.parent


def _err_lines(text: str) -> list[str]:
    return [ln for ln in text.splitlines() if ln.strip()]


def _one_line_error(capsys, argv: list[str], code: int = 2) -> str:
    """Run `argv` in-process: exit `code`, exactly one line on stderr, never a traceback; that line."""
    assert main(argv) == code
    err = _err_lines(capsys.readouterr().err)
    assert len(err) == 1 and "Traceback" not in err[0], err
    return err[0]


def test_resume_refuses_another_agent_or_step_limit(tmp_path, capsys):
    """Before: the same --out with --agent lane_follow exited 0 and reported the expert's DS as lane_follow's."""
    out = tmp_path / "X"
    bad = tmp_path / "ac.yaml"
    bad.write_text("foo: [1\n")
    run = [*EVAL, "--agent", "expert", "--seeds", "9901", "--max-steps", "20", "--out", str(out)]
    line = _one_line_error(capsys, [*run, "--agent-config", str(bad)])
    assert "ac.yaml: line 2 invalid YAML" in line and not out.exists()  # checked up front, nothing written

    assert main(run) == 0  # the fixed command
    capsys.readouterr()
    ident = json.loads((out / RUN_MANIFEST).read_text())["identity"]
    assert (ident["agent"], ident["seeds"], ident["max_steps"], ident["checkpoint"]) == ("expert", [9901], 20, None)
    stamp = {p.name: p.stat().st_mtime_ns for p in (out / "routes").iterdir()}

    line = _one_line_error(capsys, [a if a != "expert" else "lane_follow" for a in run])
    assert "made with a different --agent: expert there, lane_follow now" in line and "fresh --out" in line
    line = _one_line_error(capsys, [a if a != "20" else "30" for a in run])
    assert "made with a different --max-steps: 20 there, 30 now" in line
    assert stamp == {p.name: p.stat().st_mtime_ns for p in (out / "routes").iterdir()}

    assert main(run) == 0  # the same command resumes (nothing left to run)
    assert f"resuming {out}: 1 of 1 routes recorded" in capsys.readouterr().out
    assert res.load_results(out)["meta"]["agent"] == "expert"


def test_a_killed_worker_is_retried_on_resume(tmp_path, capsys, monkeypatch):
    """Before: a route whose worker was SIGKILLed stayed "Crashed - WorkerDied", DS 0, on every rerun."""
    monkeypatch.setenv("IDVS_TEST_MARKER", str(tmp_path / "died_once"))
    out = tmp_path / "k"
    run = [*EVAL, "--agent", "tests.eval._agents:DieOnceAgent", "--max-steps", "10", "--workers", "2",
           "--out", str(out)]
    assert main(run) == 0
    (rec,) = res.load_route_records(out)
    assert rec.status == "Crashed - WorkerDied: worker process killed by signal SIGKILL" and rec.DS == 0.0
    capsys.readouterr()
    assert main(run) == 0
    assert "retrying 1 crashed" in capsys.readouterr().out
    (rec,) = res.load_route_records(out)
    assert rec.status == "Failed - step limit" and rec.sim_steps == 10
    assert rec.crash_history == ["Crashed - WorkerDied: worker process killed by signal SIGKILL"]


def _worker_pids(out: Path, n: int, proc: subprocess.Popen, timeout_s: float = 90.0) -> list[int]:
    """Wait until `n` route logs name their worker pid; return the pids."""
    deadline = time.monotonic() + timeout_s
    while True:
        pids = [int(ln.rsplit(" ", 1)[1]) for p in sorted((out / "logs").glob("*.log")) if p.exists()
                for ln in p.read_text().splitlines() if "in worker pid" in ln]
        if len(pids) >= n:
            return pids
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the workers did not start"
        time.sleep(0.1)


@pytest.mark.parametrize("signum, to_group, code, rerun", [
    (signal.SIGTERM, False, 143, False), (signal.SIGINT, True, 130, False),
    pytest.param(signal.SIGTERM, False, 143, True, marks=pytest.mark.slow)],
    ids=["SIGTERM-to-parent", "SIGINT-to-group", "SIGTERM-then-rerun"])
def test_signal_stops_the_workers_in_one_line_and_resumes(tmp_path, capsys, monkeypatch, signum, to_group, code,
                                                          rerun):
    """Before: SIGTERM to the parent left a worker running as an orphan; Ctrl-C printed a 25-line traceback.
    SIGTERM goes to the parent only (`setsid idvs eval ... & kill -TERM $!`); SIGINT to the whole process
    group, as a terminal's Ctrl-C does."""
    out = tmp_path / "s"
    run = [*EVAL, "--agent", "tests.eval._agents:SlowAgent", "--max-steps", "40", "--workers", "2", "--out", str(out)]
    env = dict(os.environ, IDVS_TEST_STEP_S="1.0", PYTHONPATH=str(REPO))
    proc = subprocess.Popen([sys.executable, "-m", "idvs.cli", *run], cwd=REPO, env=env, start_new_session=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        pids = _worker_pids(out, 1, proc)
        if to_group:
            os.killpg(proc.pid, signum)
        else:
            os.kill(proc.pid, signum)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == code
    assert _err_lines(err) == ["idvs: interrupted; rerun the same command to resume"]
    assert not any(alive(p) for p in pids)  # no orphan left to compete with the rerun
    assert not any("Traceback" in p.read_text() for p in (out / "logs").glob("*.log"))
    keys = [(r, s) for r, s in res.load_results(out)["meta"]["pending"]]
    plan = plan_resume(out, keys, res.scan_routes(out).records, 2)
    assert len(plan.cut_short) == 1 and not plan.retry  # cut short, not crashed
    assert json.loads((out / RUN_MANIFEST).read_text())["identity"]["max_steps"] == 40
    if rerun:  # the same command resumes it (the step time is no part of the run's identity)
        monkeypatch.setenv("IDVS_TEST_STEP_S", "0")
        assert main(run) == 0
        assert "rerunning 1 cut short by an interrupted run" in capsys.readouterr().out
        assert [r.status for r in res.load_route_records(out)] == ["Failed - step limit"]


def _dataset(root: Path, frames: int = 2) -> Path:
    """A dataset directory with a manifest and no shards (enough for the checks that run before shards open)."""
    root.mkdir(parents=True)
    sh.write_manifest(root, {"schema_version": sh.SCHEMA_VERSION, "format": sh.FORMAT, "rig": {"name": "tiny"},
                             "keys": {}, "episodes": {}, "failed": {}, "frames": frames, "bytes": 0})
    return root


def _world(tmp: Path, text: str) -> str:
    p = tmp / "world.yaml"
    p.write_text(text)
    return str(p)


BAD_INPUT = [  # (argv, a fragment of the one line); {tmp} is the test's directory, {file} a regular file there
    ([*EVAL, "--agent", "expert", "--workers", "0"], "argument --workers: must be >= 1, got 0"),
    ([*EVAL, "--agent", "expert", "--workers", "-1"], "argument --workers: must be >= 1, got -1"),
    ([*EVAL, "--agent", "expert", "--seeds", "-5"], "argument --seeds: seed -5 is outside"),
    (["routes", "--suite", "town_short", "--seeds", "-5"], "argument --seeds: seed -5 is outside"),
    (["collect", "--out", "{tmp}/c", "--seeds", "-5"], "argument --seeds: seed -5 is outside"),
    ([*EVAL, "--agent", "expert", "--seeds", ""], "argument --seeds: expects comma-separated seeds"),
    ([*EVAL, "--agent", "expert", "--seeds", "1,,2"], "argument --seeds: empty item in '1,,2'"),
    ([*EVAL, "--agent", "expert", "--max-routes", "0"], "argument --max-routes: must be >= 1, got 0"),
    ([*EVAL, "--agent", "expert", "--max-routes", "-1"], "argument --max-routes: must be >= 1, got -1"),
    (["collect", "--out", "{tmp}/c", "--workers", "0"], "argument --workers: must be >= 1, got 0"),
    ([*EVAL, "--agent", "expert", "--out", "{file}"], "exists and is not a directory"),
    (["collect", "--out", "{file}"], "exists and is not a directory"),
    ([*EVAL, "--agent", "expert", "--out", "/proc/x"], "--out /proc/x: cannot create it"),
    (["collect", "--out", "/proc/x", "--frames", "1"], "--out /proc/x: cannot create it"),
    ([*EVAL, "--agent", "expert", "--world-config", "{nx0}"], "town.nx: must be >= 2 (grid nodes), got 0"),
    ([*EVAL, "--agent", "expert", "--world-config", "{nveh}"], "n_vehicles and n_pedestrians must be >= 0"),
    (["view", "sample", "{data}", "--index", "40", "--out", "{tmp}/x.png"], "--index 40: dataset"),
    (["view", "sample", "{data}", "--index", "0", "--out", "{tmp}/x.txt"], "expects a .png file"),
    ([*EVAL, "--agent", "expert", "--agent-config", "{tmp}/none.yaml"], "none.yaml: file not found"),
    ([*EVAL, "--agent", "tests.eval._agents:BrokenSetupAgent"], "RuntimeError: no accelerator for this model"),
]


@pytest.mark.parametrize("argv, msg", BAD_INPUT, ids=[" ".join(a[:1] + a[-2:]) for a, _ in BAD_INPUT])
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, argv, msg):
    (tmp_path / "file").write_text("a regular file")
    fill = {"tmp": str(tmp_path), "file": str(tmp_path / "file"), "data": str(tmp_path / "data"),
            "nx0": _world(tmp_path, "town: {nx: 0}\n") if "{nx0}" in argv else "",
            "nveh": _world(tmp_path, "traffic: {n_vehicles: -3}\n") if "{nveh}" in argv else ""}
    if "{data}" in argv:
        _dataset(tmp_path / "data")
    argv = [a.format(**fill) for a in argv]
    if "--out" not in argv and argv[0] == "eval":
        argv += ["--out", str(tmp_path / "never")]
    assert msg in _one_line_error(capsys, argv)
    assert not (tmp_path / "never").exists() and not (tmp_path / "c").exists()


def test_data_check_reports_unlisted_shards_and_files(tmp_path, capsys):
    root = _dataset(tmp_path / "ds", frames=0)
    assert main(["data", "check", str(root)]) == 0
    (root / "extra__noon__t1.p000.shard").mkdir()
    (root / "stray.npz").write_bytes(b"x")
    (root / "logs").mkdir()  # a dataset's own folder: not reported
    capsys.readouterr()
    assert main(["data", "check", str(root)]) == 1
    out = capsys.readouterr()
    assert f"UNLISTED {root / 'extra__noon__t1.p000.shard'}: a shard part the manifest does not list" in out.out
    assert f"UNLISTED {root / 'stray.npz'}: not part of the dataset" in out.out and "logs" not in out.out
    assert "0 damaged file(s), 2 unlisted" in out.err


def test_collect_out_holds_a_run_manifest_and_resume_checks_it(tmp_path, capsys):
    out = tmp_path / "ds"
    run = ["collect", "--out", str(out), "--frames", "1", "--max-routes", "1", "--quiet"]
    assert main(run) == 0
    m = sh.read_manifest(out)
    ident = m["run"]["identity"]
    assert (ident["kind"], ident["agent"], ident["checkpoint"], ident["suite"], ident["seeds"]) == \
        ("collect", "expert", None, "train", None)
    assert {"agent_config", "world_config", "criteria", "recipe_routes", "version"} <= set(ident)
    assert m["run"]["provenance"]["commit"] and m["version"] and m["sensor_hash"]
    capsys.readouterr()
    line = _one_line_error(capsys, [*run, "--seeds", "5"])
    assert "made with a different --seeds: the suite's own there, [5] now" in line
    world = tmp_path / "w.yaml"
    world.write_text((REPO / "configs" / "town" / "default.yaml").read_text().replace("n_vehicles: 64",
                                                                                       "n_vehicles: 10"))
    assert "world config (--world-config, hash)" in _one_line_error(capsys, [*run, "--world-config", str(world)])
    noise = tmp_path / "c.yaml"
    noise.write_text("collect:\n  noise: {steer_max: 0.4}\n")
    line = _one_line_error(capsys, [*run, "--config", str(noise)])
    assert "collection config (--config / --recipe) than this run asks for (config.noise.steer_max: 0.35 there, " \
           "0.4 now)" in line
    assert main([*run, "--frames", "2"]) == 0  # a larger --frames is the same run: it resumes
