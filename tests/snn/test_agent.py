"""The snn_aft agent in the closed loop: the step's raw events reach the model, the same controller drives,
components are timed, other families' checkpoints are refused."""

from __future__ import annotations

import numpy as np
import pytest

from idvs.configio import ConfigError
from idvs.control.agent import resolve_agent
from idvs.eval.route_runner import global_plan
from idvs.models.agent import InterFuserDVSAgent
from idvs.sensors.rig import SensorSuite
from idvs.sim.world import World
from idvs_snn.agent import SnnAftAgent
from tests.models.test_agent import _agent, _checkpoint


def test_snn_agent_drives_on_raw_events(suites, tmp_path):
    assert resolve_agent("snn_aft") is SnnAftAgent
    agent = _agent(SnnAftAgent, _checkpoint(tmp_path, "snn_aft_tiny"))
    assert agent.uses_events
    seen = []
    agent.model.register_forward_pre_hook(lambda m, args: seen.append(args[0]))
    world = World(suites["town_short"][0])
    agent.set_global_plan(global_plan(world.route))
    suite = SensorSuite.from_rig(agent.rig, world, fault_seed=1)
    for _ in range(3):
        world.step(agent.run_step(suite.read(), world.t))
    last = seen[-1]
    assert int(last.time_us[0]) == 100_000  # the third step, t = 0.1 s
    n = {v: len(e[0]) for v, e in last.events.items()}
    assert set(n) == {"front", "left", "right"} and sum(n.values()) > 0
    lat = agent.latency_summary()
    for k in ("rgb_backbone", "lidar_backbone", "dvs_backbone", "aft", "decoder", "heads", "controller", "step"):
        assert lat[k]["n"] == 3 and lat[k]["p50"] > 0, k
    c = agent.run_step(suite.read(), world.t)
    assert np.isfinite([c.steer, c.throttle, c.brake]).all()


def test_families_refuse_each_other(tmp_path):
    with pytest.raises(ConfigError, match="not an snn_aft checkpoint"):
        _agent(SnnAftAgent, _checkpoint(tmp_path, "interfuser_dvs_tiny"))
    with pytest.raises(ConfigError, match="not an interfuser_dvs checkpoint"):
        _agent(InterFuserDVSAgent, _checkpoint(tmp_path, "snn_aft_tiny"))
