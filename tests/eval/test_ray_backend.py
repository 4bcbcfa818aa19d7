"""`idvs eval --backend ray`: the same route jobs as Ray tasks on a local Ray give the same records, files and
resume as the local process pool; bad Ray arguments fail in one line before anything is written."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from idvs.cli import main

pytest.importorskip("ray")  # the `cluster` extra (scripts/setup.sh installs it)

ARGS = ["eval", "--agent", "lane_follow", "--suite", "town_short", "--max-routes", "2", "--max-steps", "40",
        "--workers", "2", "--quiet"]


def _routes(out):
    return {p.name: json.loads(p.read_text()) for p in sorted((out / "routes").iterdir())}


def test_ray_backend_matches_the_process_pool_and_resumes(tmp_path, capsys):
    local, ray_out = tmp_path / "local", tmp_path / "ray"
    assert main([*ARGS, "--out", str(local)]) == 0
    assert main([*ARGS, "--backend", "ray", "--out", str(ray_out)]) == 0
    a, b = _routes(local), _routes(ray_out)
    assert list(a) == list(b) and len(a) == 2
    drop = {"wall_s", "latency_ms"}
    for k in a:
        assert {x: v for x, v in a[k].items() if x not in drop} == {x: v for x, v in b[k].items() if x not in drop}
    for log in (ray_out / "logs").iterdir():  # the worker's log came back to the driver's run directory
        text = log.read_text()
        assert "in ray worker pid" in text and "Failed - step limit, 40 steps" in text
    ra = json.loads((local / "results.json").read_text())["suite"]
    rb = json.loads((ray_out / "results.json").read_text())["suite"]
    assert (ra["DS"], ra["RC"]) == (rb["DS"], rb["RC"])
    mtimes = {p.name: p.stat().st_mtime_ns for p in (ray_out / "routes").iterdir()}
    assert main([*ARGS, "--backend", "ray", "--out", str(ray_out)]) == 0  # resume: nothing reruns
    assert mtimes == {p.name: p.stat().st_mtime_ns for p in (ray_out / "routes").iterdir()}
    capsys.readouterr()


@pytest.mark.parametrize("extra, msg", [
    (["--address", "127.0.0.1:1"], "--address is for --backend ray"),
    (["--backend", "ray", "--address", "127.0.0.1:1"], "--address 127.0.0.1:1: no Ray cluster there"),
])
def test_bad_ray_arguments_fail_in_one_line(tmp_path, extra, msg):
    out = tmp_path / "never"
    p = subprocess.run([sys.executable, "-m", "idvs.cli", *ARGS, *extra, "--out", str(out)], capture_output=True,
                       text=True, timeout=300)
    assert p.returncode == 2, p.stderr
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and msg in lines[0], p.stderr
    assert not (out / "routes").exists() or not any((out / "routes").iterdir())
