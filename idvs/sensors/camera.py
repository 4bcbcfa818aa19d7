"""RGB camera: pinhole projection of the HDR scene, then a camera model (auto-exposure, clipping, gamma, 8 bit).

Projection (camera frame x forward, y left, z up; pixel centres at u = j + 0.5, v = i + 0.5)::

    f = (W / 2) / tan(fov / 2)          horizontal fov, square pixels
    X_c = R^T (X_w - o)                 R columns = camera forward, left, up in the world
    u = W / 2 - f y_c / x_c,   v = H / 2 - f z_c / x_c

so a point straight ahead lands on the image centre and one at azimuth fov / 2 on the left border (u = 0).
The camera pose is the ego pose composed with the sensor's pose: yaw_w = ego yaw + spec.yaw, pitch + = up.

Radiance (linear, relative: noon diffuse sky = 1; ``render.shade``)::

    outdoors: L = rho (E_sky (1 + n_z) / 2 + E_sun max(0, n.s) + E_street + E_head) + L_emit
              E_head = I_h cone(angle) max(0, -n.l) / (d^2 + d0^2)    (ego low beams, l = unit from the lamp)
    tunnel:   L = rho (E_tunnel lamps(a) + exp(-d_mouth / ramp) E_outdoor) + L_emit
    sky:      L = E_sky (c_hor + (c_zen - c_hor) sqrt(d_z)) + E_sun (g_halo exp(-angle / w_halo) + disk)
    veiling glare (lens flare): L <- L + g_veil mean(L)

Camera model (``CameraModel``), per frame, dt = time since the previous frame::

    Y      = 0.2126 R + 0.7152 G + 0.0722 B                          luminance
    E*     = clip(key / exp(mean log(Y + eps_m)), E_min, E_max)       log-average metering
    log E  <- log E + (1 - exp(-dt / tau)) (log E* - log E)           auto-exposure lag, time constant tau
    s      = E L ;  s <- s + sqrt(s / N_fw + sigma_r^2) N(0, 1)       shot + read noise (full scale = 1)
    I      = round(255 clip(s, 0, 1) ^ (1 / gamma))                   DR = 20 log10(1 / sigma_r) dB

The DVS input is ``log(k_dvs Y + eps)`` of the radiance *before* exposure and clipping (``log_luminance``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
from numba import njit

from idvs.configio import CONFIG_DIR, load
from idvs.sensors.dvs import LOG_EPS, log_radiance
from idvs.sensors.render import (
    PALETTE,
    Boxes,
    Scene,
    cast_boxes,
    ground_t,
    near_bound,
    rotate_rays,
    shade,
)
from idvs.sensors.spec import SensorSpec

LUMA = np.array([0.2126, 0.7152, 0.0722], np.float32)  # Rec. 709 luminance weights


@dataclass(frozen=True)
class RenderConfig:
    """Scene lighting constants the world's LightingPreset does not give (comments in camera.yaml)."""

    max_ground_m: float = 400.0
    scene_radius_m: float = 150.0
    street_light_irradiance: float = 0.02
    street_light_spacing_m: float = 25.0
    street_light_sigma_m: float = 6.0
    headlight_irradiance: float = 40.0
    headlight_d0_m: float = 5.0
    headlight_half_angle_deg: float = 30.0
    lamp_radiance: float = 6.0
    tunnel_lamp_radiance: float = 0.4
    tunnel_mouth_ramp_m: float = 4.0
    tunnel_lamp_spacing_m: float = 12.0
    window_radiance_night: float = 0.02
    sun_halo_gain: float = 0.5
    sun_halo_width_deg: float = 6.0
    sun_disk_radiance: float = 2000.0
    sun_disk_radius_deg: float = 1.0
    veiling_glare: float = 0.02
    sky_zenith_rgb: tuple[float, float, float] = (0.45, 0.6, 1.0)
    sky_horizon_rgb: tuple[float, float, float] = (0.9, 0.92, 1.0)


@dataclass(frozen=True)
class CameraModelConfig:
    key: float = 0.18
    meter_eps: float = 1e-6
    tau_s: float = 0.8
    exposure_min: float = 0.02
    exposure_max: float = 2000.0
    read_noise: float = 1e-3
    full_well_e: float = 10000.0
    gamma: float = 2.2
    motion_blur: float = 0.0
    dvs_radiance_scale: float = 1000.0
    seed: int = 0

    def __post_init__(self) -> None:
        assert self.tau_s >= 0 and 0 < self.read_noise < 1 and 0 <= self.motion_blur < 1
        assert 0 < self.exposure_min <= self.exposure_max

    @property
    def dynamic_range_db(self) -> float:
        return float(20 * np.log10(1.0 / self.read_noise))


@dataclass(frozen=True)
class CameraConfig:
    render: RenderConfig = field(default_factory=RenderConfig)
    model: CameraModelConfig = field(default_factory=CameraModelConfig)


def load_camera_config(path: str | Path | None = None) -> CameraConfig:
    return load(CameraConfig, path or CONFIG_DIR / "sensors" / "camera.yaml")


# ------------------------------------------------------------------------------------- projection
@dataclass(frozen=True)
class Intrinsics:
    width: int
    height: int
    fov_deg: float  # horizontal

    @property
    def f(self) -> float:
        return self.width / 2 / np.tan(np.deg2rad(self.fov_deg) / 2)

    @property
    def cx(self) -> float:
        return self.width / 2

    @property
    def cy(self) -> float:
        return self.height / 2

    def rays(self) -> np.ndarray:
        """(H W, 3) unit ray directions in the camera frame, row-major over pixel centres."""
        j, i = np.meshgrid(np.arange(self.width) + 0.5, np.arange(self.height) + 0.5)
        d = np.stack([np.ones_like(j), -(j - self.cx) / self.f, -(i - self.cy) / self.f], -1).reshape(-1, 3)
        return d / np.linalg.norm(d, axis=1, keepdims=True)


def camera_pose(ego_pose: tuple[float, float, float], spec: SensorSpec) -> tuple[np.ndarray, np.ndarray]:
    """World origin (3,) and rotation R (3, 3) (columns = forward, left, up) of a sensor on the ego."""
    x, y, yaw = ego_pose
    c, s = np.cos(yaw), np.sin(yaw)
    o = np.array([x + c * spec.x - s * spec.y, y + s * spec.x + c * spec.y, spec.z])
    a, p, r = yaw + np.deg2rad(spec.yaw), np.deg2rad(spec.pitch), np.deg2rad(spec.roll)
    Rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    Ry = np.array([[np.cos(p), 0, -np.sin(p)], [0, 1, 0], [np.sin(p), 0, np.cos(p)]])  # pitch + = nose up
    Rx = np.array([[1, 0, 0], [0, np.cos(r), -np.sin(r)], [0, np.sin(r), np.cos(r)]])
    return o, Rz @ Ry @ Rx


def project(points: np.ndarray, origin: np.ndarray, R: np.ndarray, intr: Intrinsics) -> tuple[np.ndarray, ...]:
    """World points (N, 3) -> pixel u, v (N,) [px, continuous] and depth x_c (N,) [m] (<= 0: behind)."""
    pc = (np.asarray(points, float).reshape(-1, 3) - origin) @ R
    with np.errstate(divide="ignore", invalid="ignore"):
        u = intr.cx - intr.f * pc[:, 1] / pc[:, 0]
        v = intr.cy - intr.f * pc[:, 2] / pc[:, 0]
    return u, v, pc[:, 0]


# ---------------------------------------------------------------------------------------- render
def cull_rect(boxes: Boxes, origin: np.ndarray, R: np.ndarray, f: float, cx: float, cy: float, h: int, w: int,
              near: float = 0.05) -> tuple[np.ndarray, ...]:
    """Pinhole bounding rectangles (r0, r1, c0, c1) of every box; empty for boxes outside the frustum.

    Camera coordinates X_c = R^T (X - o) (x forward, y left, z up); u = cx - f y_c / x_c, v = cy - f z_c / x_c.
    A box crossing the near plane gets the whole image (conservative).
    """
    n = len(boxes)
    if n == 0:
        z = np.zeros(0, np.int64)
        return z, z, z, z
    pc = np.einsum("bki,ij->bkj", boxes.corners() - origin, R)  # (B, 8, 3) camera frame
    xc = pc[..., 0]
    behind = (xc < near).all(1)
    straddle = (xc < near).any(1) & ~behind
    xs = np.maximum(xc, near)
    u = cx - f * pc[..., 1] / xs
    v = cy - f * pc[..., 2] / xs
    c0 = np.clip(np.floor(u.min(1)), 0, w).astype(np.int64)
    c1 = np.clip(np.ceil(u.max(1)) + 1, 0, w).astype(np.int64)
    r0 = np.clip(np.floor(v.min(1)), 0, h).astype(np.int64)
    r1 = np.clip(np.ceil(v.max(1)) + 1, 0, h).astype(np.int64)
    c0[straddle], r0[straddle], c1[straddle], r1[straddle] = 0, 0, w, h
    c1[behind] = c0[behind]
    return r0, r1, c0, c1


@njit(cache=True, nogil=True)
def add_veil(out, gain):  # pragma: no cover
    """Veiling glare: out (N, 3) += gain * mean over pixels of out (per channel)."""
    m0 = m1 = m2 = 0.0
    for i in range(out.shape[0]):
        m0 += out[i, 0]
        m1 += out[i, 1]
        m2 += out[i, 2]
    n = max(out.shape[0], 1)
    m0, m1, m2 = gain * m0 / n, gain * m1 / n, gain * m2 / n
    for i in range(out.shape[0]):
        out[i, 0] += m0
        out[i, 1] += m1
        out[i, 2] += m2


def light_params(scene: Scene, cfg: RenderConfig) -> np.ndarray:
    """Pack the lighting of `scene` for `render.shade` (index layout documented there by name)."""
    lt = scene.lighting
    P = lt.params
    el, az = np.deg2rad(P.sun_elevation_deg), np.deg2rad(P.sun_azimuth_deg)
    s = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    sun = P.sun if el > 0 else 0.0
    x, y, yaw = scene.ego_pose
    fwd = np.array([np.cos(yaw), np.sin(yaw), -0.05])
    fwd /= np.linalg.norm(fwd)
    head_pos = np.array([x + np.cos(yaw) * scene.ego_length / 2, y + np.sin(yaw) * scene.ego_length / 2, 0.7])
    head = cfg.headlight_irradiance if (P.headlights or lt.in_tunnel) else 0.0
    night = P.street_lights
    lp = np.zeros(32)
    lp[0:3], lp[3], lp[4] = s, sun, P.sky
    lp[5:8] = (cfg.street_light_irradiance if night else 0.0, cfg.street_light_spacing_m, cfg.street_light_sigma_m)
    lp[8:11] = (lt.tunnel_interior, cfg.tunnel_lamp_spacing_m, cfg.tunnel_mouth_ramp_m)
    lp[11:14], lp[14:17], lp[17], lp[18] = head_pos, fwd, head, np.cos(np.deg2rad(cfg.headlight_half_angle_deg))
    lp[19:23] = (cfg.sun_halo_gain, np.deg2rad(cfg.sun_halo_width_deg), cfg.sun_disk_radiance,
                 np.cos(np.deg2rad(cfg.sun_disk_radius_deg)))
    lp[23:26], lp[26:29] = cfg.sky_zenith_rgb, cfg.sky_horizon_rgb
    lp[29], lp[30], lp[31] = (cfg.window_radiance_night if night else 0.0), sun, cfg.headlight_d0_m
    return lp


def render_radiance(scene: Scene, origin: np.ndarray, R: np.ndarray, intr: Intrinsics, cfg: RenderConfig,
                    rays_cam: np.ndarray | None = None) -> np.ndarray:
    """(H, W, 3) float32 linear HDR radiance seen from (origin, R)."""
    h, w = intr.height, intr.width
    d_cam = intr.rays() if rays_cam is None else rays_cam
    dirs = rotate_rays(d_cam, R)  # (HW, 3) world
    t_buf = ground_t(origin, dirs, cfg.max_ground_m)  # (HW,) ground hits, inf above the horizon
    id_buf = np.full(h * w, -1, np.int32)
    face_buf = np.zeros(h * w, np.int32)
    b = scene.boxes
    r0, r1, c0, c1 = cull_rect(b, origin, R, intr.f, intr.cx, intr.cy, h, w)
    keep = np.flatnonzero((r1 > r0) & (c1 > c0))
    t_min = near_bound(b.select(keep), origin)
    order = np.argsort(t_min)  # near to far: occluded boxes then skip most of their rectangle
    keep, t_min = keep[order], t_min[order]
    bk = b.select(keep)
    cast_boxes(origin, dirs, w, r0[keep], r1[keep], c0[keep], c1[keep], bk.centre, bk.rot, bk.half, t_buf, id_buf,
               face_buf, t_min)
    out = np.empty((h * w, 3), np.float32)
    tex = scene.texture
    shade(origin, dirs, t_buf, id_buf, face_buf, bk.centre, bk.rot, bk.albedo, bk.emit, bk.kind, tex.tex,
          np.array([tex.x0, tex.y0, tex.res]), PALETTE, scene.tunnels, light_params(scene, cfg), out)
    add_veil(out, cfg.veiling_glare)  # veiling glare: a fraction of the total flux spread evenly
    return out.reshape(h, w, 3)


def log_luminance(radiance: np.ndarray, scale: float, eps: float = LOG_EPS) -> np.ndarray:
    """(H, W) float64 ``log(scale Y + eps)``: the DVS input, from radiance before exposure / clipping."""
    return log_radiance(luminance(radiance) * scale, eps)


def luminance(radiance: np.ndarray) -> np.ndarray:
    """(..., 3) -> (...) Rec. 709 luminance Y (explicit sum: no BLAS call)."""
    return LUMA[0] * radiance[..., 0] + LUMA[1] * radiance[..., 1] + LUMA[2] * radiance[..., 2]


# ---------------------------------------------------------------------------------- camera model
class CameraModel:
    """Stateful exposure + sensor model. ``reset()`` forgets the exposure (next frame meters afresh)."""

    def __init__(self, cfg: CameraModelConfig, seed: int = 0) -> None:
        self.cfg = cfg
        self.rng = np.random.default_rng(seed)
        self.log_exposure: float | None = None
        self._prev: np.ndarray | None = None
        self._pool: np.ndarray | None = None
        # 8-bit output of the normalised signal s: I = round(255 s^(1 / gamma)), 2^16 + 1 entries
        self._lut = np.rint(255.0 * np.linspace(0.0, 1.0, 65537) ** (1.0 / cfg.gamma)).astype(np.uint8)

    def reset(self) -> None:
        self.log_exposure, self._prev = None, None

    def target_log_exposure(self, radiance: np.ndarray) -> float:
        c = self.cfg
        y = luminance(radiance)
        log_avg = float(np.mean(np.log(y + c.meter_eps)))
        return float(np.clip(np.log(c.key) - log_avg, np.log(c.exposure_min), np.log(c.exposure_max)))

    def update_exposure(self, radiance: np.ndarray, dt: float) -> float:
        """First-order lag of log exposure towards the metered target; returns the new exposure E."""
        target = self.target_log_exposure(radiance)
        if self.log_exposure is None:
            self.log_exposure = target
        else:
            k = 1.0 - np.exp(-dt / self.cfg.tau_s) if self.cfg.tau_s > 0 else 1.0
            self.log_exposure += k * (target - self.log_exposure)
        return float(np.exp(self.log_exposure))

    def _noise(self, n: int) -> np.ndarray:
        """(n,) standard normals: a random window of a pool drawn once (4 n long) with a random sign.

        Approximation for speed: successive frames reuse the pool at random offsets, so noise is
        uncorrelated between neighbouring pixels and frames but not strictly independent."""
        if self._pool is None or len(self._pool) < 4 * n:
            self._pool = self.rng.standard_normal(4 * n, dtype=np.float32)
        k = int(self.rng.integers(0, len(self._pool) - n))
        return self._pool[k:k + n] if self.rng.random() < 0.5 else -self._pool[k:k + n]

    def expose(self, radiance: np.ndarray, dt: float, noise: bool = True) -> np.ndarray:
        """(H, W, 3) linear radiance -> (H, W, 3) uint8 image."""
        c = self.cfg
        if c.motion_blur > 0 and self._prev is not None and self._prev.shape == radiance.shape:
            blurred = (1 - c.motion_blur) * radiance + c.motion_blur * self._prev
        else:
            blurred = radiance
        self._prev = radiance
        e = self.update_exposure(radiance, dt)
        flat = np.ascontiguousarray(blurred, np.float32).reshape(-1)
        z = self._noise(flat.size) if noise else np.zeros(flat.size, np.float32)
        out = np.empty(flat.size, np.uint8)
        _sensor(flat, e, z, 1.0 / c.full_well_e, c.read_noise ** 2, self._lut, out)
        return out.reshape(radiance.shape)


@njit(cache=True, nogil=True)
def _sensor(rad, e, z, inv_fw, read2, lut, out):  # pragma: no cover
    """s = E L + sqrt(E L / N_fw + sigma_r^2) z, clipped to [0, 1], then the 8-bit gamma LUT."""
    n_lut = lut.shape[0] - 1
    for i in range(rad.shape[0]):
        s = e * rad[i]
        if s < 0:
            s = 0.0
        s += np.sqrt(s * inv_fw + read2) * z[i]
        s = min(max(s, 0.0), 1.0)
        out[i] = lut[int(s * n_lut + 0.5)]


@dataclass(frozen=True)
class CameraFrame:
    image: np.ndarray  # (H, W, 3) uint8 RGB
    log_luminance: np.ndarray  # (H, W) float64 log(k Y + eps) before exposure / clipping (DVS input)
    exposure: float  # [-] the exposure E used


class RGBCamera:
    """One RGB camera of the rig: render at its pose, then the camera model."""

    def __init__(self, spec: SensorSpec, cfg: CameraConfig, seed: int = 0, dvs_eps: float = LOG_EPS) -> None:
        self.spec = spec
        self.cfg = cfg
        self.intr = Intrinsics(spec.width, spec.height, spec.fov)
        self._rays = self.intr.rays()
        self.model = CameraModel(cfg.model, seed)
        self.dvs_eps = dvs_eps

    def pose(self, ego_pose: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
        return camera_pose(ego_pose, self.spec)

    def radiance(self, scene: Scene, ego_pose: tuple[float, float, float] | None = None) -> np.ndarray:
        o, R = self.pose(scene.ego_pose if ego_pose is None else ego_pose)
        return render_radiance(scene, o, R, self.intr, self.cfg.render, self._rays)

    def log_luminance(self, radiance: np.ndarray) -> np.ndarray:
        return log_luminance(radiance, self.cfg.model.dvs_radiance_scale, self.dvs_eps)

    def capture(self, scene: Scene, dt: float) -> CameraFrame:
        rad = self.radiance(scene)
        img = self.model.expose(rad, dt)
        return CameraFrame(img, self.log_luminance(rad), float(np.exp(self.model.log_exposure)))


# ------------------------------------------------------------------------------------------ views
def _square(img: np.ndarray, size: int) -> np.ndarray:
    """Resize so the shorter side is `size` (area filter), then centre-crop size x size."""
    h, w = img.shape[:2]
    k = size / min(h, w)
    nh, nw = max(size, round(h * k)), max(size, round(w * k))
    r = cv2.resize(img, (nw, nh), interpolation=cv2.INTER_AREA if k < 1 else cv2.INTER_LINEAR)
    y0, x0 = (nh - size) // 2, (nw - size) // 2
    return r[y0:y0 + size, x0:x0 + size]


def make_views(front: np.ndarray, left: np.ndarray, right: np.ndarray, front_size: int, side_size: int,
               focus_crop: int, focus_size: int) -> dict[str, np.ndarray]:
    """InterFuser's four image views from the raw cameras.

    front / left / right: shorter side resized to the view size, centre square crop. focus: a
    focus_crop x focus_crop centre crop of the *raw* front image, resized to focus_size (InterFuser: 128
    crop of the 800 x 600 front, no resize).
    """
    h, w = front.shape[:2]
    y0, x0 = (h - focus_crop) // 2, (w - focus_crop) // 2
    focus = front[y0:y0 + focus_crop, x0:x0 + focus_crop]
    if focus_size != focus_crop:
        focus = cv2.resize(focus, (focus_size, focus_size), interpolation=cv2.INTER_LINEAR)
    return {"front": _square(front, front_size), "left": _square(left, side_size),
            "right": _square(right, side_size), "focus": focus}
