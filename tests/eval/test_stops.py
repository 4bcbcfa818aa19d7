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
from idvs.eval.stops import StopLedger, ground_truth_tracks, stop_cause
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
    world = SimpleNamespace(ego=SimpleNamespace(speed=0.0), ground_truth=lambda: _gt())
    led = StopLedger(0.1)
    for _ in range(20):
        led.update(agent, world)
    world.ego.speed = 3.0
    led.update(agent, world)  # moving: not booked
    led.update(SimpleNamespace(), SimpleNamespace(ego=SimpleNamespace(speed=0.0)))  # no controller: nothing
    assert led.summary() == {"obstacle_false": pytest.approx(1.0)}
