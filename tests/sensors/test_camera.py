"""RGB camera: projection, occlusion, auto-exposure dynamics and dynamic range (analytic cases)."""

from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from idvs.sensors.camera import (
    CameraModel,
    CameraModelConfig,
    Intrinsics,
    RenderConfig,
    camera_pose,
    load_camera_config,
    make_views,
    project,
    render_radiance,
)
from idvs.sensors.render import MAT, Boxes, Scene, make_boxes
from idvs.sensors.spec import SensorSpec
from idvs.sim.lighting import LightingConfig, LightingState

FOV = 100.0


def _scene(boxes: Boxes, preset: str = "noon") -> Scene:
    tex = SimpleNamespace(tex=np.full((4, 4), MAT["asphalt"], np.uint8), x0=-1e4, y0=-1e4, res=5e3)
    p = LightingConfig().presets[preset]
    light = LightingState(preset, preset, p, False, 0.008, np.inf, np.inf)
    return Scene(boxes, np.zeros((0, 8)), tex, light, (0.0, 0.0, 0.0), 4.5, 0.0)


def _pose(spec: SensorSpec, ego=(0.0, 0.0, 0.0)):
    return camera_pose(ego, spec)


def test_point_ahead_lands_on_centre_and_fov_edge_on_border():
    intr = Intrinsics(160, 120, FOV)
    spec = SensorSpec("sensor.camera.rgb", "c", 1.3, 0.0, 2.3, width=160, height=120, fov=FOV)
    o, R = _pose(spec)
    half = np.tan(np.deg2rad(FOV / 2))
    pts = np.array([[11.3, 0.0, 2.3], [11.3, 10.0 * half, 2.3], [11.3, -10.0 * half, 2.3]])
    u, v, d = project(pts, o, R, intr)
    np.testing.assert_allclose(u, [80.0, 0.0, 160.0], atol=1e-9)
    np.testing.assert_allclose(v, 60.0, atol=1e-9)
    np.testing.assert_allclose(d, 10.0)
    # the ego's yaw and the sensor's yaw compose: ego facing north, camera yawed +60 (left)
    spec_l = replace(spec, yaw=60.0)
    o, R = _pose(spec_l, ego=(5.0, 3.0, np.pi / 2))
    np.testing.assert_allclose(o, [5.0, 4.3, 2.3], atol=1e-12)
    a = np.deg2rad(150.0)
    u, v, _ = project(o + 7.0 * np.array([[np.cos(a), np.sin(a), 0.0]]), o, R, intr)
    np.testing.assert_allclose([u[0], v[0]], [80.0, 60.0], atol=1e-9)


def test_ray_through_centre_pixel_is_forward():
    intr = Intrinsics(4, 2, 90.0)
    r = intr.rays().reshape(2, 4, 3)
    # pixel centres (1.5, 0.5) and (2.5, 1.5) straddle the centre symmetrically
    np.testing.assert_allclose(r[0, 1, 1], -r[1, 2, 1])
    np.testing.assert_allclose(np.linalg.norm(r, axis=-1), 1.0)
    assert np.all(r[..., 0] > 0)


def test_vehicle_occludes_building_regardless_of_order():
    cfg = RenderConfig(veiling_glare=0.0)
    spec = SensorSpec("sensor.camera.rgb", "c", 0.0, 0.0, 1.0, width=64, height=48, fov=FOV)
    o, R = _pose(spec)
    intr = Intrinsics(64, 48, FOV)
    building = make_boxes(40.0, 0.0, 0.0, 0.0, 10.0, 60.0, 20.0, (0.8, 0.8, 0.8))
    car = make_boxes(10.0, 0.0, 0.0, 0.0, 4.5, 1.9, 1.5, (0.02, 0.02, 0.02))
    img = render_radiance(_scene(Boxes.cat([building, car])), o, R, intr, cfg)
    img2 = render_radiance(_scene(Boxes.cat([car, building])), o, R, intr, cfg)
    np.testing.assert_array_equal(img, img2)  # z-buffer: drawing order does not matter
    centre, side = img[24, 32], img[20, 16]  # straight ahead: the car; 30 deg left: the building
    assert centre.mean() < 0.1 and side.mean() > 1.0
    # without the car, the centre pixel sees the building
    assert render_radiance(_scene(building), o, R, intr, cfg)[24, 32].mean() > 1.0


def test_auto_exposure_follows_first_order_lag():
    cfg = CameraModelConfig(tau_s=0.4)
    cam = CameraModel(cfg)
    dark, bright = np.full((8, 8, 3), 0.01, np.float32), np.full((8, 8, 3), 1.0, np.float32)
    cam.expose(dark, 0.05)  # first frame meters directly: E0 = key / 0.01
    e0, e_inf = np.log(cfg.key / (0.01 + cfg.meter_eps)), np.log(cfg.key / (1.0 + cfg.meter_eps))
    assert cam.log_exposure == pytest.approx(e0, abs=1e-4)
    for n in range(1, 31):
        cam.expose(bright, 0.05)
        expected = e_inf + (e0 - e_inf) * np.exp(-n * 0.05 / cfg.tau_s)
        assert cam.log_exposure == pytest.approx(expected, abs=1e-4)
    # after one time constant (8 frames) the remaining error is 1/e of the step
    cam.reset()
    cam.expose(dark, 0.05)
    for _ in range(8):
        cam.expose(bright, 0.05)
    assert (cam.log_exposure - e_inf) / (e0 - e_inf) == pytest.approx(np.exp(-1.0), rel=1e-3)


def test_tunnel_exit_saturates_then_recovers_dark_region_at_noise_floor():
    cfg = load_camera_config().model
    assert cfg.dynamic_range_db == pytest.approx(60.0)
    cam = CameraModel(cfg, seed=1)
    h, w = 40, 50
    tunnel = np.full((h, w, 3), 1e-3, np.float32)  # lamp-lit interior
    outside = np.full((h, w, 3), 1.0, np.float32)  # 1000x brighter daylight ...
    outside[:, :5] = 1e-3  # ... with a dark strip (10 % of the frame) still at tunnel level
    for _ in range(40):
        cam.expose(tunnel, 0.05)
    first = cam.expose(outside, 0.05)
    assert np.mean(first[:, 5:] == 255) > 0.99  # blinded right after the exit
    for _ in range(80):  # 4 s = 10 tau
        img = cam.expose(outside, 0.05)
    assert img[:, 5:].max() < 255 and 60 < img[:, 5:].mean() < 230  # bright region recovered
    black = CameraModel(cfg, seed=2)
    black.log_exposure = cam.log_exposure
    floor = black.expose(np.zeros((h, w, 3), np.float32), 0.05)
    assert abs(float(img[:, :5].mean()) - float(floor.mean())) < 3.0  # the dark strip sits at the noise floor


def test_views_have_the_rig_sizes():
    front = np.zeros((96, 128, 3), np.uint8)
    side = np.zeros((72, 96, 3), np.uint8)
    v = make_views(front, side, side, 96, 64, 32, 64)
    assert v["front"].shape == (96, 96, 3) and v["left"].shape == (64, 64, 3) and v["focus"].shape == (64, 64, 3)
    front = np.zeros((600, 800, 3), np.uint8)
    v = make_views(front, np.zeros((300, 400, 3), np.uint8), np.zeros((300, 400, 3), np.uint8), 224, 128, 128, 128)
    assert v["front"].shape == (224, 224, 3) and v["right"].shape == (128, 128, 3) and v["focus"].shape == (128, 128, 3)
