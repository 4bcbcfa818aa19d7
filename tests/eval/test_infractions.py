"""Infraction detection on tiny staged situations (the ego is placed and driven by hand)."""

from dataclasses import replace

import numpy as np
import pytest

from idvs.eval.infractions import RouteMonitor, load_criteria
from idvs.sim.geometry import wrap_angle
from idvs.sim.routes import RouteSpec
from idvs.sim.signals import GREEN, RED
from idvs.sim.types import Control
from idvs.sim.world import World


def _drive(w, mon, n, control):
    for _ in range(n):
        w.step(control)
        mon.update()
        if mon.done:
            break
    return [i.type for i in mon.infractions]


def _cruise(w, v=5.0):
    e = w.ego
    i = min(w.route_index + 6, len(w.route.points) - 1)
    d = w.route.points[i] - e.position
    err = float(wrap_angle(np.arctan2(d[1], d[0]) - e.heading))
    return Control(float(np.clip(-1.6 * err, -1, 1)), 0.5 if e.speed < v else 0.0, 0.0)


def _signal_world(suites, state):
    spec = suites["town_long"][0]
    w = World(spec)
    jp = next(j for j in w.route.junctions if j.kind == "signal")
    jn = w.town.junctions[jp.junction]
    group = jn.arms[jp.arm_in].group
    jn.signal_offset = w.timing.offset_for_green(group, 0.0, 12.0)
    if state == RED:
        jn.signal_offset = w.timing.offset_for_green(1 - group, 0.0, 12.0)
    assert w.timing.state(group, 0.0, jn.signal_offset) == state
    w.traffic.npcs.clear()
    w.traffic.cfg = replace(w.traffic.cfg, n_vehicles=0)
    w.place_ego(jp.s_entry - 10.0, speed=5.0)
    return w


@pytest.mark.parametrize("state, expected", [(RED, 1), (GREEN, 0)])
def test_red_light(suites, state, expected):
    w = _signal_world(suites, state)
    mon = RouteMonitor(w)
    types = []
    for _ in range(80):
        w.step(_cruise(w))
        mon.update()
    types = [i.type for i in mon.infractions]
    assert types.count("red_light") == expected


def _stop_route(town):
    # westbound on row 2 into the stop-controlled T-junction (0, 2), then north
    return RouteSpec("stop", 7, ((110.0, 321.75), (1.75, 420.0)))


@pytest.mark.parametrize("full_stop, expected", [(False, 1), (True, 0)])
def test_stop_sign(town, full_stop, expected):
    w = World(_stop_route(town))
    jp = next(j for j in w.route.junctions if j.kind == "stop")
    assert w.town.junctions[jp.junction].arms[jp.arm_in].control == "stop"
    w.traffic.npcs.clear()
    w.traffic.cfg = replace(w.traffic.cfg, n_vehicles=0)
    w.place_ego(jp.s_entry - 12.0, speed=4.0)
    mon = RouteMonitor(w)
    stopped = False
    for _ in range(200):
        to_line = jp.s_entry - w.progress_m
        if full_stop and not stopped and to_line < 5.0:
            c = Control(0.0, 0.0, 1.0)
            stopped = w.ego.speed == 0.0
        else:
            c = _cruise(w, 4.0)
        w.step(c)
        mon.update()
    assert [i.type for i in mon.infractions].count("stop_sign") == expected


def test_layout_collision_counted_once(suites):
    spec = next(s for s in suites["town_short"] if s.scenarios[0].kind == "B")
    w = World(spec)
    obs = np.array(spec.scenarios[0].at)
    i, _ = w.route.project(obs, 0, len(w.route.points))
    w.place_ego(w.route.s[i] - 12.0, speed=5.0)
    mon = RouteMonitor(w)
    _drive(w, mon, 100, Control(0.0, 0.6, 0.0))
    assert [x.type for x in mon.infractions].count("collision_layout") == 1


def test_pedestrian_and_vehicle_collision(suites):
    spec = suites["town_short"][0]
    w = World(spec)
    w.traffic.npcs.clear()
    w.traffic.cfg = replace(w.traffic.cfg, n_vehicles=0)
    w.place_ego(40.0, speed=5.0)
    ahead = w.route.points[int(np.searchsorted(w.route.s, 48.0))]
    w.peds.add_hidden(ahead, ahead + 1.0, trigger_s=1e9, speed=1.0)
    mon = RouteMonitor(w)
    _drive(w, mon, 40, Control(0.0, 0.5, 0.0))
    assert "collision_pedestrian" in [x.type for x in mon.infractions]


def test_route_deviation_ends_route(suites):
    w = World(suites["town_short"][0])
    mon = RouteMonitor(w)
    w.place_ego(30.0, lateral=35.0)
    w.step(Control())
    mon.update()
    assert mon.done and [x.type for x in mon.infractions] == ["route_deviation"]


def test_blocked_and_timeout(suites):
    w = World(suites["town_short"][0])
    mon = RouteMonitor(w, replace(load_criteria(), blocked_s=3.0))
    _drive(w, mon, 200, Control(0.0, 0.0, 1.0))
    assert mon.done and [x.type for x in mon.infractions] == ["vehicle_blocked"]
    w = World(suites["town_short"][0])
    mon = RouteMonitor(w, replace(load_criteria(), min_timeout_s=2.0, seconds_per_meter=0.0))
    _drive(w, mon, 200, Control(0.0, 0.4, 0.0))
    assert mon.done and "route_timeout" in [x.type for x in mon.infractions]


def test_completion_reaches_end(suites):
    w = World(suites["town_short"][0])
    w.traffic.npcs.clear()
    w.traffic.cfg = replace(w.traffic.cfg, n_vehicles=0)
    w.place_ego(w.route.length - 25.0, speed=4.0)
    mon = RouteMonitor(w)
    mon.completed_m = w.route.length - 25.0
    for _ in range(200):
        w.step(_cruise(w, 4.0))
        mon.update()
        if mon.done:
            break
    assert mon.reached_end and mon.end_reason == "Completed" and mon.completed_m == w.route.length
