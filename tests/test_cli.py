"""The `idvs` command: a real closed-loop run writes results.json; bad input fails in one line."""

import json
import subprocess
import sys

import pytest

from idvs.cli import main

FIELDS = {"route_id", "seed", "length_m", "completed_m", "driven_km", "outside_route_lanes_pct", "infractions",
          "RC", "IS", "DS", "status", "wall_s", "sim_steps"}


def test_eval_writes_results_and_resumes(tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["eval", "--agent", "lane_follow", "--suite", "town_short", "--max-routes", "2", "--max-steps", "200",
            "--out", str(out), "--quiet"]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "Driving Score (DS)" in text and "Vehicle Blocked" in text and "test fixture" in text
    res = json.loads((out / "results.json").read_text())
    assert len(res["routes"]) == 2
    for r in res["routes"]:
        assert FIELDS <= set(r)
        assert r["sim_steps"] == 200 and r["status"] == "Failed - step limit"
        assert 0 < r["completed_m"] < r["length_m"]
        assert all(set(i) == {"type", "t", "x", "y"} for i in r["infractions"])
    assert {"DS", "RC", "IS", "per_km"} <= set(res["suite"])
    mtimes = {p.name: p.stat().st_mtime_ns for p in (out / "routes").iterdir()}
    assert main(argv) == 0  # resume: nothing reruns
    assert mtimes == {p.name: p.stat().st_mtime_ns for p in (out / "routes").iterdir()}


def test_eval_two_workers(tmp_path, capsys):
    out = tmp_path / "par"
    assert main(["eval", "--agent", "lane_follow", "--suite", "town_short", "--max-routes", "2", "--max-steps",
                 "40", "--workers", "2", "--out", str(out), "--quiet"]) == 0
    assert len(json.loads((out / "results.json").read_text())["routes"]) == 2


@pytest.mark.parametrize("args, msg", [
    (["--agent", "nope", "--suite", "town_short"], "unknown agent 'nope'"),
    (["--agent", "lane_follow", "--suite", "nope"], "unknown suite 'nope'"),
])
def test_bad_names_fail_cleanly(tmp_path, args, msg):
    out = tmp_path / "never"
    p = subprocess.run([sys.executable, "-m", "idvs.cli", "eval", *args, "--out", str(out)], capture_output=True,
                       text=True)
    assert p.returncode == 2
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and msg in lines[0]
    assert not out.exists()


def test_malformed_route_file_fails_cleanly(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("suite: bad\nroutes:\n  - {route_id: r, keypoints: [[40, 158.25], [400, 400]]}\n")
    out = tmp_path / "never"
    p = subprocess.run([sys.executable, "-m", "idvs.cli", "eval", "--agent", "lane_follow", "--suite", str(bad),
                        "--out", str(out)], capture_output=True, text=True)
    assert p.returncode == 2 and "bad.yaml" in p.stderr and "keypoints[1]" in p.stderr
    assert not out.exists()


def test_every_subcommand_has_help():
    for cmd in ("eval", "routes", "profile"):
        p = subprocess.run([sys.executable, "-m", "idvs.cli", cmd, "--help"], capture_output=True, text=True)
        assert p.returncode == 0 and "usage" in p.stdout
