"""The expert's privileged planner: a path along the route and a speed profile, turned into waypoints.

It reads ground truth (it is the expert) and decides *where* and *how fast* to go; the hybrid safety
controller then drives those waypoints exactly as it drives a model's. Per step:

1. path: the route ahead from the ego's projection, 1 m spacing; during an overtake (scenario B) shifted
   into the oncoming lane by a smooth lateral offset profile;
2. hold points (stop before the line): red light, yellow when a comfortable stop is possible, an
   unprotected left turn while oncoming traffic would arrive within the gap time (scenario A), a stop
   sign until the full stop is made and the through road is clear, a roundabout entry while the ring is
   busy, any junction whose conflicting connector is occupied;
3. obstacles in the path corridor: a leader in the same direction caps the speed so the ego can stop
   behind it, anything else (pedestrians — also at their constant-velocity positions 1 and 2 s ahead —
   crossing or oncoming vehicles, static objects) is a hold point;
4. speed profile v(s) = min(v_max, sqrt(a_lat / kappa), sqrt(2 a_dec (s_hold - s)), leader caps), and the
   waypoints are the ego's positions at t = 0.5, 1.0, ..., 5.0 s integrating it with an acceleration limit.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from idvs.control import lane_change
from idvs.control.config import V_MAX, ExpertConfig, load_expert_config
from idvs.data.labels import N_WAYPOINTS, WAYPOINT_DT
from idvs.sim import junction_rules
from idvs.sim.config import DT
from idvs.sim.geometry import wrap_angle
from idvs.sim.types import XY, PedestrianCol, RoadOption, VehicleCol


@dataclass
class ExpertPlan:
    path: np.ndarray  # (N, 2) world frame, 1 m apart, starting at the ego's projection on the route
    v_limit: np.ndarray  # (N,) [m/s]
    waypoints: np.ndarray  # (10, 2) world frame, positions at t = 0.5 ... 5.0 s
    holds: list[tuple[float, str]] = field(default_factory=list)  # (s along path, reason)
    overtaking: bool = False


@dataclass
class _Overtake:
    s0: float  # route distance where the offset starts
    s1: float  # route distance where it is back to zero
    committed: bool = False


class ExpertPlanner:
    def __init__(self, world, cfg: ExpertConfig | None = None) -> None:
        self.cfg = cfg or load_expert_config()
        self.w = world
        self.town = world.town
        self.route = world.route
        self._stopped_at: set[int] = set()  # junction passes (index) where the stop-sign stop was made
        self._overtake: _Overtake | None = None
        self._lane_changes = lane_change.find_lane_changes(self.route, self.town)

    # ------------------------------------------------------------------------------------------- plan
    def plan(self, gt) -> ExpertPlan:
        route = self.route
        e = gt.ego
        ego_xy = np.array([e.x, e.y])
        i0 = gt.route_index
        # continuous projection of the ego on the route
        i1 = min(i0 + 1, len(route.points) - 1)
        seg = route.points[i1] - route.points[i0]
        t = float(np.clip(np.dot(ego_xy - route.points[i0], seg) / max(float(np.dot(seg, seg)), 1e-9), 0, 1))
        s_ego = float(route.s[i0] + t * (route.s[i1] - route.s[i0]))
        s_path = s_ego + np.arange(0.0, self.cfg.horizon_m, 1.0)
        s_path = s_path[s_path <= route.length]
        if len(s_path) < 2:
            s_path = np.array([s_ego, route.length + 0.5])
        base = np.stack([np.interp(s_path, route.s, route.points[:, 0]),
                         np.interp(s_path, route.s, route.points[:, 1])], axis=1)
        tang = np.gradient(base, axis=0)
        tang /= np.maximum(np.linalg.norm(tang, axis=1, keepdims=True), 1e-9)
        left = np.stack([-tang[:, 1], tang[:, 0]], axis=1)
        rel = s_path - s_ego
        holds: list[tuple[float, str]] = []
        caps = np.full(len(s_path), V_MAX)
        # scenario B: obstacle in the lane -> overtake through the oncoming lane when it is clear
        offset = self._overtake_offset(gt, s_ego, s_path, base, holds)
        path = base + left * offset[:, None]
        path = self._lane_changes_path(gt, s_ego, s_path, path, holds, caps)
        self._junction_holds(gt, s_ego, holds)
        self._corridor(gt, path, rel, caps, holds, e.speed)
        # speed profile
        v = np.minimum(caps, _curvature_speed(path, self.cfg.a_lat))
        if s_path[-1] >= route.length - 0.5:  # stop at the route end
            holds.append((route.length - s_ego, "route end"))
        for s_hold, _ in holds:
            v = np.minimum(v, np.sqrt(2 * self.cfg.a_dec * np.clip(s_hold - rel, 0.0, None)))
        v = _brake_ahead(v, rel, self.cfg.a_dec)
        wps = _integrate(path, rel, v, e.speed, self.cfg.a_acc)
        return ExpertPlan(path, v, wps, holds, self._overtake is not None and self._overtake.committed)

    # ------------------------------------------------------------------------------------- junctions
    def _junction_holds(self, gt, s_ego: float, holds: list) -> None:
        """The next junction's hold point: the sim's junction rules (`idvs.sim.junction_rules`) with the
        expert's values (``cfg.rules``), distances measured from the front bumper less the stop margin."""
        w, rules = self.w, self.cfg.rules
        town, tr = self.town, w.traffic
        front = s_ego + gt.ego_size[0] / 2
        for k, jp in enumerate(self.route.junctions):
            if jp.s_exit < s_ego:
                continue
            jn = town.junctions[jp.junction]
            conn = town.lanes[jp.lanes[0]]
            if front > jp.s_entry + 0.5:  # inside the junction: only an unprotected left still waits
                s_wait = jp.s_entry + conn.wait_s
                if jp.kind == "signal" and jp.turn == RoadOption.LEFT and front < s_wait + 0.5 and \
                        junction_rules.waits_for_gap(tr, jn, conn, tr.occupancy(), w.t, rules):
                    holds.append((s_wait - s_ego - gt.ego_size[0] / 2, "unprotected left: waiting for a gap"))
                return
            d_line = jp.s_entry - s_ego
            if d_line > rules.lookahead_m:
                return
            s_hold = d_line - gt.ego_size[0] / 2 - self.cfg.stop_margin_m
            occ = tr.occupancy()
            approach = junction_rules.Approach(jn, conn, w.t, gt.ego.speed, d_line, room_m=s_hold, line_m=s_hold,
                                               stopped=k in self._stopped_at)
            dec = junction_rules.entry_decision(tr, approach, rules, occ, lambda c, o=occ: any(o.get(x) for x in c))
            if dec.stopped:
                self._stopped_at.add(k)
            if dec.reason:
                holds.append((s_hold, dec.reason))
            return

    # ---------------------------------------------------------------------------------- lane changes
    def _lane_changes_path(self, gt, s_ego: float, s_path: np.ndarray, path: np.ndarray, holds: list,
                           caps: np.ndarray) -> np.ndarray:
        half = gt.ego_size[0] / 2
        for lc in self._lane_changes:
            if max(lc.s_start + lc.length, lc.s_route + lane_change.LANE_CHANGE_LEN) < s_ego or \
                    lc.s_earliest > s_path[-1]:
                continue
            dec = lane_change.update(lc, self.town, gt, s_ego + half)
            if dec.hold is not None:
                holds.append((dec.hold - s_ego - half, "lane change: target lane busy"))
                caps[:] = np.minimum(caps, dec.v_cap)
            path = lane_change.reshape_path(lc, self.town, s_path, path)
        return path

    # ------------------------------------------------------------------------------------- overtake
    def _overtake_offset(self, gt, s_ego: float, s_path: np.ndarray, base: np.ndarray, holds: list) -> np.ndarray:
        ot = self._overtake
        if ot is not None and s_ego > ot.s1:
            self._overtake = ot = None
        if ot is None:
            ot = self._find_obstacle(gt, s_ego)
            self._overtake = ot
        if ot is None:
            return np.zeros(len(s_path))
        if not ot.committed:
            if self._oncoming_clear(gt, s_ego, ot):
                ot.committed = True
            else:
                hold = ot.s0 + self.cfg.overtake_ramp_m - 2.0 - s_ego - gt.ego_size[0] / 2 - self.cfg.obstacle_gap_m
                holds.append((hold, "overtake: oncoming lane busy"))
                return np.zeros(len(s_path))
        up = np.clip((s_path - ot.s0) / self.cfg.overtake_ramp_m, 0, 1)
        down = np.clip((ot.s1 - s_path) / self.cfg.overtake_ramp_m, 0, 1)
        prof = np.minimum(up, down)
        return self.cfg.overtake_offset_m * prof * prof * (3 - 2 * prof)

    def _find_obstacle(self, gt, s_ego: float) -> _Overtake | None:
        v = gt.vehicles
        if len(v) == 0:
            return None
        static = v[v[:, VehicleCol.STATIC] > 0]
        route, town = self.route, self.town
        for row in static:
            i, d = route.project(row[XY], gt.route_index, window=45)
            if d > 1.2 or route.s[i] < s_ego + 2.0:
                continue
            lane = town.lanes[int(route.lane[i])]
            if lane.kind != "road" or town.edges[lane.edge].n_lanes != 1:
                continue
            s_obs, half = float(route.s[i]), row[VehicleCol.LENGTH] / 2
            ramp = self.cfg.overtake_ramp_m
            return _Overtake(s_obs - half - ramp - 3.0, s_obs + half + ramp + 3.0)
        return None

    def _oncoming_clear(self, gt, s_ego: float, ot: _Overtake) -> bool:
        """No oncoming vehicle in the oncoming lane can reach the manoeuvre area before the ego leaves it."""
        route = self.route
        t_need = (ot.s1 - s_ego) / self.cfg.overtake_speed + self.cfg.overtake_margin_s
        v = gt.vehicles
        moving = v[v[:, VehicleCol.STATIC] == 0]
        for row in moving:
            i, d = route.project(row[XY], gt.route_index, window=160)
            if not (1.5 < d < 6.0):
                continue
            p, q = route.points[i], route.points[min(i + 1, len(route.points) - 1)]
            tang = (q - p) / max(float(np.linalg.norm(q - p)), 1e-9)
            rel = row[XY] - p
            lateral = -tang[1] * rel[0] + tang[0] * rel[1]
            yaw = row[VehicleCol.YAW]
            opposite = np.cos(yaw) * tang[0] + np.sin(yaw) * tang[1] < -0.5
            if lateral <= 0 or not opposite:
                continue
            s_o = float(route.s[i])
            if s_o < s_ego - 5.0:
                continue
            if s_o < ot.s1 + 5.0:
                return False
            if (s_o - ot.s1) / max(row[VehicleCol.SPEED], 0.5) < t_need:
                return False
        return True

    # -------------------------------------------------------------------------------------- corridor
    def _corridor(self, gt, path: np.ndarray, rel: np.ndarray, caps: np.ndarray, holds: list, v_ego: float) -> None:
        L, W = gt.ego_size
        h = np.arctan2(np.gradient(path[:, 1]), np.gradient(path[:, 0]))
        objs = []
        v = gt.vehicles
        # object rows: x, y, yaw, length, width, speed, static, pedestrian, prediction time [s]
        V, P = VehicleCol, PedestrianCol
        if len(v):
            objs += [(r[V.X], r[V.Y], r[V.YAW], r[V.LENGTH], r[V.WIDTH], r[V.SPEED], r[V.STATIC] > 0, False, 0.0)
                     for r in v]
        p = gt.pedestrians
        for r in p:
            for t in (0.0, 1.0, 2.0):
                objs.append((r[P.X] + np.cos(r[P.YAW]) * r[P.SPEED] * t, r[P.Y] + np.sin(r[P.YAW]) * r[P.SPEED] * t,
                             r[P.YAW], 0.8, 0.8, 0.0, False, True, t))
        if not objs:
            return
        O = np.array(objs, dtype=float)
        near = np.hypot(O[:, 0] - path[0, 0], O[:, 1] - path[0, 1]) < self.cfg.horizon_m + 5
        O = O[near]
        if len(O) == 0:
            return
        dx = path[:, None, 0] - O[None, :, 0]  # (N, M)
        dy = path[:, None, 1] - O[None, :, 1]
        c, s = np.cos(O[:, 2])[None], np.sin(O[:, 2])[None]
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        margin = np.where(O[:, 7] > 0, 0.6, 0.35)[None]
        hit = (np.abs(lx) < O[None, :, 3] / 2 + W / 2 + margin) & (np.abs(ly) < O[None, :, 4] / 2 + W / 2 + margin)
        hit[rel < -0.5] = False
        for m in np.nonzero(hit.any(axis=0))[0]:
            k = int(np.argmax(hit[:, m]))
            s_hit = float(rel[k])
            if s_hit < L / 2 - 1.0:
                continue  # already beside / overlapping the ego: the safety controller handles it
            ped, t_pred = O[m, 7] > 0, O[m, 8]
            if ped and t_pred > 0 and s_hit > v_ego * t_pred + 10.0:
                continue  # the pedestrian will be there long before the ego
            dh = abs(float(wrap_angle(O[m, 2] - h[k])))
            gap = L / 2 + O[m, 3] / 2 + self.cfg.obstacle_gap_m
            if not ped and O[m, 6] == 0 and dh < np.pi / 4 and O[m, 5] > 0.5:
                vl = O[m, 5] * np.cos(dh)  # a leader: follow it
                caps[:] = np.minimum(caps, np.sqrt(vl**2 + 2 * self.cfg.a_dec * np.clip(s_hit - gap - rel, 0.0, None)))
            else:
                holds.append((s_hit - gap, "pedestrian" if ped else "obstacle in path"))


def _curvature_speed(path: np.ndarray, a_lat: float) -> np.ndarray:
    """v <= sqrt(a_lat / kappa), kappa = |d heading / ds| on the 1 m spaced path."""
    h = np.unwrap(np.arctan2(np.gradient(path[:, 1]), np.gradient(path[:, 0])))
    kappa = np.abs(np.gradient(h))  # per metre (1 m spacing)
    return np.sqrt(a_lat / np.maximum(kappa, 1e-6))


def _brake_ahead(v: np.ndarray, rel: np.ndarray, a_dec: float) -> np.ndarray:
    """Backward pass: v(s) <= sqrt(v(s')^2 + 2 a_dec (s' - s)) for every s' > s, so the ego slows down
    *before* a curve or a hold point instead of at it."""
    out = v.copy()
    for i in range(len(out) - 2, -1, -1):
        out[i] = min(out[i], float(np.sqrt(out[i + 1] ** 2 + 2 * a_dec * (rel[i + 1] - rel[i]))))
    return out


def _integrate(path: np.ndarray, rel: np.ndarray, v_lim: np.ndarray, v0: float, a_acc: float) -> np.ndarray:
    """Positions at t = 0.5, ..., 5.0 s driving the speed profile with acceleration <= a_acc."""
    dt = DT
    s, v = 0.0, float(v0)
    out = []
    steps = int(round(WAYPOINT_DT / dt))
    for _ in range(N_WAYPOINTS):
        for _ in range(steps):
            cap = float(np.interp(s, rel, v_lim))
            v = min(v + a_acc * dt, cap)
            s += v * dt
        out.append(s)
    sw = np.minimum(np.array(out), rel[-1])
    return np.stack([np.interp(sw, rel, path[:, 0]), np.interp(sw, rel, path[:, 1])], axis=1)
