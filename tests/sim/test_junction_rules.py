"""The one junction rule set (idvs.sim.junction_rules) on staged approaches, and its two configs."""

import dataclasses

import numpy as np
import pytest

from idvs.configio import CONFIG_DIR, ConfigError, from_dict, read_yaml
from idvs.control.config import EXPERT_RULES, ExpertConfig, load_expert_config
from idvs.sim import junction_rules as jr
from idvs.sim.config import NPC_RULES, JunctionRules, load_world_config
from idvs.sim.signals import GREEN, RED, YELLOW
from idvs.sim.types import RoadOption
from idvs.sim.world import World


def _signal_entry(w, turn=RoadOption.STRAIGHT):
    jn = next(j for j in w.town.junctions if j.kind == "signal")
    conn = next(w.town.lanes[c] for c in jn.connectors if w.town.lanes[c].turn == turn)
    return jn, conn


def _time_with(w, jn, conn, state):
    arm = jn.arms[conn.arm_in]
    return next(t for t in np.arange(0.0, 120.0, 0.05) if w.timing.state(arm.group, t, jn.signal_offset) == state)


def _decide(w, jn, conn, t, v=5.0, dist=30.0, room=None, line=None, stopped=False, rules=NPC_RULES, busy=False):
    a = jr.Approach(jn, conn, t, v, dist, dist if room is None else room, dist if line is None else line, stopped)
    return jr.entry_decision(w.traffic, a, rules, {}, lambda c: busy and bool(c))


def test_light_rules(suites):
    w = World(suites["town_short"][0])
    jn, conn = _signal_entry(w)
    assert _decide(w, jn, conn, _time_with(w, jn, conn, RED)).reason == "red light"
    t_y = _time_with(w, jn, conn, YELLOW)
    # room to stop v^2 / (2 b) + margin = 25 / 10 + 2 = 4.5 m: stop beyond it, run the yellow inside it
    assert _decide(w, jn, conn, t_y, room=4.6).reason == "yellow light"
    assert _decide(w, jn, conn, t_y, room=4.4).reason == ""
    # the expert's own values: 25 / 7 + 0.5 = 4.07 m
    assert _decide(w, jn, conn, t_y, room=4.2, rules=EXPERT_RULES).reason == "yellow light"
    assert _decide(w, jn, conn, t_y, room=4.0, rules=EXPERT_RULES).reason == ""
    t_g = _time_with(w, jn, conn, GREEN)
    assert _decide(w, jn, conn, t_g).reason == ""
    # a conflicting connector in use blocks entry only within conflict_check_m
    assert _decide(w, jn, conn, t_g, dist=14.0, busy=True).reason == "junction: conflicting traffic inside"
    assert _decide(w, jn, conn, t_g, dist=16.0, busy=True).reason == ""


def test_stop_sign_needs_the_full_stop(suites):
    w = World(suites["town_short"][0])
    jn = next(j for j in w.town.junctions if j.kind == "stop")
    stem = next(a for a in jn.arms.values() if a.control == "stop")
    conn = next(w.town.lanes[c] for c in jn.connectors if w.town.lanes[c].arm_in == stem.d)
    moving = _decide(w, jn, conn, 0.0, v=1.0, dist=3.0, line=1.0)
    assert (moving.reason, moving.stopped) == ("stop sign", False)
    halted = _decide(w, jn, conn, 0.0, v=0.1, dist=3.0, line=1.0)  # below 0.2 m/s within 1.6 m of the line
    assert halted.stopped and halted.reason == ""  # no through traffic staged: go
    far = _decide(w, jn, conn, 0.0, v=0.1, dist=5.0, line=2.0)
    assert (far.reason, far.stopped) == ("stop sign", False)


def test_configs_equal_their_yaml_and_reject_bad_values():
    assert load_world_config().traffic.rules == NPC_RULES
    assert load_expert_config() == ExpertConfig()
    assert read_yaml(CONFIG_DIR / "control" / "expert.yaml")["rules"] == dataclasses.asdict(EXPERT_RULES)
    bad = dataclasses.asdict(NPC_RULES) | {"comfort_dec": 0.0}
    with pytest.raises(ConfigError, match="comfort_dec"):
        from_dict(JunctionRules, bad, "rules")
