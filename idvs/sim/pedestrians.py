"""Pedestrians: walk the sidewalk loop around their block, cross at crosswalks on their walk signal.

Modes: WALK along a block loop; TO_CROSS walking to a crosswalk end; WAIT for the walk phase;
CROSS straight over the crosswalk; HIDDEN (scenario C: standing behind an occluder until triggered);
JAYWALK straight across the road (scenario C), then WALK again on the nearest loop.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from idvs.sim.config import DT, TrafficConfig
from idvs.sim.signals import SignalTiming
from idvs.sim.town import CONTROL_SIGNAL, Town

WALK, TO_CROSS, WAIT, CROSS, HIDDEN, JAYWALK = range(6)
PROBE_M = 0.8  # [m] a pedestrian looks this far ahead for a car in its way ...
PROBE_MARGIN_M = 0.4  # [m] ... with this margin around the car's box, and waits while there is one
TURN_BACK_S = 3.0  # [s] a pedestrian blocked this long by the ego turns back (sidewalk, crosswalk) ...
TURN_BACK_M = 3.0  # [m] ... or steps back this far (walking to a crosswalk, jaywalking)
GAIT_HZ_PER_MPS = 1.2  # [steps/s per m/s] limb cycle rate (for rendering moving limbs)


@dataclass
class Ped:
    uid: int
    mode: int
    x: float
    y: float
    speed: float
    loop: int = 0
    u: float = 0.0  # arc length along the loop
    direction: int = 1
    target: np.ndarray | None = None  # TO_CROSS / CROSS / JAYWALK destination
    cross: int = -1  # crosswalk index
    cooldown: float = 0.0
    yaw: float = 0.0
    phase: float = 0.0  # gait phase [0, 1)
    trigger_s: float = -1.0  # HIDDEN: route distance that releases the pedestrian
    blocked: bool = False  # waiting for a car in its way (reports speed 0)
    blocked_s: float = 0.0


class Pedestrians:
    def __init__(self, town: Town, cfg: TrafficConfig, timing: SignalTiming, rng: np.random.Generator) -> None:
        self.town, self.cfg, self.timing, self.rng = town, cfg, timing, rng
        self.loops = town.sidewalk_loops
        self.loop_s = [np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(lp, axis=0), axis=1))])
                       for lp in self.loops]
        pts, owner, uu = [], [], []
        for k, (lp, s) in enumerate(zip(self.loops, self.loop_s, strict=True)):
            pts.append(lp)
            owner.append(np.full(len(lp), k))
            uu.append(s)
        self._pts, self._owner, self._u = np.concatenate(pts), np.concatenate(owner), np.concatenate(uu)
        self._tree = cKDTree(self._pts)
        # crosswalks: (junction, arm, end_a, end_b)
        self.crosswalks = []
        for jn in town.junctions:
            for a in jn.arms.values():
                if a.crosswalk_ends is not None:
                    self.crosswalks.append((jn, a, a.crosswalk_ends[0], a.crosswalk_ends[1]))
        ends = [c[2] for c in self.crosswalks] + [c[3] for c in self.crosswalks]
        self._cw_tree = cKDTree(np.array(ends)) if ends else None
        self.peds: list[Ped] = []
        self.next_uid = 1
        self._tick = 0

    def _loop_pos(self, loop: int, u: float) -> np.ndarray:
        s = self.loop_s[loop]
        u = u % s[-1]
        lp = self.loops[loop]
        return np.array([np.interp(u, s, lp[:, 0]), np.interp(u, s, lp[:, 1])])

    def spawn_around(self, ego_xy: np.ndarray, n: int | None = None, min_dist: float = 20.0) -> int:
        n = self.cfg.n_pedestrians - sum(p.mode != HIDDEN for p in self.peds) if n is None else n
        made = 0
        for _ in range(n * 8):
            if made >= n:
                break
            i = int(self.rng.integers(len(self._pts)))
            p = self._pts[i]
            d = float(np.linalg.norm(p - ego_xy))
            if not min_dist <= d <= self.cfg.spawn_radius_m - 15.0:
                continue
            ped = Ped(self.next_uid, WALK, float(p[0]), float(p[1]), float(self.rng.uniform(*self.cfg.ped_speed_mps)),
                      loop=int(self._owner[i]), u=float(self._u[i]), direction=1 if self.rng.random() < 0.5 else -1,
                      phase=float(self.rng.random()))
            self.next_uid += 1
            self.peds.append(ped)
            made += 1
        return made

    def add_hidden(self, xy: np.ndarray, target: np.ndarray, trigger_s: float, speed: float) -> Ped:
        """Scenario C: a pedestrian standing at xy who walks to `target` once the ego passes trigger_s."""
        ped = Ped(self.next_uid, HIDDEN, float(xy[0]), float(xy[1]), speed, target=np.asarray(target, float),
                  trigger_s=trigger_s)
        d = ped.target - xy
        ped.yaw = float(np.arctan2(d[1], d[0]))
        self.next_uid += 1
        self.peds.append(ped)
        return ped

    def step(self, t: float, ego_route_s: float, vehicles: np.ndarray | None = None) -> None:
        """Advance by DT. `vehicles`: (n, 5) x, y, yaw, length, width of the cars a pedestrian must not walk
        into (the world passes the ego): a pedestrian whose next PROBE_M is inside one (plus PROBE_MARGIN_M)
        waits (speed 0 in `arrays`) and turns back after TURN_BACK_S (see _turn_back)."""
        self._tick += 1
        blocked = self._blocked(vehicles)
        for k, p in enumerate(self.peds):
            p.cooldown = max(p.cooldown - DT, 0.0)
            moving = True
            p.blocked = bool(blocked[k]) and p.mode in (WALK, TO_CROSS, CROSS, JAYWALK)
            if p.blocked:
                p.blocked_s += DT
                if p.blocked_s > TURN_BACK_S:  # the car stays: go back the way it came
                    self._turn_back(p)
                continue
            p.blocked_s = 0.0
            if p.mode == HIDDEN:
                moving = False
                if ego_route_s >= p.trigger_s:
                    p.mode = JAYWALK
            elif p.mode == WALK:
                p.u += p.direction * p.speed * DT
                q = self._loop_pos(p.loop, p.u)
                self._set_pos(p, q)
                if p.cooldown == 0.0 and self._cw_tree is not None and (self._tick + p.uid) % 4 == 0:
                    d, k = self._cw_tree.query(q)
                    if d < 2.5:
                        p.cooldown = 25.0
                        if self.rng.random() < self.cfg.cross_prob:
                            ci = k % len(self.crosswalks)
                            jn, arm, a, b = self.crosswalks[ci]
                            start, end = (a, b) if k < len(self.crosswalks) else (b, a)
                            p.mode, p.cross, p.target = TO_CROSS, ci, start
                            p._end = end  # type: ignore[attr-defined]
            elif p.mode == TO_CROSS:
                if self._walk_to(p, p.target):
                    p.mode = WAIT
            elif p.mode == WAIT:
                moving = False
                jn, arm, _, _ = self.crosswalks[p.cross]
                ok = (not arm.control == CONTROL_SIGNAL) or self.timing.ped_walk(arm.group, t, jn.signal_offset)
                if ok:
                    p.mode, p.target = CROSS, p._end  # type: ignore[attr-defined]
            elif p.mode in (CROSS, JAYWALK):
                if self._walk_to(p, p.target):
                    self._rejoin(p)
            if moving:
                p.phase = (p.phase + GAIT_HZ_PER_MPS * p.speed * DT) % 1.0

    def _turn_back(self, p: Ped) -> None:
        p.blocked_s = 0.0
        p.yaw = float(np.arctan2(-np.sin(p.yaw), -np.cos(p.yaw)))  # face away (the probe looks this way now)
        if p.mode == WALK:
            p.direction = -p.direction
        elif p.mode == CROSS:  # back to the kerb it started from
            start = p.target
            jn, arm, a, b = self.crosswalks[p.cross]
            p.target = a if np.allclose(start, b) else b
            p._end = start  # type: ignore[attr-defined]
        else:  # TO_CROSS / JAYWALK: step back, then rejoin the sidewalk
            p.mode = JAYWALK
            p.target = np.array([p.x, p.y]) + TURN_BACK_M * np.array([np.cos(p.yaw), np.sin(p.yaw)])

    def _blocked(self, vehicles: np.ndarray | None) -> np.ndarray:
        n = len(self.peds)
        if vehicles is None or len(vehicles) == 0 or n == 0:
            return np.zeros(n, bool)
        P = np.array([[p.x, p.y, p.yaw] for p in self.peds])
        probe = P[:, :2] + PROBE_M * np.stack([np.cos(P[:, 2]), np.sin(P[:, 2])], axis=1)
        V = np.asarray(vehicles, float)
        d = probe[:, None, :] - V[None, :, :2]  # (peds, vehicles, 2)
        c, s_ = np.cos(V[:, 2])[None], np.sin(V[:, 2])[None]
        lx = c * d[..., 0] + s_ * d[..., 1]
        ly = -s_ * d[..., 0] + c * d[..., 1]
        inside = (np.abs(lx) < V[None, :, 3] / 2 + PROBE_MARGIN_M) & (np.abs(ly) < V[None, :, 4] / 2 + PROBE_MARGIN_M)
        return inside.any(axis=1)

    def _set_pos(self, p: Ped, q: np.ndarray) -> None:
        dx, dy = q[0] - p.x, q[1] - p.y
        if dx * dx + dy * dy > 1e-8:
            p.yaw = float(np.arctan2(dy, dx))
        p.x, p.y = float(q[0]), float(q[1])

    def _walk_to(self, p: Ped, target: np.ndarray) -> bool:
        d = target - np.array([p.x, p.y])
        n = float(np.linalg.norm(d))
        step = p.speed * DT
        if n <= step:
            self._set_pos(p, target)
            return True
        self._set_pos(p, np.array([p.x, p.y]) + d / n * step)
        return False

    def _rejoin(self, p: Ped) -> None:
        _, i = self._tree.query([p.x, p.y])
        p.mode, p.loop, p.u = WALK, int(self._owner[i]), float(self._u[i])
        p.direction = 1 if self.rng.random() < 0.5 else -1
        p.cooldown = 20.0

    def despawn_far(self, ego_xy: np.ndarray) -> None:
        r = self.cfg.despawn_radius_m
        self.peds = [p for p in self.peds if p.mode == HIDDEN or np.hypot(p.x - ego_xy[0], p.y - ego_xy[1]) <= r]

    def positions(self) -> np.ndarray:
        return np.array([[p.x, p.y] for p in self.peds]).reshape(-1, 2)

    def arrays(self) -> np.ndarray:
        """(n, 7) id, x, y, yaw, speed, gait phase, mode."""
        if not self.peds:
            return np.zeros((0, 7))
        return np.array([[p.uid, p.x, p.y, p.yaw, p.speed if p.mode not in (WAIT, HIDDEN) and not p.blocked else 0.0,
                          p.phase, p.mode]
                         for p in self.peds])
