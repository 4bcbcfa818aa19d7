"""Global route -> next target waypoint (the paper's RoutePlanner, §3.4), and world <-> ego transforms."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from idvs.control.config import PlannerConfig
from idvs.sim.geometry import wrap_angle
from idvs.sim.types import RoadOption

# High-level navigation command, numbered as CARLA's ``RoadOption`` (the route's commands, idvs.sim.types).
Command = IntEnum("Command", {name: value for value, name in RoadOption.NAMES.items() if value > 0})


def _rotation(yaw: float) -> np.ndarray:
    """R(yaw) = [[cos, -sin], [sin, cos]]: ego axes expressed in the world frame."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s], [s, c]])


def world_to_ego(points: np.ndarray, ego_x: float, ego_y: float, ego_yaw: float) -> np.ndarray:
    """World points (..., 2) -> ego frame (x forward, y left).

    p_ego = R(-yaw) (p_world - p_ego_world), R(a) = [[cos a, -sin a], [sin a, cos a]].
    """
    return (np.asarray(points, dtype=np.float64) - (ego_x, ego_y)) @ _rotation(ego_yaw)


def ego_to_world(points: np.ndarray, ego_x: float, ego_y: float, ego_yaw: float) -> np.ndarray:
    """Ego points (..., 2) -> world frame: p_world = R(yaw) p_ego + p_ego_world (inverse of world_to_ego)."""
    return np.asarray(points, dtype=np.float64) @ _rotation(ego_yaw).T + (ego_x, ego_y)


class RoutePlanner:
    """Selects the target waypoint on a global route of (N, 2) world-frame points (§3.4).

    ``target(p)`` picks the furthest remaining waypoint w (by Euclidean distance) with

        d_min <= ||w - p||_2 <= d_max    (§3.4, d_min = 4 m, d_max = 50 m)

    The search runs over the *contiguous* run of remaining waypoints that starts at the first remaining one
    and ends before the first waypoint further than d_max, so a route that loops back near the ego later is
    not picked early. Waypoints are consumed ("popped"):

    - leading waypoints closer than d_min are reached and removed (the last waypoint is never removed);
    - when a target is found, every waypoint before it is removed.

    Edge cases: no waypoint in the annulus -> the next remaining waypoint (it is either beyond d_max, e.g. a
    sparse route, or the final waypoint already within d_min at the end of the route); ties in distance go
    to the later waypoint.
    """

    def __init__(self, route_xy: np.ndarray, commands: np.ndarray | list[int], config: PlannerConfig) -> None:
        route = np.asarray(route_xy, dtype=np.float64)
        if route.ndim != 2 or route.shape[1] != 2 or len(route) == 0:
            raise ValueError(f"route_xy must have shape (N>=1, 2), got {route.shape}")
        if not np.all(np.isfinite(route)):
            raise ValueError("route_xy contains non-finite values")
        cmds = np.asarray(commands)
        if cmds.shape != (len(route),):
            raise ValueError(f"commands must have shape ({len(route)},), got {cmds.shape}")
        valid = {int(c) for c in Command}
        bad = sorted({int(c) for c in cmds} - valid)
        if bad:
            raise ValueError(f"commands contain values {bad} that are not a Command {sorted(valid)}")
        self.config = config
        self._route = route  # (N, 2) world frame
        self._commands = tuple(Command(int(c)) for c in cmds)
        self._start = 0  # index of the first remaining waypoint

    @property
    def remaining(self) -> int:
        """Number of waypoints not yet popped."""
        return len(self._route) - self._start

    @property
    def start_index(self) -> int:
        """Global index of the first remaining waypoint."""
        return self._start

    def target(self, ego_xy: np.ndarray | tuple[float, float]) -> tuple[np.ndarray, Command]:
        """Target waypoint (2,) world frame and its navigation command for the ego at ``ego_xy``."""
        p = np.asarray(ego_xy, dtype=np.float64)
        d_min, d_max = self.config.d_min, self.config.d_max
        rest = self._route[self._start :]
        dist = np.linalg.norm(rest - p, axis=1)  # (remaining,)
        # Pop leading waypoints already reached (closer than d_min), never the last one.
        reached = dist < d_min
        n_pop = len(rest) - 1 if reached.all() else int(np.argmin(reached))
        self._start += n_pop
        dist = dist[n_pop:]
        # Contiguous run of waypoints within d_max.
        beyond = dist > d_max
        end = len(dist) if not beyond.any() else int(np.argmax(beyond))
        window = dist[:end]
        in_annulus = window >= d_min
        if in_annulus.any():
            cand = np.where(in_annulus, window, -np.inf)
            k = len(cand) - 1 - int(np.argmax(cand[::-1]))  # furthest; ties -> later waypoint
            self._start += k
        idx = self._start
        return self._route[idx].copy(), self._commands[idx]


@dataclass(frozen=True)
class RouteOffset:
    """Where the ego stands against the sparse plan (`RouteLine.offset`).

    ``cross_track`` [m]: signed distance of the ego centre from the plan's reference curve, + = left of it;
    ``heading_error`` [rad]: ego yaw minus the curve's tangent at the nearest point, wrapped to [-pi, pi),
    + = pointing left of it; ``curvature`` [1/m]: the reference's signed curvature there (+ = turning left,
    0 on a straight); ``usable``: the segment is a lane-keeping reference -- no plan node beside it turns by
    more than ``bend_max``, its command is LANEFOLLOW or STRAIGHT (with ``turns``: LEFT / RIGHT too, and a
    junction turn's bends are allowed; with ``straight_bends`` a STRAIGHT junction pass's bends too: the ring of a
    roundabout the route crosses) and no lane-change point lies within ``lane_change_m``; ``reason`` says
    why not otherwise; ``probe_cross_track`` [m]: the cross-track of the ego-frame probe point given to
    ``offset`` (the model's waypoint 2.5 s ahead: its intent), None without one.
    """

    cross_track: float
    heading_error: float
    usable: bool
    reason: str = ""
    curvature: float = 0.0
    probe_cross_track: float | None = None
    junction_ahead_m: float = math.inf  # [m] along the plan from the ego to the next junction node (LEFT /
    # RIGHT / STRAIGHT command: the plan's commands change at junctions); 0 inside one, inf: none ahead


def to_reference(xy: np.ndarray, route: RouteOffset) -> tuple[np.ndarray, np.ndarray]:
    """Ego-frame points (K, 2) -> (along a, lateral l) on the reference's tangent line at the ego (the ego is
    ``cross_track`` left of it, heading ``heading_error`` from it): a = x cos psi - y sin psi,
    l = e + x sin psi + y cos psi (+ = left)."""
    c, s = math.cos(route.heading_error), math.sin(route.heading_error)
    return xy[:, 0] * c - xy[:, 1] * s, route.cross_track + xy[:, 0] * s + xy[:, 1] * c


def from_reference(a: np.ndarray, l: np.ndarray, route: RouteOffset) -> np.ndarray:
    """(along, lateral) on the reference's tangent line at the ego -> ego-frame points (K, 2)."""
    c, s = math.cos(route.heading_error), math.sin(route.heading_error)
    d = l - route.cross_track
    return np.stack([a * c + d * s, -a * s + d * c], axis=1)


def node_curvatures(points: np.ndarray) -> np.ndarray:
    """(N,) signed curvature [1/m] of the circle through each interior point and its two neighbours,
    kappa_i = 2 ((p_i - p_{i-1}) x (p_{i+1} - p_i)) / (|p_i - p_{i-1}| |p_{i+1} - p_i| |p_{i+1} - p_{i-1}|)
    (+ = turning left); 0 at both ends."""
    p = np.asarray(points, dtype=np.float64)
    kappa = np.zeros(len(p))
    if len(p) >= 3:
        a, b = p[1:-1] - p[:-2], p[2:] - p[1:-1]
        cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
        kappa[1:-1] = 2.0 * cross / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1)
                                     * np.linalg.norm(p[2:] - p[:-2], axis=1))
    return kappa


JUNCTION_COMMANDS = (RoadOption.LEFT, RoadOption.RIGHT, RoadOption.STRAIGHT)


class RouteLine:
    """The sparse global plan as a reference curve the ego's GNSS + compass pose is measured against.

    Between plan points p_k and p_k+1 the reference is the circular arc through both whose curvature blends
    the node curvatures (``node_curvatures``) of p_k and p_k+1 by the fraction travelled along the chord
    (a straight chord where that is ~0): on a constant-radius lane it is the lane's centre line, where a
    chord would cut inside a bend by its sagitta c^2 / (8 R) (0.6 m for 10 m points on a 20 m radius).
    The segment the ego is on is tracked forward (a search over the next few segments from the last one), so
    a route that passes near itself later is not matched early. Only sensors a car has are used: the plan
    and the ego pose (GNSS x, y and the IMU compass).
    """

    LOOK_SEGMENTS = 4  # segments searched beyond the current one per call
    STRAIGHT_KAPPA = 1e-4  # [1/m] below this the arc is the chord

    def __init__(self, route_xy: np.ndarray, commands: np.ndarray | list[int], bend_max: float = 0.6,
                 lane_change_m: float = 40.0, turns: bool = False, lane_change_after_m: float | None = None,
                 straight_bends: bool = False) -> None:
        route = np.asarray(route_xy, dtype=np.float64)
        if route.ndim != 2 or route.shape[1] != 2 or len(route) < 2 or not np.all(np.isfinite(route)):
            raise ValueError(f"route_xy must be a finite (N>=2, 2) array, got shape {route.shape}")
        cmds = np.asarray(commands, dtype=np.int64)
        if cmds.shape != (len(route),):
            raise ValueError(f"commands must have shape ({len(route)},), got {cmds.shape}")
        if not (bend_max > 0 and lane_change_m >= 0):
            raise ValueError(f"need bend_max > 0 and lane_change_m >= 0, got {bend_max}, {lane_change_m}")
        if lane_change_after_m is not None and not lane_change_after_m >= 0:
            raise ValueError(f"need lane_change_after_m >= 0 (or None), got {lane_change_after_m}")
        keep = np.concatenate([[True], np.linalg.norm(np.diff(route, axis=0), axis=1) > 1e-6])
        self._p, self._cmd = route[keep], cmds[keep]  # repeated points dropped
        d = np.diff(self._p, axis=0)
        self._len = np.linalg.norm(d, axis=1)
        self._u = d / self._len[:, None]  # (S, 2) unit directions
        self._yaw = np.arctan2(self._u[:, 1], self._u[:, 0])
        self._kappa = node_curvatures(self._p)
        turn = np.zeros(len(self._p))  # |direction change| at each node
        turn[1:-1] = np.abs(wrap_angle(np.diff(self._yaw)))
        self._turn = turn
        lc = np.isin(self._cmd, (RoadOption.CHANGELANELEFT, RoadOption.CHANGELANERIGHT))
        self._lane_change, self._lane_change_idx = self._p[lc], np.flatnonzero(lc)
        self.bend_max, self.lane_change_m = float(bend_max), float(lane_change_m)
        # None: no reference within lane_change_m of a lane-change point on either side (the old rule); a value:
        # within lane_change_m before it, and only lane_change_after_m once the ego's segment is past it
        self.lane_change_after_m = None if lane_change_after_m is None else float(lane_change_after_m)
        self.turns = bool(turns)  # junction turns (LEFT / RIGHT and their bends) are a reference too
        self.straight_bends = bool(straight_bends)  # ... and a STRAIGHT junction pass's bends (a roundabout's ring)
        self._seg = 0

    @property
    def segment(self) -> int:
        """Index of the segment the ego was last matched to (plan point i -> i + 1)."""
        return self._seg

    def _nearest(self, p: np.ndarray) -> int:
        hi = min(len(self._u), self._seg + 1 + self.LOOK_SEGMENTS)
        idx = np.arange(self._seg, hi)
        rel = p - self._p[idx]
        along = np.clip(np.einsum("ij,ij->i", rel, self._u[idx]), 0.0, self._len[idx])
        foot = self._p[idx] + along[:, None] * self._u[idx]
        return int(idx[int(np.argmin(np.linalg.norm(p - foot, axis=1)))])

    def _reference(self, p: np.ndarray, k: int) -> tuple[float, float, float]:
        """(cross-track [m, + left], reference yaw [rad], curvature [1/m]) of point `p` against segment k's arc."""
        a, u, length = self._p[k], self._u[k], self._len[k]
        r = p - a
        along, lateral = float(u @ r), float(u[0] * r[1] - u[1] * r[0])
        f = min(1.0, max(0.0, along / length))
        kappa = (1.0 - f) * self._kappa[k] + f * self._kappa[k + 1]
        kappa = math.copysign(min(abs(kappa), 1.9 / length), kappa)  # an arc through both ends exists
        if abs(kappa) < self.STRAIGHT_KAPPA:
            return lateral, float(self._yaw[k]), 0.0
        sigma, radius = math.copysign(1.0, kappa), 1.0 / abs(kappa)
        left = np.array([-u[1], u[0]])
        centre = a + u * (length / 2) + left * sigma * math.sqrt(radius**2 - (length / 2) ** 2)
        q = p - centre
        cte = sigma * (radius - math.hypot(*q))
        return cte, math.atan2(q[1], q[0]) + sigma * math.pi / 2, kappa

    def _near_lane_change(self, p: np.ndarray, k: int) -> bool:
        """Whether `p` (on segment k) is too near a lane-change point of the plan for the plan to be a reference."""
        if not len(self._lane_change):
            return False
        dist = np.linalg.norm(self._lane_change - p, axis=1)
        if self.lane_change_after_m is None:
            return bool(np.min(dist) <= self.lane_change_m)
        limit = np.where(self._lane_change_idx > k, self.lane_change_m, self.lane_change_after_m)
        return bool(np.any(dist <= limit))

    def offset(self, x: float, y: float, yaw: float, probe: np.ndarray | None = None) -> RouteOffset:
        """The ego pose (x, y, yaw; world frame) against the reference; `probe`, an ego-frame point (x, y),
        is measured against the same reference without moving the tracked segment."""
        p = np.array([x, y], dtype=np.float64)
        k = self._seg = self._nearest(p)
        cte, ref_yaw, kappa = self._reference(p, k)
        he = float(wrap_angle(yaw - ref_yaw))
        probe_cte = None
        if probe is not None:
            q = ego_to_world(np.asarray(probe, dtype=np.float64)[:2], x, y, yaw)
            probe_cte = self._reference(q, self._nearest(q))[0]
        junction = np.flatnonzero(np.isin(self._cmd[k:-1], JUNCTION_COMMANDS))  # segments k.. that are junctions
        if len(junction) == 0:
            ahead = math.inf
        elif junction[0] == 0:
            ahead = 0.0
        else:
            along = float(np.clip(self._u[k] @ (p - self._p[k]), 0.0, self._len[k]))
            ahead = float(self._len[k] - along + self._len[k + 1:k + junction[0]].sum())
        reason = ""
        cmd, turns = int(self._cmd[k]), (RoadOption.LEFT, RoadOption.RIGHT)
        in_turn = self.turns and (cmd in turns or int(self._cmd[k + 1]) in turns)
        bends_ok = in_turn or (self.straight_bends and RoadOption.STRAIGHT in (cmd, int(self._cmd[k + 1])))
        if max(self._turn[k], self._turn[k + 1]) > self.bend_max and not bends_ok:
            reason = "plan bends"
        elif cmd not in (RoadOption.LANEFOLLOW, RoadOption.STRAIGHT) and not (in_turn and cmd in turns):
            reason = f"command {RoadOption.NAMES[cmd]}"
        elif self._near_lane_change(p, k):
            reason = "lane change near"
        return RouteOffset(cte, he, not reason, reason, kappa, probe_cte, ahead)
