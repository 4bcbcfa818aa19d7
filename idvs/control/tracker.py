"""Heuristic multi-object tracker of §3.4: world-frame tracks s = [x, y, vx, vy], nearest-neighbour matching.

Detections arrive in the ego frame as ``density_to_objects`` rows [x, y, heading, length, width, speed,
prob] and are moved to the world frame with the ego pose at once, so tracks do not drift with ego motion.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from idvs.control.config import TrackerConfig
from idvs.control.perception import OBJ_HEADING, OBJ_LENGTH, OBJ_PROB, OBJ_SPEED, OBJ_WIDTH, OBJ_X, OBJ_Y
from idvs.control.planner import world_to_ego


def smoothing_alpha(confidence: np.ndarray | float, scale: float = 0.4) -> np.ndarray:
    """alpha = 0.4 * confidence (§3.4), clipped to [0, 1]."""
    return np.minimum(np.maximum(scale * np.asarray(confidence, dtype=np.float64), 0.0), 1.0)


def smooth_velocity(v_meas: np.ndarray, v_prev: np.ndarray, alpha: np.ndarray | float) -> np.ndarray:
    """v_smooth(t) = alpha v_measured(t) + (1 - alpha) v_smooth(t-1)   (§3.4); alpha broadcasts per row."""
    a = np.asarray(alpha, dtype=np.float64)
    if a.ndim == 1:
        a = a[:, None]
    return a * v_meas + (1.0 - a) * v_prev


def greedy_match(cost: np.ndarray, gate: float) -> tuple[np.ndarray, np.ndarray]:
    """Greedy nearest-neighbour assignment on an (M, N) distance matrix.

    Pairs are taken in increasing distance (ties: row-major order) while both ends are free and the
    distance is <= gate. Returns (track_idx, det_idx), equal-length int arrays.
    """
    if cost.size == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    flat_cost = cost.ravel()
    flat = (flat_cost <= gate).nonzero()[0]
    n_cols = cost.shape[1]
    used_r, used_c = set(), set()
    mr, mc = [], []
    for f in flat[flat_cost[flat].argsort(kind="stable")].tolist():
        r, c = divmod(f, n_cols)
        if r not in used_r and c not in used_c:
            used_r.add(r)
            used_c.add(c)
            mr.append(r)
            mc.append(c)
    return np.array(mr, np.int64), np.array(mc, np.int64)


@dataclass(frozen=True)
class TrackSet:
    """A snapshot of the tracks, world frame. Index k of every array is the same track."""

    ids: np.ndarray  # (M,) int64, unique, increasing with creation
    xy: np.ndarray  # (M, 2) float64 [m] world position of the box centre
    v: np.ndarray  # (M, 2) float64 [m/s] world velocity (smoothed)
    heading: np.ndarray  # (M,) float64 [rad] world box heading, CCW from +x
    length: np.ndarray  # (M,) float64 [m]
    width: np.ndarray  # (M,) float64 [m]
    confidence: np.ndarray  # (M,) float64, prob of the last matched detection
    misses: np.ndarray  # (M,) int64, consecutive frames without a match

    def __len__(self) -> int:
        return len(self.ids)

    @property
    def state(self) -> np.ndarray:
        """(M, 4) [x, y, vx, vy], the paper's track state (§3.4)."""
        return np.concatenate([self.xy, self.v], axis=1)

    def extrapolate(self, t: float) -> np.ndarray:
        """Constant-velocity positions (M, 2) after t seconds: p(t) = p + v t."""
        return self.xy + self.v * t

    def to_ego(self, ego_x: float, ego_y: float, ego_yaw: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(xy (M, 2), v (M, 2), heading (M,)) in the ego frame of the given pose."""
        c, s = np.cos(ego_yaw), np.sin(ego_yaw)
        rot = np.array([[c, -s], [s, c]])  # v_ego = R(-yaw) v_world = v_world @ R(yaw)
        return world_to_ego(self.xy, ego_x, ego_y, ego_yaw), self.v @ rot, self.heading - ego_yaw

    @staticmethod
    def empty() -> TrackSet:
        z = np.zeros(0)
        return TrackSet(
            np.zeros(0, np.int64), np.zeros((0, 2)), np.zeros((0, 2)), z, z, z, z, np.zeros(0, np.int64)
        )


# Columns of the tracker's internal (M, 10) state table.
_X, _Y, _VX, _VY, _HEAD, _LEN, _WID, _CONF, _MISS, _ID = range(10)
_DET_BOX = [OBJ_LENGTH, OBJ_WIDTH, OBJ_PROB]  # detection columns copied to _LEN, _WID, _CONF


class Tracker:
    """Tracks objects across frames (§3.4).

    Per ``update``: (1) predict every track by constant velocity over dt; (2) move detections to the world
    frame; (3) match predicted tracks to detections greedily by Euclidean distance within
    ``match_gate``; (4) matched: position <- detection, v <- alpha v_meas + (1 - alpha) v_prev with
    alpha = 0.4 * detection prob; box/heading/confidence <- detection; misses <- 0; (5) unmatched tracks:
    misses += 1, deleted when misses > ``max_misses``; (6) unmatched detections start tracks with
    v = v_meas ("detection") or 0 ("finite_difference", no history yet).

    v_meas is speed * (cos h, sin h) with h the detection's world heading ("detection"), or
    (p_det - p_track_prev) / dt ("finite_difference"), or (p_det(t) - p_det(t0)) / (t - t0) over the track's
    matched detections of the last ``velocity_window_s`` ("window", ours: a learned map's speed channel is
    a guess from one frame and the one-step difference of 0.3 m position noise is ~6 m/s; over 0.5 s it is
    ~1 m/s before the smoothing), 0 until the track's history spans half the window. With
    ``heading_from_velocity_above`` = v_h set, (7) a track with ||v|| > v_h takes heading atan2(vy, vx).
    """

    def __init__(self, config: TrackerConfig) -> None:
        self.config = config
        self.reset()

    def reset(self) -> None:
        """Forget every track and the clock."""
        self._table = np.zeros((0, 10))  # (M, 10), columns _X.._ID
        self._tracks = TrackSet.empty()
        self._next_id = 0
        self._last_t: float | None = None
        self._hist: dict[int, deque[tuple[float, float, float]]] = {}  # "window": id -> (t, x, y) matched

    def _window_velocity(self, ids: np.ndarray, xy: np.ndarray, t: float) -> np.ndarray:
        """(N, 2) v_meas of matched tracks `ids` now at `xy` ("window"); appends to their histories."""
        w = self.config.velocity_window_s
        v = np.zeros((len(ids), 2))
        for n, k in enumerate(ids.astype(np.int64).tolist()):
            h = self._hist.setdefault(k, deque())
            h.append((t, float(xy[n, 0]), float(xy[n, 1])))
            while len(h) > 1 and t - h[0][0] > w + 1e-9:
                h.popleft()
            t0, x0, y0 = h[0]
            if t - t0 >= 0.5 * w - 1e-9:
                v[n] = ((xy[n, 0] - x0) / (t - t0), (xy[n, 1] - y0) / (t - t0))
        return v

    @property
    def tracks(self) -> TrackSet:
        return self._tracks

    def update(
        self, detections: np.ndarray, ego_x: float, ego_y: float, ego_yaw: float, t: float
    ) -> TrackSet:
        """Advance to time t [s] with ego-frame detections (N, 7); returns the new TrackSet."""
        cfg = self.config
        det = np.asarray(detections, dtype=np.float64).reshape(-1, 7)
        dt = cfg.nominal_dt if self._last_t is None or t <= self._last_t else t - self._last_t
        self._last_t = t
        old = self._table
        tab = old.copy()
        tab[:, _X : _Y + 1] += old[:, _VX : _VY + 1] * dt  # constant-velocity prediction
        tab[:, _MISS] += 1.0

        # Detections -> world frame: table rows for potential new tracks.
        n = len(det)
        new = np.empty((n, 10))
        c, s = math.cos(ego_yaw), math.sin(ego_yaw)  # ego_to_world: p R(yaw)^T + p_ego
        xy = det[:, OBJ_X : OBJ_Y + 1] @ np.array([[c, s], [-s, c]])
        xy += (ego_x, ego_y)
        new[:, _X : _Y + 1] = xy
        h = det[:, OBJ_HEADING] + ego_yaw
        ch, sh = np.cos(h), np.sin(h)
        new[:, _HEAD] = np.arctan2(sh, ch)  # wrapped to (-pi, pi]
        spd = det[:, OBJ_SPEED]
        new[:, _VX] = spd * ch
        new[:, _VY] = spd * sh
        new[:, _LEN : _CONF + 1] = det[:, _DET_BOX]  # length, width, prob
        new[:, _MISS] = 0.0

        if len(tab) and n:
            dxy = tab[:, None, _X : _Y + 1] - new[None, :, _X : _Y + 1]  # (M, N, 2)
            dxy *= dxy
            ti, di = greedy_match(np.sqrt(dxy[..., 0] + dxy[..., 1]), cfg.match_gate)
        else:
            ti = di = np.zeros(0, np.int64)
        if len(ti):
            if cfg.velocity_source == "detection":
                v_meas = new[di, _VX : _VY + 1]
            elif cfg.velocity_source == "window":
                v_meas = self._window_velocity(tab[ti, _ID], new[di, _X : _Y + 1], t)
            else:
                v_meas = (new[di, _X : _Y + 1] - old[ti, _X : _Y + 1]) / dt
            alpha = smoothing_alpha(det[di, OBJ_PROB], cfg.alpha_scale)[:, None]
            rows = new[di]
            rows[:, _VX : _VY + 1] = alpha * v_meas + (1.0 - alpha) * old[ti, _VX : _VY + 1]  # smooth_velocity
            rows[:, _ID] = tab[ti, _ID]
            tab[ti] = rows
            unmatched = np.ones(n, bool)
            unmatched[di] = False
            new = new[unmatched]
        if cfg.velocity_source != "detection":
            new[:, _VX : _VY + 1] = 0.0
        new[:, _ID] = np.arange(self._next_id, self._next_id + len(new))
        self._next_id += len(new)
        alive = tab[:, _MISS] <= cfg.max_misses
        if cfg.velocity_source == "window":
            for k in tab[~alive, _ID].astype(np.int64).tolist():
                self._hist.pop(k, None)
            for k, x, y in zip(new[:, _ID].astype(np.int64).tolist(), new[:, _X].tolist(), new[:, _Y].tolist(),
                               strict=True):
                self._hist[k] = deque([(t, x, y)])
        if not alive.all():
            tab = tab[alive]
        if cfg.heading_from_velocity_above is not None and len(tab):
            fast = np.hypot(tab[:, _VX], tab[:, _VY]) > cfg.heading_from_velocity_above
            tab[fast, _HEAD] = np.arctan2(tab[fast, _VY], tab[fast, _VX])
        self._table = tab = np.concatenate([tab, new]) if len(new) else tab
        self._tracks = TrackSet(
            ids=tab[:, _ID].astype(np.int64),
            xy=tab[:, _X : _Y + 1],
            v=tab[:, _VX : _VY + 1],
            heading=tab[:, _HEAD],
            length=tab[:, _LEN],
            width=tab[:, _WID],
            confidence=tab[:, _CONF],
            misses=tab[:, _MISS].astype(np.int64),
        )
        return self._tracks
