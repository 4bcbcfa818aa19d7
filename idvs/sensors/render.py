"""Scene geometry and ray casting shared by the cameras and the LiDAR (headless, numpy + numba).

Geometry (world frame, x east, y north, z up [m]):

* ground: the plane z = 0, textured by a per-town material raster (``GroundTexture``, 0.25 m cells:
  grass, asphalt, parking, sidewalk, kerb, white / yellow markings by highway-env line type, zebra
  crosswalks, stop lines);
* boxes: oriented 3D boxes ``(c, R, h)`` (centre, rotation whose columns are the box axes in the world,
  half extents) for buildings, tunnel walls / ceiling / lamps, vehicle bodies / cabins / lamps,
  pedestrian torso / head / swinging limbs, signal poles / heads / lamps, stop-sign poles / plates.

Ray casting (exact occlusion for any box rotation; slab method). A ray ``o + t d`` hits box b where, in
box coordinates ``o' = R^T (o - c)``, ``d' = R^T d``::

    t_near = max_k min((-h_k - o'_k) / d'_k, (h_k - o'_k) / d'_k)
    t_far  = min_k max((-h_k - o'_k) / d'_k, (h_k - o'_k) / d'_k)      hit iff 0 < t_near <= t_far

The hit face is the axis k attaining ``t_near``, on the side ``-sign(d'_k)``; its world normal is
``-sign(d'_k) R[:, k]``. The ground is hit at ``t_g = -o_z / d_z`` (``d_z < 0``). Every ray keeps the
nearest hit (a z-buffer), so occlusion is exact. A box is only tested against the rays of its
projected bounding rectangle (``r0:r1, c0:c1`` on the ray grid, columns taken modulo the grid width so
that a LiDAR's 360 deg grid wraps), which makes the caster a rasteriser: cost ~ covered pixels.
A ray that starts inside a box ignores that box.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numba import njit

from idvs.sim.geometry import DIRS
from idvs.sim.types import LightCol, PedestrianCol, SignCol, VehicleCol

# Ground materials: index -> (linear albedo RGB, LiDAR reflectivity). Values are plausible diffuse
# albedos of road materials (asphalt ~0.05-0.12, concrete ~0.3, road paint ~0.6-0.7), not measured.
MATERIALS: dict[str, tuple[tuple[float, float, float], float]] = {
    "grass": ((0.07, 0.13, 0.05), 0.25),
    "asphalt": ((0.09, 0.09, 0.10), 0.15),
    "parking": ((0.12, 0.12, 0.13), 0.15),
    "sidewalk": ((0.30, 0.29, 0.27), 0.30),
    "kerb": ((0.45, 0.45, 0.42), 0.35),
    "white": ((0.70, 0.70, 0.68), 0.80),  # white paint (retro-reflective for the LiDAR)
    "yellow": ((0.62, 0.45, 0.08), 0.70),
    "lot": ((0.20, 0.18, 0.15), 0.25),  # ground under buildings / islands
}
MAT = {name: i for i, name in enumerate(MATERIALS)}
PALETTE = np.array([m[0] for m in MATERIALS.values()], np.float32)  # (M, 3)
GROUND_REFL = np.array([m[1] for m in MATERIALS.values()], np.float32)  # (M,)
TEX_RES = 0.25  # [m] ground texture cell (= the layout raster's RES)
DASH_ON_M, DASH_PERIOD_M = 3.0, 8.0  # striped lane line: 3 m paint every 8 m
ZEBRA_M = 0.6  # [m] crosswalk stripe width (stripes and gaps)

KIND_PLAIN, KIND_FACADE, KIND_LAMP_FACE = 0, 1, 2  # shading kinds: facades get a window pattern; a face-lamp
# emits from its local +x face only (a signal lamp in its housing, RenderConfig.lamp_face_only)
_UNIT_CORNERS = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float)  # (8, 3)


# ------------------------------------------------------------------------------ light parameters
# Layout of the packed light vector `lp` that `shade` reads: the slot of each `LightParams` field, named
# ``LP_<FIELD NAME>`` (3-vectors take 3 consecutive slots). Plain ints, so the numba kernel takes them as
# compile-time constants. They live in this module, next to the kernel, because numba's on-disk cache of
# `shade` is keyed on this file: a layout change here recompiles it.
LP_SUN_DIR = 0  # 3 slots
LP_SUN_IRRADIANCE = 3
LP_SKY_IRRADIANCE = 4
LP_STREET_IRRADIANCE = 5
LP_STREET_SPACING_M = 6
LP_STREET_SIGMA_M = 7
LP_TUNNEL_IRRADIANCE = 8
LP_TUNNEL_SPACING_M = 9
LP_TUNNEL_RAMP_M = 10
LP_HEAD_POS = 11  # 3 slots
LP_HEAD_DIR = 14  # 3 slots
LP_HEAD_INTENSITY = 17
LP_HEAD_COS_HALF = 18
LP_HALO_GAIN = 19
LP_HALO_WIDTH_RAD = 20
LP_DISK_RADIANCE = 21
LP_DISK_COS_RADIUS = 22
LP_SKY_ZENITH_RGB = 23  # 3 slots
LP_SKY_HORIZON_RGB = 26  # 3 slots
LP_WINDOW_RADIANCE = 29
LP_SUN_SKY = 30
LP_HEAD_D0_M = 31
LP_SIZE = 32  # length of the packed vector


@dataclass(frozen=True)
class LightParams:
    """Everything `shade` needs to light one render, in relative linear units (noon diffuse sky = 1).

    Built per render by ``idvs.sensors.camera.light_params`` from the scene's lighting state and the
    RenderConfig; ``pack()`` flattens it into the (LP_SIZE,) vector the numba kernel reads by the
    ``LP_*`` slots. The equations that use each quantity are in ``idvs.sensors.camera``.
    """

    sun_dir: tuple[float, float, float]  # unit vector towards the sun, world frame (x east, y north, z up)
    sun_irradiance: float  # E_sun [rel] direct sun on surfaces; 0 when the sun is below the horizon
    sky_irradiance: float  # E_sky [rel] diffuse sky dome; also scales the sky's own radiance
    street_irradiance: float  # E_street [rel] street-light level (0: lights off)
    street_spacing_m: float  # [m] street-light grid period
    street_sigma_m: float  # [m] Gaussian radius of a street-light pool
    tunnel_irradiance: float  # E_tunnel [rel] tunnel lamp level inside a tunnel
    tunnel_spacing_m: float  # [m] tunnel lamp period along the tunnel axis
    tunnel_ramp_m: float  # [m] daylight decay length inside a tunnel mouth
    head_pos: tuple[float, float, float]  # [m] ego low-beam lamp position, world frame
    head_dir: tuple[float, float, float]  # unit low-beam axis, world frame (slightly down)
    head_intensity: float  # I_h [rel m^2] low-beam intensity (0: headlights off)
    head_cos_half: float  # [-] cos of the low-beam cone half angle
    halo_gain: float  # g_halo [-] sun halo radiance per unit sun
    halo_width_rad: float  # w_halo [rad] angular decay of the sun halo
    disk_radiance: float  # [rel] sun disk radiance per unit sun
    disk_cos_radius: float  # [-] cos of the sun disk's angular radius
    sky_zenith_rgb: tuple[float, float, float]  # c_zen [-] sky colour at the zenith
    sky_horizon_rgb: tuple[float, float, float]  # c_hor [-] sky colour at the horizon
    window_radiance: float  # [rel] emitted radiance of a lit facade window (0 by day)
    sun_sky: float  # E_sun [rel] sun level of the halo and disk in the sky (0: no sun in the sky)
    head_d0_m: float  # d0 [m] near-field softening distance of the low beams

    def pack(self) -> np.ndarray:
        """(LP_SIZE,) float64 vector with each field at its ``LP_*`` slot (the `lp` argument of `shade`)."""
        lp = np.zeros(LP_SIZE)
        lp[LP_SUN_DIR:LP_SUN_DIR + 3] = self.sun_dir
        lp[LP_SUN_IRRADIANCE] = self.sun_irradiance
        lp[LP_SKY_IRRADIANCE] = self.sky_irradiance
        lp[LP_STREET_IRRADIANCE] = self.street_irradiance
        lp[LP_STREET_SPACING_M] = self.street_spacing_m
        lp[LP_STREET_SIGMA_M] = self.street_sigma_m
        lp[LP_TUNNEL_IRRADIANCE] = self.tunnel_irradiance
        lp[LP_TUNNEL_SPACING_M] = self.tunnel_spacing_m
        lp[LP_TUNNEL_RAMP_M] = self.tunnel_ramp_m
        lp[LP_HEAD_POS:LP_HEAD_POS + 3] = self.head_pos
        lp[LP_HEAD_DIR:LP_HEAD_DIR + 3] = self.head_dir
        lp[LP_HEAD_INTENSITY] = self.head_intensity
        lp[LP_HEAD_COS_HALF] = self.head_cos_half
        lp[LP_HALO_GAIN] = self.halo_gain
        lp[LP_HALO_WIDTH_RAD] = self.halo_width_rad
        lp[LP_DISK_RADIANCE] = self.disk_radiance
        lp[LP_DISK_COS_RADIUS] = self.disk_cos_radius
        lp[LP_SKY_ZENITH_RGB:LP_SKY_ZENITH_RGB + 3] = self.sky_zenith_rgb
        lp[LP_SKY_HORIZON_RGB:LP_SKY_HORIZON_RGB + 3] = self.sky_horizon_rgb
        lp[LP_WINDOW_RADIANCE] = self.window_radiance
        lp[LP_SUN_SKY] = self.sun_sky
        lp[LP_HEAD_D0_M] = self.head_d0_m
        return lp


# ------------------------------------------------------------------------------------------ boxes
@dataclass
class Boxes:
    """A set of oriented boxes (B of them) with materials."""

    centre: np.ndarray  # (B, 3) [m] world
    rot: np.ndarray  # (B, 3, 3) columns = box x (length), y (width), z (height) axes in the world
    half: np.ndarray  # (B, 3) [m] half length, width, height
    albedo: np.ndarray  # (B, 3) float32 linear albedo
    emit: np.ndarray  # (B, 3) float32 emitted radiance (lamps), relative units (noon sky = 1)
    kind: np.ndarray  # (B,) int32 KIND_*
    refl: np.ndarray  # (B,) float32 LiDAR reflectivity
    vel: np.ndarray | None = None  # (B, 3) float64 [m/s] world velocity (motion blur); None -> zeros

    def __post_init__(self) -> None:
        if self.vel is None:
            self.vel = np.zeros((len(self.centre), 3))

    def __len__(self) -> int:
        return len(self.centre)

    @staticmethod
    def empty() -> Boxes:
        z = np.zeros((0, 3))
        return Boxes(z, np.zeros((0, 3, 3)), z, z.astype(np.float32), z.astype(np.float32),
                     np.zeros(0, np.int32), np.zeros(0, np.float32))

    @staticmethod
    def cat(parts: list[Boxes]) -> Boxes:
        parts = [p for p in parts if len(p)]
        if not parts:
            return Boxes.empty()
        return Boxes(*(np.concatenate([getattr(p, f) for p in parts]) for f in
                       ("centre", "rot", "half", "albedo", "emit", "kind", "refl", "vel")))

    def corners(self) -> np.ndarray:
        """(B, 8, 3) world corners (computed once per Boxes object: its arrays are not changed after use)."""
        c = self.__dict__.get("_corners")
        if c is None or len(c) != len(self.centre):
            c = self.centre[:, None] + np.einsum("bij,bkj->bki", self.rot, _UNIT_CORNERS[None] * self.half[:, None])
            self.__dict__["_corners"] = c
        return c

    def select(self, keep: np.ndarray) -> Boxes:
        return Boxes(self.centre[keep], self.rot[keep], self.half[keep], self.albedo[keep], self.emit[keep],
                     self.kind[keep], self.refl[keep], self.vel[keep])


def rotation(yaw: np.ndarray, pitch: np.ndarray | float = 0.0) -> np.ndarray:
    """(n, 3, 3) ``R = Rz(yaw) Ry(pitch)``; pitch > 0 tips the box's +x axis downwards."""
    yaw = np.atleast_1d(np.asarray(yaw, float))
    pitch = _vec(pitch, len(yaw))
    cy, sy, cp, sp = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch)
    R = np.zeros((len(yaw), 3, 3))
    R[:, 0, 0], R[:, 0, 1], R[:, 0, 2] = cy * cp, -sy, cy * sp
    R[:, 1, 0], R[:, 1, 1], R[:, 1, 2] = sy * cp, cy, sy * sp
    R[:, 2, 0], R[:, 2, 1], R[:, 2, 2] = -sp, 0.0, cp
    return R


def _vec(v, n: int, dtype=np.float64) -> np.ndarray:
    return np.full(n, v, dtype) if np.ndim(v) == 0 else np.asarray(v, dtype)


def _rgb(v, n: int) -> np.ndarray:
    v = np.asarray(v, np.float32)
    if v.ndim == 0:
        return np.full((n, 3), v, np.float32)
    return np.tile(v, (n, 1)) if v.ndim == 1 else v.astype(np.float32, copy=True)


def make_boxes(x, y, z0, yaw, length, width, height, albedo, emit=(0.0, 0.0, 0.0), kind=KIND_PLAIN,
               refl=0.5, pitch=0.0, zc=None) -> Boxes:
    """Boxes standing on z0 (or centred at zc when given), yaw about z, optional pitch. Broadcasts."""
    x = np.atleast_1d(np.asarray(x, float))
    n = len(x)
    y, z0, yaw, length, width, height = (_vec(v, n) for v in (y, z0, yaw, length, width, height))
    zc_ = z0 + height / 2 if zc is None else _vec(zc, n)
    half = np.stack([length, width, height], 1) / 2
    return Boxes(np.stack([x, y, zc_], 1), rotation(yaw, pitch), half, _rgb(albedo, n), _rgb(emit, n),
                 np.full(n, kind, np.int32), _vec(refl, n, np.float32))


# ---------------------------------------------------------------------------------------- kernels
@njit(cache=True, nogil=True)
def rotate_rays(d, R):  # pragma: no cover
    """(N, 3) rows d -> (N, 3) rows R d (no BLAS: multi-threaded OpenBLAS is slow on tiny inner sizes)."""
    out = np.empty_like(d)
    for i in range(d.shape[0]):
        for r in range(3):
            out[i, r] = R[r, 0] * d[i, 0] + R[r, 1] * d[i, 1] + R[r, 2] * d[i, 2]
    return out


_FAST = {"nsz", "arcp", "contract", "afn", "reassoc"}  # fast-math without no-nan / no-inf (buffers hold inf)


@njit(cache=True, nogil=True)
def ground_t(o, dirs, t_max):  # pragma: no cover
    """(N,) distance to the ground plane z = 0 along each ray (inf when upward or beyond t_max)."""
    t = np.full(dirs.shape[0], np.inf)
    for i in range(dirs.shape[0]):
        if dirs[i, 2] < -1e-9:
            ti = -o[2] / dirs[i, 2]
            if ti <= t_max:
                t[i] = ti
    return t


@njit(cache=True, nogil=True, inline="always")
def _slab(lo, h, d):  # pragma: no cover
    """Entry / exit ray parameters of the slab |x| <= h for a ray x = lo + t d (empty: ta > tb)."""
    if abs(d) < 1e-12:
        return (-1e30, 1e30) if abs(lo) <= h else (1e30, -1e30)
    inv = 1.0 / d
    ta, tb = (-h - lo) * inv, (h - lo) * inv
    return (ta, tb) if ta <= tb else (tb, ta)


@njit(cache=True, nogil=True, fastmath=_FAST)
def cast_boxes(o, dirs, ncols, r0, r1, c0, c1, cen, rot, half, t_buf, id_buf, face_buf, t_min):  # pragma: no cover
    """Nearest box hit per ray (updates t_buf / id_buf / face_buf in place).

    o (3,) ray origin; dirs (N, 3) unit directions on a grid of `ncols` columns; r0..c1 (B,) ray-grid
    rectangle of each box (0 <= c0 < ncols, c1 <= c0 + ncols); face = 2 k + (1 if the +k face);
    t_min (B,) a lower bound of each box's distance: rays already hitting something nearer skip the box
    (pass the boxes sorted near to far to make this occlusion culling effective).
    """
    for b in range(cen.shape[0]):
        q0, q1, q2 = o[0] - cen[b, 0], o[1] - cen[b, 1], o[2] - cen[b, 2]
        a00, a01, a02 = rot[b, 0, 0], rot[b, 0, 1], rot[b, 0, 2]
        a10, a11, a12 = rot[b, 1, 0], rot[b, 1, 1], rot[b, 1, 2]
        a20, a21, a22 = rot[b, 2, 0], rot[b, 2, 1], rot[b, 2, 2]
        h0, h1, h2 = half[b, 0], half[b, 1], half[b, 2]
        l0 = a00 * q0 + a10 * q1 + a20 * q2  # o' = R^T (o - c)
        l1 = a01 * q0 + a11 * q1 + a21 * q2
        l2 = a02 * q0 + a12 * q1 + a22 * q2
        if abs(l0) <= h0 and abs(l1) <= h1 and abs(l2) <= h2:
            continue  # the origin is inside this box
        tb_min = t_min[b]
        for r in range(r0[b], r1[b]):
            for cc in range(c0[b], c1[b]):  # 0 <= c0 < ncols, c1 <= c0 + ncols (wraps once at most)
                i = r * ncols + (cc if cc < ncols else cc - ncols)
                if t_buf[i] <= tb_min:
                    continue
                dx, dy, dz = dirs[i, 0], dirs[i, 1], dirs[i, 2]
                d0 = a00 * dx + a10 * dy + a20 * dz  # d' = R^T d
                d1 = a01 * dx + a11 * dy + a21 * dz
                d2 = a02 * dx + a12 * dy + a22 * dz
                ta0, tb0 = _slab(l0, h0, d0)
                ta1, tb1 = _slab(l1, h1, d1)
                ta2, tb2 = _slab(l2, h2, d2)
                tn, ax, dk = ta0, 0, d0
                if ta1 > tn:
                    tn, ax, dk = ta1, 1, d1
                if ta2 > tn:
                    tn, ax, dk = ta2, 2, d2
                tf = min(tb0, tb1, tb2)
                if tn > tf or tn <= 0.0 or tn >= t_buf[i]:
                    continue
                t_buf[i] = tn
                id_buf[i] = b
                face_buf[i] = 2 * ax + (1 if dk < 0 else 0)


@njit(cache=True, nogil=True, fastmath=_FAST)
def shade(o, dirs, t_buf, id_buf, face_buf, cen, rot, albedo, emit, kind, tex, tex0, palette, tunnels,
          lp, out):  # pragma: no cover
    """Linear HDR radiance per ray into out (N, 3). See ``idvs.sensors.camera`` for the equations.

    tex0 = (x0, y0, res); tunnels (T, 8) = cx, cy, cos, sin, half_len, half_w_inner, height, half_w_outer;
    lp = light parameters packed by ``LightParams.pack`` (read by the ``LP_*`` slots).
    """
    sx, sy, sz = lp[LP_SUN_DIR], lp[LP_SUN_DIR + 1], lp[LP_SUN_DIR + 2]
    e_sun, e_sky = lp[LP_SUN_IRRADIANCE], lp[LP_SKY_IRRADIANCE]
    e_street, st_sp, st_sig = lp[LP_STREET_IRRADIANCE], lp[LP_STREET_SPACING_M], lp[LP_STREET_SIGMA_M]
    e_tun, tun_sp, ramp = lp[LP_TUNNEL_IRRADIANCE], lp[LP_TUNNEL_SPACING_M], lp[LP_TUNNEL_RAMP_M]
    hx, hy, hz = lp[LP_HEAD_POS], lp[LP_HEAD_POS + 1], lp[LP_HEAD_POS + 2]
    fx, fy, fz = lp[LP_HEAD_DIR], lp[LP_HEAD_DIR + 1], lp[LP_HEAD_DIR + 2]
    e_head, head_cos = lp[LP_HEAD_INTENSITY], lp[LP_HEAD_COS_HALF]
    halo_gain, halo_w = lp[LP_HALO_GAIN], lp[LP_HALO_WIDTH_RAD]
    disk_l, disk_cos = lp[LP_DISK_RADIANCE], lp[LP_DISK_COS_RADIUS]
    win_emit, sun_raw, head_d0 = lp[LP_WINDOW_RADIANCE], lp[LP_SUN_SKY], lp[LP_HEAD_D0_M]
    th, tw = tex.shape[0], tex.shape[1]
    for i in range(dirs.shape[0]):
        dx, dy, dz = dirs[i, 0], dirs[i, 1], dirs[i, 2]
        t = t_buf[i]
        b = id_buf[i]
        if b < 0 and not t < 1e20:  # sky: gradient from horizon to zenith, sun disk and halo
            el = max(dz, 0.0) ** 0.5
            cosang = dx * sx + dy * sy + dz * sz
            halo = 0.0
            if sun_raw > 0:
                ang = np.arccos(min(1.0, max(-1.0, cosang)))
                halo = sun_raw * halo_gain * np.exp(-ang / halo_w)
                if cosang > disk_cos:
                    halo += disk_l * sun_raw
            for ch in range(3):
                hor = lp[LP_SKY_HORIZON_RGB + ch]
                out[i, ch] = e_sky * (hor + (lp[LP_SKY_ZENITH_RGB + ch] - hor) * el) + halo
            continue
        px, py, pz = o[0] + t * dx, o[1] + t * dy, o[2] + t * dz
        em0 = em1 = em2 = 0.0
        if b < 0:  # ground
            nx, ny, nz = 0.0, 0.0, 1.0
            col = int((px - tex0[0]) / tex0[2])
            row = int((py - tex0[1]) / tex0[2])
            m = tex[row, col] if 0 <= row < th and 0 <= col < tw else 0
            a0, a1, a2 = palette[m, 0], palette[m, 1], palette[m, 2]
        else:
            k = face_buf[i] // 2
            sg = 1.0 if face_buf[i] % 2 == 1 else -1.0
            nx, ny, nz = sg * rot[b, 0, k], sg * rot[b, 1, k], sg * rot[b, 2, k]
            a0, a1, a2 = albedo[b, 0], albedo[b, 1], albedo[b, 2]
            em0, em1, em2 = emit[b, 0], emit[b, 1], emit[b, 2]
            if kind[b] == 2 and (k != 0 or sg < 0.0):  # a signal lamp's sides and back: its housing
                em0 = em1 = em2 = 0.0
            if kind[b] == 1 and k != 2:  # facade: windows on a 3.5 m x 3.2 m grid above 1 m
                u = (px - cen[b, 0]) * rot[b, 0, 1 - k] + (py - cen[b, 1]) * rot[b, 1, 1 - k]
                fu, fz = u / 3.5 - np.floor(u / 3.5), pz / 3.2 - np.floor(pz / 3.2)
                if pz > 1.0 and 0.2 < fu < 0.8 and 0.3 < fz < 0.85:
                    a0, a1, a2 = 0.04, 0.05, 0.06
                    if (int(np.floor(u / 3.5)) * 7 + int(np.floor(pz / 3.2)) * 3 + b) % 4 == 0:
                        em0, em1, em2 = win_emit, win_emit * 0.85, win_emit * 0.6
        # outdoor irradiance: sky dome (1 + n_z) / 2, sun n.s, street-light pools, ego headlights
        e_out = e_sky * 0.5 * (1.0 + nz) + e_sun * max(0.0, nx * sx + ny * sy + nz * sz)
        if e_street > 0:
            ddx = px - st_sp * np.floor(px / st_sp + 0.5)
            ddy = py - st_sp * np.floor(py / st_sp + 0.5)
            e_out += e_street * (0.2 + 0.8 * np.exp(-(ddx * ddx + ddy * ddy) / (2 * st_sig * st_sig)))
        if e_head > 0:
            lx, ly, lz = px - hx, py - hy, pz - hz
            d2 = lx * lx + ly * ly + lz * lz
            dd = d2 ** 0.5 + 1e-9
            c = (lx * fx + ly * fy + lz * fz) / dd
            if c > head_cos:
                cosn = -(lx * nx + ly * ny + lz * nz) / dd
                if cosn > 0:
                    e_out += e_head * (c - head_cos) / (1 - head_cos) * cosn / (d2 + head_d0 * head_d0)
        e = e_out
        for j in range(tunnels.shape[0]):  # inside a tunnel: lamps only, daylight fades in at the mouths
            qx, qy = px - tunnels[j, 0], py - tunnels[j, 1]
            a = qx * tunnels[j, 2] + qy * tunnels[j, 3]
            lat = -qx * tunnels[j, 3] + qy * tunnels[j, 2]
            if abs(a) < tunnels[j, 4] - 0.01 and abs(lat) < tunnels[j, 7] - 0.01 and pz < tunnels[j, 6] + 0.01:
                ph = (a / tun_sp - np.floor(a / tun_sp) - 0.5) * tun_sp
                e_in = e_tun * (0.35 + 0.65 * np.exp(-ph * ph / 8.0)) * (0.6 + 0.4 * nz * nz + 0.4 * max(0.0, -nz))
                mix = np.exp(-(tunnels[j, 4] - abs(a)) / ramp)
                e = e_in + mix * e_out
                break
        out[i, 0] = a0 * e + em0
        out[i, 1] = a1 * e + em1
        out[i, 2] = a2 * e + em2


# ---------------------------------------------------------------------------------- ground texture
class GroundTexture:
    """(h, w) uint8 material index over the town, rows = y from ymin upwards (like LayoutRaster)."""

    def __init__(self, town) -> None:
        r = town.raster
        self.x0, self.y0, self.res = float(r.xmin), float(r.ymin), TEX_RES
        tex = np.full((r.h, r.w), MAT["grass"], np.uint8)
        tex[r.obstacle > 0] = MAT["lot"]
        tex[r.sidewalk > 0] = MAT["sidewalk"]
        kerb = cv2.dilate(r.drivable, np.ones((3, 3), np.uint8)) & r.sidewalk
        tex[kerb > 0] = MAT["kerb"]
        tex[r.drivable > 0] = MAT["asphalt"]
        tex[r.parking > 0] = MAT["parking"]
        self.tex = tex
        for t in town.tunnels:  # the tunnel floor is paved from wall to wall
            cv2.fillConvexPoly(tex, self._px(np.asarray(t["polygon"], float)), MAT["asphalt"], cv2.LINE_8, shift=4)
        for ln in town.lanes:
            if ln.kind != "road":
                continue
            for side, lt in zip((-1.0, 1.0), ln.hw_lane.line_types, strict=True):  # (inner = left, outer = right)
                if int(lt) == 0:
                    continue
                rn = np.stack([np.sin(ln.heading), -np.cos(ln.heading)], 1)  # right normal
                pts = ln.pts + rn * (side * ln.width / 2)
                yellow = int(lt) == 2 and ln.k == 0 and side < 0
                mat = MAT["yellow"] if yellow else MAT["white"]
                if int(lt) == 2:
                    self._line(pts, mat)
                else:
                    on = (ln.s % DASH_PERIOD_M) < DASH_ON_M
                    starts = np.flatnonzero(on & ~np.r_[False, on[:-1]])
                    for s0 in starts:
                        e = s0
                        while e + 1 < len(on) and on[e + 1]:
                            e += 1
                        self._line(pts[s0:e + 1], mat)
        for jn in town.junctions:
            for a in jn.arms.values():
                if a.stop_line is not None and a.control in ("signal", "stop"):
                    self._line(a.stop_line, MAT["white"], thickness=2)
                if a.crosswalk is not None:
                    self._zebra(a.crosswalk)

    def _px(self, pts: np.ndarray) -> np.ndarray:
        return np.round(np.stack([(pts[:, 0] - self.x0) / self.res, (pts[:, 1] - self.y0) / self.res], 1)
                        * 16).astype(np.int32)

    def _line(self, pts: np.ndarray, mat: int, thickness: int = 1) -> None:
        if len(pts) >= 2:
            cv2.polylines(self.tex, [self._px(pts)], False, int(mat), thickness, cv2.LINE_8, shift=4)

    def _zebra(self, poly: np.ndarray) -> None:
        """Stripes parallel to the traffic direction (poly[0] -> poly[1]) across the crossing."""
        along = poly[1] - poly[0]  # along traffic (crosswalk depth)
        across = poly[3] - poly[0]
        n = max(int(np.linalg.norm(across) / ZEBRA_M), 1)
        for k in range(0, n, 2):
            a0, a1 = poly[0] + across * (k / n), poly[0] + across * (min(k + 1, n) / n)
            q = np.stack([a0, a0 + along, a1 + along, a1])
            cv2.fillConvexPoly(self.tex, self._px(q), MAT["white"], cv2.LINE_8, shift=4)


_TEXTURES: dict[int, GroundTexture] = {}
_STATIC: dict[int, tuple[Boxes, np.ndarray]] = {}


def ground_texture(town) -> GroundTexture:
    if id(town) not in _TEXTURES:
        _TEXTURES[id(town)] = GroundTexture(town)
    return _TEXTURES[id(town)]


def static_scene(town, tunnel_lamp_spacing: float, tunnel_lamp_radiance: float) -> tuple[Boxes, np.ndarray]:
    """Buildings, tunnel walls / ceilings / lamps (cached per town) and the (T, 8) tunnel volume table."""
    key = id(town)
    if key not in _STATIC:
        b = town.buildings
        rng = np.random.default_rng(0)
        tint = (0.18 + 0.25 * rng.random((len(b), 1))) * np.array([1.0, 0.95, 0.85])
        parts = [make_boxes(b[:, 0], b[:, 1], 0.0, b[:, 2], b[:, 3], b[:, 4], b[:, 5], 0.3, kind=KIND_FACADE,
                            refl=0.4)]
        parts[0].albedo[:] = tint
        vol = []
        for t in town.tunnels:
            w = t["walls"]
            parts.append(make_boxes(w[:, 0], w[:, 1], 0.0, w[:, 2], w[:, 3], w[:, 4], w[:, 5], (0.35, 0.34, 0.3),
                                    refl=0.4))
            mid = w[:, :2].mean(0)
            hw_out = float(t["half_width"]) + 0.8
            L, h = float(w[0, 3]), float(t["height"])
            parts.append(make_boxes(mid[0], mid[1], h, t["yaw"], L, 2 * hw_out, 0.6, (0.3, 0.3, 0.28), refl=0.4))
            n = int(L // tunnel_lamp_spacing)
            s = (np.arange(n) - (n - 1) / 2) * tunnel_lamp_spacing
            u = np.array([np.cos(t["yaw"]), np.sin(t["yaw"])])
            parts.append(make_boxes(mid[0] + s * u[0], mid[1] + s * u[1], h - 0.12, t["yaw"], 1.2, 0.3, 0.12,
                                    (0.8, 0.8, 0.7), emit=np.array([1.0, 0.85, 0.6]) * tunnel_lamp_radiance))
            vol.append([mid[0], mid[1], u[0], u[1], L / 2, float(t["half_width"]), h, hw_out])
        _STATIC[key] = (Boxes.cat(parts), np.array(vol, float).reshape(-1, 8))
    return _STATIC[key]


# --------------------------------------------------------------------------------- dynamic actors
def vehicle_boxes(v: np.ndarray, headlights: bool, lamp: float) -> Boxes:
    """Body, cabin (glass), axles and lamps of (n, 9) vehicle rows (``VehicleCol``: id, x, y [m], yaw [rad],
    length, width [m], speed [m/s], static, height [m])."""
    if len(v) == 0:
        return Boxes.empty()
    x, y, yaw = v[:, VehicleCol.X], v[:, VehicleCol.Y], v[:, VehicleCol.YAW]
    L, W, H = v[:, VehicleCol.LENGTH], v[:, VehicleCol.WIDTH], v[:, VehicleCol.HEIGHT]
    c, s = np.cos(yaw), np.sin(yaw)
    paint = np.abs(np.sin(np.outer(v[:, VehicleCol.ID] * 12.9898, [1.0, 1.7, 2.3]))) * 0.6 + 0.05  # colour from id
    truck = H > 2.5
    body_top = np.where(truck, H, 0.55 * H + 0.1)
    body = make_boxes(x, y, 0.3, yaw, L, W, body_top - 0.3, 0.3, refl=0.6)
    body.albedo[:] = paint
    cab_l = np.where(truck, 0.0, 0.5 * L)
    off = -0.08 * L
    cab = make_boxes(x + off * c, y + off * s, body_top, yaw, cab_l, 0.9 * W, np.maximum(H - body_top, 0.01),
                     (0.05, 0.06, 0.08), refl=0.3)
    cab = cab.select(~truck)
    ax = np.concatenate([np.full(len(v), 0.33), np.full(len(v), -0.33)])
    c2, s2, L2, W2 = np.tile(c, 2), np.tile(s, 2), np.tile(L, 2), np.tile(W, 2)
    axles = make_boxes(np.tile(x, 2) + ax * L2 * c2, np.tile(y, 2) + ax * L2 * s2, 0.0, np.tile(yaw, 2), 0.65,
                       0.98 * W2, 0.6, (0.02, 0.02, 0.02), refl=0.1)
    # lamps: (front, rear) x (right, left) corners; head- / tail-lights emit when headlights are on
    fwd = np.repeat([0.5, 0.5, -0.5, -0.5], len(v))
    lat = np.repeat([-0.35, 0.35, -0.35, 0.35], len(v)) * np.tile(W, 4)
    c4, s4, L4 = np.tile(c, 4), np.tile(s, 4), np.tile(L, 4)
    front = fwd > 0
    alb = np.where(front[:, None], np.float32(0.9), np.array([0.5, 0.03, 0.03], np.float32))
    lamps = make_boxes(np.tile(x, 4) + fwd * L4 * c4 - lat * s4, np.tile(y, 4) + fwd * L4 * s4 + lat * c4, 0.6,
                       np.tile(yaw, 4), 0.08, 0.3, 0.15, alb, refl=0.9)
    if headlights:
        lamps.emit[:] = np.where(front[:, None], np.array([1.0, 0.95, 0.85]), np.array([0.3, 0.006, 0.006])) * lamp
    speed = v[:, VehicleCol.SPEED]
    vel = np.stack([speed * c, speed * s, np.zeros(len(v))], 1)  # (n, 3) [m/s] along the heading
    body.vel[:], cab.vel[:], axles.vel[:], lamps.vel[:] = vel, vel[~truck], np.tile(vel, (2, 1)), np.tile(vel, (4, 1))
    return Boxes.cat([body, cab, axles, lamps])


def pedestrian_boxes(p: np.ndarray) -> Boxes:
    """Torso, head, arms and legs of (m, 7) pedestrian rows (``PedestrianCol``); limbs swing with the gait.

    Leg pitch = +-A sin(2 pi phase) with A = 0.45 rad when walking (speed > 0), arms opposite at A / 2;
    the gait phase is in cycles, [0, 1) (``idvs.sim.pedestrians``).
    """
    if len(p) == 0:
        return Boxes.empty()
    x, y, yaw = p[:, PedestrianCol.X], p[:, PedestrianCol.Y], p[:, PedestrianCol.YAW]
    v, ph = p[:, PedestrianCol.SPEED], p[:, PedestrianCol.PHASE]
    c, s = np.cos(yaw), np.sin(yaw)
    cloth = np.abs(np.sin(np.outer(p[:, PedestrianCol.ID] * 78.233, [1.0, 1.3, 1.9]))) * 0.45 + 0.05
    swing = np.where(v > 0.05, 0.45, 0.0) * np.sin(2 * np.pi * ph)
    torso = make_boxes(x, y, 0.85, yaw, 0.28, 0.45, 0.6, 0.3, refl=0.4)
    torso.albedo[:] = cloth
    parts = [torso, make_boxes(x, y, 1.47, yaw, 0.22, 0.2, 0.24, (0.55, 0.4, 0.3), refl=0.4)]
    for side in (-1.0, 1.0):
        for z_j, lat, ln, amp, alb in ((0.85, 0.12, 0.85, 1.0, (0.1, 0.1, 0.15)), (1.42, 0.29, 0.62, -0.5, None)):
            th = side * amp * swing
            jx, jy = x - side * lat * s, y + side * lat * c  # joint (hip / shoulder)
            # limb hangs from the joint: centre = joint + R (0, 0, -ln / 2), R = Rz(yaw) Ry(th)
            cx_ = jx - np.sin(th) * ln / 2 * c
            cy_ = jy - np.sin(th) * ln / 2 * s
            cz_ = z_j - np.cos(th) * ln / 2
            limb = make_boxes(cx_, cy_, 0.0, yaw, 0.13, 0.13, ln, 0.3, refl=0.4, pitch=th, zc=cz_)
            limb.albedo[:] = cloth if alb is None else alb
            parts.append(limb)
    vel = np.stack([v * c, v * s, np.zeros(len(p))], 1)  # (m, 3) [m/s] walking velocity (limb swing ignored)
    for part in parts:
        part.vel[:] = vel
    return Boxes.cat(parts)


LAMP_RGB = {0: (1.0, 0.06, 0.02), 1: (1.0, 0.55, 0.0), 2: (0.1, 1.0, 0.35)}  # red, yellow, green
LAMP_DZ_M = {0: 0.33, 1: 0.0, 2: -0.33}  # [m] each lamp's centre above the signal head's centre
LAMP_SIZE_M = 0.26  # [m] side of a lamp's square face
LAMP_FACE_M = 0.19  # [m] lamps' offset from the head's centre towards the traffic they face


def signal_boxes(lights: np.ndarray, signs: np.ndarray, lamp: float, face_only: bool = False) -> Boxes:
    """Poles, heads and the three lamps (only the lit one emits; with `face_only` only from its face, towards
    the traffic it faces) of traffic lights (``LightCol`` rows); stop-sign poles and plates (``SignCol`` rows)."""
    parts = []
    if len(lights):
        u = DIRS[lights[:, LightCol.ARM].astype(int)]  # (k, 2) the head faces traffic arriving on its arm: +u
        yaw = np.arctan2(u[:, 1], u[:, 0])
        hx, hy, hz = lights[:, LightCol.HEAD_X], lights[:, LightCol.HEAD_Y], lights[:, LightCol.HEAD_Z]
        state = lights[:, LightCol.STATE].astype(int)
        parts.append(make_boxes(hx - 0.3 * u[:, 0], hy - 0.3 * u[:, 1], 0.0, yaw, 0.18, 0.18, hz + 0.6, (0.2,) * 3))
        parts.append(make_boxes(hx, hy, 0.0, yaw, 0.35, 0.4, 1.1, (0.03,) * 3, zc=hz))
        for st, dz in LAMP_DZ_M.items():
            rgb = np.array(LAMP_RGB[st], np.float32)
            bx = make_boxes(hx + LAMP_FACE_M * u[:, 0], hy + LAMP_FACE_M * u[:, 1], 0.0, yaw, 0.04, LAMP_SIZE_M,
                            LAMP_SIZE_M, rgb * 0.15,
                            zc=hz + dz, refl=0.9, kind=KIND_LAMP_FACE if face_only else KIND_PLAIN)
            bx.emit[:] = (state == st)[:, None] * rgb * lamp
            parts.append(bx)
    if len(signs):
        u = DIRS[signs[:, SignCol.ARM].astype(int)]
        yaw = np.arctan2(u[:, 1], u[:, 0])
        sx, sy, sz = signs[:, SignCol.SIGN_X], signs[:, SignCol.SIGN_Y], signs[:, SignCol.SIGN_Z]
        parts.append(make_boxes(sx - 0.05 * u[:, 0], sy - 0.05 * u[:, 1], 0.0, yaw, 0.07, 0.07, sz, (0.4,) * 3))
        parts.append(make_boxes(sx, sy, 0.0, yaw, 0.04, 0.75, 0.75, (0.6, 0.03, 0.03), zc=sz + 0.2, refl=0.9))
    return Boxes.cat(parts)


# ------------------------------------------------------------------------------------------ scene
@dataclass
class Scene:
    """Everything a sensor sees at one instant (built once per step, shared by all sensors)."""

    boxes: Boxes
    tunnels: np.ndarray  # (T, 8) tunnel volumes, see `shade`
    texture: GroundTexture
    lighting: object  # idvs.sim.lighting.LightingState
    ego_pose: tuple[float, float, float]  # x, y [m], yaw [rad] world frame
    ego_length: float  # [m]
    t: float  # [s]


def assemble_scene(town, gt, lamp: float, tunnel_lamp: float, tunnel_spacing: float, radius: float = 150.0,
                   lamp_face_only: bool = False) -> Scene:
    """Static town boxes within `radius` plus this step's vehicles (moving and static), pedestrians, signals
    and signs from `gt`, the world's GroundTruth (sensor-internal use only: it never reaches an agent)."""
    base, vol = static_scene(town, tunnel_spacing, tunnel_lamp)
    ex, ey = gt.ego.x, gt.ego.y
    near = np.hypot(base.centre[:, 0] - ex, base.centre[:, 1] - ey) - np.hypot(base.half[:, 0], base.half[:, 1])
    head = bool(gt.lighting.params.headlights or gt.lighting.in_tunnel)
    boxes = Boxes.cat([base.select(near < radius), vehicle_boxes(gt.vehicles, head, lamp),
                       pedestrian_boxes(gt.pedestrians), signal_boxes(gt.lights, gt.stop_signs, lamp, lamp_face_only)])
    return Scene(boxes, vol, ground_texture(town), gt.lighting, (gt.ego.x, gt.ego.y, gt.ego.yaw), gt.ego_size[0],
                 gt.t)


def near_bound(boxes: Boxes, origin: np.ndarray) -> np.ndarray:
    """(B,) lower bound of the distance from `origin` to each box: |c - o| - |h|, at least 0."""
    return np.maximum(np.linalg.norm(boxes.centre - origin, axis=1) - np.linalg.norm(boxes.half, axis=1), 0.0)
