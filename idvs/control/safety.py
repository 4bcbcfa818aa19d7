"""Heuristic safety policy (§3.7, App. B): traffic rules and model-based collision avoidance.

(a) ``TrafficRules``: the red-light state machine with the Forced Crossover timeout, and stop signs.
(b) Collision avoidance: tracks extrapolated at constant velocity to each horizon t, rasterised into an
    ego-frame occupancy grid (T, H, W), the ego's planned path swept against it, then App. B's desired
    speed and emergency brake. Every equation is a small pure function below.

Occupancy grid (ego frame): slice k is horizon ``horizons[k]``; row r covers x in
[x_min + r res, x_min + (r + 1) res), column c covers y in [-y_half + c res, -y_half + (c + 1) res).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from idvs.control.config import CollisionConfig, TrafficRuleConfig
from idvs.control.tracker import TrackSet


class SafetyRule(StrEnum):
    """Which rule set the final longitudinal command (strongest first in ``HybridController``)."""

    NONE = "none"  # the PID followed the nominal (waypoint / curvature) speed
    COLLISION_SLOWDOWN = "collision_slowdown"  # App. B's v_cmd was below the nominal speed
    EMERGENCY_BRAKE = "emergency_brake"  # d_0 < max(3.0, v), App. B
    RED_LIGHT = "red_light"  # §3.7
    FORCED_CROSSOVER = "forced_crossover"  # red light ignored after 1000 stopped steps, §3.7
    STOP_SIGN = "stop_sign"


# ----------------------------------------------------------------------------------------- equations


def buffered_distance(dist: np.ndarray | float, buffer: float = 2.0) -> np.ndarray:
    """d_t = max(0, dist(p_ego(t), p_obs(t)) - buffer)   (App. B, buffer = 2.0 m)."""
    return np.maximum(0.0, np.asarray(dist, dtype=np.float64) - buffer)


def fold_horizons(d: np.ndarray, horizons: tuple[float, ...]) -> tuple[float, float]:
    """The distances App. B's equation uses, folded over all horizons as InterFuser's controller does:

        d_0.5 <- min_{t < 1.0} d_t   (InterFuser: min(d_0, d_0.5, d_0.75))
        d_1.0 <- min_t d_t           (InterFuser: min(d_0.5, d_0.75, d_1.5, d_2.0), d_0.5 already folded)

    so that obstacles predicted at 0.75, 1.5 and 2.0 s (§3.7) also limit the speed.
    """
    h = np.asarray(horizons)
    d = np.asarray(d, dtype=np.float64)
    return float(d[h < 1.0].min()), float(d.min())


def appendix_b_speed(
    d_05: float, d_10: float, v: float, v_max: float = 6.5, damping_speed: float = 2.5
) -> float:
    """Desired speed (App. B, eq. heuristic_control):

    v_cmd = max(0, min(v_max,
                       4 d_0.5 - v - max(0, v - 2.5),
                       2 d_1.0 - 0.5 v - max(0, v - 2.5)))
    """
    damp = max(0.0, v - damping_speed)
    return max(0.0, min(v_max, 4.0 * d_05 - v - damp, 2.0 * d_10 - 0.5 * v - damp))


def emergency_brake(d_0: float, v: float, min_distance: float = 3.0) -> bool:
    """Emergency brake (v_cmd = 0) when d_0 < max(3.0, v)   (App. B; §3.7)."""
    return d_0 < max(min_distance, v)


# ----------------------------------------------------------------------------------------- traffic rules


@dataclass(frozen=True)
class TrafficDecision:
    """What the traffic rules demand this step."""

    stop: bool  # the ego must stop (desired speed 0, brake)
    rule: SafetyRule  # RED_LIGHT, STOP_SIGN, FORCED_CROSSOVER (not stopping) or NONE
    red_stopped_steps: int  # steps stopped at an enforced red light since it turned red
    crossover_steps_left: int  # remaining Forced Crossover steps (0 = inactive)
    stop_sign_state: str  # "armed" | "stopping" | "cleared"


class TrafficRules:
    """Traffic-light state machine and stop-sign handling (§3.7).

    Red light: a red light is *seen* when P(red) + P(yellow) > 0.7 (§3.7) and *enforced* only when the ego
    is close to a junction, P(junction) > ``junction_threshold`` (the paper's Fig. "Safety Validation
    Logic": "checks if the vehicle is close to a junction before enforcing red light stops"). Each step
    with an enforced red light and speed < ``stopped_speed`` increments ``red_stopped_steps``; a step
    without a seen red light resets it to 0. When a step starts with ``red_stopped_steps`` >= 1000
    (50 s at 20 Hz) a Forced Crossover begins: the light is ignored until P(junction) drops to the
    threshold (the ego has entered / cleared the junction zone) or ``forced_crossover_max_steps`` have
    passed. Exactly 1000 stopped steps are held; the 1001st step is released.

    Stop sign: armed -> (P(sign) > ``stop_sign_threshold``) stopping: stop until the ego has been below
    ``stopped_speed`` for ``stop_sign_hold_steps`` consecutive steps -> cleared: proceed; re-armed only
    once P(sign) < ``stop_sign_release``, so the same sign is not re-triggered.
    """

    def __init__(self, config: TrafficRuleConfig) -> None:
        self.config = config
        self.reset()

    def reset(self) -> None:
        self.red_stopped_steps = 0
        self.crossover_steps_left = 0
        self.stop_sign_state = "armed"
        self.stop_sign_hold = 0

    def step(
        self, p_red_or_yellow: float, p_junction: float, p_stop_sign: float, speed: float
    ) -> TrafficDecision:
        cfg = self.config
        stopped = speed < cfg.stopped_speed
        near_junction = p_junction > cfg.junction_threshold
        red_seen = p_red_or_yellow > cfg.light_threshold

        crossing = False
        if self.crossover_steps_left > 0:
            if near_junction:
                self.crossover_steps_left -= 1
                crossing = True
            else:
                self.crossover_steps_left = 0
        red_stop = False
        if not red_seen:
            self.red_stopped_steps = 0
        elif near_junction and not crossing:
            if self.red_stopped_steps >= cfg.forced_crossover_steps:
                self.red_stopped_steps = 0
                self.crossover_steps_left = cfg.forced_crossover_max_steps - 1  # this step is the first
                crossing = True
            else:
                red_stop = True
                self.red_stopped_steps += int(stopped)

        sign_stop = self._stop_sign(p_stop_sign, stopped)
        if red_stop:
            rule = SafetyRule.RED_LIGHT
        elif sign_stop:
            rule = SafetyRule.STOP_SIGN
        elif crossing:
            rule = SafetyRule.FORCED_CROSSOVER
        else:
            rule = SafetyRule.NONE
        return TrafficDecision(
            red_stop or sign_stop,
            rule,
            self.red_stopped_steps,
            self.crossover_steps_left,
            self.stop_sign_state,
        )

    def _stop_sign(self, p_sign: float, stopped: bool) -> bool:
        cfg = self.config
        if self.stop_sign_state == "cleared" and p_sign < cfg.stop_sign_release:
            self.stop_sign_state = "armed"
        if self.stop_sign_state == "armed" and p_sign > cfg.stop_sign_threshold:
            self.stop_sign_state, self.stop_sign_hold = "stopping", 0
        if self.stop_sign_state != "stopping":
            return False
        if self.stop_sign_hold >= cfg.stop_sign_hold_steps:
            self.stop_sign_state = "cleared"
            return False
        self.stop_sign_hold = self.stop_sign_hold + 1 if stopped else 0
        return True


# ----------------------------------------------------------------------------------------- collision check


@dataclass(frozen=True)
class PlannedPath:
    """The ego's planned path, ego frame, resampled at a fixed arc-length step from the ego's centre."""

    s: np.ndarray  # (M,) [m] arc length, s[0] = 0 at the ego's centre
    xy: np.ndarray  # (M, 2) [m]
    tangent: np.ndarray  # (M, 2) unit tangents
    waypoint_length: float  # [m] arc length covered by the waypoints (the rest is the straight extension)


def planned_path(waypoints: np.ndarray, length: float, step: float) -> PlannedPath:
    """Polyline (0, 0) -> waypoints, points closer than 1 cm to the previous dropped, extended straight
    along its last direction (+x if the waypoints are degenerate) to ``length``, resampled every ``step``.
    """
    pts = np.empty((len(waypoints) + 2, 2))  # origin, waypoints, extension end
    pts[0] = 0.0
    pts[1:-1] = waypoints
    d = pts[1:-1] - pts[:-2]
    seg = np.sqrt(d[:, 0] ** 2 + d[:, 1] ** 2)
    keep = np.flatnonzero(seg > 1e-2) + 1
    pts = np.concatenate([pts[:1], pts[keep], pts[-1:]])
    seg = seg[keep - 1]
    wp_length = float(seg.sum())
    if len(seg) == 0:
        pts[-1] = (length, 0.0)
    else:
        last_dir = (pts[-2] - pts[-3]) / seg[-1]
        pts[-1] = pts[-2] + last_dir * max(length - wp_length, step)
    d = pts[1:] - pts[:-1]  # (P, 2)
    seg = np.sqrt(d[:, 0] ** 2 + d[:, 1] ** 2)
    s_pts = np.concatenate([[0.0], np.cumsum(seg)])
    s = np.arange(0.0, length + 1e-9, step)  # (M,)
    i = np.minimum(np.searchsorted(s_pts, s, side="right") - 1, len(seg) - 1)
    tangent = d[i] / seg[i, None]
    xy = pts[i] + tangent * (s - s_pts[i])[:, None]
    return PlannedPath(s=s, xy=xy, tangent=tangent, waypoint_length=wp_length)


def predict_boxes(
    tracks: TrackSet, ego_x: float, ego_y: float, ego_yaw: float, horizons: tuple[float, ...]
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Constant-velocity boxes at every horizon, ego frame of the current pose.

    p_k(t) = p_k + v_k t. Returns centres (T, M, 2), headings (M,), lengths (M,), widths (M,).
    """
    xy, v, heading = tracks.to_ego(ego_x, ego_y, ego_yaw)
    t = np.asarray(horizons)[:, None, None]  # (T, 1, 1)
    return xy[None] + v[None] * t, heading, tracks.length, tracks.width


def rasterize_boxes(
    centers: np.ndarray, heading: np.ndarray, length: np.ndarray, width: np.ndarray, cfg: CollisionConfig
) -> np.ndarray:
    """Occupancy (T, H, W) bool of oriented boxes, one slice per horizon (see module docstring).

    A cell is occupied when its centre lies in the box grown by res/2 on every side (conservative: a box
    smaller than a cell still marks its cell). Scanline rasterisation, vectorised over boxes and rows: for
    the row centre line x = X, the box |u| <= a, |w| <= b with u = dx cos h + dy sin h,
    w = -dx sin h + dy cos h (dx = X - cx, dy = y - cy) is the interval of dy where

        -a <= dx cos h + dy sin h <= a   and   -b <= -dx sin h + dy cos h <= b,

    and the cells of that row whose centres fall in it are filled.
    """
    T, M = centers.shape[:2]
    H, W = cfg.grid_shape
    grid = np.zeros((T, H, W), dtype=bool)
    if M == 0:
        return grid
    res = cfg.grid_resolution
    a = length / 2 + res / 2  # (M,) grown half-length [m]
    b = width / 2 + res / 2
    c, s = np.cos(heading), np.sin(heading)
    eps = 1e-6  # axis-aligned boxes: the huge slopes below then put the row interval at +-inf or off-grid
    s[np.abs(s) < eps] = eps
    c[np.abs(c) < eps] = eps
    ex = np.abs(c) * a + np.abs(s) * b  # (M,) AABB half-extent along x [m]
    n_rows = int(math.ceil(2 * float(ex.max()) / res)) + 2
    # |u| <= a  <=>  dy in [-dx c/s -+ a/|s|];  |w| <= b  <=>  dy in [dx s/c -+ b/|c|]; in cells (/ res)
    k1, r1 = -c / (s * res), a / (np.abs(s) * res)  # (M,)
    k2, r2 = s / (c * res), b / (np.abs(c) * res)
    cx = centers[..., 0]  # (T, M)
    rows = np.floor((cx - ex - cfg.grid_x_min) / res)[..., None] + np.arange(n_rows)  # (T, M, R) float
    dx = (cfg.grid_x_min + 0.5 * res) + rows * res - cx[..., None]  # (T, M, R) row centre - box centre
    m1, m2 = k1[:, None] * dx, k2[:, None] * dx
    lo = np.maximum(m1 - r1[:, None], m2 - r2[:, None])  # [cells] relative to the box centre
    hi = np.minimum(m1 + r1[:, None], m2 + r2[:, None])
    cy = ((centers[..., 1] + cfg.grid_y_half) / res - 0.5)[..., None]  # (T, M, 1) box centre [cells]
    col_lo = np.maximum(np.ceil(cy + lo), 0.0)
    col_hi = np.minimum(np.floor(cy + hi), W - 1.0)
    n = (
        np.where((rows >= 0) & (rows < H), np.maximum(col_hi - col_lo + 1.0, 0.0), 0.0)
        .astype(np.int64)
        .ravel()
    )
    total = int(n.sum())
    if total == 0:
        return grid
    base = ((rows + (np.arange(T) * H)[:, None, None]) * W + col_lo).astype(np.int64).ravel()  # run starts
    # Flat cell indices of all runs: +1 within a run, a jump to the next run's start between runs.
    keep = n > 0
    base, n = base[keep], n[keep]
    inc = np.ones(total, np.int64)
    inc[0] = base[0]
    inc[np.cumsum(n[:-1])] = base[1:] - (base[:-1] + n[:-1] - 1)
    grid.reshape(-1)[np.cumsum(inc)] = True
    return grid


def path_clearance(
    grid: np.ndarray, path: PlannedPath, horizons: tuple[float, ...], speed: float, cfg: CollisionConfig
) -> np.ndarray:
    """Raw distance dist(p_ego(t), p_obs(t)) [m] per horizon (T,), before the buffer.

    At horizon t the ego's centre is advanced along the path to s_e = v t (current speed). The path is
    swept by a corridor of half-width ego_width/2 + lateral_margin; samples with arc length
    s >= s_e - ego_length/2 (the ego's rear at t and beyond) are checked against grid slice t.
    With s* the first occupied sample: dist = max(0, s* - (s_e + ego_length/2)) (bumper to obstacle),
    or path_length - (s_e + ego_length/2) (clipped at 0) when the swept path is free.
    """
    res = cfg.grid_resolution
    T = grid.shape[0]
    H, W = cfg.grid_shape
    lat = corridor_offsets(cfg)  # (K,)
    K, M = len(lat), len(path.s)
    tx, ty = path.tangent[:, 0, None], path.tangent[:, 1, None]  # (M, 1); the normal (-ty, tx) points left
    r = np.floor((path.xy[:, 0, None] - lat * ty - cfg.grid_x_min) / res)  # (M, K)
    c = np.floor((path.xy[:, 1, None] + lat * tx + cfg.grid_y_half) / res)
    ok = ((r >= 0) & (r < H) & (c >= 0) & (c < W)).ravel()
    flat = (r * W + c).ravel().astype(np.int64)
    flat[~ok] = 0
    # Occupied corridor points (T, M K), sample-major; keep those at or beyond the ego's rear at t.
    s_e = speed * np.asarray(horizons)  # (T,)
    first = np.ceil((s_e - cfg.ego_length / 2) / (path.s[1] - path.s[0]) - 1e-9) * K  # (T,) first kept point
    occ = np.take(grid.reshape(T, H * W), flat, axis=1) & ok & (np.arange(M * K) >= first[:, None])
    hit = occ.any(axis=1)
    s_hit = path.s[occ.argmax(axis=1) // K]
    front = s_e + cfg.ego_length / 2
    free = np.maximum(0.0, path.s[-1] - front)
    return np.where(hit, np.maximum(0.0, s_hit - front), free)


@functools.lru_cache(maxsize=8)
def corridor_offsets(cfg: CollisionConfig) -> np.ndarray:
    """Lateral offsets (K,) [m] of the swept corridor, -half..half with half = ego_width/2 + margin and a
    spacing of at most one grid cell (so no occupied cell can slip between two samples). Read-only."""
    half = cfg.ego_width / 2 + cfg.lateral_margin
    n_lat = max(cfg.lateral_samples, int(math.ceil(2 * half / cfg.grid_resolution)) + 1)
    lat = np.linspace(-half, half, n_lat)
    lat.flags.writeable = False
    return lat


@dataclass(frozen=True)
class CollisionResult:
    """Everything the collision check computed this step."""

    dist: np.ndarray  # (T,) [m] raw bumper-to-obstacle distance along the path per horizon
    d: np.ndarray  # (T,) [m] buffered d_t = max(0, dist - buffer), App. B
    d_05: float  # [m] folded d_0.5 used by App. B
    d_10: float  # [m] folded d_1.0 used by App. B
    d_safe: float  # [m] min_t d_t (§3.7)
    v_cmd: float  # [m/s] App. B desired speed (0 under emergency brake)
    emergency: bool  # d_0 < max(3.0, v)
    grid: np.ndarray  # (T, H, W) bool occupancy, ego frame
    path: PlannedPath


def collision_check(
    tracks: TrackSet,
    ego_x: float,
    ego_y: float,
    ego_yaw: float,
    speed: float,
    waypoints: np.ndarray,
    cfg: CollisionConfig,
) -> CollisionResult:
    """Model-based collision avoidance (§3.7, App. B) for one step."""
    centers, heading, length, width = predict_boxes(tracks, ego_x, ego_y, ego_yaw, cfg.horizons)
    grid = rasterize_boxes(centers, heading, length, width, cfg)
    path = planned_path(waypoints, cfg.path_length, cfg.path_step)
    dist = path_clearance(grid, path, cfg.horizons, speed, cfg)
    d = buffered_distance(dist, cfg.buffer)
    d_05, d_10 = fold_horizons(d, cfg.horizons)
    d_0 = float(d[cfg.horizons.index(0.0)])
    emergency = emergency_brake(d_0, speed, cfg.emergency_min_distance)
    v_cmd = 0.0 if emergency else appendix_b_speed(d_05, d_10, speed, cfg.v_max, cfg.damping_speed)
    return CollisionResult(
        dist=dist,
        d=d,
        d_05=d_05,
        d_10=d_10,
        d_safe=float(d.min()),
        v_cmd=v_cmd,
        emergency=emergency,
        grid=grid,
        path=path,
    )
