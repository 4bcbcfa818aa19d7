"""The expert in tiny staged situations: it obeys lights, stops for pedestrians, overtakes a blocker."""

from dataclasses import replace

import numpy as np
import pytest

from idvs.control.agent import make_agent
from idvs.control.oracle import oracle_perception
from idvs.eval.infractions import RouteMonitor
from idvs.eval.route_runner import global_plan
from idvs.sensors.rig import SensorSuite
from idvs.sim.signals import GREEN, RED
from idvs.sim.world import World


def _expert(w):
    a = make_agent("expert")
    a.setup()
    a.set_privileged(w)
    a.set_global_plan(global_plan(w.route))
    return a, SensorSuite(a.sensors(), w)


def _empty(w):
    w.traffic.npcs.clear()
    w.traffic.cfg = replace(w.traffic.cfg, n_vehicles=0)
    w.peds.peds.clear()
    w.peds.cfg = replace(w.peds.cfg, n_pedestrians=0)


def _drive(w, a, ss, n, mon=None):
    for _ in range(n):
        w.step(a.run_step(ss.read(), w.t))
        if mon is not None:
            mon.update()


def test_oracle_is_the_labels(suites):
    w = World(suites["town_short"][0])
    a, ss = _expert(w)
    _drive(w, a, ss, 5)
    lab = a.last.labels
    p = oracle_perception(lab)
    np.testing.assert_array_equal(p.waypoints, lab.waypoints)
    np.testing.assert_array_equal(p.density, lab.density)
    assert p.traffic_light.sum() == 1.0 and lab.waypoints.shape == (10, 2) and lab.density.shape == (20, 20, 7)


@pytest.mark.parametrize("state", [RED, GREEN])
def test_stops_at_red_goes_on_green(suites, state):
    w = World(suites["town_long"][0])
    _empty(w)
    jp = next(j for j in w.route.junctions if j.kind == "signal")
    jn = w.town.junctions[jp.junction]
    group = jn.arms[jp.arm_in].group
    jn.signal_offset = w.timing.offset_for_green(group if state == GREEN else 1 - group, 0.0, 12.0)
    w.place_ego(jp.s_entry - 35.0, speed=5.0)
    a, ss = _expert(w)
    mon = RouteMonitor(w)
    _drive(w, a, ss, 160, mon)  # 8 s: the light does not change in that time
    assert "red_light" not in [i.type for i in mon.infractions]
    if state == RED:
        assert w.ego.speed < 0.1 and jp.s_entry - 8.0 < w.progress_m < jp.s_entry
    else:
        assert w.progress_m > jp.s_entry


def test_stops_for_a_pedestrian_in_the_lane(suites):
    w = World(suites["town_short"][0])
    _empty(w)
    w.place_ego(30.0, speed=6.0)
    ahead = w.route.points[int(np.searchsorted(w.route.s, 55.0))]
    w.peds.add_hidden(ahead, ahead + 1.0, trigger_s=1e9, speed=1.0)
    a, ss = _expert(w)
    mon = RouteMonitor(w)
    _drive(w, a, ss, 160, mon)
    assert "collision_pedestrian" not in [i.type for i in mon.infractions]
    assert w.ego.speed < 0.1 and w.progress_m < 55.0


def test_overtakes_a_double_parked_car_when_the_oncoming_lane_is_clear(suites):
    spec = next(s for s in suites["town_short"] if s.scenarios[0].kind == "B")
    w = World(spec)
    _empty(w)
    obs = np.array(spec.scenarios[0].at)
    s_obs = float(w.route.s[w.route.project(obs, 0, len(w.route.points))[0]])
    w.place_ego(s_obs - 40.0, speed=4.0)
    w.scenarios.items = [it for it in w.scenarios.items if it.spec.kind != "B"]  # no oncoming cars
    a, ss = _expert(w)
    mon = RouteMonitor(w)
    _drive(w, a, ss, 400, mon)
    assert not [i.type for i in mon.infractions if i.type.startswith("collision")]
    assert w.progress_m > s_obs + 15.0
    assert 0.0 < mon.outside_route_lanes_pct < 30.0  # the pass went through the oncoming lane


def test_short_route_closed_loop(suites):
    """A real route with traffic: the expert makes progress and hits nothing in 40 s."""
    w = World(suites["town_short"][2])
    a, ss = _expert(w)
    mon = RouteMonitor(w)
    _drive(w, a, ss, 800, mon)
    assert not [i for i in mon.infractions if i.type.startswith("collision") or i.type == "red_light"]
    assert mon.completed_m > 60.0
