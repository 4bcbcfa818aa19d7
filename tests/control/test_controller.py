"""HybridController behaviour from tiny scenarios: steering sign, braking for obstacles, rules, inputs."""

import math

import numpy as np
import pytest

from idvs.control.config import ControllerConfig
from idvs.control.controller import HybridController, curvature_speed
from idvs.control.perception import Perception, objects_to_density
from idvs.control.planner import Command
from idvs.control.profile import profile_controller
from idvs.control.safety import SafetyRule, planned_path
from idvs.sim.types import Control, EgoState


def _perception(objects=(), wp_spacing=2.0, lateral=0.0, light=(0, 0, 0, 1), junction=0.0, stop_sign=0.0):
    s = np.arange(1, 11) * wp_spacing
    wp = np.stack([s, lateral * s**2 / 20.0], 1).astype(np.float32)  # curving left (+) / right (-)
    density = objects_to_density(np.asarray(objects, float).reshape(-1, 7))
    return Perception(wp, np.asarray(light, np.float32), stop_sign, junction, density)


def _ego(speed, t=0.0):
    return EgoState(x=0.0, y=0.0, yaw=0.0, speed=speed, steer_angle=0.0, t=t)


def _run(perception, speed, steps=1):
    ctrl = HybridController(ControllerConfig())
    for k in range(steps):
        control, dbg = ctrl.step(perception, _ego(speed, 0.05 * k), (20.0, 0.0), Command.LANEFOLLOW)
    return control, dbg


def test_steering_sign_left_target_gives_negative_steer():
    left, _ = _run(_perception(lateral=1.0), speed=3.0)
    right, _ = _run(_perception(lateral=-1.0), speed=3.0)
    straight, _ = _run(_perception(lateral=0.0), speed=3.0)
    assert left.steer < 0.0 < right.steer  # Control.steer +1 = right (CARLA)
    assert straight.steer == pytest.approx(0.0)


def test_free_road_accelerates():
    control, dbg = _run(_perception(wp_spacing=2.0), speed=2.0)  # waypoints ask for 4 m/s
    assert control.throttle > 0.0 and control.brake == 0.0
    assert dbg.rule is SafetyRule.NONE and dbg.desired_speed == pytest.approx(4.0)


def test_stationary_object_on_path_brakes():
    car = [8.0, 0.0, 0.0, 4.5, 2.0, 0.0, 0.9]  # rear at 5.75 m, ego front at 2.5 m
    control, dbg = _run(_perception([car], wp_spacing=2.5), speed=5.0, steps=3)
    assert control.brake == 1.0 and control.throttle == 0.0
    assert dbg.rule is SafetyRule.EMERGENCY_BRAKE and dbg.v_safe == 0.0
    assert len(dbg.tracks) == 1 and dbg.d[0] < 3.0


def test_object_off_path_does_not_brake():
    car = [8.0, 6.0, 0.0, 4.5, 2.0, 0.0, 0.9]  # parked 6 m to the left
    control, dbg = _run(_perception([car], wp_spacing=2.0), speed=3.0, steps=3)
    assert control.brake == 0.0 and control.throttle > 0.0
    assert dbg.rule is SafetyRule.NONE and len(dbg.tracks) == 1


def test_object_further_ahead_slows_without_emergency():
    car = [18.0, 0.0, 0.0, 4.5, 2.0, 0.0, 0.9]
    control, dbg = _run(_perception([car], wp_spacing=3.0), speed=5.0)
    assert dbg.rule is SafetyRule.COLLISION_SLOWDOWN and dbg.v_safe < 5.0
    assert control.throttle == 0.0


def test_red_light_at_junction_brakes_and_safety_overrides_pid():
    control, dbg = _run(_perception(light=(0.9, 0.0, 0.05, 0.05), junction=0.9), speed=3.0)
    assert control.brake == 1.0 and control.throttle == 0.0 and dbg.rule is SafetyRule.RED_LIGHT
    control, dbg = _run(_perception(light=(0.9, 0.0, 0.05, 0.05), junction=0.1), speed=3.0)
    assert control.brake == 0.0 and dbg.rule is SafetyRule.NONE


def test_debug_contents():
    control, dbg = _run(_perception([[8.0, 6.0, 0.0, 4.5, 2.0, 0.0, 0.9]]), speed=3.0)
    assert isinstance(control, Control)
    assert dbg.grid_shape == (6, 160, 160) and dbg.occupancy.any()
    assert dbg.d.shape == dbg.dist.shape == (6,) and dbg.horizons == (0.0, 0.5, 0.75, 1.0, 1.5, 2.0)
    np.testing.assert_allclose(dbg.aim_ego, [3.0, 0.0])
    assert dbg.command is Command.LANEFOLLOW


def test_deterministic_and_reset():
    ctrl = HybridController(ControllerConfig())
    p = _perception([[12.0, 1.0, 0.3, 4.5, 2.0, 2.0, 0.8]], lateral=0.5)
    first = [ctrl.step(p, _ego(3.0, 0.05 * k), (20.0, 0.0), 4)[0] for k in range(5)]
    ctrl.reset()
    again = [ctrl.step(p, _ego(3.0, 0.05 * k), (20.0, 0.0), 4)[0] for k in range(5)]
    assert first == again


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(perception="not a perception"), "Perception"),
        (dict(ego=(0.0, 0.0)), "EgoState"),
        (dict(ego=EgoState(0.0, 0.0, 0.0, -1.0, 0.0, 0.0)), "speed"),
        (dict(ego=EgoState(0.0, math.nan, 0.0, 1.0, 0.0, 0.0)), "finite"),
        (dict(target=(1.0, 2.0, 3.0)), "route_target"),
        (dict(target=(1.0, math.inf)), "route_target"),
        (dict(command=9), "Command"),
    ],
)
def test_bad_inputs_raise(kwargs, match):
    args = dict(perception=_perception(), ego=_ego(1.0), target=(10.0, 0.0), command=Command.LANEFOLLOW)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        HybridController(ControllerConfig()).step(
            args["perception"], args["ego"], args["target"], args["command"]
        )


def test_curvature_speed_on_a_circle():
    r = 10.0
    ang = np.arange(1, 11) * 0.2  # 2 m apart on a circle of radius 10 m turning left
    wp = np.stack([r * np.sin(ang), r * (1 - np.cos(ang))], 1)
    path = planned_path(wp, 30.0, 0.25)
    # kappa = 1 / r (the polyline's chords shorten the arc by < 1 %): v = sqrt(2.5 * 10)
    assert curvature_speed(path, path.waypoint_length, 2.0, 2.5) == pytest.approx(5.0, rel=0.02)
    straight = planned_path(np.stack([np.arange(1.0, 11.0), np.zeros(10)], 1), 30.0, 0.25)
    assert curvature_speed(straight, 10.0, 2.0, 2.5) == math.inf


def test_curve_limits_speed():
    _, dbg = _run(_perception(wp_spacing=3.0, lateral=3.0), speed=5.0)
    assert dbg.v_curve < 6.0 and dbg.desired_speed <= dbg.v_curve


def test_profile_smoke():
    out = profile_controller(n_steps=20, seed=0, warmup=2)
    assert out["n_steps"] == 20 and 0 < out["p50_ms"] <= out["p95_ms"]


def test_forced_crossover_drives_on_even_if_waypoints_stall():
    ctrl = HybridController(ControllerConfig())
    red = _perception(wp_spacing=0.0, light=(0.9, 0.0, 0.05, 0.05), junction=0.9)
    for k in range(1000):
        control, dbg = ctrl.step(red, _ego(0.0, 0.05 * k), (20.0, 0.0), Command.STRAIGHT)
        assert control.brake == 1.0 and dbg.rule is SafetyRule.RED_LIGHT
    control, dbg = ctrl.step(red, _ego(0.0, 50.0), (20.0, 0.0), Command.STRAIGHT)
    assert dbg.rule is SafetyRule.FORCED_CROSSOVER
    assert dbg.desired_speed == pytest.approx(2.0) and control.throttle > 0.0 and control.brake == 0.0


def _drive(lead_x0, lead_v, steps, ego_v0=5.0):
    """Ego on a straight road behind one car; point-mass longitudinal dynamics. Returns gaps, ego speeds."""
    ctrl = HybridController(ControllerConfig())
    x, v, lead, dt = 0.0, ego_v0, lead_x0, 0.05
    gaps, speeds = [], []
    for k in range(steps):
        car = [lead - x, 0.0, 0.0, 4.5, 2.0, lead_v, 0.95]
        control, _ = ctrl.step(_perception([car], wp_spacing=2.5), _ego(v, k * dt), (20.0, 0.0), 4)
        v = max(0.0, v + (4.0 * control.throttle / 0.75 - 8.0 * control.brake) * dt)
        x += v * dt
        lead += lead_v * dt
        gaps.append(lead - 2.25 - (x + 2.5))  # bumper to bumper [m]
        speeds.append(v)
    return np.array(gaps), np.array(speeds)


def test_stop_before_obstacle():
    gaps, speeds = _drive(lead_x0=25.0, lead_v=0.0, steps=300)
    assert gaps.min() > 1.0 and speeds[-1] == 0.0 and gaps[-1] < 8.0


def test_follow_slower_lead_without_stopping():
    gaps, speeds = _drive(lead_x0=18.0, lead_v=3.0, steps=400)
    assert gaps.min() > 1.0 and speeds[200:].min() > 1.0
    assert abs(speeds[-100:].mean() - 3.0) < 0.75  # settles near the lead's speed
