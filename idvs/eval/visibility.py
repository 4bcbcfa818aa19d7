"""Which pedestrians and vehicles the RGB cameras and the DVS can see, per lighting condition (issue 9).

    idvs profile visibility --suite adverse --seeds 11,12 --every 5 --json vis.json --figure vis.png

The expert drives each route of the suite; the rig's cameras (RGB and DVS of each pose share one render)
are read every step, and every ``every``-th step each camera's objects are measured. An *observation* is
one object seen by one camera at one measured step (an object in two overlapping cameras counts twice).
This module holds the measurement and the rules, as pure functions over arrays; the drive is
``idvs.eval.visibility_run``, the table / JSON / figure ``idvs.eval.visibility_report``.

Object pixels. The id buffer is a ray cast (``render.cast_boxes``, as the camera renders) of the actors'
render boxes (``render.vehicle_boxes`` / ``pedestrian_boxes``, with a box -> actor map from
``actors.owned_boxes``), with the town's static boxes, signal poles and the ground as occluders,
at the frame's instant (a motion-blurred image smears the object beyond it). An object is in a camera's view
when it is within ``max_range_m`` of the camera (ground-plane distance to its centre) and at least
``min_pixels`` of its pixels are visible. Its surround is the ring of width ``ring_px`` around the
bounding rectangle of those pixels (clipped to the image; the object's pixels all lie inside the
rectangle, so the ring holds none of them); an observation whose ring has < ``min_pixels`` pixels is
dropped (an object filling the image).

RGB, on the 8-bit luminance ``Y = 0.2126 R + 0.7152 G + 0.0722 B`` of the image (Rec. 709 weights)::

    CNR = |mu_o - mu_s| / sigma_n,   sigma_n^2 = mean_{o u s} (Y - Y')^2 / 2 + 1 / 12     rgb visible iff CNR > 3

with means over the object (o) and its ring (s), and sigma_n the sensor's *temporal* noise there: Y' is a
second, independent read-out of the same exposure (``SensorSuite.resample``), so (Y - Y') / sqrt(2) is pure
shot + read + quantisation noise at the gain of that frame; 1/12 LSB^2 (8-bit quantisation) keeps a
noise-free (saturated) pair finite. The scene's own texture does not count as noise: a spatial standard
deviation would call a car with dark windows "invisible" at noon (tried: 1 % of noon objects pass).
``saturated`` = the fraction of the object's pixels with any channel at 255.

DVS, on the events of the step (the interval since the previous read)::

    dvs visible iff n_o >= dvs_min_events  and  n_o / |o| >= dvs_density_ratio * n_s / |s|

(``n`` events, ``|.|`` pixels), so that noise events spread evenly over the image do not count as seeing.
``dvs_visible`` uses the adjacent ring s above (the issue's literal rule). A moving object's own edge fires
just outside its silhouette too (the background it uncovers or covers within the step), so that ring holds
the object's events as well and the ratio test rejects objects the DVS does see; ``dvs_visible_guard``
applies the same test against a guarded ring g: the ``ring_px`` wide ring that starts ``dvs_guard_px``
outside the bounding rectangle (ours: about one step's image motion of a near object). Both are reported.

Conditions (``CONDITIONS``; a camera frame may belong to several, its observations count in each):

* ``tunnel``: the camera is inside a tunnel (route distance, camera offset included); then no other.
  Otherwise (camera outdoors):
* ``noon`` / ``dusk`` / ``night``: the route segment's outdoor preset (``LightingState.base_preset``).
  The ``glare`` preset (a low sun) is none of the three.
* ``glare``: the sun above the horizon and within ``glare_deg`` of the camera's optical axis (any preset).
* ``tunnel_exit``: less than ``tunnel_exit_s`` since the camera left a tunnel (step resolution, 50 ms).
* ``night_headlights``: ``night``, and an oncoming vehicle's headlights in the camera's view: a traffic
  vehicle (not parked) within ``headlight_range_m`` whose front centre (lamp height) projects into the
  image in front of the camera, the camera within ``oncoming_cone_deg`` of its heading (no occlusion test).

The worst moment of a condition is its camera frame with the lowest RGB visible fraction among those
where the DVS sees at least one object (ties: more DVS-visible, then more objects); if the DVS sees
nothing in any frame of that condition, the frame with the lowest RGB fraction.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from idvs.configio import CONFIG_DIR, ConfigError, load
from idvs.sensors.camera import Intrinsics, luminance, project
from idvs.sim.lighting import LightingPreset, LightingState
from idvs.sim.types import VehicleCol

KIND_VEHICLE, KIND_PEDESTRIAN = 0, 1
LAMP_Z_M = 0.7  # [m] height of the point tested for "headlights in view" (the lamps of render.vehicle_boxes)
QUANT_VAR = 1.0 / 12.0  # [LSB^2] variance of uniform 8-bit quantisation noise: the CNR's noise floor

CONDITIONS = ("noon", "dusk", "night", "glare", "tunnel", "tunnel_exit", "night_headlights")
_BIT = {c: 1 << i for i, c in enumerate(CONDITIONS)}
OUTDOOR_PRESETS = ("noon", "dusk", "night")


@dataclass(frozen=True)
class VisibilityConfig:
    """Thresholds and rules (sources in configs/eval/visibility.yaml)."""

    max_range_m: float = 30.0
    cnr_visible: float = 3.0
    dvs_min_events: int = 5
    dvs_density_ratio: float = 3.0
    min_pixels: int = 12
    ring_px: int = 3
    dvs_guard_px: int = 4
    glare_deg: float = 30.0
    tunnel_exit_s: float = 2.0
    headlight_range_m: float = 50.0
    oncoming_cone_deg: float = 60.0
    occluder_margin_m: float = 10.0

    def __post_init__(self) -> None:
        if self.min_pixels < 1 or self.ring_px < 1 or self.dvs_min_events < 1:
            raise ConfigError(f"min_pixels, ring_px and dvs_min_events must be >= 1: {self}")


def load_visibility_config(path: str | Path | None = None) -> VisibilityConfig:
    return load(VisibilityConfig, path or CONFIG_DIR / "eval" / "visibility.yaml")


# ------------------------------------------------------------------------------ per-frame measurement
@dataclass(frozen=True)
class ObjectStats:
    """The objects of one camera frame with >= min_pixels visible pixels (n of them)."""

    actor: np.ndarray  # (n,) int64 value of the object in the id buffer
    pixels: np.ndarray  # (n,) int64 visible pixels of the object
    ring_pixels: np.ndarray  # (n,) int64 pixels of its surround ring
    rect: np.ndarray  # (n, 4) int64 r0, r1, c0, c1 bounding rectangle of its pixels (r1, c1 exclusive)
    cnr: np.ndarray  # (n,) float64 contrast-to-noise ratio of the 8-bit luminance, object vs ring
    saturated: np.ndarray  # (n,) float64 fraction of its pixels with a channel at 255
    events: np.ndarray  # (n,) int64 DVS events on its pixels in the step
    ring_events: np.ndarray  # (n,) int64 DVS events on its ring
    rgb_visible: np.ndarray  # (n,) bool CNR > cnr_visible
    dvs_visible: np.ndarray  # (n,) bool events >= dvs_min_events and density >= ratio x ring density
    dvs_visible_guard: np.ndarray  # (n,) bool the same against the guarded ring (dvs_guard_px outside)


def _integral(a: np.ndarray) -> np.ndarray:
    """(C, H, W) -> (C, H + 1, W + 1) summed-area tables with a zero first row / column."""
    s = np.zeros((a.shape[0], a.shape[1] + 1, a.shape[2] + 1))
    s[:, 1:, 1:] = a.cumsum(1).cumsum(2)
    return s


def _rect_sum(s: np.ndarray, r0, r1, c0, c1) -> np.ndarray:
    """(C, n) sums of each channel over the rectangles [r0, r1) x [c0, c1)."""
    return s[:, r1, c1] - s[:, r0, c1] - s[:, r1, c0] + s[:, r0, c0]


def measure_objects(image: np.ndarray, event_count: np.ndarray, ids: np.ndarray, cfg: VisibilityConfig,
                    image2: np.ndarray) -> ObjectStats:
    """CNR, saturation and DVS events of every object of the id buffer (see the module docstring).

    image (H, W, 3) uint8 RGB; image2 the same frame read out again with independent noise; event_count
    (H, W) events per pixel in the step; ids (H, W) int, >= 0 the object seen at the pixel, -1 none.
    Objects with < min_pixels pixels or a ring < min_pixels are left out.
    """
    h, w = ids.shape
    if image.shape[:2] != (h, w) or event_count.shape != (h, w) or image2.shape != image.shape:
        raise ValueError(f"image {image.shape}, image2 {image2.shape}, events {event_count.shape} and ids "
                         f"{ids.shape} differ in size")
    y = luminance(image.astype(np.float64))  # (H, W) 8-bit luminance
    d2 = (y - luminance(image2.astype(np.float64))) ** 2 / 2  # (H, W) temporal noise variance estimate
    sat = (image == 255).any(-1)
    ev = event_count.astype(np.float64)
    flat = ids.ravel()
    sel = np.flatnonzero(flat >= 0)
    k = flat[sel].astype(np.int64)
    n_ids = int(k.max()) + 1 if k.size else 0
    px = np.bincount(k, minlength=n_ids)
    rows, cols = np.divmod(sel, w)
    r0, c0 = np.full(n_ids, h), np.full(n_ids, w)
    r1, c1 = np.zeros(n_ids, np.int64), np.zeros(n_ids, np.int64)
    np.minimum.at(r0, k, rows)
    np.minimum.at(c0, k, cols)
    np.maximum.at(r1, k, rows + 1)
    np.maximum.at(c1, k, cols + 1)
    yf, ef = y.ravel()[sel], ev.ravel()[sel]
    obj = np.stack([np.bincount(k, yf, n_ids), np.bincount(k, d2.ravel()[sel], n_ids),
                    np.bincount(k, sat.ravel()[sel], n_ids), np.bincount(k, ef, n_ids)])  # (4, n_ids)
    table = _integral(np.stack([y, d2, np.ones_like(y), ev]))  # (4, H + 1, W + 1)
    g = cfg.ring_px
    R0, R1 = np.maximum(r0 - g, 0), np.minimum(r1 + g, h)
    C0, C1 = np.maximum(c0 - g, 0), np.minimum(c1 + g, w)
    keep = np.flatnonzero(px >= cfg.min_pixels)
    inner = _rect_sum(table, r0[keep], r1[keep], c0[keep], c1[keep])
    ring = _rect_sum(table, R0[keep], R1[keep], C0[keep], C1[keep]) - inner  # (4, n)
    ring_px = np.rint(ring[2]).astype(np.int64)
    ok = ring_px >= cfg.min_pixels
    keep, ring, ring_px = keep[ok], ring[:, ok], ring_px[ok]
    n_o = px[keep].astype(np.float64)
    mu_o, mu_s = obj[0, keep] / n_o, ring[0] / ring_px
    noise_var = (obj[1, keep] + ring[1]) / (n_o + ring_px) + QUANT_VAR  # temporal noise over o u s
    cnr = np.abs(mu_o - mu_s) / np.sqrt(noise_var)
    e_o, e_s = np.rint(obj[3, keep]).astype(np.int64), np.rint(ring[3]).astype(np.int64)
    dvs = (e_o >= cfg.dvs_min_events) & (e_o / n_o >= cfg.dvs_density_ratio * e_s / ring_px)
    a = cfg.dvs_guard_px  # the guarded ring: from a to a + g px outside the rectangle
    rk = (r0[keep], r1[keep], c0[keep], c1[keep])
    g_in = _rect_sum(table, *_grow(rk, a, h, w))
    g_ring = _rect_sum(table, *_grow(rk, a + g, h, w)) - g_in  # (4, n)
    g_px = np.maximum(g_ring[2], 1.0)
    dvs_g = (e_o >= cfg.dvs_min_events) & (e_o / n_o >= cfg.dvs_density_ratio * g_ring[3] / g_px)
    return ObjectStats(keep.astype(np.int64), px[keep], ring_px, np.stack([r0, r1, c0, c1], 1)[keep], cnr,
                       obj[2, keep] / n_o, e_o, e_s, cnr > cfg.cnr_visible, dvs, dvs_g)


def _grow(rect: tuple[np.ndarray, ...], d: int, h: int, w: int) -> tuple[np.ndarray, ...]:
    """Rectangles (r0, r1, c0, c1) grown by d px on every side, clipped to the H x W image."""
    r0, r1, c0, c1 = rect
    return np.maximum(r0 - d, 0), np.minimum(r1 + d, h), np.maximum(c0 - d, 0), np.minimum(c1 + d, w)


# --------------------------------------------------------------------------------------- conditions
@dataclass(frozen=True)
class CameraContext:
    """What decides a camera frame's conditions."""

    lighting: LightingState
    forward: np.ndarray  # (3,) unit optical axis of the camera, world frame
    in_tunnel: bool  # the camera (not the ego's centre) is inside a tunnel
    since_exit_s: float  # [s] since the camera last left a tunnel; inf if it never did, or is inside
    oncoming_headlights: bool  # an oncoming vehicle's headlights in this camera's view


def sun_direction(p: LightingPreset) -> np.ndarray:
    """(3,) unit vector towards the sun, world frame (azimuth CCW from +x)."""
    el, az = np.deg2rad(p.sun_elevation_deg), np.deg2rad(p.sun_azimuth_deg)
    return np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])


def condition_mask(ctx: CameraContext, cfg: VisibilityConfig) -> int:
    """Bit i set = the frame belongs to CONDITIONS[i] (rules in the module docstring)."""
    if ctx.in_tunnel:
        return _BIT["tunnel"]
    lt, m = ctx.lighting, 0
    if lt.base_preset in OUTDOOR_PRESETS:
        m |= _BIT[lt.base_preset]
    f = np.asarray(ctx.forward, float)
    cos_sun = float(sun_direction(lt.params) @ f) / float(np.linalg.norm(f))
    if lt.params.sun_elevation_deg > 0 and cos_sun > np.cos(np.deg2rad(cfg.glare_deg)):
        m |= _BIT["glare"]
    if ctx.since_exit_s < cfg.tunnel_exit_s:
        m |= _BIT["tunnel_exit"]
    if lt.base_preset == "night" and ctx.oncoming_headlights:
        m |= _BIT["night_headlights"]
    return m


def condition_names(mask: int) -> tuple[str, ...]:
    return tuple(c for c in CONDITIONS if mask & _BIT[c])


def camera_in_tunnel(lt: LightingState, forward_offset_m: float) -> bool:
    """Whether a camera `forward_offset_m` ahead of the ego's centre is inside a tunnel (along the route)."""
    if lt.in_tunnel:
        return lt.dist_to_tunnel_exit > forward_offset_m
    return lt.dist_to_tunnel_entry <= forward_offset_m


class TunnelExitClock:
    """Time since a camera last left a tunnel: call ``update(t, inside)`` every step, in order."""

    def __init__(self) -> None:
        self._inside = False
        self._left_t: float | None = None

    def update(self, t: float, inside: bool) -> float:
        """[s] since the last inside -> outside step; inf while inside or before the first exit."""
        if self._inside and not inside:
            self._left_t = t
        self._inside = inside
        return np.inf if inside or self._left_t is None else t - self._left_t


def oncoming_headlights(vehicles: np.ndarray, origin: np.ndarray, R: np.ndarray, intr: Intrinsics,
                        cfg: VisibilityConfig) -> bool:
    """Any traffic vehicle's front in view, facing the camera (rule in the module docstring)."""
    v = vehicles[vehicles[:, VehicleCol.STATIC] == 0]
    if len(v) == 0:
        return False
    fwd = np.stack([np.cos(v[:, VehicleCol.YAW]), np.sin(v[:, VehicleCol.YAW])], 1)  # (n, 2)
    front = v[:, [VehicleCol.X, VehicleCol.Y]] + 0.5 * v[:, VehicleCol.LENGTH, None] * fwd
    to_cam = origin[:2] - front
    d = np.linalg.norm(to_cam, axis=1)
    facing = np.einsum("ij,ij->i", to_cam, fwd) > np.cos(np.deg2rad(cfg.oncoming_cone_deg)) * d
    u, vv, depth = project(np.c_[front, np.full(len(v), LAMP_Z_M)], origin, R, intr)
    in_img = (depth > 0.1) & (u >= 0) & (u < intr.width) & (vv >= 0) & (vv < intr.height)
    return bool(np.any(facing & in_img & (d < cfg.headlight_range_m)))


# ------------------------------------------------------------------------------------------ summary
OBS_DTYPE = np.dtype([
    ("step", np.int32),  # world step of the measurement
    ("camera", np.int8),  # index into RouteVisibility.cameras
    ("kind", np.int8),  # KIND_VEHICLE | KIND_PEDESTRIAN
    ("uid", np.int64),  # the actor's ground-truth id
    ("dist_m", np.float32),  # [m] ground-plane distance camera -> actor centre
    ("pixels", np.int32),  # visible pixels
    ("cnr", np.float32),
    ("saturated", np.float32),  # fraction of its pixels with a channel at 255
    ("events", np.int32),  # DVS events on its pixels in the step
    ("ring_events", np.int32),
    ("rgb_visible", np.bool_),
    ("dvs_visible", np.bool_),
    ("dvs_visible_guard", np.bool_),
    ("conditions", np.uint8),  # bit i = CONDITIONS[i] (condition_mask)
    ("ego_speed", np.float32),  # [m/s] the ego's speed at the measurement (a DVS sees static things only in motion)
])
EGO_MOVING_MPS = 1.0  # [m/s] ours: the summary's "ego moving" split


@dataclass(frozen=True)
class ConditionSummary:
    """One condition's observations; fractions are nan when there are none."""

    objects: int  # observations (object x camera x measured step)
    rgb_visible: float  # fraction with CNR > cnr_visible
    dvs_visible: float  # fraction the DVS sees
    dvs_only: float  # fraction the DVS sees and the RGB does not
    rgb_saturated: float  # mean over observations of the saturated pixel fraction
    cnr_median: float
    dvs_visible_guard: float  # fraction the DVS sees against the guarded ring
    ego_moving: float  # fraction made while the ego moved faster than EGO_MOVING_MPS
    rgb_visible_moving: float  # rgb_visible over those observations only
    dvs_visible_moving: float  # dvs_visible over those observations only


def summarise(obs: np.ndarray) -> dict[str, ConditionSummary]:
    """CONDITIONS, then "all" (every observation, also those in no condition), from (N,) OBS_DTYPE rows."""
    out = {}
    for name in (*CONDITIONS, "all"):
        o = obs if name == "all" else obs[(obs["conditions"] & _BIT[name]) != 0]
        if len(o) == 0:
            out[name] = ConditionSummary(0, *([float("nan")] * 9))
            continue
        rgb, dvs = o["rgb_visible"], o["dvs_visible"]
        mov = o["ego_speed"] > EGO_MOVING_MPS
        nan = float("nan")
        out[name] = ConditionSummary(len(o), float(rgb.mean()), float(dvs.mean()), float((dvs & ~rgb).mean()),
                                     float(o["saturated"].mean()), float(np.median(o["cnr"])),
                                     float(o["dvs_visible_guard"].mean()), float(mov.mean()),
                                     float(rgb[mov].mean()) if mov.any() else nan,
                                     float(dvs[mov].mean()) if mov.any() else nan)
    return out
