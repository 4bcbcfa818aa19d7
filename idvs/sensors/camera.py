"""RGB camera: pinhole projection of the HDR scene, optics (flare, motion blur), then a sensor model.

Projection (camera frame x forward, y left, z up; pixel centres at u = j + 0.5, v = i + 0.5)::

    f = (W / 2) / tan(fov / 2)          horizontal fov, square pixels
    X_c = R^T (X_w - o)                 R columns = camera forward, left, up in the world
    u = W / 2 - f y_c / x_c,   v = H / 2 - f z_c / x_c

so a point straight ahead lands on the image centre and one at azimuth fov / 2 on the left border (u = 0).
The camera pose is the ego pose composed with the sensor's pose: yaw_w = ego yaw + spec.yaw, pitch + = up.

Radiance (linear, relative: noon diffuse sky = 1 ~ 8000 cd/m^2; ``render.shade``)::

    outdoors: L = rho (E_sky (1 + n_z) / 2 + E_sun max(0, n.s) + E_street + E_head) + L_emit
              E_head = I_h cone(angle) max(0, -n.l) / (d^2 + d0^2)    (ego low beams, l = unit from the lamp)
    tunnel:   L = rho (E_tunnel lamps(a) + exp(-d_mouth / ramp) E_outdoor) + L_emit
    sky:      L = E_sky (c_hor + (c_zen - c_hor) sqrt(d_z)) + E_sun (g_halo exp(-angle / w_halo) + disk)

Optics (``idvs.sensors.optics``): veiling glare as an energy-conserving long-tailed PSF, applied to the
radiance both the RGB sensor and the DVS of that pose see; motion blur over the exposure time (RGB only).

Sensor model (``CameraModel``), per frame, dt = time since the previous frame, K = sensitivity::

    Y      = 0.2126 R + 0.7152 G + 0.0722 B                              luminance
    X*     = key N_fw / (K exp(mean log(Y + eps_m)))                      metered exposure [s x gain]
    log X  <- log X + (1 - exp(-dt / tau)) (log X* - log X)              auto-exposure lag, time constant tau
    X      clipped to [t_min, t_max g_max];  t = clip(X, t_min, t_max),  g = X / t in [1, g_max]
                                                                          (time first, then gain)
    S      = K L t                         [e-]  signal electrons (L = radiance blurred over t)
    S     <- S + sqrt(S + sigma_r^2) N(0, 1)        shot noise (Gaussian limit of Poisson) + read noise [e-]
    S     <- clip(S, 0, N_fw)                       full well
    s      = clip(g S / N_fw, 0, 1);  DN = round(2^b s)    analog gain after the noise, b-bit ADC
    I      = round(255 (DN / 2^b) ^ (1 / gamma))            8-bit output

so at gain g the read noise is amplified g times and the output saturates at N_fw / g electrons; the
single-exposure dynamic range is 20 log10(N_fw / sigma_r) dB. The DVS input is ``log(k_dvs Y + eps)`` of
the radiance after the optics but before exposure and clipping (``log_luminance``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numba import njit

from idvs.configio import CONFIG_DIR, load_preset
from idvs.sensors.dvs import LOG_EPS, log_radiance
from idvs.sensors.optics import FlareConfig, FlarePSF, motion_blur
from idvs.sensors.render import (
    PALETTE,
    Boxes,
    LightParams,
    Scene,
    cast_boxes,
    ground_t,
    near_bound,
    rotate_rays,
    shade,
)
from idvs.sensors.spec import SensorSpec
from idvs.sim.config import DT as FRAME_PERIOD_S  # [s] one frame at 20 Hz: the longest possible exposure
from idvs.sim.geometry import wrap_angle

LUMA = np.array([0.2126, 0.7152, 0.0722], np.float32)  # Rec. 709 luminance weights
METER_GRID_PX = 200  # [px] metering samples every (W // 200)-th pixel (all of them below 400 px width)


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
    # a signal lamp emits from its face only (towards the traffic it faces), not from its sides -- a real lamp sits
    # in a hooded housing. False (the default: every face of a lamp box emits) keeps the sensors every dataset and
    # checkpoint so far were made with; session 23 found the cross street's lamps, seen edge-on, in the focus view
    # in the opposite phase (idvs.control.lamp_check; docs/results/focus_light/README.md). Preset `lamp_face`.
    lamp_face_only: bool = False
    tunnel_lamp_radiance: float = 0.4
    tunnel_mouth_ramp_m: float = 4.0
    tunnel_lamp_spacing_m: float = 12.0
    window_radiance_night: float = 0.02
    sun_halo_gain: float = 0.5
    sun_halo_width_deg: float = 6.0
    sun_disk_radiance: float = 2000.0
    sun_disk_radius_deg: float = 1.0
    sky_zenith_rgb: tuple[float, float, float] = (0.45, 0.6, 1.0)
    sky_horizon_rgb: tuple[float, float, float] = (0.9, 0.92, 1.0)


@dataclass(frozen=True)
class CameraModelConfig:
    """Exposure and sensor constants (values and sources in configs/sensors/camera.yaml)."""

    key: float = 0.18  # [-] metered log-average luminance -> this share of full scale
    meter_eps: float = 1e-7  # [rel] added before the log in metering
    tau_s: float = 0.8  # [s] auto-exposure time constant
    t_min_s: float = 1e-5  # [s] shortest exposure time
    t_max_s: float = 0.05  # [s] longest exposure time (<= the frame period)
    gain_max: float = 16.0  # [-] highest analog gain
    sensitivity_e: float = 2.6e7  # [e- / s] electrons per second per unit relative radiance (K)
    full_well_e: float = 10000.0  # [e-] N_fw
    read_noise_e: float = 10.0  # [e- rms] sigma_r, before the gain
    adc_bits: int = 12  # [bit] b: the ADC has 2^b steps over full scale
    gamma: float = 2.2  # [-] output gamma
    motion_blur: bool = True  # integrate motion over the exposure time
    blur_max_taps: int = 8  # [-] cap on the samples per pixel of the motion blur
    dvs_radiance_scale: float = 1000.0  # [-] radiance -> DVS photocurrent units
    seed: int = 0

    def __post_init__(self) -> None:
        if not (self.tau_s >= 0 and 0 < self.t_min_s <= self.t_max_s <= FRAME_PERIOD_S + 1e-12):
            raise ValueError(f"need tau_s >= 0 and 0 < t_min_s <= t_max_s <= the frame period {FRAME_PERIOD_S} s, "
                             f"got tau_s={self.tau_s}, t_min_s={self.t_min_s}, t_max_s={self.t_max_s}")
        if not (self.gain_max >= 1 and self.sensitivity_e > 0 and self.full_well_e > 0 and self.read_noise_e > 0):
            raise ValueError("need gain_max >= 1 and sensitivity_e, full_well_e, read_noise_e > 0")
        if not (1 <= self.adc_bits <= 16 and self.blur_max_taps >= 2 and 0 < self.key < 1):
            raise ValueError("need adc_bits in 1..16, blur_max_taps >= 2 and key in (0, 1)")

    @property
    def dynamic_range_db(self) -> float:
        """Single-exposure dynamic range at unity gain, 20 log10(N_fw / sigma_r)."""
        return float(20 * np.log10(self.full_well_e / self.read_noise_e))

    @property
    def exposure_limits(self) -> tuple[float, float]:
        """[s x gain] the range of X = t g."""
        return self.t_min_s, self.t_max_s * self.gain_max


@dataclass(frozen=True)
class CameraConfig:
    render: RenderConfig = field(default_factory=RenderConfig)
    model: CameraModelConfig = field(default_factory=CameraModelConfig)
    flare: FlareConfig = field(default_factory=FlareConfig)


CAMERA_PRESETS = ("realistic", "ideal")  # camera.yaml, camera_ideal.yaml (the pre-issue-9 camera)


def load_camera_config(preset: str | Path = "realistic") -> CameraConfig:
    """``realistic`` (configs/sensors/camera.yaml), ``ideal`` (its camera_ideal.yaml overlay) or a YAML path."""
    return load_preset(CameraConfig, CONFIG_DIR / "sensors" / "camera.yaml", preset)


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


def light_params(scene: Scene, cfg: RenderConfig) -> LightParams:
    """The lighting of `scene` as `render.shade` reads it (``.pack()`` gives the kernel's vector)."""
    lt = scene.lighting
    P = lt.params
    el, az = np.deg2rad(P.sun_elevation_deg), np.deg2rad(P.sun_azimuth_deg)
    s = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    sun = P.sun if el > 0 else 0.0
    x, y, yaw = scene.ego_pose
    fwd = np.array([np.cos(yaw), np.sin(yaw), -0.05])
    fwd /= np.linalg.norm(fwd)
    head_pos = np.array([x + np.cos(yaw) * scene.ego_length / 2, y + np.sin(yaw) * scene.ego_length / 2, 0.7])
    night = P.street_lights
    return LightParams(
        sun_dir=_vec3(s),
        sun_irradiance=float(sun),
        sky_irradiance=float(P.sky),
        street_irradiance=float(cfg.street_light_irradiance if night else 0.0),
        street_spacing_m=float(cfg.street_light_spacing_m),
        street_sigma_m=float(cfg.street_light_sigma_m),
        tunnel_irradiance=float(lt.tunnel_interior),
        tunnel_spacing_m=float(cfg.tunnel_lamp_spacing_m),
        tunnel_ramp_m=float(cfg.tunnel_mouth_ramp_m),
        head_pos=_vec3(head_pos),
        head_dir=_vec3(fwd),
        head_intensity=float(cfg.headlight_irradiance if (P.headlights or lt.in_tunnel) else 0.0),
        head_cos_half=float(np.cos(np.deg2rad(cfg.headlight_half_angle_deg))),
        halo_gain=float(cfg.sun_halo_gain),
        halo_width_rad=float(np.deg2rad(cfg.sun_halo_width_deg)),
        disk_radiance=float(cfg.sun_disk_radiance),
        disk_cos_radius=float(np.cos(np.deg2rad(cfg.sun_disk_radius_deg))),
        sky_zenith_rgb=_vec3(cfg.sky_zenith_rgb),
        sky_horizon_rgb=_vec3(cfg.sky_horizon_rgb),
        window_radiance=float(cfg.window_radiance_night if night else 0.0),
        sun_sky=float(sun),
        head_d0_m=float(cfg.headlight_d0_m),
    )


def _vec3(v) -> tuple[float, float, float]:
    """A 3-vector (array or sequence) as a tuple of Python floats (exact: float64 -> float)."""
    a, b, c = (float(x) for x in v)
    return a, b, c


@dataclass(frozen=True)
class Render:
    """One render of the scene from a camera pose, with what the motion blur needs."""

    radiance: np.ndarray  # (H, W, 3) float32 linear radiance (relative units)
    depth: np.ndarray  # (H W,) float64 [m] ray length to the hit, inf for sky
    box_id: np.ndarray  # (H W,) int32 index into box_vel, -1 for ground / sky
    box_vel: np.ndarray  # (B, 3) float64 [m/s] world velocity of each rendered box
    dirs: np.ndarray  # (H W, 3) world ray directions
    origin: np.ndarray  # (3,) camera origin [m] world
    ego_pose: tuple[float, float, float]  # ego x, y [m], yaw [rad] this render was made at


@dataclass(frozen=True)
class Cast:
    """The z-buffered ray cast of a box set from one camera pose (before shading)."""

    dirs: np.ndarray  # (H W, 3) world ray directions
    depth: np.ndarray  # (H W,) float64 [m] ray length to the nearest hit, inf for sky
    box_id: np.ndarray  # (H W,) int32 index into `kept` / `boxes` (-1: ground or sky)
    face: np.ndarray  # (H W,) int32 hit face of the box
    kept: np.ndarray  # (K,) int64 indices into the input boxes of those cast, near to far
    boxes: Boxes  # the K cast boxes (input boxes[kept])


def cast(boxes: Boxes, origin: np.ndarray, R: np.ndarray, intr: Intrinsics, rays_cam: np.ndarray,
         max_ground_m: float) -> Cast:
    """Ray-cast `boxes` and the ground from (origin, R): exact occlusion (``render.cast_boxes``)."""
    h, w = intr.height, intr.width
    dirs = rotate_rays(rays_cam, R)  # (HW, 3) world
    t_buf = ground_t(origin, dirs, max_ground_m)  # (HW,) ground hits, inf above the horizon
    id_buf = np.full(h * w, -1, np.int32)
    face_buf = np.zeros(h * w, np.int32)
    r0, r1, c0, c1 = cull_rect(boxes, origin, R, intr.f, intr.cx, intr.cy, h, w)
    keep = np.flatnonzero((r1 > r0) & (c1 > c0))
    t_min = near_bound(boxes.select(keep), origin)
    order = np.argsort(t_min)  # near to far: occluded boxes then skip most of their rectangle
    keep, t_min = keep[order], t_min[order]
    bk = boxes.select(keep)
    cast_boxes(origin, dirs, w, r0[keep], r1[keep], c0[keep], c1[keep], bk.centre, bk.rot, bk.half, t_buf, id_buf,
               face_buf, t_min)
    return Cast(dirs, t_buf, id_buf, face_buf, keep, bk)


def render(scene: Scene, origin: np.ndarray, R: np.ndarray, intr: Intrinsics, cfg: RenderConfig,
           rays_cam: np.ndarray | None = None, ego_pose: tuple[float, float, float] | None = None) -> Render:
    """Ray-cast and shade the scene from (origin, R): linear HDR radiance plus depth / box-id buffers."""
    c = cast(scene.boxes, origin, R, intr, intr.rays() if rays_cam is None else rays_cam, cfg.max_ground_m)
    bk = c.boxes
    out = np.empty((intr.height * intr.width, 3), np.float32)
    tex = scene.texture
    shade(origin, c.dirs, c.depth, c.box_id, c.face, bk.centre, bk.rot, bk.albedo, bk.emit, bk.kind, tex.tex,
          np.array([tex.x0, tex.y0, tex.res]), PALETTE, scene.tunnels, light_params(scene, cfg).pack(), out)
    return Render(out.reshape(intr.height, intr.width, 3), c.depth, c.box_id, bk.vel, c.dirs,
                  np.asarray(origin, float), scene.ego_pose if ego_pose is None else ego_pose)


def render_radiance(scene: Scene, origin: np.ndarray, R: np.ndarray, intr: Intrinsics, cfg: RenderConfig,
                    rays_cam: np.ndarray | None = None) -> np.ndarray:
    """(H, W, 3) float32 linear HDR radiance seen from (origin, R), before any optics."""
    return render(scene, origin, R, intr, cfg, rays_cam).radiance


def log_luminance(radiance: np.ndarray, scale: float, eps: float = LOG_EPS) -> np.ndarray:
    """(H, W) float64 ``log(scale Y + eps)``: the DVS input, from radiance before exposure / clipping."""
    return log_radiance(luminance(radiance) * scale, eps)


def luminance(radiance: np.ndarray) -> np.ndarray:
    """(..., 3) -> (...) Rec. 709 luminance Y (explicit sum: no BLAS call)."""
    return LUMA[0] * radiance[..., 0] + LUMA[1] * radiance[..., 1] + LUMA[2] * radiance[..., 2]


# ---------------------------------------------------------------------------------- camera model
class CameraModel:
    """Stateful auto-exposure + sensor model. ``reset()`` forgets the exposure (next frame meters afresh)."""

    def __init__(self, cfg: CameraModelConfig, seed: int = 0) -> None:
        self.cfg = cfg
        self.rng = np.random.default_rng(seed)
        self.log_exposure: float | None = None  # log X, X = t g [s]
        self._pool: np.ndarray | None = None
        lo, hi = cfg.exposure_limits
        self._log_lo, self._log_hi = float(np.log(lo)), float(np.log(hi))
        # 8-bit output of the ADC code DN in 0..2^b: I = round(255 (DN / 2^b)^(1 / gamma))
        self._levels = 2**cfg.adc_bits
        self._lut = np.rint(255.0 * np.linspace(0.0, 1.0, self._levels + 1) ** (1.0 / cfg.gamma)).astype(np.uint8)

    def reset(self) -> None:
        self.log_exposure = None

    @property
    def exposure(self) -> float:
        """X = t g [s] (nan before the first frame)."""
        return float(np.exp(self.log_exposure)) if self.log_exposure is not None else float("nan")

    @property
    def exposure_time(self) -> float:
        """t [s]: the exposure reaches X through the time first, up to t_max."""
        c = self.cfg
        return float(min(max(self.exposure, c.t_min_s), c.t_max_s))

    @property
    def gain(self) -> float:
        """g = X / t in [1, g_max]."""
        return float(min(max(self.exposure / self.exposure_time, 1.0), self.cfg.gain_max))

    def target_log_exposure(self, radiance: np.ndarray) -> float:
        """log X* = log(key N_fw / (K exp(mean log(Y + eps)))), clipped to the exposure limits."""
        c = self.cfg
        step = max(1, radiance.shape[1] // METER_GRID_PX)  # AE statistics on a coarse grid, as cameras do
        log_avg = float(np.mean(np.log(luminance(radiance[::step, ::step]) + c.meter_eps)))
        x = np.log(c.key * c.full_well_e / c.sensitivity_e) - log_avg
        return float(np.clip(x, self._log_lo, self._log_hi))

    def update_exposure(self, radiance: np.ndarray, dt: float) -> float:
        """First-order lag of log X towards the metered target; returns the new X [s]."""
        target = self.target_log_exposure(radiance)
        if self.log_exposure is None:
            self.log_exposure = target
        else:
            k = 1.0 - np.exp(-dt / self.cfg.tau_s) if self.cfg.tau_s > 0 else 1.0
            self.log_exposure += k * (target - self.log_exposure)
        return self.exposure

    def _noise(self, n: int) -> np.ndarray:
        """(n,) standard normals: a random window of a pool drawn once (4 n long) with a random sign.

        Approximation for speed: successive frames reuse the pool at random offsets, so noise is
        uncorrelated between neighbouring pixels and frames but not strictly independent."""
        if self._pool is None or len(self._pool) < 4 * n:
            self._pool = self.rng.standard_normal(4 * n, dtype=np.float32)
        k = int(self.rng.integers(0, len(self._pool) - n))
        return self._pool[k:k + n] if self.rng.random() < 0.5 else -self._pool[k:k + n]

    def sense(self, radiance: np.ndarray, noise: bool = True) -> np.ndarray:
        """(H, W, 3) radiance (already integrated over the exposure) -> (H, W, 3) uint8 at the current X."""
        c = self.cfg
        if self.log_exposure is None:
            raise ValueError("CameraModel.sense() before any exposure: call update_exposure() first")
        flat = np.ascontiguousarray(radiance, np.float32).reshape(-1)
        z = self._noise(flat.size) if noise else np.zeros(flat.size, np.float32)
        out = np.empty(flat.size, np.uint8)
        _sensor(flat, c.sensitivity_e * self.exposure_time, self.gain, z, c.full_well_e, c.read_noise_e ** 2,
                self._levels, self._lut, out)
        return out.reshape(radiance.shape)

    def expose(self, radiance: np.ndarray, dt: float, noise: bool = True) -> np.ndarray:
        """Meter, update the exposure, and read out (no motion blur: a static scene)."""
        self.update_exposure(radiance, dt)
        return self.sense(radiance, noise)


@njit(cache=True, nogil=True)
def _sensor(rad, k_t, g, z, n_fw, read2, levels, lut, out):  # pragma: no cover
    """S = K t L [e-]; S += sqrt(S + sigma_r^2) z; clip to the full well; DN = round(2^b clip(g S / N_fw));
    8-bit through the gamma LUT."""
    scale = g * levels / n_fw
    for i in range(rad.shape[0]):
        s = k_t * rad[i]
        if s < 0:
            s = 0.0
        s += np.sqrt(s + read2) * z[i]
        s = min(max(s, 0.0), n_fw)
        dn = min(s * scale, levels)
        out[i] = lut[int(dn + 0.5)]


@dataclass(frozen=True)
class CameraFrame:
    image: np.ndarray  # (H, W, 3) uint8 RGB
    log_luminance: np.ndarray  # (H, W) float64 log(k Y + eps) after the optics, before exposure (DVS input)
    exposure: float  # [s] X = t g used
    exposure_time: float  # [s] t
    gain: float  # [-] g


class RGBCamera:
    """One RGB camera of the rig: render at its pose, optics, then the sensor model."""

    def __init__(self, spec: SensorSpec, cfg: CameraConfig, seed: int = 0, dvs_eps: float = LOG_EPS) -> None:
        self.spec = spec
        self.cfg = cfg
        self.intr = Intrinsics(spec.width, spec.height, spec.fov)
        self._rays = self.intr.rays()
        self.model = CameraModel(cfg.model, seed)
        self.flare = FlarePSF(spec.height, spec.width, self.intr.f, cfg.flare)
        self.dvs_eps = dvs_eps
        self._last_pose: tuple[float, float, float] | None = None  # ego pose of the previous exposed frame
        self.last_blur_px = 0.0  # mean motion of the last frame over its exposure [px] (diagnostics)
        self._last_signal: np.ndarray | None = None  # what the sensor integrated last frame (after the blur)

    def pose(self, ego_pose: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
        return camera_pose(ego_pose, self.spec)

    def render(self, scene: Scene, ego_pose: tuple[float, float, float] | None = None) -> Render:
        """Render at the camera's pose on `ego_pose` (default: the scene's), with the flare applied."""
        ep = scene.ego_pose if ego_pose is None else ego_pose
        o, R = self.pose(ep)
        r = render(scene, o, R, self.intr, self.cfg.render, self._rays, ep)
        self.flare.apply(r.radiance)
        return r

    def radiance(self, scene: Scene, ego_pose: tuple[float, float, float] | None = None) -> np.ndarray:
        return self.render(scene, ego_pose).radiance

    def log_luminance(self, radiance: np.ndarray) -> np.ndarray:
        return log_luminance(radiance, self.cfg.model.dvs_radiance_scale, self.dvs_eps)

    def expose(self, r: Render, dt: float) -> np.ndarray:
        """Auto-exposure, motion blur over the chosen exposure time, sensor read-out -> (H, W, 3) uint8.

        The exposure ends at the render instant; the camera's pose at its start is interpolated between
        the previous frame's ego pose and this one (held when there is no previous frame)."""
        m = self.model
        m.update_exposure(r.radiance, dt)
        rad = r.radiance
        if m.cfg.motion_blur and dt > 0:
            t_exp = m.exposure_time
            p1 = r.ego_pose
            p0 = self._last_pose if self._last_pose is not None else p1
            a = max(0.0, 1.0 - t_exp / dt)  # start of the exposure as a fraction of the frame interval
            dyaw = float(wrap_angle(p1[2] - p0[2]))
            ps = (p0[0] + a * (p1[0] - p0[0]), p0[1] + a * (p1[1] - p0[1]), p0[2] + a * dyaw)
            o0, R0 = self.pose(ps)
            blurred = np.empty_like(rad)
            self.last_blur_px = motion_blur(rad, r.dirs, r.depth, r.box_id, r.box_vel, r.origin, o0, R0,
                                            self.intr.f, self.intr.cx, self.intr.cy, t_exp, m.cfg.blur_max_taps,
                                            blurred)
            rad = blurred
        self._last_pose = r.ego_pose
        self._last_signal = rad
        return m.sense(rad)

    def resample(self) -> np.ndarray:
        """A second, independent noise draw of the last exposed frame (same signal, exposure and gain):
        ``image - resample()`` is pure temporal noise, for measuring a frame's noise level."""
        if self._last_signal is None:
            raise ValueError("RGBCamera.resample() before any exposed frame")
        return self.model.sense(self._last_signal)

    def capture(self, scene: Scene, dt: float) -> CameraFrame:
        r = self.render(scene)
        img = self.expose(r, dt)
        m = self.model
        return CameraFrame(img, self.log_luminance(r.radiance), m.exposure, m.exposure_time, m.gain)
