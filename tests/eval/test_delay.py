"""Latency in the loop (idvs.eval.delay): a control acts d = round(X / 50 ms) steps after its readings, the
last control held meanwhile; the delay is part of the run's identity; 'measured' reads a profile file."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from idvs.configio import ConfigError
from idvs.eval.delay import ActionDelay, delay_steps, measured_delay_ms, resolve_delay_ms
from idvs.sim.types import Control


@pytest.mark.parametrize("ms, steps", [(0, 0), (24.9, 0), (25.1, 1), (50, 1), (74, 1), (76, 2), (100, 2), (200, 4)])
def test_delay_rounds_to_sim_steps(ms, steps):
    assert delay_steps(ms) == steps


@pytest.mark.parametrize("bad", [-1.0, float("nan"), float("inf")])
def test_negative_delay_is_refused(bad):
    with pytest.raises(ConfigError, match=">= 0"):
        delay_steps(bad)


def test_fifo_holds_the_neutral_control_then_acts_late():
    cs = [Control(steer=0.1 * k, throttle=0.5) for k in range(5)]
    d = ActionDelay(2)
    assert [d.push(c) for c in cs] == [Control(), Control(), cs[0], cs[1], cs[2]]
    z = ActionDelay(0)
    assert [z.push(c) for c in cs] == cs


def test_measured_reads_eval_results_and_profile_files(tmp_path: Path):
    res = tmp_path / "results.json"
    res.write_text(json.dumps({"meta": {"agent": "interfuser_dvs"},
                               "suite": {"latency_ms": {"step": {"p50": 61.0, "p95": 89.0}}}}))
    assert measured_delay_ms("interfuser_dvs", res) == 61.0
    assert resolve_delay_ms("measured", "interfuser_dvs", res) == 61.0
    with pytest.raises(ConfigError, match="measured agent 'interfuser_dvs', not 'interfuser'"):
        measured_delay_ms("interfuser", res)
    prof = tmp_path / "energy.json"
    prof.write_text(json.dumps({"models": {"snn_aft": {"latency_ms": {"forward": {"p50": 61.2}}}}}))
    assert measured_delay_ms("snn_aft", prof) == 61.2
    with pytest.raises(ConfigError, match="no step latency of agent 'interfuser'"):
        measured_delay_ms("interfuser", prof)
    with pytest.raises(ConfigError, match="no such file"):
        measured_delay_ms("snn_aft", tmp_path / "none.json")
    with pytest.raises(ConfigError, match="needs --latency-profile"):
        resolve_delay_ms("measured", "snn_aft", None)
    with pytest.raises(ConfigError, match="expected a number of ms or 'measured'"):
        resolve_delay_ms("fast", "snn_aft", None)
    with pytest.raises(ConfigError, match="is for --action-delay-ms measured"):
        resolve_delay_ms("100", "snn_aft", prof)
    assert resolve_delay_ms(None, "snn_aft", None) == 0.0


def test_a_delayed_constant_control_is_the_same_drive_d_steps_later():
    """Full throttle from rest: with a 200 ms delay (4 steps) the car stands 4 steps, then drives what the
    undelayed car drove -- 24 delayed steps cover exactly the distance of 20 undelayed ones."""
    from idvs.cli import _load_routes
    from idvs.eval.route_runner import RouteJob, run_route

    _, _, specs = _load_routes("town_short", None, None)
    s = specs[0]

    def km(steps: int, delay_ms: float) -> float:
        job = RouteJob(s.route_id, s.seed, s, "tests.eval._agents:FullThrottleAgent", "town_short",
                       max_steps=steps, action_delay_ms=delay_ms)
        return run_route(job, Path("/dev/null")).driven_km

    assert km(20, 0.0) > 0.0
    assert km(24, 200.0) == km(20, 0.0)
    assert km(24, 0.0) > km(24, 200.0)


def test_the_delay_is_part_of_the_run_identity(tmp_path: Path):
    out = tmp_path / "run"
    base = [sys.executable, "-m", "idvs.cli", "eval", "--agent", "lane_follow", "--suite", "town_short",
            "--max-routes", "1", "--max-steps", "10", "--quiet", "--out", str(out)]
    p = subprocess.run([*base, "--action-delay-ms", "100"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    ident = json.loads((out / "run_manifest.json").read_text())["identity"]
    assert ident["action_delay_ms"] == 100.0 and ident["action_delay_steps"] == 2
    assert json.loads((out / "results.json").read_text())["meta"]["action_delay_ms"] == 100.0
    p = subprocess.run(base, capture_output=True, text=True)  # same --out, no delay: another run
    assert p.returncode == 2 and "--action-delay-ms" in p.stderr and "0 (no delay) now" in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1
