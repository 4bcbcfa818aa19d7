"""LiDAR check of the density map's boxes (idvs.control.lidar_check): against a real sweep of a parked car,
a phantom box on empty road is dropped, the real box is kept, a box beyond range passes, a box turned
across the car's axis is turned back; the L-shape fit by hand (both criteria, and the clipped corner of a long
vehicle where only closeness finds the legs); the free-space trim of a box side that faces the ego; bad input
and bad config."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from idvs.configio import ConfigError
from idvs.control.config import ControllerConfig, LidarCheckConfig, controller_config_from_dict
from idvs.control.controller import HybridController
from idvs.control.lidar_check import (
    check_detections,
    closeness_axes,
    min_area_axes,
    obstacle_points,
    refit_heading,
    trim_free_space,
)
from idvs.control.perception import OBJ_HEADING, Perception, objects_to_density
from idvs.sensors.lidar import Lidar, LidarConfig
from idvs.sensors.render import MAT, Scene, make_boxes
from idvs.sensors.spec import SensorSpec
from idvs.sim.lighting import LightingConfig, LightingState
from idvs.sim.types import EgoState

CAR = (10.0, 3.0)  # parked car centre, ego frame [m]: 10 m ahead, 3 m left, aligned with the road


def lidar_sweep(boxes) -> np.ndarray:
    """A default-rig LiDAR sweep (CARLA dropoff on) of `boxes` (render.Boxes) on an empty asphalt plane at noon,
    the ego at the origin heading +x."""
    tex = SimpleNamespace(tex=np.full((4, 4), MAT["asphalt"], np.uint8), x0=-1e4, y0=-1e4, res=5e3)
    light = LightingState("noon", "noon", LightingConfig().presets["noon"], False, 0.008, np.inf, np.inf)
    scene = Scene(boxes, np.zeros((0, 8)), tex, light, (0.0, 0.0, 0.0), 4.5, 0.0)
    return Lidar(SensorSpec("sensor.lidar.ray_cast", "lidar", 0.0, 0.0, 2.5), LidarConfig(seed=3)).sweep(scene)


@pytest.fixture(scope="module")
def sweep():
    """A sweep of one 4.5 x 1.8 m car parked at CAR."""
    return lidar_sweep(make_boxes(CAR[0], CAR[1], 0.0, 0.0, 4.5, 1.8, 1.5, 0.3))


def _box(x, y, heading=0.0, length=4.5, width=1.8):
    return np.array([x, y, heading, length, width, 0.0, 0.9])


def test_phantom_dropped_real_kept_far_passes(sweep):
    dets = np.stack([_box(*CAR), _box(8.0, -3.0), _box(30.0, 0.0)])  # real, phantom on empty road, beyond 20 m
    kept, rep = check_detections(dets, sweep, LidarCheckConfig(enabled=True))
    assert (rep.checked, rep.dropped) == (2, 1)
    np.testing.assert_allclose(kept[:, :2], [CAR, (30.0, 0.0)])
    assert kept[0, OBJ_HEADING] == pytest.approx(0.0, abs=0.06)  # an aligned box keeps its heading


def test_misoriented_box_turned_back_to_the_car_axis(sweep):
    # the learned map's parked truck at 2.35 rad: the nearer direction along the car's axis is pi
    kept, rep = check_detections(_box(*CAR, heading=2.35)[None], sweep, LidarCheckConfig(enabled=True))
    assert rep.refitted == 1 and len(kept) == 1
    assert abs(math.remainder(kept[0, OBJ_HEADING] - math.pi, 2 * math.pi)) <= math.radians(5.0)
    kept, _ = check_detections(_box(*CAR, heading=0.6)[None], sweep, LidarCheckConfig(enabled=True))
    assert kept[0, OBJ_HEADING] == pytest.approx(0.0, abs=math.radians(5.0))
    # pedestrian-sized boxes are verified, never refitted
    ped, rep = check_detections(_box(*CAR, heading=1.0, length=0.8, width=0.8)[None], sweep,
                                LidarCheckConfig(enabled=True))
    assert rep.refitted == 0 and ped[0, OBJ_HEADING] == 1.0


def test_ground_returns_are_not_evidence(sweep):
    ground = sweep[sweep[:, 2] < 0.1]
    kept, rep = check_detections(_box(*CAR)[None], ground, LidarCheckConfig(enabled=True))
    assert rep.dropped == 1 and len(kept) == 0
    assert len(obstacle_points(sweep, LidarCheckConfig())) > 50


def test_l_shape_fit_by_hand():
    # two visible sides of a 4 x 2 m rectangle turned by 30 deg
    a = math.radians(30.0)
    u, v = np.linspace(-2, 2, 41), np.linspace(-1, 1, 21)
    pts = np.concatenate([np.stack([u, np.full_like(u, -1.0)], 1), np.stack([np.full_like(v, -2.0), v], 1)])
    xy = pts @ np.array([[math.cos(a), math.sin(a)], [-math.sin(a), math.cos(a)]])
    for ang, eu, ev in (min_area_axes(xy, 5.0), closeness_axes(xy, 5.0, 0.01)):
        assert ang == pytest.approx(a) and (eu, ev) == pytest.approx((4.0, 2.0))
    cfg = LidarCheckConfig()
    assert refit_heading(a + 0.4, xy, cfg) == pytest.approx(a)
    assert refit_heading(a + math.pi - 0.3, xy, cfg) == pytest.approx(a + math.pi)


def test_clipped_corner_of_a_long_vehicle_takes_its_legs_not_the_hypotenuse():
    # scenario C's 8 x 2.5 m truck seen from behind-left inside the 3 m refit radius (session 18, town_long
    # route 9): its left side (4.13 m of it) and rear face, an L whose hull is a right triangle. A rectangle
    # along the hypotenuse has the same area as the one along the legs, so the minimum-area fit is decided by
    # how the 5 deg grid meets the two: here the truck stands 1 deg off the ego's axis and its hypotenuse at
    # 29 deg to the side (30 deg on the grid) -> area takes 30 deg (the route's box swung into the lane); the
    # closeness criterion puts every point within a.sin(1 deg) = 7 cm of an edge at 0 deg.
    a = 4.13
    b = a * math.tan(math.radians(29.0))
    side = np.stack([np.linspace(0.0, a, 60), np.zeros(60)], 1)
    rear = np.stack([np.zeros(30), np.linspace(0.0, -b, 30)], 1)
    xy = np.concatenate([side, rear])
    xy -= xy.mean(0)
    e = math.radians(1.0)
    xy = xy @ np.array([[math.cos(e), math.sin(e)], [-math.sin(e), math.cos(e)]])
    ang, eu, ev = min_area_axes(xy, 5.0)
    assert ang == pytest.approx(math.radians(30.0))  # the failure
    ang, eu, ev = closeness_axes(xy, 5.0, 0.01)
    assert ang == 0.0 and (eu, ev) == pytest.approx((a, b), abs=0.08)
    # a box on the truck predicted 10 deg off is turned back to the road, not swung 30 deg into the lane
    assert refit_heading(math.pi - 0.17, xy, LidarCheckConfig(fit="closeness")) == pytest.approx(math.pi)
    assert refit_heading(math.pi - 0.17, xy, LidarCheckConfig(fit="area")) == pytest.approx(math.radians(210.0))


def test_controller_drops_the_phantom_that_would_brake(sweep):
    """The same step with and without the check: a phantom car 6 m ahead in the lane brakes (the waypoints
    ask 4 m/s at 2 m/s), the check (which sees only the ground there) lets the controller drive on."""
    ego = EgoState(x=0.0, y=0.0, yaw=0.0, speed=2.0, steer_angle=0.0, t=0.0)
    wp = np.stack([np.arange(1, 11) * 2.0, np.zeros(10)], 1).astype(np.float32)
    per = Perception(wp, np.array([0, 0, 0, 1], np.float32), 0.0, 0.0, objects_to_density(_box(6.0, 0.0)[None]))
    base = ControllerConfig()
    on = controller_config_from_dict({"lidar_check": {"enabled": True}})
    c_off, d_off = HybridController(base).step(per, ego, (20.0, 0.0), 4, lidar=sweep)
    c_on, d_on = HybridController(on).step(per, ego, (20.0, 0.0), 4, lidar=sweep)
    assert d_off.lidar_check is None and c_off.brake > 0
    assert d_on.lidar_check.dropped == 1 and c_on.brake == 0 and c_on.throttle > 0


def test_bad_input_and_config():
    with pytest.raises(ValueError, match="LiDAR points"):
        check_detections(_box(5.0, 0.0)[None], np.zeros((10, 2)), LidarCheckConfig())
    same, rep = check_detections(_box(5.0, 0.0)[None], None, LidarCheckConfig())
    assert len(same) == 1 and rep.checked == 0
    with pytest.raises(ConfigError):
        controller_config_from_dict({"lidar_check": {"z_min": 3.0, "z_max": 2.0}})
    with pytest.raises(ConfigError):
        controller_config_from_dict({"lidar_check": {"min_points": 0}})
    with pytest.raises(ConfigError):
        controller_config_from_dict({"lidar_check": {"fit": "hull"}})
    with pytest.raises(ConfigError):
        controller_config_from_dict({"lidar_check": {"closeness_d0_m": 0.0}})


def test_a_box_side_facing_the_ego_moves_back_to_the_returns(sweep):
    """The car's right side (towards the ego) is at y = 3.0 - 0.9 = 2.1 m, its rear at x = 7.75 m. A box 0.5 m too
    near the ego's lane moves back until its right side meets the returns; 1.0 m too near, by trim_max_m (0.6)
    only; a box already beyond the returns is never pulled towards the ego; the rear, which the returns touch,
    stays."""
    cfg = LidarCheckConfig(enabled=True, trim_free_space=True)
    kept, _ = check_detections(np.stack([_box(CAR[0], 2.5), _box(CAR[0], 2.0), _box(CAR[0], 3.4)]), sweep, cfg)
    right = kept[:, 1] - 0.9
    assert right[0] == pytest.approx(2.1, abs=0.06)
    assert right[1] == pytest.approx(2.0 - 0.9 + 0.6, abs=1e-9)
    assert kept[2, 1] == 3.4
    np.testing.assert_allclose(kept[:, 0], CAR[0], atol=0.06)
    off, _ = check_detections(_box(CAR[0], 2.5)[None], sweep, LidarCheckConfig(enabled=True))
    assert off[0, 1] == 2.5  # the default: no trim


def test_free_space_trim_by_hand():
    """A wall of returns along y = -1.72 from x = -5 to 3 (a parked truck's inner side right of the ego): the
    box at y = -2.47 (width 2.07: inner side -1.435) moves to -2.755; the ego beside the box (|u| < L/2) leaves
    its length alone; no returns in the box: unchanged."""
    wall = np.stack([np.linspace(-5.0, 3.0, 33), np.full(33, -1.72)], 1)
    box = np.array([0.7, -2.47, 0.0, 5.37, 2.07, 0.0, 0.9])
    np.testing.assert_allclose(trim_free_space(box, wall, 0.3, 0.6)[:2], [0.7, -2.755], atol=1e-9)
    turned = box.copy()
    turned[2] = math.pi  # the same box pointing the other way: the same side faces the ego
    np.testing.assert_allclose(trim_free_space(turned, wall, 0.3, 0.6)[:2], [0.7, -2.755], atol=1e-9)
    np.testing.assert_array_equal(trim_free_space(box, wall + [0.0, -5.0], 0.3, 0.6), box)
