"""LiDAR: ranges to a box and to the ground against geometry, BEV histogram by hand."""

from types import SimpleNamespace

import numpy as np
import pytest

from idvs.sensors.lidar import Lidar, LidarConfig, bev_from_config, bev_histogram
from idvs.sensors.render import MAT, Boxes, Scene, make_boxes
from idvs.sensors.spec import SensorSpec
from idvs.sim.lighting import LightingConfig, LightingState

EXACT = dict(dropoff_general_rate=0.0, dropoff_zero_intensity=0.0, azimuth_bins=360)


def _scene(boxes: Boxes, ego=(0.0, 0.0, 0.0)) -> Scene:
    tex = SimpleNamespace(tex=np.full((4, 4), MAT["asphalt"], np.uint8), x0=-1e4, y0=-1e4, res=5e3)
    p = LightingConfig().presets["noon"]
    return Scene(boxes, np.zeros((0, 8)), tex, LightingState("noon", "noon", p, False, 0.008, np.inf, np.inf),
                 ego, 4.5, 0.0)


def _lidar(**kw) -> Lidar:
    return Lidar(SensorSpec("sensor.lidar.ray_cast", "lidar", 0.0, 0.0, 2.5), LidarConfig(**{**EXACT, **kw}))


def test_ground_points_at_the_channel_angles():
    lid = _lidar()
    pts = lid.sweep(_scene(Boxes.empty()))
    ahead = pts[(np.abs(pts[:, 1]) < 1e-6) & (pts[:, 0] > 0)]  # azimuth 0
    el = np.deg2rad(np.linspace(10.0, -30.0, 64))
    down = -el[el < 0]
    expect = np.sort((2.5 / np.tan(down))[2.5 / np.sin(down) <= 50.0])  # ground x of each channel within range
    x = np.sort(ahead[:, 0])
    np.testing.assert_allclose(ahead[:, 2], 0.0, atol=1e-5)
    assert len(x) == len(expect)
    np.testing.assert_allclose(x, expect, rtol=1e-5)
    assert pts[:, 3].min() >= 0 and pts[:, 3].max() <= 1


def test_range_to_a_box_at_known_distance_in_the_ego_frame():
    lid = _lidar()
    # ego at (100, 50) facing north; a wall 12 m ahead of the sensor
    ego = (100.0, 50.0, np.pi / 2)
    wall = make_boxes(100.0, 50.0 + 12.0 + 0.5, 0.0, 0.0, 20.0, 1.0, 6.0, 0.3)
    pts = lid.sweep(_scene(wall, ego))
    front = pts[(np.abs(pts[:, 1]) < 1e-4) & (pts[:, 2] > 0.05)]
    assert len(front) > 10
    np.testing.assert_allclose(front[:, 0], 12.0, atol=1e-4)  # the face nearest to the sensor
    # every hit ray: range along the ray = 12 / (cos e cos a) for hits on the wall face
    on = (pts[:, 2] > 0.05) & (pts[:, 0] > 11.0)
    np.testing.assert_allclose(pts[on, 0], 12.0, atol=1e-4)


def test_dropout_removes_about_the_general_rate():
    full = _lidar().sweep(_scene(Boxes.empty()))
    some = _lidar(dropoff_general_rate=0.45).sweep(_scene(Boxes.empty()))
    assert len(some) / len(full) == pytest.approx(0.55, abs=0.03)


def test_bev_histogram_by_hand():
    pts = np.array([
        [0.05, 0.05, 0.0, 1.0],  # row floor((28 - 0.05) 8) = 223, col floor((14 - 0.05) 8) = 111, below
        [10.0, -3.0, 1.0, 1.0],  # row 144, col 136, above
        *[[20.01, 5.01, 0.2, 1.0]] * 7,  # row floor(7.99 8) = 63, col floor(8.99 8) = 71, 7 points -> clipped at 5
        [-1.0, 0.0, 0.0, 1.0],  # behind: outside
        [5.0, 20.0, 0.0, 1.0],  # beyond 14 m left: outside
    ])
    h = bev_histogram(pts, 224, 8.0, 5, 0.5)
    assert h.shape == (2, 224, 224) and h.dtype == np.float32
    assert h[0, 223, 111] == pytest.approx(0.2)
    assert h[1, 144, 136] == pytest.approx(0.2)
    assert h[0, 63, 71] == 1.0
    assert h.sum() == pytest.approx(0.2 + 0.2 + 1.0)
    h2 = bev_from_config(pts, LidarConfig(bev_size=96, bev_px_per_m=4.0))
    assert h2.shape == (2, 96, 96) and h2[1, int((24 - 10) * 4), int((12 + 3) * 4)] == pytest.approx(0.2)
