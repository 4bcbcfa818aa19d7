"""Background vehicles: lane-following NPCs with highway-env's IDM and junction rules.

Each NPC rides its lane centre line (lane, s) and picks a random route through the lane graph. Its
longitudinal acceleration is highway-env's Intelligent Driver Model (IDMVehicle's equation and
constants), vectorised over all NPCs:

    a = a_max [1 - (v / v0)^delta - (d*(v, dv) / d)^2],   d* = d0 + v T + v dv / (2 sqrt(a_max b))

where d is the centre distance to the nearest obstacle along the NPC's path: the leader on its lanes, a
virtual stop at the stop line (red/yellow light, stop sign before the full stop, no right of way), or a
pedestrian / the ego inside its path corridor. Junction rules: obey the light; stop at stop signs, then
go when the through road is clear; unprotected left turns yield to oncoming traffic; roundabout entries
yield to the ring; never enter a junction while a conflicting connector is occupied or the exit is full.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from highway_env.vehicle.behavior import IDMVehicle

from idvs.sim import junction_rules
from idvs.sim.config import DT, TrafficConfig
from idvs.sim.geometry import wrap_angle
from idvs.sim.signals import GREEN, SignalTiming
from idvs.sim.town import CONTROL_SIGNAL, CONTROL_STOP, Town
from idvs.sim.types import ActorId, RoadOption

# highway-env's IDM constants (IDMVehicle class attributes), read once.
IDM_ACC_MAX = IDMVehicle.ACC_MAX  # 6.0 [m/s2]
IDM_COMFORT_ACC = IDMVehicle.COMFORT_ACC_MAX  # 3.0 [m/s2]
IDM_COMFORT_DEC = -IDMVehicle.COMFORT_ACC_MIN  # 5.0 [m/s2]
IDM_TIME_WANTED = IDMVehicle.TIME_WANTED  # 1.5 [s]
IDM_DELTA = IDMVehicle.DELTA  # 4.0


@dataclass
class Occupant:
    s: float
    v: float
    half_len: float
    who: int  # NPC index, -1 ego, -2 static obstacle


@dataclass
class NPC:
    uid: int
    lane: int
    s: float
    v: float
    length: float
    width: float
    v_factor: float
    route: list[int] = field(default_factory=list)  # upcoming lanes after `lane`
    wait: float = 0.0  # [s] waiting at a junction entry
    still: float = 0.0  # [s] continuously below 0.1 m/s
    stopped_at_sign: bool = False
    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0


class Traffic:
    def __init__(self, town: Town, lanemap, cfg: TrafficConfig, timing: SignalTiming, rng: np.random.Generator,
                 blocked_lanes: set[int]) -> None:
        self.town = town
        self.cfg = cfg
        self.timing = timing
        self.rng = rng
        self.blocked = set(blocked_lanes)
        self.npcs: list[NPC] = []
        self.next_uid = ActorId.NPC_FIRST
        self.b = cfg.behaviour
        self.rules = cfg.rules
        self._ego_disc_at = np.asarray(cfg.behaviour.ego_disc_at, float)
        self.static_in_lane: dict[int, list[Occupant]] = {}  # scenario obstacles standing in lanes
        self.lanemap = lanemap
        self._arm_conn: dict[tuple[int, int], frozenset[int]] = {}
        self._stem_wait: dict[int, float] = {}
        self._ego_xy = np.zeros(2)
        self._ego_still = 0.0  # [s] the ego continuously standing
        self._spawn_ok = np.array([ln.kind == "road" and ln.idx not in self.blocked for ln in town.lanes])
        self._lane_len = np.array([ln.length for ln in town.lanes])

    # ----------------------------------------------------------------------------------------- spawning
    def _new_npc(self, lane: int, s: float, v: float) -> NPC:
        truck = self.rng.random() < 0.1
        length = float(self.rng.uniform(6.5, 8.0) if truck else self.rng.uniform(4.2, 5.0))
        width = float(2.4 if truck else self.rng.uniform(1.8, 2.0))
        npc = NPC(self.next_uid, lane, s, v, length, width, float(self.rng.uniform(*self.cfg.speed_factor)))
        self.next_uid += 1
        self._extend(npc)
        return npc

    def _open(self, lane: int) -> bool:
        """A lane NPCs may route into: not blocked, and not a connector that only leads to blocked lanes."""
        if lane in self.blocked:
            return False
        L = self.town.lanes[lane]
        return L.kind == "road" or any(x not in self.blocked for x in L.successors)

    def _extend(self, npc: NPC) -> None:
        last = npc.route[-1] if npc.route else npc.lane
        while len(npc.route) < 4:
            succ = [x for x in self.town.lanes[last].successors if self._open(x)]
            if not succ:
                succ = self.town.lanes[last].successors
            last = succ[int(self.rng.integers(len(succ)))]
            npc.route.append(last)

    def spawn_around(self, ego_xy: np.ndarray, n: int | None = None, min_dist: float | None = None,
                     others: list[np.ndarray] | None = None) -> int:
        """Spawn up to `n` NPCs on road lanes between `min_dist` and `spawn_radius_m` of the ego.

        Candidate places are lane samples inside the spawn ring, so spawns are uniform along lane length.
        """
        n = self.cfg.n_vehicles - len(self.npcs) if n is None else n
        if n <= 0:
            return 0
        min_dist = self.cfg.min_spawn_dist_m if min_dist is None else min_dist
        lm = self.lanemap
        idx = np.array(lm.tree.query_ball_point(ego_xy, self.cfg.spawn_radius_m), dtype=np.int64)
        if len(idx) == 0:
            return 0
        idx = idx[self._spawn_ok[lm.lane_of[idx]]]
        idx = idx[np.linalg.norm(lm.pts[idx] - ego_xy, axis=1) >= min_dist]
        idx = idx[(lm.s_of[idx] > 3.0) & (lm.s_of[idx] < self._lane_len[lm.lane_of[idx]] - 8.0)]
        if len(idx) == 0:
            return 0
        occupied = np.array([[v.x, v.y] for v in self.npcs] + [np.asarray(o) for o in (others or [])]).reshape(-1, 2)
        made = 0
        for i in self.rng.choice(idx, size=min(len(idx), n * 6), replace=False):
            if made >= n:
                break
            p = lm.pts[i]
            if len(occupied) and float(np.min(np.sum((occupied - p) ** 2, axis=1))) < self.b.spawn_spacing_m**2:
                continue
            lane = int(lm.lane_of[i])
            L = self.town.lanes[lane]
            npc = self._new_npc(lane, float(lm.s_of[i]), float(self.rng.uniform(0.5, 1.0)) * L.speed_limit * 0.8)
            self._place(npc)
            self.npcs.append(npc)
            occupied = np.concatenate([occupied, p[None]])
            made += 1
        return made

    def add_npc(self, lane: int, s: float, v: float, route: list[int]) -> NPC:
        """Scenario hook: an NPC on a given lane with a given route."""
        npc = NPC(self.next_uid, lane, s, v, 4.6, 1.9, 1.0, list(route))
        self.next_uid += 1
        self._extend(npc)
        self._place(npc)
        self.npcs.append(npc)
        return npc

    def _place(self, npc: NPC) -> None:
        L = self.town.lanes[npc.lane]
        npc.x = float(np.interp(npc.s, L.s, L.pts[:, 0]))
        npc.y = float(np.interp(npc.s, L.s, L.pts[:, 1]))
        npc.yaw = float(np.interp(npc.s, L.s, L.heading_u))

    # --------------------------------------------------------------------------------------------- step
    def step(self, t: float, ego_xy: np.ndarray, ego_v: float, ego_yaw: float, ego_lanes: list[tuple[int, float]],
             ego_half_len: float, peds: np.ndarray, ego_signal: int = -1) -> None:
        """Advance all NPCs by DT. `ego_lanes`: (lane, s) pairs the ego overlaps; `peds`: (m, 2) positions;
        `ego_signal`: the lane the ego's indicator asks to merge into (-1: none)."""
        lanes = self.town.lanes
        self._ego_xy = np.asarray(ego_xy, dtype=float)
        self._ego_still = self._ego_still + DT if ego_v < 0.1 else 0.0
        occ = self.occupancy(ego_lanes, ego_v, ego_half_len)
        self._update_stem_waits(occ)
        conn_busy: set[int] = {ln for ln in occ if lanes[ln].kind in ("connector", "corner", "ring")}
        n = len(self.npcs)
        gap = np.full(n, 1e3)
        v_lead = np.zeros(n)
        d0 = np.full(n, self.b.gap_vehicle_m)
        # the ego's body as three discs along its heading (rear, centre, front): an NPC merging behind it
        # must see its rear, not only its centre
        ego_dir = np.array([np.cos(ego_yaw), np.sin(ego_yaw)])
        disc_at = self._ego_disc_at * max(ego_half_len - self.b.ego_disc_r_m, 0.0)
        ego_discs = np.asarray(ego_xy, float)[None] + np.outer(disc_at, ego_dir)
        corridor_objs = np.concatenate([peds.reshape(-1, 2), ego_discs])
        obj_r = np.concatenate([np.full(len(peds), 0.4), np.full(len(ego_discs), self.b.ego_disc_r_m)])
        obj_is_ego = np.zeros(len(obj_r), bool)
        obj_is_ego[len(peds):] = True
        ego_in_chain = {lane for lane, _ in ego_lanes}
        if n:  # objects in a box ahead of each NPC (cheap prefilter for the path-corridor check)
            pos = np.array([[v.x, v.y] for v in self.npcs])
            yaw = np.array([v.yaw for v in self.npcs])
            d = corridor_objs[None] - pos[:, None]  # (n, m, 2)
            c, s_ = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
            lx = c * d[..., 0] + s_ * d[..., 1]
            ly = -s_ * d[..., 0] + c * d[..., 1]
            near_obj = (lx > 0.0) & (lx < self.b.corridor_m + 2.0) & (np.abs(ly) < 2.5 + 0.45 * lx)
        merging = self._merging_ego(ego_xy, ego_v, ego_yaw, ego_half_len, ego_signal)
        for i, npc in enumerate(self.npcs):
            g, vl, dd = self._leader(npc, i, occ)
            mg = merging.get(i)
            if mg is not None and mg < g:
                g, vl, dd = mg, ego_v, self.b.gap_vehicle_m
            sg = self._junction_stop(npc, t, occ, conn_busy)
            if sg is not None and sg < g:
                g, vl, dd = sg, 0.0, self.b.gap_stopline_m
            if near_obj[i].any():
                cg = self._corridor(npc, corridor_objs[near_obj[i]], obj_r[near_obj[i]],
                                    obj_is_ego[near_obj[i]] & bool(ego_in_chain & ({npc.lane} | set(npc.route))))
                if cg is not None and cg < g:
                    g, vl, dd = cg, 0.0, self.b.gap_ped_m
            gap[i], v_lead[i], d0[i] = g, vl, dd
        if n == 0:
            return
        v = np.array([x.v for x in self.npcs])
        v0 = np.array([lanes[x.lane].speed_limit * x.v_factor for x in self.npcs])
        # slow down ahead of a curved connector: look at the next lane's limit
        for i, npc in enumerate(self.npcs):
            nxt = lanes[npc.route[0]]
            if nxt.speed_limit < lanes[npc.lane].speed_limit:
                dist = lanes[npc.lane].length - npc.s
                v0[i] = min(v0[i], float(np.sqrt(nxt.speed_limit**2 + 2 * 1.5 * max(dist - 3.0, 0.0))))
        half = np.array([x.length / 2 for x in self.npcs])
        acc = idm_acceleration(v, v0, gap - half, v_lead, d0)
        v_new = np.clip(v + acc * DT, 0.0, None)
        ds = 0.5 * (v + v_new) * DT
        for i, npc in enumerate(self.npcs):
            npc.v = float(v_new[i])
            npc.still = npc.still + DT if npc.v < 0.1 else 0.0
            npc.s += float(ds[i])
            while npc.s > lanes[npc.lane].length:
                npc.s -= lanes[npc.lane].length
                npc.lane = npc.route.pop(0)
                npc.stopped_at_sign = False
                npc.wait = 0.0
                self._extend(npc)
            self._place(npc)

    def _merging_ego(self, ego_xy, ego_v: float, ego_yaw: float, ego_half_len: float, signal: int) -> dict[int, float]:
        """NPC index -> centre distance to the ego for NPCs that let the ego merge in front of them.

        Courtesy, as drivers do for a car with its indicator on: the ego's route needs it in lane `signal`
        (the neighbour of the lane it is in, see World._signal), it waits slow beside that lane, and the NPC
        in that lane has not yet reached it (its front behind the ego's rear): the NPC treats the ego as
        its leader and stops behind it, which opens the gap."""
        out: dict[int, float] = {}
        if signal < 0 or ego_v > self.b.merge_max_v or not self.npcs:
            return out
        L = self.town.lanes[signal]
        d = np.hypot(L.pts[:, 0] - ego_xy[0], L.pts[:, 1] - ego_xy[1])
        k = int(np.argmin(d))
        dh = abs(float(wrap_angle(ego_yaw - float(L.heading_u[k]))))
        if d[k] > self.b.merge_lat_m or dh > np.radians(self.b.merge_max_dh_deg):
            return out
        s_ego = float(L.s[k])
        for i, npc in enumerate(self.npcs):
            if npc.lane != signal:
                continue
            ahead = s_ego - npc.s
            if npc.length / 2 < ahead - ego_half_len + 1.0 and ahead < self.b.merge_range_m:
                out[i] = ahead - ego_half_len
        return out

    def _leader(self, npc: NPC, i: int, occ: dict[int, list[Occupant]]) -> tuple[float, float, float]:
        """Centre distance to the nearest occupant ahead along the NPC's lanes (plus its half length)."""
        lanes = self.town.lanes
        offset = -npc.s
        for k, ln in enumerate([npc.lane] + npc.route):
            for o in occ.get(ln, ()):
                if o.who == i:
                    continue
                ahead = offset + o.s
                if ahead > 0.0 or (k == 0 and o.s > npc.s - 0.01 and o.who != i and ahead >= 0):
                    if ahead > 0.0:
                        return ahead - o.half_len, o.v, self.b.gap_vehicle_m
            offset += lanes[ln].length
            if offset > self.b.lookahead_m:
                break
        return 1e3, 0.0, self.b.gap_vehicle_m

    def _junction_stop(self, npc: NPC, t: float, occ: dict[int, list[Occupant]], busy: set[int]) -> float | None:
        """Distance to a stop line the NPC must stop at (None = may proceed): the junction rules
        (`idvs.sim.junction_rules`, with ``cfg.rules``), then the NPC's own "do not block the box"."""
        lanes = self.town.lanes
        L = lanes[npc.lane]
        if L.kind == "connector" and L.turn == RoadOption.LEFT and self.town.junctions[L.junction].kind == "signal":
            # unprotected left: wait inside the junction at the turn's waiting point until oncoming is clear
            s_wait = L.wait_s
            if npc.s < s_wait and junction_rules.waits_for_gap(self, self.town.junctions[L.junction], L, occ, t,
                                                               self.rules):
                return s_wait - npc.s
            return None
        if L.kind != "road":
            return None
        nxt = lanes[npc.route[0]]
        if nxt.junction < 0:
            return None
        jn = self.town.junctions[nxt.junction]
        if jn.kind == "corner":
            return None
        dist = L.length - npc.s
        if dist > self.rules.lookahead_m:
            return None
        approach = junction_rules.Approach(jn, nxt, t, npc.v, dist, room_m=dist, line_m=dist - npc.length / 2,
                                           stopped=npc.stopped_at_sign)
        dec = junction_rules.entry_decision(self, approach, self.rules, occ, lambda c: bool(c & busy))
        npc.stopped_at_sign = dec.stopped
        stop = bool(dec.reason) or (dist < self.rules.conflict_check_m and self._exit_full(npc, occ))
        if stop:
            if npc.v < 0.1 and dist < 8.0:
                npc.wait += DT
            return dist
        if dist < 3.0:
            busy.add(nxt.idx)  # reserve: later NPCs in this step see the connector as taken
        return None

    def stem_wait_s(self, jn) -> float:
        """[s] how long some vehicle (NPC or ego) has been standing at junction `jn`'s stop-sign line."""
        return self._stem_wait.get(jn.id, 0.0)

    def _update_stem_waits(self, occ) -> None:
        """Seconds that some vehicle (NPC or ego) has been standing at each stop-sign line."""
        lanes = self.town.lanes
        for jn in self.town.junctions:
            if jn.kind != "stop" or np.hypot(*(jn.center - self._ego_xy)) > 150.0:
                continue
            waiting = any(lanes[ln].length - o.s < 8.0 and o.v < self.b.standing_v
                          for a in jn.arms.values() if a.control == CONTROL_STOP
                          for ln in a.in_lanes for o in occ.get(ln, ()))
            self._stem_wait[jn.id] = self._stem_wait.get(jn.id, 0.0) + DT if waiting else 0.0

    def _standing_s(self, o: Occupant) -> float:
        return self._ego_still if o.who == -1 else (self.npcs[o.who].still if o.who >= 0 else 0.0)

    @staticmethod
    def left_wait_taken(conn, occ) -> bool:
        """Is an unprotected left's waiting point (`Lane.wait_s`) taken? A car that has not yet driven 3 m past
        it holds it; the next turner waits before the junction."""
        return any(o.s < conn.wait_s + 3.0 for o in occ.get(conn.idx, ()))

    def yielding_lefts(self, jn, arm_in: int, occ) -> frozenset[int]:
        """Connectors of the opposite arm's unprotected left turn whose occupants all stand at or before
        their waiting point (front bumper at or before `Lane.wait_s`, whose pose clears the opposite arm's
        paths): they yield to traffic from `arm_in`, so they do not block it."""
        out = []
        opp = (arm_in + 2) % 4
        for ci in jn.connectors:
            c = self.town.lanes[ci]
            if c.arm_in == opp and c.turn == RoadOption.LEFT and \
                    all(o.s + o.half_len < c.wait_s + 0.1 for o in occ.get(ci, ())):
                out.append(ci)
        return frozenset(out)

    def from_arm(self, jn, d: int) -> frozenset[int]:
        key = (jn.id, d)
        if key not in self._arm_conn:
            self._arm_conn[key] = frozenset(c for c in jn.connectors if self.town.lanes[c].arm_in == d)
        return self._arm_conn[key]

    def occupancy(self, ego_lanes: list[tuple[int, float]] = (), ego_v: float = 0.0, ego_half_len: float = 2.45,
                  ) -> dict[int, list[Occupant]]:
        """Lane -> occupants sorted by s (NPCs, static in-lane obstacles, optionally the ego)."""
        occ: dict[int, list[Occupant]] = {k: list(v) for k, v in self.static_in_lane.items()}
        for i, npc in enumerate(self.npcs):
            occ.setdefault(npc.lane, []).append(Occupant(npc.s, npc.v, npc.length / 2, i))
        for lane, s in ego_lanes:
            occ.setdefault(lane, []).append(Occupant(s, ego_v, ego_half_len, -1))
        for v in occ.values():
            v.sort(key=lambda o: o.s)
        return occ

    def oncoming(self, jn, conn, occ, base: float | None = None, per_mps: float | None = None,
                 t: float | None = None) -> bool:
        """Would oncoming traffic reach the junction within the gap (base + per_mps * v metres; default the
        NPC rules' left-turn gap)?

        Opposing left-turners do not conflict (right-hand traffic) and are ignored; at yellow/red an
        oncoming vehicle that can still stop comfortably (d > v^2 / 2b + 2 m) is expected to stop; a
        standing oncoming vehicle yields to whoever is already inside the junction.
        """
        opp = jn.arms.get((conn.arm_in + 2) % 4)
        if opp is None:
            return False
        base = self.rules.left_gap_base_m if base is None else base
        per_mps = self.rules.left_gap_per_mps if per_mps is None else per_mps
        lanes = self.town.lanes
        stopping = t is not None and opp.control == CONTROL_SIGNAL and \
            self.timing.state(opp.group, t, jn.signal_offset) != GREEN
        for ln in opp.in_lanes:
            for o in occ.get(ln, ()):
                d = lanes[ln].length - o.s
                if o.who >= 0 and self.npcs[o.who].route and lanes[self.npcs[o.who].route[0]].turn == RoadOption.LEFT:
                    continue
                if stopping and d > o.v**2 / (2 * self.rules.comfort_dec) + self.rules.yellow_margin_m:
                    continue
                if o.v < 0.3:
                    if not stopping and d < self.b.left_courtesy_line_m and self._standing_s(o) > self.rules.courtesy_s:
                        return True  # it has waited long enough at the line: the left turner lets it go
                    continue  # standing: it yields to whoever is already in the junction
                if d < base + per_mps * o.v:
                    return True
        for ci in jn.connectors:
            c = lanes[ci]
            if c.arm_in == opp.d and c.turn != RoadOption.LEFT and occ.get(ci):
                return True
        return False

    def priority_traffic(self, jn, stem: int, occ, base: float | None = None, per_mps: float | None = None) -> bool:
        """Would through traffic reach a stop junction within base + per_mps * v metres (default the NPC
        rules' priority gap) of a car leaving its stem `stem`?"""
        lanes = self.town.lanes
        base = self.rules.priority_base_m if base is None else base
        per_mps = self.rules.priority_per_mps if per_mps is None else per_mps
        for d, a in jn.arms.items():
            if d == stem:
                continue
            for ln in a.in_lanes:
                if not occ.get(ln):
                    continue
                o = max(occ[ln], key=lambda x: x.s)  # the first in the lane: those behind it queue behind it
                d = lanes[ln].length - o.s
                if o.v < self.b.standing_v:
                    continue  # standing or creeping (queued, or letting us in at its line): not coming
                if d < base + per_mps * o.v:
                    return True
        return False

    def ring_traffic(self, jn, entry, occ) -> bool:
        lanes = self.town.lanes
        merge = entry.key[1]
        for ci in jn.connectors:
            c = lanes[ci]
            if c.kind == "ring" and c.key[1] == merge:
                for o in occ.get(ci, ()):
                    if c.length - o.s < 6.0 + 3.0 * o.v:
                        return True
                for prev in jn.connectors:
                    p = lanes[prev]
                    if p.kind == "ring" and p.key[1] == c.key[0] and occ.get(prev):
                        if max(o.s for o in occ[prev]) > p.length - 8.0:
                            return True
        return False

    def _exit_full(self, npc: NPC, occ) -> bool:
        """Do not block the box: the first road lane after the junction must have room for this car."""
        lanes = self.town.lanes
        for ln in npc.route[1:8]:
            if lanes[ln].kind == "road":
                os_ = occ.get(ln, ())
                return bool(os_) and os_[0].s - os_[0].half_len < npc.length + 2.0 and os_[0].v < 2.0
        return False

    def _corridor(self, npc: NPC, objs: np.ndarray, radii: np.ndarray, skip: np.ndarray) -> float | None:
        """Distance along the NPC's path to the first object (pedestrian, ego) within its corridor."""
        lanes = self.town.lanes
        pts, ss = [], []
        offset = -npc.s
        for ln in [npc.lane] + npc.route:
            L = lanes[ln]
            m = (L.s + offset > 0.0) & (L.s + offset < self.b.corridor_m)
            if m.any():
                pts.append(L.pts[m][::2])
                ss.append((L.s[m] + offset)[::2])
            offset += L.length
            if offset > self.b.corridor_m:
                break
        if not pts:
            return None
        P, S = np.concatenate(pts), np.concatenate(ss)
        d = np.linalg.norm(P[:, None] - objs[None], axis=-1)  # (n_pts, n_objs)
        hit = d < (npc.width / 2 + radii + 0.3)[None]
        hit[:, skip] = False
        if not hit.any():
            return None
        return float(S[np.argmax(hit.any(axis=1))])

    # ---------------------------------------------------------------------------------------- despawn
    def despawn_far(self, ego_xy: np.ndarray) -> None:
        """Remove NPCs outside the bubble, and (like CARLA's traffic manager) NPCs stuck for
        `stuck_despawn_s` that are not right next to the ego."""
        keep = []
        for npc in self.npcs:
            d = float(np.hypot(npc.x - ego_xy[0], npc.y - ego_xy[1]))
            if d > self.cfg.despawn_radius_m:
                continue
            if npc.still > self.cfg.stuck_despawn_s and d > 30.0:
                continue
            if npc.still > 10.0 and any(o.s > npc.s for o in self.static_in_lane.get(npc.lane, ())):
                continue  # queued behind a scenario obstacle it can never pass (NPCs do not overtake)
            keep.append(npc)
        self.npcs = keep

    def arrays(self) -> np.ndarray:
        """(n, 9) id, x, y, yaw, length, width, speed, static=0, height."""
        if not self.npcs:
            return np.zeros((0, 9))
        return np.array([[v.uid, v.x, v.y, v.yaw, v.length, v.width, v.v, 0.0, 3.2 if v.length > 6 else 1.5]
                         for v in self.npcs])


def idm_acceleration(v: np.ndarray, v0: np.ndarray, gap: np.ndarray, v_lead: np.ndarray,
                     d0: np.ndarray) -> np.ndarray:
    """highway-env's IDM (IDMVehicle.acceleration / desired_gap), vectorised; `gap` is bumper-to-obstacle.

    a = A [1 - (v/v0)^delta] - A (d*/gap)^2,  d* = d0 + v T + v (v - v_lead) / (2 sqrt(A B)), clipped to
    [-ACC_MAX, ACC_MAX] as highway-env clips its IDM output.
    """
    free = IDM_COMFORT_ACC * (1.0 - np.power(np.maximum(v, 0.0) / np.maximum(v0, 0.1), IDM_DELTA))
    d_star = d0 + v * IDM_TIME_WANTED + v * (v - v_lead) / (2.0 * np.sqrt(IDM_COMFORT_ACC * IDM_COMFORT_DEC))
    inter = IDM_COMFORT_ACC * np.square(np.maximum(d_star, 0.0) / np.maximum(gap, 0.1))
    return np.clip(free - inter, -IDM_ACC_MAX * 1.5, IDM_ACC_MAX)
