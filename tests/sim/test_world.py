"""Closed-loop behaviour of the world: determinism, kinematics, traffic rules of the NPCs."""

import numpy as np
import pytest

from idvs.sim.benchmark import follow_route
from idvs.sim.config import SignalConfig
from idvs.sim.signals import GREEN, RED, YELLOW, SignalTiming
from idvs.sim.types import Control
from idvs.sim.world import World


def _run(spec, n, controls=None):
    w = World(spec)
    for k in range(n):
        w.step(controls[k] if controls else follow_route(w))
    return w


def test_same_seed_same_world(suites):
    spec = suites["town_short"][1]
    a, b = _run(spec, 300), _run(spec, 300)
    ga, gb = a.ground_truth(), b.ground_truth()
    assert ga.ego == gb.ego
    np.testing.assert_array_equal(ga.vehicles, gb.vehicles)
    np.testing.assert_array_equal(ga.pedestrians, gb.pedestrians)


def test_other_seed_other_traffic(suites):
    from dataclasses import replace

    spec = suites["town_short"][1]
    a, b = _run(spec, 50), _run(replace(spec, seed=spec.seed + 1), 50)
    assert a.ground_truth().vehicles.shape != b.ground_truth().vehicles.shape or \
        not np.allclose(a.ground_truth().vehicles[:, 1:3], b.ground_truth().vehicles[:, 1:3])


def test_braking_stops_never_reverses(suites):
    w = World(suites["town_short"][0])
    for _ in range(60):
        w.step(Control(0.0, 1.0, 0.0))
    assert w.ego.speed > 3.0
    fwd = np.array([np.cos(w.ego.heading), np.sin(w.ego.heading)])
    last = w.ego.position.copy()
    for _ in range(100):
        w.step(Control(0.0, 0.0, 1.0))
        assert w.ego.speed >= 0.0
        assert float(np.dot(w.ego.position - last, fwd)) >= -1e-9
        last = w.ego.position.copy()
    assert w.ego.speed == 0.0


def test_steer_right_turns_clockwise(suites):
    w = World(suites["town_short"][0])
    yaw0 = w.ego.heading
    for _ in range(40):
        w.step(Control(0.5, 0.5, 0.0))
    assert w.ego.heading < yaw0


def test_bad_control_is_rejected(suites):
    w = World(suites["town_short"][0])
    with pytest.raises(ValueError, match="throttle"):
        w.step(Control(0.0, 1.5, 0.0))
    with pytest.raises(ValueError, match="steer"):
        Control(float("nan"), 0.0, 0.0)
    with pytest.raises(TypeError):
        w.step((0.0, 1.0, 0.0))


def test_signal_cycle_by_hand():
    t = SignalTiming(SignalConfig(green_s=10.0, yellow_s=2.0, all_red_s=1.0))
    assert t.cycle == 26.0
    assert [t.state(0, x, 0.0) for x in (0.0, 9.9, 10.0, 11.9, 12.0, 12.9, 13.0)] == \
        [GREEN, GREEN, YELLOW, YELLOW, RED, RED, RED]
    assert [t.state(1, x, 0.0) for x in (12.9, 13.0, 22.9, 23.0, 25.0, 26.0)] == [RED, GREEN, GREEN, YELLOW, RED, RED]
    # never both green; all-red between phases
    for x in np.arange(0, 52, 0.25):
        assert not (t.state(0, x, 3.0) == GREEN and t.state(1, x, 3.0) == GREEN)


def test_npcs_stop_at_red_lights(suites):
    """Over a long drive, no NPC crosses a stop line of a red signal on its approach."""
    from idvs.sim.town import CONTROL_SIGNAL

    w = World(suites["town_long"][2])
    town = w.town
    violations, crossings = 0, 0
    prev = {n.uid: (n.lane, n.s) for n in w.traffic.npcs}
    for _ in range(1200):
        w.step(follow_route(w))
        for n in w.traffic.npcs:
            if n.uid in prev:
                lane0, s0 = prev[n.uid]
                L = town.lanes[lane0]
                if lane0 != n.lane and L.kind == "road" and L.successors:
                    jn = town.junctions[town.lanes[L.successors[0]].junction]
                    arm = jn.arms.get(town.lanes[n.lane].arm_in) if town.lanes[n.lane].junction == jn.id else None
                    if arm is not None and arm.control == CONTROL_SIGNAL:
                        crossings += 1
                        violations += w.timing.state(arm.group, w.t, jn.signal_offset) == RED
        prev = {n.uid: (n.lane, n.s) for n in w.traffic.npcs}
    assert crossings > 5
    assert violations == 0


def test_density_and_lighting(suites):
    w = World(suites["town_long"][0])
    counts = []
    for k in range(400):
        w.step(follow_route(w))
        if k % 40 == 0:
            gt = w.ground_truth(100.0)
            counts.append((int(np.sum(gt.vehicles[:, 7] == 0)), len(gt.pedestrians)))
    veh, ped = np.mean(counts, axis=0)
    assert veh >= 20 and ped >= 10
    assert w.lighting().base_preset == "noon"


def test_pedestrian_does_not_walk_into_a_standing_car(suites):
    """A jaywalker heading straight at the standing ego stops short of its body, then turns back; a
    pedestrian with a free path walks on."""
    from idvs.sim.pedestrians import TURN_BACK_S

    w = World(suites["town_short"][0])
    w.traffic.npcs.clear()
    w.peds.peds.clear()
    e, yaw = w.ego.position.copy(), w.ego.heading
    side = np.array([-np.sin(yaw), np.cos(yaw)])
    start, target = e + 5.0 * side, e - 5.0 * side  # walk across the ego's middle
    ped = w.peds.add_hidden(start, target, trigger_s=-1.0, speed=1.4)
    gaps = []
    for _ in range(int((5.0 / 1.4 + TURN_BACK_S + 2.0) / 0.05)):
        w.step(Control(0.0, 0.0, 1.0))
        gaps.append(float(np.dot(np.array([ped.x, ped.y]) - e, side)))
    gaps = np.array(gaps)
    assert gaps.min() > w.ego.WIDTH / 2  # never inside the car
    assert gaps.min() < w.ego.WIDTH / 2 + 1.5  # it came up to the car and waited there
    assert gaps[-1] > gaps.min() + 1.0  # then it went back
    ped2 = w.peds.add_hidden(e + 40 * side, e + 30 * side, trigger_s=-1.0, speed=1.4)
    for _ in range(60):
        w.step(Control(0.0, 0.0, 1.0))
    assert np.hypot(ped2.x - (e + 30 * side)[0], ped2.y - (e + 30 * side)[1]) < 7.0  # a free path: it walks
