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
    checked = refitted = 0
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
    return out[keep], LidarCheckReport(checked, int((~keep).sum()), refitted)


__all__ = ["LidarCheckReport", "check_detections", "closeness_axes", "min_area_axes", "obstacle_points",
           "points_in_box", "refit_heading", "trim_free_space", "unexplained_obstacles"]
