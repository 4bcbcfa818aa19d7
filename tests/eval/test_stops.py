"""Stop causes: each stopped step booked to the rule that held the car, obstacle stops checked against
the ground truth (a real box ahead -> obstacle_true, a phantom -> obstacle_false)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from idvs.control.config import ControllerConfig
from idvs.control.controller import HybridController
from idvs.control.perception import Perception, objects_to_density
from idvs.control.planner import Command
from idvs.eval.stops import STANDOFF_MIN_S, StopLedger, ground_truth_tracks, path_blocker, stand_off_text, stop_cause
from idvs.sim.types import EgoState, PedestrianCol, VehicleCol

CAR = [8.0, 0.0, 0.0, 4.5, 2.0, 0.0, 0.9]  # ego frame: x, y, heading, length, width, speed, prob


def _debug(objects=(), wp_spacing=2.5, light=(0, 0, 0, 1), junction=0.0, speed=0.0):
    s = np.arange(1, 11) * wp_spacing
    wp = np.stack([s, np.zeros_like(s)], 1).astype(np.float32)
    p = Perception(wp, np.asarray(light, np.float32), 0.0, junction,
                   objects_to_density(np.asarray(objects, float).reshape(-1, 7)))
    ctrl = HybridController(ControllerConfig())
    for k in range(3):
        _, dbg = ctrl.step(p, EgoState(0.0, 0.0, 0.0, speed, 0.0, 0.05 * k), (20.0, 0.0), Command.LANEFOLLOW)
    return dbg


def _gt(vehicles=(), pedestrians=(), yaw=0.0):
    v = np.zeros((len(vehicles), 9))
    for i, (x, y, h, length, width, speed) in enumerate(vehicles):
        v[i, [VehicleCol.X, VehicleCol.Y, VehicleCol.YAW, VehicleCol.LENGTH, VehicleCol.WIDTH, VehicleCol.SPEED]] = \
            (x, y, h, length, width, speed)
    p = np.zeros((len(pedestrians), 7))
    for i, (x, y, h, speed) in enumerate(pedestrians):
        p[i, [PedestrianCol.X, PedestrianCol.Y, PedestrianCol.YAW, PedestrianCol.SPEED]] = (x, y, h, speed)
    return SimpleNamespace(ego=EgoState(0.0, 0.0, yaw, 0.0, 0.0, 0.0), vehicles=v, pedestrians=p)


def test_obstacle_stop_true_or_false_by_the_ground_truth():
    dbg = _debug([CAR])
    assert dbg.rule.value == "emergency_brake"
    assert stop_cause(dbg, _gt([(8.0, 0.0, 0.0, 4.5, 2.0, 0.0)]), 0.0) == "obstacle_true"
    assert stop_cause(dbg, _gt(), 0.0) == "obstacle_false"  # nothing there: the box was a phantom
    assert stop_cause(dbg, _gt([(8.0, 5.0, 0.0, 4.5, 2.0, 0.0)]), 0.0) == "obstacle_false"  # parked beside
    assert stop_cause(dbg, _gt(pedestrians=[(6.0, 0.0, 0.0, 0.0)]), 0.0) == "obstacle_true"
    # a car crossing into the path within the check's horizons is a true reason to wait
    assert stop_cause(dbg, _gt([(8.0, -3.0, np.pi / 2, 4.5, 2.0, 6.0)]), 0.0) == "obstacle_true"
    assert stop_cause(dbg, _gt([(8.0, -4.0, -np.pi / 2, 4.5, 2.0, 6.0)]), 0.0) == "obstacle_false"  # leaving
    assert stop_cause(dbg, _gt([(8.0, 0.0, 0.0, 4.5, 2.0, 0.0)]), 0.0) == "obstacle_true"


def test_rules_and_waypoint_stops():
    assert stop_cause(_debug(light=(1, 0, 0, 0), junction=1.0), _gt(), 0.0) == "red_light"
    assert stop_cause(_debug(wp_spacing=0.05), _gt(), 0.0) == "waypoints"  # the model asks to stand
    assert stop_cause(_debug(), _gt(), 0.0) == "starting"


def test_ground_truth_tracks_velocity_and_range():
    t = ground_truth_tracks(_gt([(10.0, 0.0, np.pi / 2, 4.0, 2.0, 3.0), (100.0, 0.0, 0.0, 4.0, 2.0, 0.0)],
                                [(5.0, 1.0, np.pi, 1.2)]))
    assert len(t) == 2  # the car 100 m away cannot matter
    np.testing.assert_allclose(t.v, [[0.0, 3.0], [-1.2, 0.0]], atol=1e-12)
    np.testing.assert_allclose(t.length, [4.0, 0.8])


def test_ledger_books_only_stopped_steps_of_agents_with_a_controller():
    dbg = _debug([CAR])
    agent = SimpleNamespace(controller_debug=lambda: dbg)
    world = SimpleNamespace(ego=SimpleNamespace(speed=0.0), ground_truth=lambda: _gt(), t=0.0)
    led = StopLedger(0.1)
    for _ in range(20):
        led.update(agent, world)
        world.t += 0.05
    world.ego.speed = 3.0
    led.update(agent, world)  # moving: not booked
    led.update(SimpleNamespace(), SimpleNamespace(ego=SimpleNamespace(speed=0.0), t=1.0))  # no controller: nothing
    assert led.summary() == {"obstacle_false": pytest.approx(1.0)}
    assert led.stand_offs() == []  # 1 s is no stand-off


def _gt_ids(vehicles=(), pedestrians=(), ego=(0.0, 0.0, 0.0)):
    """_gt with ids 1, 2, ... and a STATIC flag as a 7th vehicle field; the ego at (x, y, yaw)."""
    g = _gt([v[:6] for v in vehicles], pedestrians)
    g.vehicles[:, VehicleCol.ID] = np.arange(1, len(vehicles) + 1)
    g.vehicles[:, VehicleCol.STATIC] = [v[6] if len(v) > 6 else 0 for v in vehicles]
    g.pedestrians[:, PedestrianCol.ID] = np.arange(101, 101 + len(pedestrians))
    g.ego = EgoState(*ego, 0.0, 0.0, 0.0)
    return g


def test_path_blocker_is_the_first_object_on_the_planned_path():
    path = np.stack([np.arange(1, 41) * 0.5, np.zeros(40)], 1)  # straight ahead, 0.5 .. 20 m (ego frame)
    b = path_blocker(_gt_ids([(12.0, 0.5, 0.0, 4.5, 2.0, 0.0), (8.0, 5.0, 0.0, 4.5, 2.0, 0.0)]), path)
    assert b == {"kind": "vehicle", "id": 1, "along_m": 12.0, "offset_m": 0.5, "speed_mps": 0.0,
                 "heading_deg": 0.0}  # not the one beside it
    assert path_blocker(_gt_ids([(12.0, 0.0, np.pi, 4.5, 2.0, 3.0)]), path)["heading_deg"] == 180.0  # oncoming
    b = path_blocker(_gt_ids([(12.0, 0.0, 0.0, 4.5, 2.0, 0.0, 1)], [(6.0, -1.0, 0.0, 1.2)]), path)
    assert (b["kind"], b["id"], b["along_m"], b["speed_mps"]) == ("pedestrian", 101, 6.0, 1.2)  # nearer along
    assert path_blocker(_gt_ids([(12.0, 0.0, 0.0, 4.5, 2.0, 0.0, 1)]), path)["kind"] == "static"
    assert path_blocker(_gt_ids([(-6.0, 0.0, 0.0, 4.5, 2.0, 0.0)]), path) is None  # behind the ego
    assert path_blocker(_gt_ids([(30.0, 0.0, 0.0, 4.5, 2.0, 0.0)]), path) is None  # beyond the path
    # the ego at (100, 50) heading north (+y): a car 10 m north of it is ahead on the path
    b = path_blocker(_gt_ids([(100.0, 60.0, 0.0, 4.5, 2.0, 0.0)], ego=(100.0, 50.0, np.pi / 2)), path)
    assert b is not None and b["along_m"] == pytest.approx(10.0) and b["offset_m"] == pytest.approx(0.0, abs=1e-9)
    assert b["heading_deg"] == -90.0  # it heads east: crossing from the ego's left to its right


def test_stand_offs_are_long_stops_with_their_blocker():
    dbg = _debug([CAR])  # an emergency brake for a box 8 m ahead on the path
    agent = SimpleNamespace(controller_debug=lambda: dbg)
    gts = {"car": _gt_ids([(8.0, 0.0, 0.0, 4.5, 2.0, 0.0)]), "other": _gt_ids([(9.0, 0.0, 0.0, 4.5, 2.0, 0.5),
                                                                                 (8.0, 0.3, 0.0, 4.5, 2.0, 0.0)])}
    world = SimpleNamespace(ego=SimpleNamespace(speed=0.0), t=0.0, gt="car")
    world.ground_truth = lambda: gts[world.gt]

    def drive(seconds, speed, gt="car"):
        world.ego.speed, world.gt = speed, gt
        for _ in range(round(seconds / 0.05)):
            led.update(agent, world)
            world.t = round(world.t + 0.05, 2)

    led = StopLedger(0.1)
    drive(10.0, 5.0)  # moving
    drive(20.0, 0.0)  # stopped 20 s behind car 1 ...
    drive(0.5, 0.3)  # ... a 0.5 s creep (below the 1 s gap): the same stand-off ...
    drive(20.0, 0.0, gt="other")  # ... 20 s more, now car 2 stands first on the path
    drive(5.0, 5.0)  # moving: the stand-off ends
    drive(10.0, 0.0)  # a 10 s stop: not a stand-off
    drive(2.0, 5.0)
    drive(STANDOFF_MIN_S, 0.0)  # a last one from t 67.5, still going at the route's end
    (a, b) = led.stand_offs()
    assert a["t_s"] == 10.0 and a["duration_s"] == pytest.approx(40.5) and not a["open_at_end"]
    assert a["causes"] == {"obstacle_true": pytest.approx(40.0)}  # the creep at 0.3 m/s is above the stop speed
    assert (a["blocker_first"]["id"], a["blocker_last"]["id"], a["same_blocker"]) == (1, 2, False)
    assert a["blocker_last"]["along_m"] == pytest.approx(8.0, abs=0.3)
    assert b["open_at_end"] and b["same_blocker"] and b["duration_s"] == pytest.approx(STANDOFF_MIN_S)
    assert stand_off_text(b) == ("30 s at t 68 (obstacle_true 30) behind vehicle 1 at 8.0 m, 0.0 m/s, heading +0 deg "
                                 "(the same from the start)")
