"""LiDAR: a 64-channel ray fan cast against the scene boxes and the ground; InterFuser's BEV histogram.

Rays (sensor frame = ego axes at the sensor position; one full 360 deg sweep per 20 Hz step, no rolling
shutter: the sweep is instantaneous)::

    elevation e_i = upper - i (upper - lower) / (C - 1),   i = 0..C-1      (C channels, +10 ... -30 deg)
    azimuth   a_j = 2 pi j / A,                            j = 0..A-1      (0 = forward, + = left)
    d_ij = (cos e cos a, cos e sin a, sin e)

Each ray keeps its nearest hit (``render.cast_boxes``; ground at ``t = -z_s / d_z``) within ``range_m``.
Return (CARLA's ``sensor.lidar.ray_cast`` model, plus a material reflectivity and Lambert term)::

    I = rho |cos theta_inc| exp(-alpha d)                      alpha: atmosphere attenuation [1/m]
    dropped with p_general, then with p_zero max(0, 1 - I / I_limit)    (CARLA dropoff_* parameters)
    range noise: d <- d + sigma N(0, 1)

Points are returned in the ego frame (x forward, y left, z up from the ground under the ego centre).

BEV histogram (``bev_histogram``; InterFuser / TransFuser ``lidar_to_histogram_features``)::

    row = floor((x_far - x) ppm),  x_far = S / ppm - back      row 0 = farthest ahead
    col = floor((S / (2 ppm) - y) ppm)                            col 0 = leftmost
    H[c, row, col] = min(#points with (z <= z_split if c == 0 else z > z_split), M) / M
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from idvs.sensors.render import GROUND_REFL, Scene, cast_boxes, ground_t, near_bound, rotate_rays
from idvs.sensors.spec import SensorSpec
from idvs.sim.geometry import wrap_angle


@dataclass(frozen=True)
class LidarConfig:
    """LiDAR and BEV parameters (set per rig in configs/sensors/rig_*.yaml, section `lidar`)."""

    channels: int = 64  # InterFuser / CARLA default 32; SPEC §3 asks for 64
    upper_fov_deg: float = 10.0  # [deg] CARLA upper_fov default 10
    lower_fov_deg: float = -30.0  # [deg] CARLA lower_fov default -30
    azimuth_bins: int = 1024  # rays per channel per sweep
    range_m: float = 50.0  # [m] InterFuser's lidar 'range': 50 (as we recall it; CARLA default 10)
    atmosphere_attenuation: float = 0.004  # [1/m] CARLA atmosphere_attenuation_rate default
    dropoff_general_rate: float = 0.45  # CARLA default
    dropoff_intensity_limit: float = 0.8  # CARLA default
    dropoff_zero_intensity: float = 0.4  # CARLA default
    noise_stddev: float = 0.0  # [m] CARLA default
    bev_size: int = 224  # [px] square BEV side (InterFuser 224)
    bev_px_per_m: float = 8.0  # [px/m] InterFuser / TransFuser pixels_per_meter
    bev_back_m: float = 0.0  # [m] BEV starts this far behind the ego centre (0: the area ahead, TransFuser style)
    bev_max_per_cell: int = 5  # InterFuser / TransFuser hist_max_per_pixel
    bev_split_z_m: float = 0.5  # [m] below / above split (TransFuser: z <= -2.0 m in a 2.5 m high lidar frame)
    seed: int = 0

    def __post_init__(self) -> None:
        if self.channels < 2 or self.azimuth_bins < 4 or self.range_m <= 0 or self.bev_size < 1:
            raise ValueError("channels >= 2, azimuth_bins >= 4, range_m > 0 and bev_size >= 1 are required")
        if self.upper_fov_deg <= self.lower_fov_deg:
            raise ValueError(f"upper_fov_deg {self.upper_fov_deg} must exceed lower_fov_deg {self.lower_fov_deg}")


class Lidar:
    def __init__(self, spec: SensorSpec, cfg: LidarConfig) -> None:
        self.spec, self.cfg = spec, cfg
        el = np.deg2rad(np.linspace(cfg.upper_fov_deg, cfg.lower_fov_deg, cfg.channels))  # (C,)
        az = 2 * np.pi * np.arange(cfg.azimuth_bins) / cfg.azimuth_bins  # (A,)
        E, A = np.meshgrid(el, az, indexing="ij")
        self.rays = np.stack([np.cos(E) * np.cos(A), np.cos(E) * np.sin(A), np.sin(E)], -1).reshape(-1, 3)
        self.rng = np.random.default_rng(cfg.seed)

    def origin(self, ego_pose: tuple[float, float, float]) -> tuple[np.ndarray, float]:
        x, y, yaw = ego_pose
        c, s = np.cos(yaw), np.sin(yaw)
        sp = self.spec
        return np.array([x + c * sp.x - s * sp.y, y + s * sp.x + c * sp.y, sp.z]), yaw + np.deg2rad(sp.yaw)

    def _columns(self, scene: Scene, o: np.ndarray, heading: float) -> tuple[np.ndarray, ...]:
        """Azimuth column range [c0, c1) (mod A) of every box; empty when out of range."""
        b = scene.boxes
        A, C = self.cfg.azimuth_bins, self.cfg.channels
        n = len(b)
        if n == 0:
            z = np.zeros(0, np.int64)
            return z, z, z, z
        rel = b.corners()[..., :2] - o[:2]  # (B, 8, 2)
        cen = b.centre[:, :2] - o[:2]
        phc = np.arctan2(cen[:, 1], cen[:, 0]) - heading  # (B,)
        d = np.arctan2(rel[..., 1], rel[..., 0]) - heading - phc[:, None]
        d = wrap_angle(d)
        step = 2 * np.pi / A
        c0 = np.floor((phc + d.min(1)) / step).astype(np.int64)
        c1 = np.ceil((phc + d.max(1)) / step).astype(np.int64) + 1
        full = (np.hypot(cen[:, 0], cen[:, 1]) <= np.hypot(b.half[:, 0], b.half[:, 1])) | (c1 - c0 >= A)
        width = np.minimum(c1 - c0, A)
        c0 = np.where(full, 0, c0 % A)
        c1 = np.where(full, A, c0 + width)
        far = np.linalg.norm(cen, axis=1) - np.linalg.norm(b.half, axis=1) > self.cfg.range_m
        c1 = np.where(far, c0, c1)
        # elevation rows: conservative bounds from the horizontal distance range [d_lo, d_hi] and z extent
        dist = np.hypot(cen[:, 0], cen[:, 1])
        hr = np.hypot(b.half[:, 0], b.half[:, 1]) + np.abs(b.rot[:, 2, 0]) * b.half[:, 2]  # tilted limbs
        d_lo, d_hi = np.maximum(dist - hr, 1e-3), dist + hr
        zr = np.einsum("bk,bk->b", np.abs(b.rot[:, 2, :]), b.half)  # vertical half extent
        z_top, z_bot = b.centre[:, 2] + zr - o[2], b.centre[:, 2] - zr - o[2]
        e_hi = np.arctan2(z_top, np.where(z_top > 0, d_lo, d_hi))
        e_lo = np.arctan2(z_bot, np.where(z_bot > 0, d_hi, d_lo))
        up, lo = np.deg2rad(self.cfg.upper_fov_deg), np.deg2rad(self.cfg.lower_fov_deg)
        de = (up - lo) / (C - 1)
        r0 = np.clip(np.floor((up - e_hi) / de), 0, C).astype(np.int64)
        r1 = np.clip(np.ceil((up - e_lo) / de) + 1, 0, C).astype(np.int64)
        inside = dist <= hr
        r0, r1 = np.where(inside, 0, r0), np.where(inside, C, r1)
        return r0, r1, c0, c1

    def sweep(self, scene: Scene) -> np.ndarray:
        """(N, 4) float32 points x, y, z [m] (ego frame), intensity [0, 1]."""
        cfg = self.cfg
        o, heading = self.origin(scene.ego_pose)
        ch, sh = np.cos(heading), np.sin(heading)
        Rz = np.array([[ch, -sh, 0.0], [sh, ch, 0.0], [0.0, 0.0, 1.0]])
        dirs = rotate_rays(self.rays, Rz)  # (N, 3) world
        t_buf = ground_t(o, dirs, cfg.range_m)
        id_buf = np.full(len(dirs), -1, np.int32)
        face = np.zeros(len(dirs), np.int32)
        r0, r1, c0, c1 = self._columns(scene, o, heading)
        keep = np.flatnonzero(c1 > c0)
        t_min = near_bound(scene.boxes.select(keep), o)
        order = np.argsort(t_min)
        keep, t_min = keep[order], t_min[order]
        b = scene.boxes.select(keep)
        cast_boxes(o, dirs, cfg.azimuth_bins, r0[keep], r1[keep], c0[keep], c1[keep], b.centre, b.rot, b.half,
                   t_buf, id_buf, face, t_min)
        tex = scene.texture
        ex, ey, eyaw = scene.ego_pose
        u = self.rng.random((len(dirs), 2), dtype=np.float32)
        noise = (cfg.noise_stddev * self.rng.standard_normal(len(dirs)) if cfg.noise_stddev > 0
                 else np.zeros(len(dirs)))
        pose = np.array([ex, ey, np.cos(eyaw), np.sin(eyaw), tex.x0, tex.y0, tex.res, cfg.range_m,
                         cfg.atmosphere_attenuation, cfg.dropoff_general_rate, cfg.dropoff_zero_intensity,
                         cfg.dropoff_intensity_limit])
        out = np.empty((len(dirs), 4), np.float32)
        n = _points(o, dirs, t_buf, id_buf, face, b.rot, b.refl, tex.tex, GROUND_REFL, pose, u, noise, out)
        return out[:n].copy()


@njit(cache=True, nogil=True)
def _points(o, dirs, t_buf, id_buf, face, rot, refl_box, tex, ground_refl, pp, u, noise, out):  # pragma: no cover
    """Intensity, dropout and the world -> ego transform of the hits; returns the number of points kept."""
    ex, ey, c, s, x0, y0, res, rng_m, att, p_gen, p_zero, i_lim = (pp[0], pp[1], pp[2], pp[3], pp[4], pp[5],
                                                                   pp[6], pp[7], pp[8], pp[9], pp[10], pp[11])
    th, tw = tex.shape[0], tex.shape[1]
    n = 0
    for i in range(dirs.shape[0]):
        t = t_buf[i]
        if not t <= rng_m:
            continue
        dx, dy, dz = dirs[i, 0], dirs[i, 1], dirs[i, 2]
        b = id_buf[i]
        if b >= 0:
            k = face[i] // 2
            refl = refl_box[b]
            cosi = abs(rot[b, 0, k] * dx + rot[b, 1, k] * dy + rot[b, 2, k] * dz)
        else:
            px, py = o[0] + t * dx, o[1] + t * dy
            col = min(max(int((px - x0) / res), 0), tw - 1)
            row = min(max(int((py - y0) / res), 0), th - 1)
            refl = ground_refl[tex[row, col]]
            cosi = abs(dz)
        inten = refl * cosi * np.exp(-att * t)
        if u[i, 0] < p_gen or u[i, 1] < p_zero * max(0.0, 1.0 - inten / i_lim):
            continue
        t += noise[i]
        wx, wy = o[0] + t * dx - ex, o[1] + t * dy - ey
        out[n, 0] = c * wx + s * wy
        out[n, 1] = -s * wx + c * wy
        out[n, 2] = o[2] + t * dz
        out[n, 3] = inten
        n += 1
    return n


def bev_histogram(points: np.ndarray, size: int = 224, px_per_m: float = 8.0, max_per_cell: int = 5,
                  split_z: float = 0.5, back_m: float = 0.0) -> np.ndarray:
    """(N, >=3) ego-frame points -> (2, size, size) float32 BEV: channel 0 below / 1 above `split_z`."""
    pts = np.asarray(points)
    x_far = size / px_per_m - back_m
    row = np.floor((x_far - pts[:, 0]) * px_per_m).astype(np.int64)
    col = np.floor((size / (2 * px_per_m) - pts[:, 1]) * px_per_m).astype(np.int64)
    ch = (pts[:, 2] > split_z).astype(np.int64)
    ok = (row >= 0) & (row < size) & (col >= 0) & (col < size)
    flat = (ch[ok] * size + row[ok]) * size + col[ok]
    hist = np.bincount(flat, minlength=2 * size * size).reshape(2, size, size)
    return (np.minimum(hist, max_per_cell) / max_per_cell).astype(np.float32)


def bev_from_config(points: np.ndarray, cfg: LidarConfig) -> np.ndarray:
    return bev_histogram(points, cfg.bev_size, cfg.bev_px_per_m, cfg.bev_max_per_cell, cfg.bev_split_z_m,
                         cfg.bev_back_m)
