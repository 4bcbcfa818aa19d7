"""RGB camera: projection, occlusion, auto-exposure dynamics, sensor noise, motion blur, flare (analytic cases)."""

from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from idvs.configio import ConfigError
from idvs.sensors.camera import (
    CameraModel,
    CameraModelConfig,
    Intrinsics,
    RenderConfig,
    camera_pose,
    load_camera_config,
    project,
    render,
    render_radiance,
)
from idvs.sensors.optics import FlareConfig, FlarePSF, glare_kernel, motion_blur
from idvs.sensors.render import MAT, Boxes, Scene, make_boxes
from idvs.sensors.spec import SensorSpec
from idvs.sensors.views import make_views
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
    cfg = RenderConfig()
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
    cam.expose(dark, 0.05)  # first frame meters directly: X0 = key N_fw / (K 0.01)
    c = np.log(cfg.key * cfg.full_well_e / cfg.sensitivity_e)
    e0, e_inf = c - np.log(0.01 + cfg.meter_eps), c - np.log(1.0 + cfg.meter_eps)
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


@pytest.mark.parametrize("preset", ["realistic", "ideal"])
def test_tunnel_exit_saturates_then_recovers_dark_region_at_noise_floor(preset):
    cfg = load_camera_config(preset).model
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


# ------------------------------------------------------------------------- exposure time, gain, noise
def test_exposure_is_time_first_then_gain_within_limits():
    cfg = CameraModelConfig()
    cam = CameraModel(cfg)
    k0 = cfg.key * cfg.full_well_e / cfg.sensitivity_e  # X* = k0 / (Y + eps) for a uniform scene of luminance Y
    for x, t, g in ((k0, k0, 1.0),  # day: short time, unity gain
                    (0.02, 0.02, 1.0),  # dimmer: longer time, still unity gain
                    (0.2, 0.05, 4.0),  # time at the frame period, then gain
                    (5.0, 0.05, 16.0),  # beyond the gain limit: X = t_max g_max, the image gets dark
                    (1e-9, 1e-5, 1.0)):  # brighter than t_min can handle: saturates
        cam.reset()
        cam.update_exposure(np.full((4, 4, 3), k0 / x - cfg.meter_eps, np.float32), 0.05)
        assert (cam.exposure_time, cam.gain) == (pytest.approx(t, rel=1e-4), pytest.approx(g, rel=1e-4))


def test_noise_variance_at_known_signal_and_gain_equals_the_formula():
    """gamma 1, so the 8-bit output I = 255 g S / N_fw: var(I) = (255 g / N_fw)^2 (S + sigma_r^2) + 1/12."""
    cfg = CameraModelConfig(gamma=1.0, adc_bits=16)
    n_fw, sig_r = cfg.full_well_e, cfg.read_noise_e
    cam = CameraModel(cfg, seed=3)
    for s_e, g in ((2000.0, 4.0), (500.0, 16.0), (8000.0, 1.0)):
        t = 0.05 if g > 1 else s_e / (cfg.sensitivity_e * 1.0)  # radiance 1 / K per (e- / s) below
        cam.log_exposure = float(np.log(t * g))
        rad = np.full((400, 250, 3), s_e / (cfg.sensitivity_e * cam.exposure_time), np.float32)
        img = cam.sense(rad).astype(np.float64)
        mean = 255.0 * g * s_e / n_fw
        var = (255.0 * g / n_fw) ** 2 * (s_e + sig_r**2) + 1.0 / 12.0
        assert img.mean() == pytest.approx(mean, rel=2e-3)
        assert img.var() == pytest.approx(var, rel=0.03)  # 300 000 samples: sampling error ~0.3 %


def test_night_gain_makes_dark_objects_sink_below_the_noise():
    """At the gain limit a 1 e- signal is buried in 10 e- read noise (CNR ~ 0.1), a 200 e- one is not."""
    cfg = CameraModelConfig(gamma=1.0)
    cam = CameraModel(cfg, seed=4)
    cam.log_exposure = float(np.log(cfg.t_max_s * cfg.gain_max))
    k_t = cfg.sensitivity_e * cfg.t_max_s
    for s_e, visible in ((1.0, False), (200.0, True)):
        img = np.zeros((60, 120, 3), np.float32)
        img[:, 60:] = s_e / k_t  # object on the right, black background on the left
        out = cam.sense(img)[..., 1].astype(float)
        cnr = (out[:, 60:].mean() - out[:, :60].mean()) / np.sqrt((out[:, 60:].var() + out[:, :60].var()) / 2)
        assert bool(cnr > 3) is visible


def test_exposure_limits_are_checked():
    with pytest.raises(ValueError, match="frame period"):
        CameraModelConfig(t_max_s=0.1)
    with pytest.raises(ValueError, match="gain_max"):
        CameraModelConfig(gain_max=0.5)
    with pytest.raises(ConfigError, match="unknown preset 'foggy'"):
        load_camera_config("foggy")
    with pytest.raises(ValueError, match="sense"):
        CameraModel(CameraModelConfig()).sense(np.zeros((2, 2, 3), np.float32))


# ------------------------------------------------------------------------------------ motion blur
def _edge_width(t_exp: float, speed: float = 30.0) -> float:
    """Rendered width [px] of the ramp at a dark box's trailing edge, the box moving left at `speed`."""
    w, h = 160, 40
    spec = SensorSpec("sensor.camera.rgb", "c", 0.0, 0.0, 1.0, width=w, height=h, fov=FOV)
    o, R = _pose(spec)
    intr = Intrinsics(w, h, FOV)
    wall = make_boxes(30.0, 0.0, 0.0, 0.0, 1.0, 80.0, 20.0, (0.8, 0.8, 0.8))
    car = make_boxes(10.0, 0.0, 0.0, 0.0, 2.0, 4.0, 3.0, (0.02, 0.02, 0.02))
    car.vel[:] = (0.0, speed, 0.0)  # +y = left in the camera
    r = render(_scene(Boxes.cat([wall, car])), o, R, intr, RenderConfig())
    out = np.empty_like(r.radiance)
    motion_blur(r.radiance, r.dirs, r.depth, r.box_id, r.box_vel, o, o, R, intr.f, intr.cx, intr.cy, t_exp, 64, out)
    row = out[h // 2, :, 1]
    lo, hi = row.min(), row.max()
    return float(np.sum((row > lo + 0.02 * (hi - lo)) & (row < hi - 0.02 * (hi - lo))))


def test_moving_edge_blur_width_is_proportional_to_exposure_time():
    """Image speed f v / d = 67.1 px x 30 m/s / 9 m = 224 px/s (the car's face is at 9 m): its trailing edge
    smears over 224 t_exp px (the gather blurs inside the moving silhouette only: one edge, see optics)."""
    assert _edge_width(0.0) == 0
    widths = [_edge_width(t) for t in (0.01, 0.02, 0.04)]
    f = 80 / np.tan(np.deg2rad(FOV / 2))
    expect = [f * 30.0 / 9.0 * t for t in (0.01, 0.02, 0.04)]
    np.testing.assert_allclose(widths, expect, rtol=0.25, atol=1.5)
    assert widths[2] / widths[1] == pytest.approx(2.0, rel=0.2)


# ----------------------------------------------------------------------------------------- flare
def test_glare_kernel_is_normalised_and_falls_as_inverse_square():
    k = glare_kernel((101, 101), 50.0, 100.0)
    assert k.sum() == pytest.approx(1.0, abs=1e-12)
    c = 100
    # k(r) / k(2 r) = (4 r^2 + 1) / (r^2 + 1) -> 4 for r >> theta_0 (one pixel)
    assert k[c, c + 20] / k[c, c + 40] == pytest.approx((4 * 400 + 1) / (400 + 1), rel=1e-9)
    np.testing.assert_allclose(k, k[::-1, ::-1])  # symmetric


@pytest.mark.parametrize("size, tol", [(64, 1e-5), (240, 0.02)])  # 240 px is resampled onto a 96 px grid
def test_flare_psf_conserves_energy_and_lifts_the_neighbourhood_of_a_bright_source(size, tol):
    h = w = size
    cfg = FlareConfig(fraction=0.02, theta_max_deg=20.0, grid_px=96)
    f = w / 2 / np.tan(np.deg2rad(FOV / 2))
    psf = FlarePSF(h, w, f, cfg)
    img = np.full((h, w, 3), 1e-3, np.float32)
    img[h // 2 - 1:h // 2 + 1, w // 2 - 1:w // 2 + 1] = 1e4  # a lamp 10^7 x the background
    before = img.sum(dtype=np.float64)
    out = psf.apply(img.copy())
    assert out.sum(dtype=np.float64) == pytest.approx(before, rel=tol)  # the support (20 deg) fits the image
    near = out[h // 2, w // 2 + w // 16, 1]  # ~6 deg from the lamp
    assert near > 100 * 1e-3  # its surroundings are washed out ...
    bg = psf.apply(np.full((h, w, 3), 1e-3, np.float32))
    assert out[2, 2, 1] == pytest.approx(bg[2, 2, 1], rel=1e-3)  # ... the far corner (> 20 deg) is not


@pytest.mark.parametrize("h, w", [(72, 96), (96, 128), (31, 50)])
def test_flare_psf_is_the_linear_same_convolution(h, w):
    """The FFT's period is only 2 h - 1 per axis (FlarePSF): still the linear 'same' convolution with the
    kernel -- scipy's direct-free reference -- with no wrapped-around light from the far edge."""
    from scipy.signal import fftconvolve

    cfg = FlareConfig(fraction=0.02, theta_max_deg=100.0, grid_px=max(h, w))
    f = w / 2 / np.tan(np.deg2rad(FOV / 2))
    psf = FlarePSF(h, w, f, cfg)
    rng = np.random.default_rng(3)
    img = (rng.random((h, w, 3)) ** 8 * 100).astype(np.float32)
    img[0, 0] = 1e5  # a source in a corner: a circular convolution would throw its halo onto the other corners
    k = glare_kernel((h, w), f, cfg.theta_max_deg)
    ref = np.stack([fftconvolve(img[..., c].astype(np.float64), k, mode="same") for c in range(3)], -1)
    want = (1 - cfg.fraction) * img + cfg.fraction * np.maximum(ref, 0.0)
    np.testing.assert_allclose(psf.apply(img.copy()), want, rtol=1e-4, atol=1e-3)


def _lamp_view(face_only: bool, camera_xy: tuple[float, float], yaw_deg: float) -> np.ndarray:
    """Linear radiance (32 x 32 px, 2 deg: 1 cm per px at 15 m) of one green signal head at (20, 0, 4) facing +x
    (ARM 0: traffic arriving from +x), seen by a camera at `camera_xy` at the green lamp's height, looking
    `yaw_deg`."""
    from idvs.sensors.render import signal_boxes
    from idvs.sim.signals import GREEN
    from idvs.sim.types import LightCol

    row = np.zeros((1, len(LightCol)))
    row[0, LightCol.STATE], row[0, LightCol.ARM] = GREEN, 0
    row[0, LightCol.HEAD_X], row[0, LightCol.HEAD_Y], row[0, LightCol.HEAD_Z] = 20.0, 0.0, 4.0
    boxes = signal_boxes(row, np.zeros((0, 9)), lamp=6.0, face_only=face_only)
    spec = SensorSpec("sensor.camera.rgb", "c", 0.0, 0.0, 4.0 - 0.33, width=32, height=32, fov=2.0)
    o, R = camera_pose((camera_xy[0], camera_xy[1], np.deg2rad(yaw_deg)), spec)
    return render_radiance(_scene(boxes, "night"), o, R, Intrinsics(32, 32, 2.0), RenderConfig())


def test_a_face_only_signal_lamp_shines_towards_its_traffic_and_not_sideways():
    """RenderConfig.lamp_face_only: seen from the traffic it faces (15 m out on +x, looking back) the lit green
    lamp emits as before; seen edge-on from the cross street (15 m out on +y, looking along -y) it is dark --
    where the old boxes (every face emits) show a green sliver, the cross street's lamp that session 23's lamp
    check read as the ego's."""
    front_old, front_new = (_lamp_view(f, (35.0, 0.0), 180.0) for f in (False, True))
    side_old, side_new = (_lamp_view(f, (20.19, 15.0), -90.0) for f in (False, True))
    green = lambda img: float((img[..., 1] - img[..., 0]).max())  # noqa: E731
    assert green(front_new) > 1.0 and green(front_new) == pytest.approx(green(front_old), rel=0.05)
    assert green(side_old) > 1.0 and green(side_new) < 0.05 * green(side_old)
