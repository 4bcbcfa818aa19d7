"""The expert's lane changes: it picks its own moment instead of following the route's fixed blend.

A route encodes a lane change as two neighbouring lanes in a row; `idvs.sim.routes` blends from one to
the other over LANE_CHANGE_LEN at the middle of the shared stretch. The expert instead changes as soon as
the target lane is free around it, anywhere from the start of the source lane to the latest point that
still leaves a whole manoeuvre before the target lane ends: a gap in front that grows with the closing
speed, and a gap behind that lets a faster follower brake (reaction + braking on the closing speed)
plus a headway on its own speed. Until then
it keeps its own lane; at the latest point it stops and waits for a gap (followers let a waiting car with
its indicator on in, see idvs.sim.traffic). A car alongside is let past (the ego drops below
its speed) so the ego can fall in behind it. The manoeuvre is shorter when
slow (a car at a standstill changes lanes in 10 m, not 25).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from idvs.sim.lanemap import LANE_CHANGE_LEN
from idvs.sim.types import VehicleCol

GAP_FRONT_M = 6.0  # [m] bumper gap to a target-lane vehicle ahead, plus GAP_CLOSING_S x closing speed
GAP_BACK_M = 2.0  # [m] bumper gap to a target-lane vehicle behind, plus GAP_CLOSING_S x closing speed
GAP_CLOSING_S = 2.5  # [s]
REACT_S, FOLLOWER_DEC = 1.0, 4.0  # [s], [m/s2] a faster follower needs closing x (react + closing / 2 dec)
HEADWAY_S = 0.5  # [s] the gap behind also grows with the follower's own speed
LEN_MIN_M, LEN_PER_MPS = 10.0, 3.0  # manoeuvre length min(LANE_CHANGE_LEN, max(LEN_MIN_M, LEN_MIN_M + per x v))
LET_PASS_MPS = 1.5  # [m/s] below a moving target-lane car alongside, to fall in behind it
LET_PASS_MIN_V = 3.0  # [m/s] a slower car alongside (a queue) is not followed down to a stop
EARLIEST_M = 3.0  # [m] after the start of the source lane
LANE_HALF_WIDTH = 1.9  # [m] a vehicle centre this close to the target lane centre line is in that lane
END_MARGIN_M = 5.0  # [m] the manoeuvre must end this far before the target piece ends
NEAR_M = 60.0  # [m] target-lane vehicles farther than this from the ego are not looked at
DECIDE_M = 3.0  # [m] the start point slides ahead of the ego's front while the target lane is busy


@dataclass
class LaneChange:
    src: int  # lane ids
    dst: int
    s_route: float  # route distance where the route's own blend starts (the target piece's start)
    s_lane: float  # lane coordinate (shared by src and dst) at s_route
    s_earliest: float  # route distance of the earliest start
    s_latest: float  # route distance of the latest start
    s_start: float  # chosen start (route distance); slides forward while the target lane is busy
    length: float = LANE_CHANGE_LEN  # [m] manoeuvre length, fixed when committed
    committed: bool = False


def find_lane_changes(route, town) -> list[LaneChange]:
    out = []
    for n in range(1, len(route.pieces)):
        a, b = route.pieces[n - 1], route.pieces[n]
        la = town.lanes[a.lane]
        if b.lane not in (la.left, la.right):
            continue
        # piece.route_s0 ignores the extra length of earlier blends: anchor on the piece's first route point,
        # which sits one sample step after the piece start (see idvs.sim.routes._densify)
        first = np.nonzero(route.lane == b.lane)[0]
        first = first[first >= int(np.searchsorted(route.s, b.route_s0 - 2.0))]
        i = int(first[0])
        step = (b.s1 - b.s0) / max(int(np.ceil((b.s1 - b.s0) / 1.0)), 1)
        s_route = float(route.s[i]) - step
        s_end = s_route + (b.s1 - b.s0)
        latest = max(s_route, s_end - LANE_CHANGE_LEN - END_MARGIN_M)
        earliest = min(s_route - (b.s0 - a.s0) + EARLIEST_M, s_route)
        out.append(LaneChange(a.lane, b.lane, s_route, b.s0, earliest, latest, earliest))
    return out


def reshape_path(lc: LaneChange, town, s_path: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Replace the route's blend: committed, a blend that starts at lc.s_start; not yet, the source lane as
    far as it goes, so nothing in the target lane counts as in the path."""
    src = town.lanes[lc.src]
    if lc.committed:
        m = (s_path >= min(lc.s_route, lc.s_start)) & (s_path <= max(lc.s_start + lc.length,
                                                                      lc.s_route + LANE_CHANGE_LEN))
    else:
        m = (s_path >= min(lc.s_route, lc.s_start)) & (s_path <= lc.s_route + src.length - lc.s_lane)
    if not m.any():
        return path
    s_lane = lc.s_lane + (s_path[m] - lc.s_route)
    q = src.point_at(s_lane).T  # (M, 2)
    p = town.lanes[lc.dst].point_at(s_lane).T
    if lc.committed:
        beta = np.clip((s_path[m] - lc.s_start) / lc.length, 0.0, 1.0)
        beta = beta * beta * (3 - 2 * beta)
    else:
        beta = np.zeros(int(m.sum()))
    out = path.copy()
    out[m] = (1 - beta)[:, None] * q + beta[:, None] * p
    return out


def _target_lane_vehicles(lc: LaneChange, town, gt) -> list[tuple[float, float, float]]:
    """(ds, speed, half length sum) of every vehicle in the target lane near the ego; ds is the centre
    distance along the target lane (positive ahead)."""
    v = gt.vehicles
    if len(v) == 0:
        return []
    dst = town.lanes[lc.dst]
    e = gt.ego
    i_e = int(np.argmin(np.hypot(dst.pts[:, 0] - e.x, dst.pts[:, 1] - e.y)))
    s_e = float(dst.s[i_e])
    near = v[np.hypot(v[:, VehicleCol.X] - e.x, v[:, VehicleCol.Y] - e.y) < NEAR_M]
    if len(near) == 0:
        return []
    d = np.hypot(dst.pts[None, :, 0] - near[:, VehicleCol.X, None], dst.pts[None, :, 1] - near[:, VehicleCol.Y, None])
    k = np.argmin(d, axis=1)
    inside = d[np.arange(len(near)), k] <= LANE_HALF_WIDTH
    half = gt.ego_size[0] / 2 + near[:, VehicleCol.LENGTH] / 2
    return [(float(dst.s[k[m]]) - s_e, float(near[m, VehicleCol.SPEED]), float(half[m])) for m in np.nonzero(inside)[0]]


def _blocks(ds: float, v: float, half: float, v_ego: float) -> bool:
    closing_front = max(v_ego - v, 0.0)
    closing_back = max(v - v_ego, 0.0)
    back = half + GAP_BACK_M + closing_back * (REACT_S + closing_back / (2 * FOLLOWER_DEC)) + HEADWAY_S * v
    return -back < ds < half + GAP_FRONT_M + GAP_CLOSING_S * closing_front


def target_lane_blockers(lc: LaneChange, town, gt) -> list[tuple[float, float, float]]:
    """Target-lane vehicles inside the gaps the ego needs around it (empty: the change may start)."""
    return [b for b in _target_lane_vehicles(lc, town, gt) if _blocks(*b, gt.ego.speed)]


def target_lane_clear(lc: LaneChange, town, gt) -> bool:
    return not target_lane_blockers(lc, town, gt)


@dataclass(frozen=True)
class Decision:
    hold: float | None  # route distance the ego's front must not pass (not committed), None once committed
    v_cap: float = float("inf")  # [m/s] let a target-lane car that is alongside go ahead


def update(lc: LaneChange, town, gt, s_front: float) -> Decision:
    """Advance the decision: commit when the target lane is clear, otherwise slide the start forward.

    Waiting at the latest point the ego relies on the followers' courtesy (its indicator is on, see
    idvs.sim.traffic.Traffic._merging_ego): the next one stops behind it and the gap behind opens."""
    if lc.committed:
        return Decision(None)
    if s_front + DECIDE_M < lc.s_start:
        return Decision(lc.s_latest)
    blockers = target_lane_blockers(lc, town, gt)
    if not blockers:
        lc.committed = True
        lc.s_start = max(lc.s_start, s_front - 1.0)
        lc.length = float(min(LANE_CHANGE_LEN, LEN_MIN_M + LEN_PER_MPS * gt.ego.speed))
        return Decision(None)
    lc.s_start = min(max(lc.s_start, s_front + DECIDE_M), lc.s_latest)
    L = gt.ego_size[0]
    v_cap = min([max(v - LET_PASS_MPS, 0.0) for ds, v, _ in blockers if ds > -L and v > LET_PASS_MIN_V],
                default=float("inf"))
    return Decision(lc.s_latest, v_cap)
