"""Routes: a sparse list of keypoints (like a CARLA route XML) interpolated into a dense lane path.

A `RouteSpec` is what a suite file holds: id, seed, keypoints, scenarios, lighting. `interpolate_route`
turns it into a `Route` (1 m spaced points, lanes, navigation commands, the junctions it passes), the way
the Leaderboard's `interpolate_trajectory` uses CARLA's global route planner.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from idvs.sim.geometry import wrap_angle
from idvs.sim.lanemap import LANE_CHANGE_LEN, LaneMap, LanePos
from idvs.sim.town import Town
from idvs.sim.types import RoadOption

KEYPOINT_TOLERANCE_M = 2.5  # a keypoint must lie this close to a lane centre line
LIGHTING_PRESETS = ("noon", "dusk", "night", "glare")
SCENARIO_KINDS = ("A", "B", "C")


class RouteError(ValueError):
    """A route is malformed or leaves the road network. The message names the route and field."""


@dataclass(frozen=True)
class ScenarioSpec:
    kind: str  # "A" unprotected left, "B" double-parked vehicle overtake, "C" pedestrian behind a truck
    at: tuple[float, float]  # A: junction centre; B: obstacle position; C: truck position (world frame)


@dataclass(frozen=True)
class LightingSegment:
    from_m: float  # route distance where this preset starts
    preset: str


@dataclass(frozen=True)
class RouteSpec:
    route_id: str
    seed: int
    keypoints: tuple[tuple[float, float], ...]
    scenarios: tuple[ScenarioSpec, ...] = ()
    lighting: tuple[LightingSegment, ...] = (LightingSegment(0.0, "noon"),)
    suite: str = ""
    town_weather: str = ""

    def to_dict(self) -> dict:
        return {"route_id": self.route_id, "seed": self.seed,
                "keypoints": [[round(x, 2), round(y, 2)] for x, y in self.keypoints],
                "scenarios": [{"kind": s.kind, "at": [round(s.at[0], 2), round(s.at[1], 2)]}
                              for s in self.scenarios],
                "lighting": [{"from_m": seg.from_m, "preset": seg.preset} for seg in self.lighting]}

    @classmethod
    def from_dict(cls, d: dict, suite: str = "") -> RouteSpec:
        """The inverse of ``to_dict`` (a data manifest's episode route, a results file's route)."""
        scenarios = tuple(ScenarioSpec(s["kind"], (float(s["at"][0]), float(s["at"][1])))
                          for s in d.get("scenarios", []))
        lighting = tuple(LightingSegment(float(s["from_m"]), s["preset"]) for s in d.get("lighting", []))
        return cls(d["route_id"], int(d["seed"]), tuple((float(x), float(y)) for x, y in d["keypoints"]), scenarios,
                   lighting or (LightingSegment(0.0, "noon"),), suite)


@dataclass(frozen=True)
class Piece:
    lane: int
    s0: float
    s1: float
    route_s0: float  # route distance at s0


@dataclass(frozen=True)
class JunctionPass:
    junction: int
    kind: str  # junction kind
    arm_in: int
    arm_out: int
    turn: int  # RoadOption
    s_entry: float  # route distance at the stop line / junction entry
    s_exit: float
    lanes: tuple[int, ...]  # connector / ring lanes used


@dataclass
class Route:
    spec: RouteSpec
    points: np.ndarray  # (N, 2) every ~1 m, world frame
    s: np.ndarray  # (N,) route distance [m]
    lane: np.ndarray  # (N,) lane id of each point
    command: np.ndarray  # (N,) RoadOption
    pieces: list[Piece]
    junctions: list[JunctionPass]
    tunnels: list[tuple[float, float]] = field(default_factory=list)  # route-distance intervals

    @property
    def length(self) -> float:
        return float(self.s[-1])

    @property
    def lane_set(self) -> frozenset[int]:
        return frozenset(int(p.lane) for p in self.pieces)

    def project(self, xy: np.ndarray, hint: int = 0, window: int = 80) -> tuple[int, float]:
        """Index of the nearest route point searching [hint - 5, hint + window) and its distance."""
        lo, hi = max(hint - 5, 0), min(hint + window, len(self.points))
        d = np.linalg.norm(self.points[lo:hi] - xy, axis=1)
        i = int(np.argmin(d))
        return lo + i, float(d[i])

    def preset_at(self, s: float) -> str:
        preset = self.spec.lighting[0].preset
        for seg in self.spec.lighting:
            if s >= seg.from_m:
                preset = seg.preset
        return preset


def validate_spec(spec: RouteSpec, where: str) -> None:
    if len(spec.keypoints) < 2:
        raise RouteError(f"{where}: route '{spec.route_id}' field 'keypoints' needs at least 2 points")
    for k, p in enumerate(spec.keypoints):
        if len(p) != 2 or not all(np.isfinite(p)):
            raise RouteError(f"{where}: route '{spec.route_id}' keypoints[{k}] must be a finite [x, y] pair")
    for k, sc in enumerate(spec.scenarios):
        if sc.kind not in SCENARIO_KINDS:
            raise RouteError(f"{where}: route '{spec.route_id}' scenarios[{k}].kind {sc.kind!r} not in "
                             f"{SCENARIO_KINDS}")
    if not spec.lighting:
        raise RouteError(f"{where}: route '{spec.route_id}' field 'lighting' is empty")
    for k, seg in enumerate(spec.lighting):
        if seg.preset not in LIGHTING_PRESETS:
            raise RouteError(f"{where}: route '{spec.route_id}' lighting[{k}].preset {seg.preset!r} not in "
                             f"{LIGHTING_PRESETS}")


def interpolate_route(town: Town, lanemap: LaneMap, spec: RouteSpec, where: str = "route") -> Route:
    """Keypoints -> dense lane path. Raises RouteError naming the keypoint that leaves the road network."""
    validate_spec(spec, where)
    kps = np.array(spec.keypoints, dtype=float)
    cands: list[list[LanePos]] = []
    for k, p in enumerate(kps):
        c = [lp for lp in lanemap.candidates(p, KEYPOINT_TOLERANCE_M) if town.lanes[lp.lane].kind == "road"]
        c = c or lanemap.candidates(p, KEYPOINT_TOLERANCE_M)
        if not c:
            near = lanemap.tree.query(p)[0]
            raise RouteError(f"{where}: route '{spec.route_id}' keypoints[{k}] ({p[0]:.1f}, {p[1]:.1f}) is "
                             f"{near:.1f} m from the nearest lane (tolerance {KEYPOINT_TOLERANCE_M} m)")
        cands.append(c[:4])
    # Viterbi over keypoint lane candidates: cheapest chain of shortest paths.
    cost = [np.zeros(len(cands[0]))]
    back: list[list[tuple[int, list[int]]]] = []
    for k in range(1, len(kps)):
        ck = np.full(len(cands[k]), np.inf)
        bk: list[tuple[int, list[int]]] = [(-1, [])] * len(cands[k])
        for j, b in enumerate(cands[k]):
            for i, a in enumerate(cands[k - 1]):
                if not np.isfinite(cost[-1][i]):
                    continue
                res = lanemap.shortest_path(a, b)
                if res is None:
                    continue
                c = cost[-1][i] + res[0]
                if c < ck[j]:
                    ck[j], bk[j] = c, (i, res[1])
        if not np.isfinite(ck).any():
            raise RouteError(f"{where}: route '{spec.route_id}' has no drivable path from keypoints[{k - 1}] "
                             f"to keypoints[{k}]")
        cost.append(ck)
        back.append(bk)
    j = int(np.argmin(cost[-1]))
    chain: list[tuple[LanePos, LanePos, list[int]]] = []
    for k in range(len(kps) - 1, 0, -1):
        i, seq = back[k - 1][j]
        chain.append((cands[k - 1][i], cands[k][j], seq))
        j = i
    chain.reverse()
    return _densify(town, spec, chain)


def _densify(town: Town, spec: RouteSpec, chain: list[tuple[LanePos, LanePos, list[int]]]) -> Route:
    lanes = town.lanes
    raw: list[list[float]] = []  # [lane, s0, s1]
    for a, b, seq in chain:
        for n, ln in enumerate(seq):
            s0 = a.s if n == 0 else 0.0
            s1 = b.s if n == len(seq) - 1 else lanes[ln].length
            if raw and raw[-1][0] == ln and abs(raw[-1][2] - s0) < 1e-6:
                raw[-1][2] = s1
            else:
                raw.append([ln, s0, s1])
    # lane changes: neighbours instead of successors -> shift the split point, blend geometry
    blends: set[int] = set()
    for n in range(1, len(raw)):
        la, lb = raw[n - 1][0], raw[n][0]
        if lb in (lanes[la].left, lanes[la].right):
            s_in, s_out = raw[n - 1][1], raw[n][2]
            s_c = float(np.clip(0.5 * (s_in + s_out) - LANE_CHANGE_LEN / 2, s_in, max(s_in, s_out - LANE_CHANGE_LEN)))
            raw[n - 1][2] = s_c
            raw[n][1] = s_c
            blends.add(n)
    pts, lane_ids, cmds = [], [], []
    pieces: list[Piece] = []
    route_s = 0.0
    for n, (ln, s0, s1) in enumerate(raw):
        ln = int(ln)
        L = lanes[ln]
        pieces.append(Piece(ln, s0, s1, route_s))
        m = max(int(np.ceil((s1 - s0) / 1.0)), 1)
        sv = np.linspace(s0, s1, m + 1)[(1 if pts else 0):]
        p = np.stack([np.interp(sv, L.s, L.pts[:, 0]), np.interp(sv, L.s, L.pts[:, 1])], axis=1)
        cmd = np.full(len(sv), L.turn if L.kind == "connector" else RoadOption.LANEFOLLOW)
        if n in blends:
            prev = lanes[int(raw[n - 1][0])]
            beta = np.clip((sv - s0) / LANE_CHANGE_LEN, 0.0, 1.0)
            beta = beta * beta * (3 - 2 * beta)
            q = np.stack([np.interp(sv, prev.s, prev.pts[:, 0]), np.interp(sv, prev.s, prev.pts[:, 1])], axis=1)
            p = (1 - beta)[:, None] * q + beta[:, None] * p
            in_change = (sv - s0) < LANE_CHANGE_LEN
            cmd[in_change] = RoadOption.CHANGELANELEFT if ln == prev.left else RoadOption.CHANGELANERIGHT
        pts.append(p)
        lane_ids.append(np.full(len(sv), ln))
        cmds.append(cmd)
        route_s += s1 - s0
    P = np.concatenate(pts)
    S = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))])
    route = Route(spec, P, S, np.concatenate(lane_ids), np.concatenate(cmds).astype(np.int64), pieces, [])
    _find_junctions(town, route)
    _find_tunnels(town, route)
    return route


def _find_junctions(town: Town, route: Route) -> None:
    lanes = town.lanes
    n = 0
    pieces = route.pieces
    while n < len(pieces):
        L = lanes[pieces[n].lane]
        if L.junction < 0 or town.junctions[L.junction].kind == "corner":
            n += 1
            continue
        jid = L.junction
        m = n
        while m + 1 < len(pieces) and lanes[pieces[m + 1].lane].junction == jid:
            m += 1
        first, last = lanes[pieces[n].lane], lanes[pieces[m].lane]
        s_entry = pieces[n].route_s0
        s_exit = pieces[m].route_s0 + pieces[m].s1 - pieces[m].s0
        jn = town.junctions[jid]
        if jn.kind == "roundabout":
            dh = float(wrap_angle(last.heading[-1] - first.heading[0]))
            turn = RoadOption.STRAIGHT if abs(dh) < np.pi / 4 else (RoadOption.LEFT if dh > 0 else RoadOption.RIGHT)
            i0, i1 = np.searchsorted(route.s, [s_entry, s_exit])
            route.command[i0:i1] = turn
        else:
            turn = first.turn
        route.junctions.append(JunctionPass(jid, jn.kind, first.arm_in, last.arm_out, int(turn), s_entry, s_exit,
                                            tuple(int(pieces[k].lane) for k in range(n, m + 1))))
        n = m + 1


def _find_tunnels(town: Town, route: Route) -> None:
    for p in route.pieces:
        L = town.lanes[p.lane]
        if not L.in_tunnel or L.edge < 0:
            continue
        e = town.edges[L.edge]
        s0, s1 = e.tunnel
        if L.idx in e.bwd:  # the tunnel interval is given along the forward lanes
            s0, s1 = L.length - s1, L.length - s0
        a, b = max(s0, p.s0), min(s1, p.s1)
        if b > a:
            route.tunnels.append((p.route_s0 + a - p.s0, p.route_s0 + b - p.s0))
