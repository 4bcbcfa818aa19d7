"""Heuristic safety policy (§3.7, App. B): traffic rules and model-based collision avoidance.

(a) ``TrafficRules``: the red-light state machine with the Forced Crossover timeout, and stop signs.
(b) Collision avoidance: tracks extrapolated at constant velocity to each horizon t, the ego's planned
    path swept against the predicted boxes, then App. B's desired speed and emergency brake. The sweep is
    analytic (``corridor_clearance``: exact corridor-segment vs oriented-box tests per path sample, no
    grid); the occupancy grid of the boxes (``rasterize_boxes``) and the grid sweep (``path_clearance``)
    are kept for debugging / visualisation and as the reference the analytic check is tested against
    (they agree to within one grid cell). Every equation is a small pure function below.

Occupancy grid (ego frame): slice k is horizon ``horizons[k]``; row r covers x in
[x_min + r res, x_min + (r + 1) res), column c covers y in [-y_half + c res, -y_half + (c + 1) res).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from idvs.control.config import V_MAX, CollisionConfig, TrafficRuleConfig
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
    d_05: float, d_10: float, v: float, v_max: float = V_MAX, damping_speed: float = 2.5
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


LANE_HALF_M = 1.75  # [m] half a lane (configs/town/default.yaml lane_width_m 3.5): "ahead in the ego's lane"


@dataclass(frozen=True)
class JunctionScene:
    """What the tracks say about the junction ahead (``junction_scene``)."""

    crossing: bool = False  # a track moves across the ego's heading in the box ahead
    with_light: bool = False  # a track drives along the ego's axis through it (oncoming, or ahead in lane)
    crossing_crossover: bool | None = None  # ... crossing above ``crossover_min_speed`` (None: as ``crossing``)


def junction_scene(tracks: TrackSet, x: float, y: float, yaw: float, cfg: TrafficRuleConfig) -> JunctionScene:
    """Crossing / with-the-light movers among `tracks` (world frame) seen from the ego pose (see the config)."""
    if len(tracks) == 0:
        return JunctionScene()
    p, v, _ = tracks.to_ego(x, y, yaw)
    inside = (p[:, 0] > 0.0) & (p[:, 0] < cfg.scene_ahead_m) & (np.abs(p[:, 1]) < cfg.scene_lateral_m)
    speed = np.hypot(v[:, 0], v[:, 1])
    moving = inside & (speed > cfg.scene_min_speed)
    across = np.abs(v[:, 1]) > np.abs(v[:, 0])
    oncoming = (v[:, 0] < 0.0) & (p[:, 1] > 0.0)
    ahead_in_lane = (v[:, 0] > 0.0) & (np.abs(p[:, 1]) < LANE_HALF_M)
    crossing = bool(np.any(moving & across))
    slow = None if cfg.crossover_min_speed is None else \
        bool(np.any(inside & across & (speed > cfg.crossover_min_speed)))
    return JunctionScene(crossing, bool(np.any(moving & ~across & (oncoming | ahead_in_lane))), slow)


@dataclass(frozen=True)
class TrafficDecision:
    """What the traffic rules demand this step."""

    stop: bool  # the ego must stop (desired speed 0, brake)
    rule: SafetyRule  # RED_LIGHT, STOP_SIGN, FORCED_CROSSOVER (not stopping) or NONE
    red_stopped_steps: int  # steps stopped at an enforced red light since it turned red
    crossover_steps_left: int  # remaining Forced Crossover steps (0 = inactive)
    stop_sign_state: str  # "armed" | "stopping" | "cleared"
    crossover_clear_steps: int = 0  # consecutive steps without a crossing track (the forced crossover's gate)
    lamp_green_steps: int = 0  # consecutive steps the focus view showed a lit green lamp (lamp_check)
    lamp_crossing: bool = False  # the crossover under way was started by the lamp (lamp_green_steps)
    lamp_aborted: bool = False  # a lamp-started crossover was ended before the line: the red-light rule holds


class TrafficRules:
    """Traffic-light state machine and stop-sign handling (§3.7).

    Red light: a red light is *seen* when P(red) + P(yellow) > 0.7 (§3.7) and *enforced* only when the ego is close
    to a junction, P(junction) > ``junction_threshold`` (the paper's Fig. "Safety Validation Logic": "checks if the
    vehicle is close to a junction before enforcing red light stops"). Each step with an enforced red light and
    speed < ``stopped_speed`` increments ``red_stopped_steps``; ``red_release_steps`` consecutive steps without a
    seen red light (1 by default) reset it to 0. When a step starts with ``red_stopped_steps`` >= 1000 (50 s at 20
    Hz) a Forced Crossover begins: the light is ignored until P(junction) drops to the threshold (the ego has
    entered / cleared the junction zone) or ``forced_crossover_max_steps`` have passed. Exactly 1000 stopped steps
    are held; the 1001st step is released.

    Stop sign: armed -> (P(sign) > ``stop_sign_threshold``) stopping: stop until the ego has been below
    ``stopped_speed`` for ``stop_sign_hold_steps`` consecutive steps -> cleared: proceed; re-armed only
    once P(sign) < ``stop_sign_release``, so the same sign is not re-triggered.

    Junction traffic (ours, off by default; ``junction_scene`` from the tracks): with ``cross_clear_steps`` a
    forced crossover and a stop-sign release also wait until no track has crossed the ego's path ahead for
    that many steps (crossing traffic has the green or the right of way) -- the forced crossover
    ``crossover_clear_steps`` of them if set, counting crossers above ``crossover_min_speed`` if set (for at most
    ``crossover_gate_max_steps`` past the crossover's count if set, then the stop-sign release's gate); with
    ``green_evidence_steps`` a red hold of at least ``green_after_steps`` ends once that many consecutive steps
    saw a track moving with the light (oncoming through the junction, or ahead in the ego's lane) and none
    crossing -- the evidence a driver uses when the light itself is misread (a learned classifier that says red
    whenever the car stands at a line). The release starts a crossover like the forced one.

    With ``lamp_green_steps`` a red hold of at least ``lamp_green_after_steps`` also ends once that many consecutive
    steps saw a lit green lamp and no red / yellow one in the focus view (``lamp_green``, idvs.control.lamp_check),
    and starts a crossover like the forced one; with ``lamp_red_first`` only once the hold has seen a lit red lamp
    there (``lamp_red``: the ego's own head resolved). With ``lamp_red_hold`` a lit red lamp (``lamp_red``) holds
    an ego slower than ``lamp_red_hold_speed`` near a junction like a seen red, and ends a crossover there, for at
    most ``lamp_red_hold_max_steps`` consecutive steps; no release starts meanwhile. With ``lamp_abort_steps`` a
    lamp-started crossover ends once the lamp has read no green for that many steps while the ego can still stop
    before the line (``line_m``, its front's distance along the plan: more than ``lamp_abort_min_m`` and than
    v^2 / (2 ``lamp_abort_decel``)); the ego is then held as at a red until the lamp reads green for
    ``lamp_green_steps`` again or a release (the forced crossover's included) starts -- while the line is ahead
    whatever P(junction) says (with no line known, while near a junction).

    Red hold (ours, off by default): once the red-light rule has held the ego standing, the hold goes on while
    P(red) + P(yellow) > ``red_hold_release`` (hysteresis below §3.7's 0.7) or, with ``red_hold_clear``, until
    ``cross_clear_steps`` steps saw no crossing track; it counts towards the Forced Crossover like a seen red.
    """

    def __init__(self, config: TrafficRuleConfig) -> None:
        self.config = config
        self.reset()

    def reset(self) -> None:
        self.red_stopped_steps = 0
        self.red_unseen_steps = 0
        self.red_holding = False  # the red-light rule holds the ego, which has stood at it (red_hold_*)
        self.crossover_steps_left = 0
        self.stop_sign_state = "armed"
        self.stop_sign_hold = 0
        self.clear_steps = 0  # consecutive steps without a crossing track
        self.crossover_clear = 0  # ... without one above crossover_min_speed (the forced crossover's gate)
        self.green_steps = 0  # consecutive steps with a track moving with the light and none crossing
        self.lamp_steps = 0  # consecutive steps with a lit green lamp in the focus view (lamp_check)
        self.lamp_red_seen = False  # this red hold has seen a lit red lamp in the focus view
        self.lamp_red_steps = 0  # consecutive steps a lit red lamp held the standing ego (lamp_red_hold)
        self.lamp_lost = 0  # consecutive steps without a lit green lamp (lamp_abort_steps)
        self.lamp_crossing = False  # the crossover under way was started by the lamp
        self.lamp_aborted = False  # a lamp-started crossover was ended before the line: held as at a red

    def step(
        self, p_red_or_yellow: float, p_junction: float, p_stop_sign: float, speed: float,
        scene: JunctionScene | None = None, lamp_green: bool = False, lamp_red: bool = False,
        line_m: float = math.inf,
    ) -> TrafficDecision:
        """``line_m``: [m] the ego's front to the next junction's line along the plan (inf: unknown; only
        ``lamp_abort_steps`` uses it)."""
        cfg = self.config
        stopped = speed < cfg.stopped_speed
        near_junction = p_junction > cfg.junction_threshold
        red_seen = p_red_or_yellow > cfg.light_threshold
        scene = scene or JunctionScene()
        self.clear_steps = 0 if scene.crossing else self.clear_steps + 1
        slow = scene.crossing if scene.crossing_crossover is None else scene.crossing_crossover
        self.crossover_clear = 0 if slow else self.crossover_clear + 1
        self.green_steps = self.green_steps + 1 if scene.with_light and not scene.crossing else 0
        clear = self.clear_steps >= cfg.cross_clear_steps
        need = cfg.cross_clear_steps if cfg.crossover_clear_steps is None else cfg.crossover_clear_steps
        crossover_clear = self.crossover_clear >= need
        if cfg.crossover_gate_max_steps is not None and \
                self.red_stopped_steps >= cfg.forced_crossover_steps + cfg.crossover_gate_max_steps:
            crossover_clear = clear  # the gate waited long enough: the stop-sign release's gap acceptance
        green = cfg.green_evidence_steps > 0 and self.green_steps >= cfg.green_evidence_steps
        self.lamp_steps = self.lamp_steps + 1 if lamp_green else 0
        self.lamp_lost = 0 if lamp_green else self.lamp_lost + 1
        lamp = cfg.lamp_green_steps > 0 and self.lamp_steps >= cfg.lamp_green_steps \
            and (self.lamp_red_seen or not cfg.lamp_red_first)

        if cfg.lamp_red_hold and lamp_red and near_junction and speed < cfg.lamp_red_hold_speed:
            self.lamp_red_steps += 1
        else:
            self.lamp_red_steps = 0
        lamp_hold = 0 < self.lamp_red_steps <= cfg.lamp_red_hold_max_steps

        crossing = False
        if self.crossover_steps_left > 0:
            abort = (self.lamp_crossing and cfg.lamp_abort_steps > 0 and self.lamp_lost >= cfg.lamp_abort_steps
                     and line_m > max(cfg.lamp_abort_min_m, speed * speed / (2.0 * cfg.lamp_abort_decel)))
            if near_junction and not lamp_hold and not abort:
                self.crossover_steps_left -= 1
                crossing = True
            else:
                self.crossover_steps_left = 0
                self.lamp_aborted = abort
        if not crossing:
            self.lamp_crossing = False
        # the hold lasts while the plan's line is ahead (the head's P(junction) dips at a line: town_long route 3,
        # session 26, standing 0.9 m before it at a red) -- with no line known, while near a junction
        line_ahead = 0.0 < line_m < math.inf or (line_m == math.inf and near_junction)
        if self.lamp_aborted and (lamp or not line_ahead):
            self.lamp_aborted = False  # the lamp reads green again (a release may follow), or the line is passed
        red_stop = False
        release = cfg.light_threshold if cfg.red_hold_release is None else cfg.red_hold_release
        held = self.red_holding and near_junction and not crossing and (
            p_red_or_yellow > release or (cfg.red_hold_clear and not clear))
        red_seen = red_seen or held or lamp_hold or self.lamp_aborted
        self.red_unseen_steps = 0 if red_seen else self.red_unseen_steps + 1
        if not red_seen:
            if self.red_unseen_steps >= cfg.red_release_steps:
                self.red_stopped_steps = 0
                self.lamp_red_seen = False
        elif (near_junction or self.lamp_aborted) and not crossing:
            by_lamp = stopped and lamp and self.red_stopped_steps >= cfg.lamp_green_after_steps
            if not lamp_hold and (
                    (self.red_stopped_steps >= cfg.forced_crossover_steps and crossover_clear) or
                    (stopped and green and self.red_stopped_steps >= cfg.green_after_steps) or by_lamp):
                self.red_stopped_steps = 0
                self.lamp_red_seen = False
                self.lamp_crossing, self.lamp_aborted = by_lamp, False
                self.crossover_steps_left = cfg.forced_crossover_max_steps - 1  # this step is the first
                crossing = True
            else:
                red_stop = True
                self.red_stopped_steps += int(stopped)
                self.lamp_red_seen = self.lamp_red_seen or lamp_red

        self.red_holding = red_stop and (stopped or self.red_holding)
        sign_stop = self._stop_sign(p_stop_sign, stopped, clear)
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
            self.crossover_clear,
            self.lamp_steps,
            self.lamp_crossing and crossing,
            self.lamp_aborted,
        )

    def _stop_sign(self, p_sign: float, stopped: bool, clear: bool = True) -> bool:
        cfg = self.config
        if self.stop_sign_state == "cleared" and p_sign < cfg.stop_sign_release:
            self.stop_sign_state = "armed"
        if self.stop_sign_state == "armed" and p_sign > cfg.stop_sign_threshold:
            self.stop_sign_state, self.stop_sign_hold = "stopping", 0
        if self.stop_sign_state != "stopping":
            return False
        if self.stop_sign_hold >= cfg.stop_sign_hold_steps and clear:
            self.stop_sign_state = "cleared"
            return False
        self.stop_sign_hold = self.stop_sign_hold + 1 if stopped else 0
        return True


# ----------------------------------------------------------------------------------------- collision check


@dataclass(frozen=True)
class PathPieces:
    """The straight pieces of a ``PlannedPath`` polyline, for the analytic collision check.

    Piece p starts at arc length ``s0[p]`` at point ``start[p]`` with unit direction ``direction[p]``
    (complex x + iy); path samples ``first[p] <= m < stop[p]`` lie on it, at start + direction (s_m - s0).
    """

    start: np.ndarray  # (P,) complex128 [m]
    direction: np.ndarray  # (P,) complex128, unit
    s0: np.ndarray  # (P,) [m]
    first: np.ndarray  # (P,) int64, first sample index on the piece
    stop: np.ndarray  # (P,) int64, one past the last sample index on the piece

    @staticmethod
    def from_samples(s: np.ndarray, xy: np.ndarray, tangent: np.ndarray) -> PathPieces:
        """One piece per sample: exact for any sampled path (polyline or not)."""
        idx = np.arange(len(s))
        return PathPieces(
            start=xy[:, 0] + 1j * xy[:, 1],
            direction=tangent[:, 0] + 1j * tangent[:, 1],
            s0=np.asarray(s, dtype=np.float64),
            first=idx,
            stop=idx + 1,
        )


@dataclass(frozen=True)
class PlannedPath:
    """The ego's planned path, ego frame, resampled at a fixed arc-length step from the ego's centre.

    Stored as its straight pieces; the samples' ``xy`` and ``tangent`` are computed on first access.
    """

    s: np.ndarray  # (M,) [m] arc length, s[0] = 0 at the ego's centre
    waypoint_length: float  # [m] arc length covered by the waypoints (the rest is the straight extension)
    pieces: PathPieces

    @functools.cached_property
    def piece_index(self) -> np.ndarray:
        """(M,) int64: the piece each sample lies on."""
        pc = self.pieces
        return np.repeat(np.arange(len(pc.s0)), pc.stop - pc.first)

    @functools.cached_property
    def tangent(self) -> np.ndarray:
        """(M, 2) unit tangents."""
        return self.pieces.direction.view(np.float64).reshape(-1, 2)[self.piece_index]

    @functools.cached_property
    def xy(self) -> np.ndarray:
        """(M, 2) [m] sample positions."""
        i, pc = self.piece_index, self.pieces
        start = pc.start.view(np.float64).reshape(-1, 2)
        return start[i] + self.tangent * (self.s - pc.s0[i])[:, None]


@functools.lru_cache(maxsize=8)
def _arc_samples(length: float, step: float) -> np.ndarray:
    s = np.arange(0.0, length + 1e-9, step)
    s.flags.writeable = False
    return s


def planned_path(waypoints: np.ndarray, length: float, step: float) -> PlannedPath:
    """Polyline (0, 0) -> waypoints, points closer than 1 cm to the previous dropped, extended straight
    along its last direction (+x if the waypoints are degenerate) to ``length``, resampled every ``step``.
    """
    n_wp = len(waypoints)
    pts = np.empty((n_wp + 2, 2))  # origin, waypoints, extension end
    pts[0] = 0.0
    pts[1:-1] = waypoints
    pts[-1] = pts[-2]  # placeholder: the extension end is set below
    d = pts[1:] - pts[:-1]  # (P, 2)
    d *= d
    seg = np.sqrt(d[:, 0] + d[:, 1])
    keep = seg[:-1] > 1e-2
    dropped = not keep.all()
    if dropped:
        idx = np.flatnonzero(keep) + 1
        pts = np.concatenate([pts[:1], pts[idx], pts[-1:]])
        seg = np.concatenate([seg[idx - 1], seg[-1:]])  # distances to the raw predecessors, as before
    wp_length = float(seg[:-1].sum())
    if len(seg) == 1:
        ex, ey = length, 0.0
    else:
        (x2, y2), (x1, y1) = pts[-3:-1].tolist()
        seg_last = float(seg[-2])
        ext = max(length - wp_length, step)
        ex, ey = x1 + (x1 - x2) / seg_last * ext, y1 + (y1 - y2) / seg_last * ext
        ex_d, ey_d = ex - x1, ey - y1
    pts[-1] = ex, ey
    d = pts[1:] - pts[:-1]
    if dropped:  # piece lengths between the kept points
        sq = d * d
        seg = np.sqrt(sq[:, 0] + sq[:, 1])
    else:
        if len(seg) == 1:
            ex_d, ey_d = ex, ey
        seg[-1] = math.sqrt(ex_d * ex_d + ey_d * ey_d)
    direction = d / seg[:, None]  # (P, 2)
    s_pts = np.cumsum(seg)
    s_pts[1:] = s_pts[:-1]
    s_pts[0] = 0.0  # piece start arc lengths (P,)
    s = _arc_samples(float(length), float(step))
    first = np.searchsorted(s, s_pts, side="left")  # samples with s_pts[p] <= s < s_pts[p + 1]
    stop = np.empty_like(first)
    stop[:-1] = first[1:]
    stop[-1] = len(s)  # the last piece also takes any sample beyond its end
    pieces = PathPieces(
        start=pts[:-1].view(np.complex128)[:, 0],
        direction=direction.view(np.complex128)[:, 0],
        s0=s_pts,
        first=first,
        stop=stop,
    )
    return PlannedPath(s=s, waypoint_length=wp_length, pieces=pieces)


def _as_complex(xy: np.ndarray) -> np.ndarray:
    """(..., 2) float64 -> (...) complex128 x + iy, a view where the layout allows."""
    try:
        return xy.view(np.complex128)[..., 0]
    except ValueError:  # last axis not contiguous, or not float64
        xy = np.asarray(xy, dtype=np.float64)
        return xy[..., 0] + 1j * xy[..., 1]


@functools.lru_cache(maxsize=8)
def _horizon_table(horizons: tuple[float, ...]) -> tuple[np.ndarray, tuple[int, ...], int]:
    """(horizons (T, 1) array, indices of the horizons < 1.0 s, index of 0.0 s). Read-only."""
    h = np.asarray(horizons, dtype=np.float64)[:, None]
    h.flags.writeable = False
    return h, tuple(k for k, t in enumerate(horizons) if t < 1.0), horizons.index(0.0)


def predict_centers(
    tracks: TrackSet, ego_x: float, ego_y: float, ego_yaw: float, horizons: tuple[float, ...]
) -> tuple[np.ndarray, np.ndarray]:
    """``predict_boxes`` in complex form: centres (T, M) complex128 x + iy and headings (M,), ego frame.

    p_ego = (p_world - p_ego_world) exp(-i yaw), v_ego = v_world exp(-i yaw), p_k(t) = p_k + v_k t.
    """
    rot = complex(math.cos(ego_yaw), -math.sin(ego_yaw))
    p = (_as_complex(tracks.xy) - complex(ego_x, ego_y)) * rot  # (M,)
    v = _as_complex(tracks.v) * rot
    return p + v * _horizon_table(tuple(horizons))[0], tracks.heading - ego_yaw


def predict_boxes(
    tracks: TrackSet, ego_x: float, ego_y: float, ego_yaw: float, horizons: tuple[float, ...]
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Constant-velocity boxes at every horizon, ego frame of the current pose.

    p_k(t) = p_k + v_k t. Returns centres (T, M, 2), headings (M,), lengths (M,), widths (M,).
    """
    cz, heading = predict_centers(tracks, ego_x, ego_y, ego_yaw, horizons)
    return cz.view(np.float64).reshape(*cz.shape, 2), heading, tracks.length, tracks.width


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


def corridor_clearance(
    centers: np.ndarray,
    heading: np.ndarray,
    length: np.ndarray,
    width: np.ndarray,
    path: PlannedPath,
    horizons: tuple[float, ...],
    speed: float,
    cfg: CollisionConfig,
    grow: float | None = None,
) -> np.ndarray:
    """Raw distance dist(p_ego(t), p_obs(t)) [m] per horizon (T,), analytically, without a grid.

    The check of ``path_clearance`` on the ``rasterize_boxes`` grid, exact instead of sampled on cells:
    path sample m is hit at horizon t when its corridor cross-section, the segment p_m +- half n_m
    (half = ego_width/2 + lateral_margin, n_m the left normal), intersects a predicted box (centre c,
    axes e_u along its heading and e_w, half-extents a, b grown by ``grow``, default res/2 as the grid's
    cell-centre convention). Separating axes e_u, e_w and the segment's normal (the path tangent d):

        |(p - c).e_u| <= a + half |d.e_w|,  |(p - c).e_w| <= b + half |d.e_u|,
        |(p - c).d| <= a |d.e_u| + b |d.e_w|.

    On a straight piece of the path p = q + d sigma, so each condition is |alpha + beta sigma| <= L, an
    interval of sigma; their intersection is the exact hit interval of the piece, and the first path
    sample inside it (and at or beyond the ego's rear at t) is that piece's first hit. Vectorised over
    horizons x boxes x pieces, in complex arithmetic (rotation = multiplication by exp(-i heading)).
    dist = max(0, s* - (s_e + ego_length/2)) with s* the first hit sample over all boxes, as in
    ``path_clearance``, or the free-path value; unlike the grid the check has no spatial extent limit.
    """
    cz = _as_complex(np.ascontiguousarray(centers, dtype=np.float64))  # (T, N)
    return _clearance(cz, heading, length, width, path, horizons, speed, cfg, grow)


def _clearance(
    cz: np.ndarray,
    heading: np.ndarray,
    length: np.ndarray,
    width: np.ndarray,
    path: PlannedPath,
    horizons: tuple[float, ...],
    speed: float,
    cfg: CollisionConfig,
    grow: float | None = None,
) -> np.ndarray:
    """``corridor_clearance`` with the box centres as (T, N) complex x + iy."""
    s = path.s
    n_s = len(s)
    step = float(s[1] - s[0])
    half_len = cfg.ego_length / 2
    s_e = speed * _horizon_table(tuple(horizons))[0][:, 0]  # (T,)
    front = s_e + half_len
    free = np.maximum(0.0, float(s[-1]) - front)
    n_obj = cz.shape[1]
    if n_obj == 0:
        return free
    g = cfg.grid_resolution / 2 if grow is None else float(grow)
    half = cfg.ego_width / 2 + cfg.lateral_margin
    pc = path.pieces
    k = 1.0 / step  # arc length is measured in path samples below
    # Piece p: p(s) = o_p + d_p s with o_p = start_p - d_p s0_p, so hit intervals come out in s itself.
    org = pc.start - pc.direction * pc.s0  # (P,)
    rot = np.exp(-1j * np.asarray(heading, dtype=np.float64))  # (N,) world -> box frame
    # Each condition is |alpha + beta s| <= L, i.e. s in centre -+ radius with centre = -alpha / beta,
    # radius = L / |beta| (beta ~ 0: huge bounds). Per (box, piece): beta_u, beta_w = d.e_u, d.e_w.
    beta = (pc.direction * rot[:, None]).view(np.float64).reshape(n_obj, -1, 2)  # (N, P, 2)
    abs_beta = np.abs(beta)
    inv = np.where(abs_beta < 1e-9, 1e-9, beta)
    np.divide(-k, inv, out=inv)  # -1 / beta [samples / m]
    ab = np.empty((n_obj, 1, 2))  # grown half-extents a, b
    ab[:, 0, 0] = length
    ab[:, 0, 1] = width
    ab *= 0.5
    ab += g
    # Radii in samples (the 1e-9 keeps boundary contacts): L_u = a + half |d.e_w|, L_w = b + half |d.e_u|,
    # L_t = a |d.e_u| + b |d.e_w| (beta_t = 1).
    rad = (ab + half * abs_beta[..., ::-1]) * np.abs(inv) + 1e-9  # (N, P, 2)
    abs_beta *= ab
    rad_t = (abs_beta[..., 0] + abs_beta[..., 1]) * k + 1e-9  # (N, P)
    # Centres: alpha = o_p - c in the box frame (u + i w) and along the piece (t).
    rel = org - cz[:, :, None]  # (T, N, P)
    mid_t = (rel * (pc.direction.conj() * -k)).real
    rel *= rot[:, None]
    mid = rel.view(np.float64).reshape(*rel.shape, 2)
    mid *= inv  # (T, N, P, 2)
    lo = np.maximum(mid[..., 0] - rad[..., 0], mid[..., 1] - rad[..., 1])  # exact hit interval of s
    np.maximum(lo, mid_t - rad_t, out=lo)  # (T, N, P) [samples]
    hi = np.minimum(mid[..., 0] + rad[..., 0], mid[..., 1] + rad[..., 1])
    np.minimum(hi, mid_t + rad_t, out=hi)
    # First sample of each piece inside [lo, hi], on the piece and at or beyond the ego's rear at t.
    rear = np.ceil((s_e - half_len) * k - 1e-9)  # (T,)
    np.maximum(lo, np.maximum(pc.first, rear[:, None])[:, None], out=lo)
    np.minimum(hi, pc.stop - 1, out=hi)
    m_lo = np.ceil(lo, out=lo)
    m_hit = np.where(m_lo <= hi, m_lo, n_s).min(axis=(1, 2))  # (T,); m_lo <= hi <=> m_lo <= floor(hi)
    return np.where(m_hit < n_s, np.maximum(0.0, m_hit * step - front), free)


@dataclass(frozen=True)
class CollisionResult:
    """Everything the collision check computed this step; the occupancy grid is rasterised on demand."""

    dist: np.ndarray  # (T,) [m] raw bumper-to-obstacle distance along the path per horizon
    d: np.ndarray  # (T,) [m] buffered d_t = max(0, dist - buffer), App. B
    d_05: float  # [m] folded d_0.5 used by App. B
    d_10: float  # [m] folded d_1.0 used by App. B
    d_safe: float  # [m] min_t d_t (§3.7)
    v_cmd: float  # [m/s] App. B desired speed (0 under emergency brake)
    emergency: bool  # d_0 < max(3.0, v)
    path: PlannedPath
    centers: np.ndarray  # (T, M, 2) [m] predicted box centres per horizon, ego frame
    heading: np.ndarray  # (M,) [rad] box headings, ego frame
    length: np.ndarray  # (M,) [m]
    width: np.ndarray  # (M,) [m]
    config: CollisionConfig

    @functools.cached_property
    def grid(self) -> np.ndarray:
        """(T, H, W) bool occupancy, ego frame (module docstring), rasterised on first access (debug and
        visualisation only: the check itself is ``corridor_clearance``)."""
        return rasterize_boxes(self.centers, self.heading, self.length, self.width, self.config)


def collision_check(
    tracks: TrackSet,
    ego_x: float,
    ego_y: float,
    ego_yaw: float,
    speed: float,
    waypoints: np.ndarray,
    cfg: CollisionConfig,
) -> CollisionResult:
    """Model-based collision avoidance (§3.7, App. B) for one step (analytic path check, no grid)."""
    cz, heading = predict_centers(tracks, ego_x, ego_y, ego_yaw, cfg.horizons)
    path = planned_path(waypoints, cfg.path_length, cfg.path_step)
    dist = _clearance(cz, heading, tracks.length, tracks.width, path, cfg.horizons, speed, cfg)
    d = np.maximum(dist - cfg.buffer, 0.0)  # buffered_distance
    dl = d.tolist()
    _, below_1s, k0 = _horizon_table(cfg.horizons)
    d_05, d_10 = min(dl[k] for k in below_1s), min(dl)  # fold_horizons
    emergency = emergency_brake(dl[k0], speed, cfg.emergency_min_distance)
    v_cmd = 0.0 if emergency else appendix_b_speed(d_05, d_10, speed, cfg.v_max, cfg.damping_speed)
    return CollisionResult(
        dist=dist,
        d=d,
        d_05=d_05,
        d_10=d_10,
        d_safe=d_10,
        v_cmd=v_cmd,
        emergency=emergency,
        path=path,
        centers=cz.view(np.float64).reshape(*cz.shape, 2),
        heading=heading,
        length=tracks.length,
        width=tracks.width,
        config=cfg,
    )
