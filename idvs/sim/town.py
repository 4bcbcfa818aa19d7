"""The town: a grid road network on highway-env lanes, with junctions, signals, signs and static layout.

Layout (TownConfig): grid nodes (i, j) at (i, j) * spacing. Corner nodes are curved roads (quarter arcs),
other perimeter nodes are T-junctions, interior nodes 4-way junctions, one of them a roundabout. Signals
control every junction except the roundabout, the corners and the `stop_nodes` (T-junctions whose stem
has a stop sign). Row `arterial_row` is a multi-lane arterial. Two-way single-lane roads have a kerbside
parking strip on both sides; sidewalks run along every road. Some edges are tunnels.

Every lane is a highway-env lane (StraightLane on edges, PolyLaneFixedWidth for junction connectors,
CircularLane on the roundabout ring) registered in a highway-env `RoadNetwork`; we also sample each lane
every LANE_DS metres into arrays for vectorised look-ups (`Lane.pts`, `Lane.heading`).
Lane k = 0 is the innermost lane of its direction (next to the centre line).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from highway_env.road.lane import CircularLane, LineType, PolyLaneFixedWidth, StraightLane
from highway_env.road.road import RoadNetwork

from idvs.sim.config import TownConfig
from idvs.sim.geometry import DIRS, E, N, S, W, hermite, polyline_length, resample, right_normal
from idvs.sim.types import RoadOption

LANE_DS = 0.5  # [m] sampling step of lane centre lines
CONTROL_SIGNAL, CONTROL_STOP, CONTROL_NONE, CONTROL_YIELD = "signal", "stop", "none", "yield"
STRAIGHT_CONFLICT_M = 2.6  # [m] centre-line distance below which two straight movements conflict
TURN_CONFLICT_M = 3.8  # [m] the same when one of them turns
LEFT_WAIT_FRAC = 0.3  # an unprotected left turner waits at most this fraction of the turn into the junction
LEFT_WAIT_CLEAR_M = 0.8  # [m] ... and with its body this far clear of the opposite arm's straight / right paths
LEFT_WAIT_CAR = (4.8, 2.0)  # [m] length, width of the car (the waiter) and of the oncoming car that passes it


@dataclass
class Lane:
    idx: int
    key: tuple[str, str, int]  # highway-env lane index (from, to, id)
    kind: str  # "road" | "connector" | "ring" | "corner"
    hw_lane: object  # the highway-env lane object
    pts: np.ndarray  # (n, 2) centre line every LANE_DS m
    heading: np.ndarray  # (n,) [rad]
    s: np.ndarray  # (n,) arc length [m]
    width: float
    speed_limit: float  # [m/s]
    junction: int = -1  # junction id for connectors / ring lanes
    edge: int = -1  # edge id for road lanes
    k: int = 0  # 0 = innermost lane of its direction
    turn: int = RoadOption.LANEFOLLOW  # LEFT/RIGHT/STRAIGHT for connectors
    arm_in: int = -1  # junction arm the connector comes from
    arm_out: int = -1
    successors: list[int] = field(default_factory=list)
    left: int = -1  # same-direction neighbour lane to the left (lane change), -1 if none
    right: int = -1
    in_tunnel: bool = False
    wait_s: float = -1.0  # left connectors at signals: front-bumper arc length where the turner waits for a gap

    def __post_init__(self) -> None:
        self.heading_u = np.unwrap(self.heading)  # continuous heading for interpolation

    @property
    def length(self) -> float:
        return float(self.s[-1])

    def point_at(self, s: float) -> np.ndarray:
        return np.array([np.interp(s, self.s, self.pts[:, 0]), np.interp(s, self.s, self.pts[:, 1])])


@dataclass
class Arm:
    d: int  # direction E/N/W/S
    u: np.ndarray  # unit vector centre -> outwards
    r_stop: float  # distance centre -> stop line [m]
    n_in: int
    n_out: int
    control: str = CONTROL_NONE
    group: int = 0  # signal group
    edge: int = -1
    in_lanes: list[int] = field(default_factory=list)  # edge lanes arriving at this arm (k order)
    out_lanes: list[int] = field(default_factory=list)
    stop_line: np.ndarray | None = None  # (2, 2) segment across the incoming lanes
    crosswalk: np.ndarray | None = None  # (4, 2) polygon
    crosswalk_ends: np.ndarray | None = None  # (2, 2) pedestrian end points (sidewalk centres)
    light_head: np.ndarray | None = None  # (3,) position of the signal head [m]
    stop_sign: np.ndarray | None = None  # (3,) position of the sign


@dataclass
class Junction:
    id: int
    grid: tuple[int, int]
    kind: str  # "signal" | "stop" | "roundabout" | "corner"
    center: np.ndarray
    arms: dict[int, Arm]
    connectors: list[int] = field(default_factory=list)
    conflicts: dict[int, frozenset[int]] = field(default_factory=dict)
    signal_offset: float = 0.0  # [s] current phase offset (scenario A may shift it during a run)
    base_offset: float = 0.0  # [s] the town's offset, restored by World.reset
    radius: float = 0.0  # bounding radius of the junction area [m]


@dataclass
class Edge:
    id: int
    a: tuple[int, int]
    b: tuple[int, int]
    da: int  # arm direction at a pointing to b
    db: int
    n_lanes: int
    parking: bool
    speed: float
    fwd: list[int] = field(default_factory=list)  # lanes a -> b, k order
    bwd: list[int] = field(default_factory=list)
    tunnel: tuple[float, float] | None = None  # [s0, s1] along fwd lanes


@dataclass
class Town:
    cfg: TownConfig
    network: RoadNetwork
    lanes: list[Lane]
    junctions: list[Junction]
    edges: list[Edge]
    node_junction: dict[tuple[int, int], int]
    parked: np.ndarray  # (n, 5) x, y, yaw, length, width of kerbside parked cars
    buildings: np.ndarray  # (n, 6) x, y, yaw, length, width, height
    tunnels: list[dict]  # per tunnel: polygon (4,2), walls (k,6) boxes, height, edge id
    sidewalk_loops: list[np.ndarray]  # closed pedestrian paths (n, 2) around each block
    extent: tuple[float, float, float, float]  # xmin, ymin, xmax, ymax

    def lane_by_key(self, key: tuple[str, str, int]) -> Lane:
        return self.lanes[self._key_index[key]]

    def __post_init__(self) -> None:
        self._key_index = {ln.key: ln.idx for ln in self.lanes}


def _node(j: Junction | tuple[int, int], d: int | str, io: str) -> str:
    g = j.grid if isinstance(j, Junction) else j
    return f"J{g[0]}{g[1]}:{d}:{io}"


class TownBuilder:
    """Builds a `Town` from a `TownConfig`. Deterministic given cfg.seed."""

    def __init__(self, cfg: TownConfig) -> None:
        self.cfg = cfg
        self.rng = np.random.default_rng(cfg.seed)
        self.net = RoadNetwork()
        self.lanes: list[Lane] = []
        self.junctions: list[Junction] = []
        self.edges: list[Edge] = []
        self.node_junction: dict[tuple[int, int], int] = {}

    # ----------------------------------------------------------------------------------------- layout
    def _kind(self, g: tuple[int, int]) -> str:
        c = self.cfg
        i, j = g
        corner = i in (0, c.nx - 1) and j in (0, c.ny - 1)
        if corner:
            return "corner"
        if tuple(c.roundabout) == g:
            return "roundabout"
        if g in {tuple(s) for s in c.stop_nodes}:
            return "stop"
        return "signal"

    def _arm_dirs(self, g: tuple[int, int]) -> list[int]:
        i, j = g
        dirs = []
        if i < self.cfg.nx - 1:
            dirs.append(E)
        if j < self.cfg.ny - 1:
            dirs.append(N)
        if i > 0:
            dirs.append(W)
        if j > 0:
            dirs.append(S)
        return dirs

    def _n_lanes(self, g: tuple[int, int], d: int) -> int:
        """Lanes per direction on the edge leaving node g in direction d."""
        if d in (E, W) and g[1] == self.cfg.arterial_row:
            return self.cfg.arterial_lanes
        return 1

    def build(self) -> Town:
        c = self.cfg
        for i in range(c.nx):
            for j in range(c.ny):
                self._make_junction((i, j))
        for i in range(c.nx):
            for j in range(c.ny):
                if i + 1 < c.nx:
                    self._make_edge((i, j), (i + 1, j), E, W)
                if j + 1 < c.ny:
                    self._make_edge((i, j), (i, j + 1), N, S)
        for jn in self.junctions:
            self._make_connectors(jn)
        self._link_successors()
        for jn in self.junctions:
            self._make_conflicts(jn)
            if jn.kind == "signal":
                self._make_left_waits(jn)
        parked = self._parked_cars()
        tunnels = self._tunnels()
        loops = self._sidewalk_loops()
        ext = (-60.0, -60.0, (c.nx - 1) * c.spacing_m + 60.0, (c.ny - 1) * c.spacing_m + 60.0)
        town = Town(c, self.net, self.lanes, self.junctions, self.edges, self.node_junction, parked,
                    np.zeros((0, 6)), tunnels, loops, ext)
        town.buildings = _buildings(town, self.rng)
        return town

    def _make_junction(self, g: tuple[int, int]) -> None:
        c = self.cfg
        center = np.array([g[0] * c.spacing_m, g[1] * c.spacing_m], dtype=float)
        kind = self._kind(g)
        dirs = self._arm_dirs(g)
        arms: dict[int, Arm] = {}
        for d in dirs:
            n = self._n_lanes(g, d)
            cross = [self._n_lanes(g, e) for e in dirs if e % 2 != d % 2]
            hw_cross = max(cross) * c.lane_width_m if cross else c.lane_width_m
            if kind == "corner":
                r = c.corner_radius_m
            elif kind == "roundabout":
                r = c.roundabout_radius_m + 14.0
            else:
                r = hw_cross + c.crosswalk_width_m + 2.0
            arms[d] = Arm(d=d, u=DIRS[d].copy(), r_stop=r, n_in=n, n_out=n)
        jid = len(self.junctions)
        off = float(self.rng.uniform(0, 42.0))
        jn = Junction(jid, g, kind, center, arms, signal_offset=off, base_offset=off)
        jn.radius = max(a.r_stop for a in arms.values()) + 2.0
        if kind == "signal":
            for d, a in arms.items():
                a.control = CONTROL_SIGNAL
                a.group = d % 2  # E-W arms group 0, N-S arms group 1
        elif kind == "stop":
            # T-junction: the stem (the arm without an opposite) stops, the through road has priority.
            for d, a in arms.items():
                a.control = CONTROL_STOP if ((d + 2) % 4) not in arms else CONTROL_NONE
        elif kind == "roundabout":
            for a in arms.values():
                a.control = CONTROL_YIELD
        self.junctions.append(jn)
        self.node_junction[g] = jid
        for a in arms.values():
            self._arm_furniture(jn, a)

    def _arm_furniture(self, jn: Junction, a: Arm) -> None:
        """Stop line, crosswalk and signal head / stop sign geometry for one arm."""
        c = self.cfg
        w = c.lane_width_m
        t_in = -a.u
        rn = right_normal(t_in)
        base = jn.center + a.u * a.r_stop
        a.stop_line = np.stack([base, base + rn * a.n_in * w])
        if jn.kind in ("signal", "stop"):
            hw = a.n_in * w
            r0, r1 = a.r_stop - 0.5 - c.crosswalk_width_m, a.r_stop - 0.5
            lat = right_normal(a.u)  # across the arm
            a.crosswalk = np.stack([jn.center + a.u * r0 - lat * hw, jn.center + a.u * r1 - lat * hw,
                                    jn.center + a.u * r1 + lat * hw, jn.center + a.u * r0 + lat * hw])
            rm = 0.5 * (r0 + r1)
            side = hw + c.sidewalk_width_m / 2 + 0.5
            a.crosswalk_ends = np.stack([jn.center + a.u * rm - lat * side, jn.center + a.u * rm + lat * side])
        if a.control == CONTROL_SIGNAL:
            opp = max((o.r_stop for d2, o in jn.arms.items() if d2 % 2 != a.d % 2), default=a.r_stop)
            far = jn.center + t_in * (opp - 1.0) + rn * (a.n_in * w + 1.5)
            a.light_head = np.array([far[0], far[1], 5.0])
        if a.control == CONTROL_STOP:
            p = base + rn * (a.n_in * w + 1.2)
            a.stop_sign = np.array([p[0], p[1], 2.2])

    # ------------------------------------------------------------------------------------------ lanes
    def _add_lane(self, frm: str, to: str, hw_lane, kind: str, width: float, speed: float, **kw) -> Lane:
        self.net.add_lane(frm, to, hw_lane)
        key = (frm, to, len(self.net.graph[frm][to]) - 1)
        if isinstance(hw_lane, StraightLane):
            n = max(int(np.ceil(hw_lane.length / LANE_DS)), 1) + 1
            s = np.linspace(0.0, hw_lane.length, n)
            pts = hw_lane.start[None] + s[:, None] * hw_lane.direction[None]
            heading = np.full(n, hw_lane.heading)
        else:
            n = max(int(np.ceil(hw_lane.length / LANE_DS)), 1) + 1
            s = np.linspace(0.0, hw_lane.length, n)
            pts = np.array([hw_lane.position(si, 0.0) for si in s])
            s = polyline_length(pts)
            d = np.gradient(pts, axis=0)
            heading = np.arctan2(d[:, 1], d[:, 0])
        lane = Lane(len(self.lanes), key, kind, hw_lane, pts, heading, s, width, speed, **kw)
        self.lanes.append(lane)
        return lane

    def _make_edge(self, ga: tuple[int, int], gb: tuple[int, int], da: int, db: int) -> None:
        c = self.cfg
        w = c.lane_width_m
        ja, jb = self.junctions[self.node_junction[ga]], self.junctions[self.node_junction[gb]]
        n = self._n_lanes(ga, da)
        art = n > 1
        eid = len(self.edges)
        corner_edge = ja.kind == "corner" or jb.kind == "corner"
        edge = Edge(eid, ga, gb, da, db, n, parking=not art and not corner_edge,
                    speed=c.arterial_speed_mps if art else c.town_speed_mps)
        for tc in c.tunnels:
            if {tuple(tc.a), tuple(tc.b)} == {ga, gb}:
                edge.parking = False
        self.edges.append(edge)
        for fwd in (True, False):
            j0, j1, d0, d1 = (ja, jb, da, db) if fwd else (jb, ja, db, da)
            t = DIRS[d0]
            rn = right_normal(t)
            for k in range(n):
                off = rn * (k + 0.5) * w
                start = j0.center + t * j0.arms[d0].r_stop + off
                end = j1.center - t * j1.arms[d1].r_stop + off
                inner = LineType.CONTINUOUS if k == 0 else LineType.STRIPED
                outer = LineType.CONTINUOUS if k == n - 1 else LineType.STRIPED
                hw = StraightLane(start, end, width=w, line_types=(inner, outer), speed_limit=edge.speed)
                ln = self._add_lane(_node(j0, d0, "o"), _node(j1, d1, "i"), hw, "road", w, edge.speed,
                                    edge=eid, k=k)
                (edge.fwd if fwd else edge.bwd).append(ln.idx)
                j0.arms[d0].out_lanes.append(ln.idx)
                j1.arms[d1].in_lanes.append(ln.idx)
                j0.arms[d0].edge = j1.arms[d1].edge = eid
            lanes = edge.fwd if fwd else edge.bwd
            for k in range(n):  # lane k+1 is to the right of lane k
                if k + 1 < n:
                    self.lanes[lanes[k]].right = lanes[k + 1]
                    self.lanes[lanes[k + 1]].left = lanes[k]

    def _make_connectors(self, jn: Junction) -> None:
        c = self.cfg
        w = c.lane_width_m
        if jn.kind == "roundabout":
            self._make_roundabout(jn)
            return
        for din, ain in jn.arms.items():
            for dout, aout in jn.arms.items():
                if din == dout:
                    continue
                t_in, t_out = -ain.u, aout.u
                cross = t_in[0] * t_out[1] - t_in[1] * t_out[0]
                if abs(cross) < 0.5:
                    turn, pairs = RoadOption.STRAIGHT, [(k, min(k, aout.n_out - 1)) for k in range(ain.n_in)]
                elif cross > 0:
                    turn, pairs = RoadOption.LEFT, [(0, 0)]
                else:
                    turn, pairs = RoadOption.RIGHT, [(ain.n_in - 1, aout.n_out - 1)]
                for kin, kout in pairs:
                    lin = self.lanes[ain.in_lanes[kin]]
                    lout = self.lanes[aout.out_lanes[kout]]
                    p0, p1 = lin.pts[-1], lout.pts[0]
                    h0, h1 = float(lin.heading[-1]), float(lout.heading[0])
                    if turn == RoadOption.STRAIGHT:
                        hw = StraightLane(p0, p1, width=w, line_types=(LineType.NONE, LineType.NONE))
                        radius = 1e9
                    else:
                        hw = PolyLaneFixedWidth(list(map(tuple, hermite(p0, h0, p1, h1))), width=w,
                                                line_types=(LineType.NONE, LineType.NONE))
                        radius = 0.5 * float(np.linalg.norm(p1 - p0)) * np.sqrt(2)
                    kind = "corner" if jn.kind == "corner" else "connector"
                    speed = min(lin.speed_limit, float(np.sqrt(2.5 * radius)))
                    ln = self._add_lane(_node(jn, din, "i"), _node(jn, dout, "o"), hw, kind, w, speed,
                                        junction=jn.id, turn=turn if kind == "connector" else
                                        RoadOption.LANEFOLLOW, arm_in=din, arm_out=dout)
                    jn.connectors.append(ln.idx)

    def _make_roundabout(self, jn: Junction) -> None:
        """Counter-clockwise single-lane ring (right-hand traffic) with an entry and exit per arm.

        Ring, entry and exit lanes keep ``turn = LANEFOLLOW``: the command of a roundabout traversal
        (LEFT / RIGHT / STRAIGHT from the heading change) is set per route (``routes._find_junctions``)."""
        c = self.cfg
        R, w, beta = c.roundabout_radius_m, c.lane_width_m + 1.0, np.deg2rad(28.0)
        speed = float(np.sqrt(2.5 * R))
        th = {d: np.arctan2(DIRS[d][1], DIRS[d][0]) for d in jn.arms}
        order = sorted(jn.arms, key=lambda d: th[d] % (2 * np.pi))
        ring = lambda phi: jn.center + R * np.array([np.cos(phi), np.sin(phi)])  # noqa: E731
        for idx, d in enumerate(order):
            nxt = order[(idx + 1) % len(order)]
            ph_x, ph_e = th[d] - beta, th[d] + beta
            ph_xn = th[nxt] - beta
            ph_xn = ph_xn + 2 * np.pi if ph_xn < ph_e else ph_xn
            for frm, to, a0, a1 in ((f"X{d}", f"E{d}", ph_x, ph_e), (f"E{d}", f"X{nxt}", ph_e, ph_xn)):
                hw = CircularLane(jn.center, R, a0, a1, clockwise=True, width=w,
                                  line_types=(LineType.CONTINUOUS, LineType.CONTINUOUS))
                ln = self._add_lane(f"J{jn.grid[0]}{jn.grid[1]}:{frm}", f"J{jn.grid[0]}{jn.grid[1]}:{to}", hw,
                                    "ring", w, speed, junction=jn.id)
                jn.connectors.append(ln.idx)
            arm = jn.arms[d]
            lin, lout = self.lanes[arm.in_lanes[0]], self.lanes[arm.out_lanes[0]]
            pe, he = ring(ph_e), ph_e + np.pi / 2
            px, hx = ring(ph_x), ph_x + np.pi / 2
            ent = hermite(lin.pts[-1], float(lin.heading[-1]), pe, he)
            ext = hermite(px, hx, lout.pts[0], float(lout.heading[0]))
            for frm, to, pts, a_in, a_out in ((_node(jn, d, "i"), f"J{jn.grid[0]}{jn.grid[1]}:E{d}", ent, d, -1),
                                              (f"J{jn.grid[0]}{jn.grid[1]}:X{d}", _node(jn, d, "o"), ext, -1, d)):
                hw = PolyLaneFixedWidth(list(map(tuple, pts)), width=c.lane_width_m,
                                        line_types=(LineType.NONE, LineType.NONE))
                ln = self._add_lane(frm, to, hw, "connector", c.lane_width_m, speed, junction=jn.id,
                                    arm_in=a_in, arm_out=a_out)
                jn.connectors.append(ln.idx)

    def _link_successors(self) -> None:
        by_from: dict[str, list[int]] = {}
        for ln in self.lanes:
            by_from.setdefault(ln.key[0], []).append(ln.idx)
        for ln in self.lanes:
            cands = by_from.get(ln.key[1], [])
            end = ln.pts[-1]
            for ci in cands:
                if np.linalg.norm(self.lanes[ci].pts[0] - end) < 0.75:
                    ln.successors.append(ci)

    def _make_conflicts(self, jn: Junction) -> None:
        """Two connectors of one junction conflict if their cars' bodies can touch: centre lines within
        STRAIGHT_CONFLICT_M for two straight movements, within TURN_CONFLICT_M when one of them turns (an
        angled car sweeps its corners wider), unless they leave from the same lane (then they queue)."""
        conn = [self.lanes[i] for i in jn.connectors if self.lanes[i].kind in ("connector", "corner")]
        out: dict[int, set[int]] = {ln.idx: set() for ln in conn}
        for a_i, la in enumerate(conn):
            for lb in conn[a_i + 1:]:
                if la.key[0] == lb.key[0] and np.linalg.norm(la.pts[0] - lb.pts[0]) < 0.5:
                    continue
                pa, pb = la.pts[::2], lb.pts[::2]
                d = np.linalg.norm(pa[:, None] - pb[None], axis=-1)
                turning = la.turn != RoadOption.STRAIGHT or lb.turn != RoadOption.STRAIGHT
                if d.min() < (TURN_CONFLICT_M if turning else STRAIGHT_CONFLICT_M):
                    out[la.idx].add(lb.idx)
                    out[lb.idx].add(la.idx)
        jn.conflicts = {k: frozenset(v) for k, v in out.items()}

    def _make_left_waits(self, jn: Junction) -> None:
        """Waiting point of each unprotected left turn: the furthest front-bumper arc length (at most
        LEFT_WAIT_FRAC of the turn) at which a LEFT_WAIT_CAR box leaves LEFT_WAIT_CLEAR_M between itself and a
        car of the same size on any straight / right path of the opposite arm. A turner waiting there
        blocks nobody it yields to (the oncoming car's path is clear of it, with margin)."""
        length, width = LEFT_WAIT_CAR
        reach = width / 2 + LEFT_WAIT_CLEAR_M  # the oncoming car's half width plus the clearance
        for ci in jn.connectors:
            c = self.lanes[ci]
            if c.turn != RoadOption.LEFT:
                continue
            s_max = LEFT_WAIT_FRAC * c.length
            opp = [self.lanes[o].pts for o in jn.connectors
                   if self.lanes[o].arm_in == (c.arm_in + 2) % 4 and self.lanes[o].turn != RoadOption.LEFT]
            if not opp:  # T junction: nothing comes from the opposite side
                c.wait_s = s_max
                continue
            P = np.concatenate(opp)
            c.wait_s = 0.0
            for s_b in np.arange(0.0, s_max + 1e-6, 0.25):
                s_c = s_b - length / 2  # centre; before the connector it stands on the (straight) road lane
                if s_c >= 0.0:
                    xy, h = c.point_at(s_c), float(np.interp(s_c, c.s, c.heading_u))
                else:
                    h = float(c.heading[0])
                    xy = c.pts[0] + s_c * np.array([np.cos(h), np.sin(h)])
                d = P - xy
                lx = np.cos(h) * d[:, 0] + np.sin(h) * d[:, 1]
                ly = -np.sin(h) * d[:, 0] + np.cos(h) * d[:, 1]
                if np.any((np.abs(lx) < length / 2 + reach) & (np.abs(ly) < width / 2 + reach)):
                    break
                c.wait_s = float(s_b)

    # ----------------------------------------------------------------------------------- static layout
    def _parked_cars(self) -> np.ndarray:
        c = self.cfg
        cars = []
        for e in self.edges:
            if not e.parking:
                continue
            for lanes in (e.fwd, e.bwd):
                ln = self.lanes[lanes[-1]]
                t = np.array([np.cos(ln.heading[0]), np.sin(ln.heading[0])])
                off = right_normal(t) * (c.lane_width_m / 2 + c.parking_width_m / 2)
                s = 10.0
                while s < ln.length - 10.0:
                    if self.rng.random() < c.parked_prob:
                        length = float(self.rng.uniform(4.2, 4.9))
                        p = ln.point_at(s) + off
                        cars.append([p[0], p[1], ln.heading[0], length, 1.9])
                    s += c.parking_slot_m
        return np.array(cars, dtype=float).reshape(-1, 5)

    def _tunnels(self) -> list[dict]:
        c = self.cfg
        out = []
        for tc in c.tunnels:
            key = (tuple(tc.a), tuple(tc.b))
            edge = next((e for e in self.edges if {e.a, e.b} == set(key)), None)
            if edge is None:
                raise ValueError(f"tunnel {key}: no road edge between these grid nodes")
            ln = self.lanes[edge.fwd[0]]
            s0, s1 = tc.start_frac * ln.length, tc.end_frac * ln.length
            edge.tunnel = (s0, s1)
            for li in edge.fwd + edge.bwd:
                self.lanes[li].in_tunnel = True
            t = np.array([np.cos(ln.heading[0]), np.sin(ln.heading[0])])
            rn = right_normal(t)
            centre_line0 = ln.point_at(s0) - rn * 0.5 * c.lane_width_m
            centre_line1 = ln.point_at(s1) - rn * 0.5 * c.lane_width_m
            hw = edge.n_lanes * c.lane_width_m + 1.0
            poly = np.stack([centre_line0 + rn * hw, centre_line1 + rn * hw, centre_line1 - rn * hw,
                             centre_line0 - rn * hw])
            mid = 0.5 * (centre_line0 + centre_line1)
            length = s1 - s0
            yaw = float(ln.heading[0])
            walls = np.array([[*(mid + rn * (hw + 0.4)), yaw, length, 0.8, tc.height_m],
                              [*(mid - rn * (hw + 0.4)), yaw, length, 0.8, tc.height_m]])
            out.append({"edge": edge.id, "polygon": poly, "walls": walls, "height": tc.height_m,
                        "s_range": (s0, s1), "yaw": yaw, "half_width": hw})
        return out

    def _sidewalk_loops(self) -> list[np.ndarray]:
        """One closed pedestrian path per block, at the sidewalk centre, through the crosswalk ends."""
        c = self.cfg
        loops = []
        for i in range(c.nx - 1):
            for j in range(c.ny - 1):
                corners = []
                for g, quad in (((i, j), (1, 1)), ((i + 1, j), (-1, 1)), ((i + 1, j + 1), (-1, -1)),
                                ((i, j + 1), (1, -1))):
                    jn = self.junctions[self.node_junction[g]]
                    q = np.array(quad, dtype=float)
                    hx = self._road_half(g, N if quad[1] > 0 else S, vertical=True)
                    hy = self._road_half(g, E if quad[0] > 0 else W, vertical=False)
                    if jn.kind == "corner":
                        # inner side of the quarter arc: centre at (R, R) in the block's quadrant
                        rad = c.corner_radius_m - c.lane_width_m - c.sidewalk_width_m / 2
                        ctr = jn.center + q * c.corner_radius_m
                        a0 = np.arctan2(-q[1], -q[0])
                        phis = a0 + np.linspace(-np.pi / 4, np.pi / 4, 12)
                        arc = ctr + rad * np.stack([np.cos(phis), np.sin(phis)], axis=1)
                        # order the arc so that the loop runs counter-clockwise around the block
                        corners.extend(list(arc))
                    elif jn.kind == "roundabout":
                        r_out = c.roundabout_radius_m + c.lane_width_m + c.sidewalk_width_m + 1.0
                        rs = min(a.r_stop for a in jn.arms.values())
                        pts = [jn.center + q * np.array([hx, rs]), jn.center + q * r_out / np.sqrt(2) * 1.05,
                               jn.center + q * np.array([rs, hy])]
                        if quad[0] * quad[1] < 0:
                            pts = pts[::-1]
                        corners.extend(pts)
                    else:
                        corners.append(jn.center + q * np.array([hx, hy]))
                loop = np.array(corners + [corners[0]])
                loops.append(resample(loop, 1.0))
        return loops

    def _road_half(self, g: tuple[int, int], d: int, vertical: bool) -> float:
        """Half width from a road centre line to the sidewalk centre along arm direction d of node g."""
        c = self.cfg
        jn = self.junctions[self.node_junction[g]]
        arm = jn.arms.get(d)
        n = arm.n_in if arm is not None else 1
        edge = self.edges[arm.edge] if arm is not None and arm.edge >= 0 else None
        park = c.parking_width_m if edge is not None and edge.parking else 0.0
        return n * c.lane_width_m + park + c.sidewalk_width_m / 2


def _buildings(town: Town, rng: np.random.Generator) -> np.ndarray:
    """Fill each block with a few boxes, kept clear of roads and sidewalks (checked on a raster)."""
    from idvs.sim.layout import LayoutRaster  # local import: the raster needs the finished lanes

    raster = LayoutRaster(town)
    c = town.cfg
    L = c.spacing_m
    out = []
    for i in range(-1, c.nx):
        for j in range(-1, c.ny):
            x0, y0 = i * L, j * L
            for _ in range(10):
                cx = x0 + float(rng.uniform(0.1, 0.9)) * L
                cy = y0 + float(rng.uniform(0.1, 0.9)) * L
                bl, bw = float(rng.uniform(14, 40)), float(rng.uniform(12, 30))
                h = float(rng.uniform(8, 32))
                if not (town.extent[0] + 5 < cx < town.extent[2] - 5 and town.extent[1] + 5 < cy < town.extent[3] - 5):
                    continue
                box = np.array([cx, cy, 0.0, bl, bw, h])
                if raster.box_clear(box, margin=2.0) and all(
                        not _boxes_close(box, b) for b in out):
                    out.append(box)
    return np.array(out).reshape(-1, 6)


def _boxes_close(a: np.ndarray, b: np.ndarray, gap: float = 4.0) -> bool:
    return (abs(a[0] - b[0]) < (a[3] + b[3]) / 2 + gap) and (abs(a[1] - b[1]) < (a[4] + b[4]) / 2 + gap)


_CACHE: dict = {}


def build_town(cfg: TownConfig) -> Town:
    """Build (and cache per process) the town for `cfg`."""
    key = repr(cfg)
    if key not in _CACHE:
        town = TownBuilder(cfg).build()
        from idvs.sim.layout import LayoutRaster

        town.raster = LayoutRaster(town)
        _CACHE[key] = town
    return _CACHE[key]


__all__ = ["Town", "Lane", "Junction", "Arm", "Edge", "build_town", "LANE_DS"]
