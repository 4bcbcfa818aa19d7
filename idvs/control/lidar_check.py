"""LiDAR evidence for the density map's boxes (ours): the hybrid controller's check of a learned map.

A learned density map puts boxes where nothing stands (a phantom parked car at the kerb held a learned
agent under an emergency brake for 100 s, issue 13) and turns real parked cars across the lane (a parked
truck predicted at 2.35 rad). The LiDAR the model also reads sees both directly. For every detection whose
centre lies within ``range_m`` of the ego (ego frame, ``idvs.control.perception`` OBJ_* columns):

1. evidence: the obstacle returns (``z_min <= z <= z_max`` above the ground) inside the box footprint grown
   by ``margin_m`` on each side; fewer than ``min_points`` -> the detection is dropped;
2. heading refit (``refit_heading``, vehicles only: length >= ``vehicle_min_length``): the returns within
   ``refit_radius_m`` of the box centre define the orientation of a rectangle around them, searched over
   [0, pi/2) in ``angle_step_deg`` (the L-shape fit of Zhang et al., "Efficient L-Shape Fitting for Vehicle
   Detection Using Laser Scanners", IV 2017). ``fit: closeness`` (their closeness criterion): the angle whose
   rectangle edges the points hug, score = sum over points of 1 / max(d, ``closeness_d0_m``), d = a point's
   distance to the nearest edge; ``fit: area``: the minimum-area rectangle. The area criterion cannot tell
   an L from its hypotenuse: the visible corner of a long vehicle clipped by the radius is a right triangle,
   whose rectangle along the hypotenuse has the same area as the one along its legs (measured, session 18:
   scenario C's 8 m truck fitted at 30 deg, its box swung into the lane and held town_long route 9 under an
   emergency brake for 242 s). The box takes the rectangle axis along the longer side when one side is
   ``elongation`` times the other, else the axis nearer its own heading; of the two directions along that
   axis it keeps the one nearer its own heading.

3. free-space trim (``trim_free_space``, vehicles only): a LiDAR ray that returns from an object's near face
   has crossed empty space up to it, so a box side that faces the ego (the ego lies beyond it, box frame)
   with every return of the box (grown by ``margin_m``) farther from the ego than itself is too near: the box
   moves back along that axis until the side touches the nearest return, by at most ``trim_max_m``; never
   towards the ego. Measured, issue 13 session 21: town_short route 2's 8 m parked truck (inner edge 1.72 m
   right of the ego's centre) predicted 0.3 m into the lane, inside the corridor the collision check sweeps
   (ego half width 1.0 + 0.3 m), held the car under an emergency brake for 180 s.

4. unexplained returns (``unexplained_obstacles``, off unless ``unexplained_range_m`` > 0): obstacle returns within
   ``unexplained_range_m`` of the ego that no kept box (grown by ``margin_m``) explains are binned into
   ``unexplained_cell_m`` cells; each cell with at least ``unexplained_min_points`` returns becomes a standing
   square obstacle (the cell's size, at its returns' mean) that the controller adds to the collision checks only
   -- not to the tracker, the junction scene or the overtake. Measured, issue 13 session 21: town_long route 4,
   a pedestrian stood beside the car's front-right corner (0.6 m ahead of its centre, 1.7 m right) whom the
   density map never held; creeping out of an emergency stop into a right turn the car drove into her at 2.6
   m/s -- the LiDAR had her all along, inside the corridor the collision check sweeps.

5. free-space carving (``carve_free_space``, vehicles only; after the trim): a box part the LiDAR sees through is
   not there. Per azimuth bin of ``carve_azimuth_deg`` around the sensor (``sensor_x_m``, ``sensor_y_m``, ego
   frame) the nearest obstacle return is the range up to which every ray of that bearing crossed the body-height
   band (``z_min`` .. ``z_max``) unobstructed: a car standing there would have returned a ray at body height from
   its near face. The box footprint is sampled in ``carve_cell_m`` cells; a cell is *free* when it lies at least
   ``carve_min_range_m`` from the sensor (nearer, the lowest channel passes above a car's roof) and the nearest
   return over its bin and the two beside it lies more than ``carve_margin_m`` beyond it. Slices of cells across
   the box (then along it) are peeled off each end while at least ``carve_slice_frac`` of a slice's observable
   cells are free; a box peeled to nothing is dropped. Unlike the trim this reaches the sides that do not face
   the ego. Measured, issue 13 session 24: town_long route 4 stood 182 s (obstacle_false) in a tunnel, angled 18
   deg towards the wall, under an emergency brake from a 6.3 m box the map put on the wall ahead of a real car
   (the car's front and the wall's returns inside it kept it): its front corner reached 0.6 m into the ego's
   corridor, over road the LiDAR saw to the wall.

Detections beyond ``range_m`` (sparse returns) and every detection when no point cloud is given pass
unchanged. Pedestrians (shorter boxes) are verified but never refitted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from idvs.control.config import LidarCheckConfig
from idvs.control.perception import OBJ_HEADING, OBJ_LENGTH, OBJ_PROB, OBJ_WIDTH, OBJ_X, OBJ_Y
from idvs.sim.geometry import wrap_angle


@dataclass(frozen=True)
class LidarCheckReport:
    """What the check did to one step's detections."""

    checked: int  # detections within range
    dropped: int  # ... without LiDAR evidence
    refitted: int  # ... whose heading the L-shape fit changed by more than 0.05 rad
    carved: int = 0  # ... that free-space carving made smaller (step 5; those it peeled to nothing are dropped)


def obstacle_points(points: np.ndarray, cfg: LidarCheckConfig) -> np.ndarray:
    """(K, 2) x, y of the returns between ``z_min`` and ``z_max`` within ``range_m`` + 5 m of the ego."""
    p = np.asarray(points)
    if p.ndim != 2 or p.shape[1] < 3:
        raise ValueError(f"LiDAR points must be (N, >=3) x, y, z, got shape {p.shape}")
    z = p[:, 2]
    near = (z >= cfg.z_min) & (z <= cfg.z_max) & (np.hypot(p[:, 0], p[:, 1]) <= cfg.range_m + 5.0)
    return p[near, :2].astype(np.float64)


def points_in_box(xy: np.ndarray, box: np.ndarray, margin: float) -> np.ndarray:
    """Mask of the points inside a box (x, y, heading, length, width) grown by ``margin`` on each side."""
    c, s = math.cos(box[OBJ_HEADING]), math.sin(box[OBJ_HEADING])
    d = xy - box[[OBJ_X, OBJ_Y]]
    along, across = d[:, 0] * c + d[:, 1] * s, -d[:, 0] * s + d[:, 1] * c
    return (np.abs(along) <= box[OBJ_LENGTH] / 2 + margin) & (np.abs(across) <= box[OBJ_WIDTH] / 2 + margin)


def _candidate_axes(xy: np.ndarray, step_deg: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(angles (A,), u (K, A), v (K, A)): the points' coordinates along and across each candidate axis."""
    ang = np.deg2rad(np.arange(0.0, 90.0, step_deg))
    c, s = np.cos(ang), np.sin(ang)
    return ang, xy[:, 0:1] * c + xy[:, 1:2] * s, -xy[:, 0:1] * s + xy[:, 1:2] * c


def min_area_axes(xy: np.ndarray, step_deg: float) -> tuple[float, float, float]:
    """(angle in [0, pi/2), extent along it, extent across it) of the minimum-area rectangle around `xy`
    over the angles k * step_deg."""
    ang, u, v = _candidate_axes(xy, step_deg)
    ext_u, ext_v = u.max(0) - u.min(0), v.max(0) - v.min(0)
    k = int(np.argmin(ext_u * ext_v))
    return float(ang[k]), float(ext_u[k]), float(ext_v[k])


def closeness_axes(xy: np.ndarray, step_deg: float, d0: float) -> tuple[float, float, float]:
    """(angle, extent along it, extent across it) of the rectangle whose edges the points of `xy` lie
    closest to (Zhang et al. 2017's closeness criterion, module docstring) over the angles k * step_deg."""
    ang, u, v = _candidate_axes(xy, step_deg)
    du = np.minimum(u - u.min(0), u.max(0) - u)  # (K, A) distance to the nearer edge across u
    dv = np.minimum(v - v.min(0), v.max(0) - v)
    score = (1.0 / np.maximum(np.minimum(du, dv), d0)).sum(0)
    k = int(np.argmax(score))
    return float(ang[k]), float(u[:, k].max() - u[:, k].min()), float(v[:, k].max() - v[:, k].min())


def refit_heading(heading: float, xy: np.ndarray, cfg: LidarCheckConfig) -> float:
    """The box heading after the L-shape fit of `xy` (module docstring, step 2)."""
    a, eu, ev = closeness_axes(xy, cfg.angle_step_deg, cfg.closeness_d0_m) if cfg.fit == "closeness" \
        else min_area_axes(xy, cfg.angle_step_deg)
    axes = (a, a + math.pi / 2)
    if max(eu, ev) >= cfg.elongation * max(min(eu, ev), 1e-6):
        axis = axes[0] if eu >= ev else axes[1]
    else:
        axis = min(axes, key=lambda t: abs(wrap_angle(2 * (t - heading))))
    return min((axis, axis + math.pi), key=lambda t: abs(wrap_angle(t - heading)))


def trim_free_space(box: np.ndarray, xy: np.ndarray, margin: float, max_shift: float) -> np.ndarray:
    """The box (x, y, heading, length, width, ...) after the free-space trim (module docstring, step 3) against
    the obstacle returns `xy` (K, 2), both ego frame (the ego at the origin); a copy."""
    out = np.array(box, dtype=np.float64)
    c, s = math.cos(out[OBJ_HEADING]), math.sin(out[OBJ_HEADING])
    rel = np.asarray(xy, np.float64) - out[[OBJ_X, OBJ_Y]]
    u, v = rel[:, 0] * c + rel[:, 1] * s, -rel[:, 0] * s + rel[:, 1] * c  # box frame: along, across
    half = (out[OBJ_LENGTH] / 2, out[OBJ_WIDTH] / 2)
    inside = (np.abs(u) <= half[0] + margin) & (np.abs(v) <= half[1] + margin)
    if not inside.any():
        return out
    ego = (-out[OBJ_X] * c - out[OBJ_Y] * s, out[OBJ_X] * s - out[OBJ_Y] * c)  # the origin in box frame
    axes = ((c, s), (-s, c))
    for k, (coord, h) in enumerate(((u, half[0]), (v, half[1]))):
        if abs(ego[k]) <= h:  # the ego is not beyond this pair of sides
            continue
        side = math.copysign(1.0, ego[k])
        gap = h - float((side * coord[inside]).max())  # free space between the near side and the nearest return
        shift = min(max(gap, 0.0), max_shift)
        out[OBJ_X] -= side * shift * axes[k][0]
        out[OBJ_Y] -= side * shift * axes[k][1]
    return out


def nearest_per_bearing(xy: np.ndarray, cfg: LidarCheckConfig) -> np.ndarray:
    """(n_bins,) [m] per bearing bin of ``carve_azimuth_deg`` around the sensor, the nearest obstacle return over
    the bin and the two beside it (inf: none) -- how far every ray of that bearing crossed the body-height band
    (module docstring, step 5)."""
    width = math.radians(cfg.carve_azimuth_deg)
    nearest = np.full(max(3, int(math.ceil(2 * math.pi / width))), np.inf)
    if len(xy):
        rel = np.asarray(xy, np.float64) - (cfg.sensor_x_m, cfg.sensor_y_m)
        np.minimum.at(nearest, _bearing_bin(rel, width, len(nearest)), np.hypot(rel[:, 0], rel[:, 1]))
    return np.minimum(nearest, np.minimum(np.roll(nearest, 1), np.roll(nearest, -1)))


def _bearing_bin(rel: np.ndarray, width: float, n_bins: int) -> np.ndarray:
    return np.floor((np.arctan2(rel[:, 1], rel[:, 0]) + math.pi) / width).astype(np.int64) % n_bins


def free_cells(cells: np.ndarray, nearest: np.ndarray, cfg: LidarCheckConfig) -> tuple[np.ndarray, np.ndarray]:
    """(free, observable) masks of the ego-frame points `cells` (K, 2) given ``nearest_per_bearing`` (module
    docstring, step 5)."""
    rel = np.asarray(cells, np.float64) - (cfg.sensor_x_m, cfg.sensor_y_m)
    r = np.hypot(rel[:, 0], rel[:, 1])
    observable = r >= cfg.carve_min_range_m
    near = nearest[_bearing_bin(rel, math.radians(cfg.carve_azimuth_deg), len(nearest))]
    return observable & (near > r + cfg.carve_margin_m), observable


def _peel(free: np.ndarray, obs: np.ndarray, frac: float) -> tuple[int, int]:
    """[lo, hi) of the slices (axis 0) left after peeling each end while a slice's free cells are at least
    `frac` of its observable ones (and it has one); lo == hi: all peeled."""
    n_obs, n_free = obs.sum(1), (free & obs).sum(1)
    gone = (n_obs > 0) & (n_free >= frac * n_obs)
    lo, hi = 0, len(gone)
    while lo < hi and gone[lo]:
        lo += 1
    while hi > lo and gone[hi - 1]:
        hi -= 1
    return lo, hi


def carve_free_space(box: np.ndarray, nearest: np.ndarray, cfg: LidarCheckConfig) -> np.ndarray | None:
    """The box (x, y, heading, length, width, ...) with the parts the LiDAR sees through peeled off (module
    docstring, step 5; `nearest`: ``nearest_per_bearing`` of the step's obstacle returns), a copy; None when
    nothing is left."""
    out = np.array(box, dtype=np.float64)
    cell = cfg.carve_cell_m
    nu = max(1, int(math.ceil(out[OBJ_LENGTH] / cell)))
    nv = max(1, int(math.ceil(out[OBJ_WIDTH] / cell)))
    du, dv = out[OBJ_LENGTH] / nu, out[OBJ_WIDTH] / nv
    u = (np.arange(nu) + 0.5) * du - out[OBJ_LENGTH] / 2
    v = (np.arange(nv) + 0.5) * dv - out[OBJ_WIDTH] / 2
    c, s = math.cos(out[OBJ_HEADING]), math.sin(out[OBJ_HEADING])
    uu, vv = np.meshgrid(u, v, indexing="ij")  # (nu, nv)
    cells = np.stack([out[OBJ_X] + uu * c - vv * s, out[OBJ_Y] + uu * s + vv * c], -1).reshape(-1, 2)
    free, obs = free_cells(cells, nearest, cfg)
    free, obs = free.reshape(nu, nv), obs.reshape(nu, nv)
    u0, u1 = _peel(free, obs, cfg.carve_slice_frac)  # slices across the box, from its ends
    if u0 == u1:
        return None
    v0, v1 = _peel(free[u0:u1].T, obs[u0:u1].T, cfg.carve_slice_frac)  # then slices along it, from its sides
    if v0 == v1:
        return None
    lo_u, hi_u = u[u0] - du / 2, u[u1 - 1] + du / 2
    lo_v, hi_v = v[v0] - dv / 2, v[v1 - 1] + dv / 2
    mu, mv = (lo_u + hi_u) / 2, (lo_v + hi_v) / 2
    out[OBJ_X] += mu * c - mv * s
    out[OBJ_Y] += mu * s + mv * c
    out[OBJ_LENGTH], out[OBJ_WIDTH] = hi_u - lo_u, hi_v - lo_v
    return out


def unexplained_obstacles(objects: np.ndarray, points: np.ndarray | None, cfg: LidarCheckConfig) -> np.ndarray:
    """(K, 7) standing square boxes (OBJ_* columns, ego frame, heading 0, probability 1) where obstacle returns
    within ``unexplained_range_m`` lie outside every box of `objects` grown by ``margin_m`` (module docstring,
    step 4); (0, 7) when off or without a point cloud."""
    empty = np.zeros((0, 7))
    if points is None or cfg.unexplained_range_m <= 0:
        return empty
    xy = obstacle_points(points, cfg)
    xy = xy[np.hypot(xy[:, 0], xy[:, 1]) <= cfg.unexplained_range_m]
    for box in np.asarray(objects, dtype=np.float64):
        if len(xy) == 0:
            break
        xy = xy[~points_in_box(xy, box, cfg.margin_m)]
    if len(xy) == 0:
        return empty
    cell = np.floor(xy / cfg.unexplained_cell_m).astype(np.int64)
    _, inv, counts = np.unique(cell, axis=0, return_inverse=True, return_counts=True)
    inv = inv.reshape(-1)
    keep = counts >= cfg.unexplained_min_points
    if not keep.any():
        return empty
    sums = np.zeros((len(counts), 2))
    np.add.at(sums, inv, xy)
    centre = sums[keep] / counts[keep, None]
    out = np.zeros((len(centre), 7))
    out[:, OBJ_X], out[:, OBJ_Y] = centre[:, 0], centre[:, 1]
    out[:, OBJ_LENGTH] = out[:, OBJ_WIDTH] = cfg.unexplained_cell_m
    out[:, OBJ_PROB] = 1.0
    return out


def check_detections(objects: np.ndarray, points: np.ndarray | None,
                     cfg: LidarCheckConfig) -> tuple[np.ndarray, LidarCheckReport]:
    """The detections (N, 7) with LiDAR evidence (module docstring); returns (kept copy, report)."""
    objects = np.asarray(objects, dtype=np.float64)
    if points is None or len(objects) == 0:
        return objects.copy(), LidarCheckReport(0, 0, 0)
    xy = obstacle_points(points, cfg)
    out = objects.copy()
    keep = np.ones(len(out), dtype=bool)
    checked = refitted = shrunk = 0
    nearest = nearest_per_bearing(xy, cfg) if cfg.carve_free_space else None
    for k, box in enumerate(out):
        if math.hypot(box[OBJ_X], box[OBJ_Y]) > cfg.range_m:
            continue
        checked += 1
        if int(points_in_box(xy, box, cfg.margin_m).sum()) < cfg.min_points:
            keep[k] = False
            continue
        if cfg.refit_heading and box[OBJ_LENGTH] >= cfg.vehicle_min_length:
            near = xy[np.hypot(xy[:, 0] - box[OBJ_X], xy[:, 1] - box[OBJ_Y]) <= cfg.refit_radius_m]
            if len(near) >= cfg.refit_min_points:
                h = refit_heading(float(box[OBJ_HEADING]), near - near.mean(0), cfg)
                if abs(wrap_angle(h - box[OBJ_HEADING])) > 0.05:
                    refitted += 1
                out[k, OBJ_HEADING] = h
        if cfg.trim_free_space and box[OBJ_LENGTH] >= cfg.vehicle_min_length:
            out[k] = trim_free_space(out[k], xy, cfg.margin_m, cfg.trim_max_m)
        if cfg.carve_free_space and box[OBJ_LENGTH] >= cfg.vehicle_min_length:
            carved = carve_free_space(out[k], nearest, cfg)
            if carved is None:
                keep[k] = False
                continue
            if carved[OBJ_LENGTH] < out[k, OBJ_LENGTH] - 1e-9 or carved[OBJ_WIDTH] < out[k, OBJ_WIDTH] - 1e-9:
                shrunk += 1
            out[k] = carved
    return out[keep], LidarCheckReport(checked, int((~keep).sum()), refitted, shrunk)


__all__ = ["LidarCheckReport", "carve_free_space", "check_detections", "closeness_axes", "free_cells",
           "min_area_axes", "nearest_per_bearing", "obstacle_points",
           "points_in_box", "refit_heading", "trim_free_space", "unexplained_obstacles"]
