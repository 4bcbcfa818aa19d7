"""Vectorised lane look-ups (which lane is a point on) and lane-graph routing."""

from __future__ import annotations

import heapq
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from idvs.sim.geometry import wrap_angle
from idvs.sim.town import Town

LANE_CHANGE_COST = 8.0  # [m] routing penalty of one lane change
LANE_CHANGE_LEN = 25.0  # [m] longitudinal length of a lane change manoeuvre


@dataclass(frozen=True)
class LanePos:
    lane: int
    s: float  # [m] along the lane
    lat: float  # [m] signed lateral offset, + = left of the lane direction
    dist: float  # [m] |lat| (distance to the centre line)


class LaneMap:
    """All lane samples in one KD-tree."""

    def __init__(self, town: Town) -> None:
        self.town = town
        self.pts = np.concatenate([ln.pts for ln in town.lanes])
        self.heading = np.concatenate([ln.heading for ln in town.lanes])
        self.lane_of = np.concatenate([np.full(len(ln.pts), ln.idx) for ln in town.lanes])
        self.s_of = np.concatenate([ln.s for ln in town.lanes])
        self.tree = cKDTree(self.pts)

    def candidates(self, xy: np.ndarray, radius: float) -> list[LanePos]:
        """Every lane passing within `radius` of xy, nearest sample per lane."""
        idx = self.tree.query_ball_point(np.asarray(xy, float), radius)
        best: dict[int, LanePos] = {}
        for i in idx:
            ln = int(self.lane_of[i])
            d = self.pts[i] - xy
            h = self.heading[i]
            lat = float(-(-np.sin(h) * d[0] + np.cos(h) * d[1]))
            dist = float(np.hypot(*d))
            if ln not in best or dist < best[ln].dist:
                best[ln] = LanePos(ln, float(self.s_of[i]), lat, dist)
        return sorted(best.values(), key=lambda p: p.dist)

    def locate(self, xy: np.ndarray, heading: float | None = None, radius: float = 3.0,
               heading_tol: float = np.pi / 2) -> LanePos | None:
        """The lane xy is on: nearest centre line within `radius`, optionally heading-compatible."""
        for c in self.candidates(xy, radius):
            if heading is None:
                return c
            h = np.interp(c.s, self.town.lanes[c.lane].s, self.town.lanes[c.lane].heading)
            if abs(float(wrap_angle(h - heading))) < heading_tol:
                return c
        return None

    # ---------------------------------------------------------------------------------------- routing
    def shortest_path(self, a: LanePos, b: LanePos) -> tuple[float, list[int]] | None:
        """Dijkstra over lanes (successors + lane changes) from position a to position b.

        Returns (cost [m], lane sequence). A lane change is encoded as two consecutive lanes that are
        lateral neighbours rather than successors.
        """
        lanes = self.town.lanes
        if a.lane == b.lane and b.s >= a.s:
            return b.s - a.s, [a.lane]
        start_cost = lanes[a.lane].length - a.s
        pq: list[tuple[float, int, int]] = [(start_cost, 0, a.lane)]
        best = {a.lane: start_cost}
        prev: dict[int, int] = {}
        counter = 1
        while pq:
            cost, _, ln = heapq.heappop(pq)
            if cost > best.get(ln, np.inf):
                continue
            if ln == b.lane and ln != a.lane:
                seq = [ln]
                while seq[-1] in prev:
                    seq.append(prev[seq[-1]])
                seq.reverse()
                return cost - lanes[ln].length + b.s, seq
            nbrs = [(nx, lanes[nx].length) for nx in lanes[ln].successors]
            if lanes[ln].kind == "road" and lanes[ln].length > 2 * LANE_CHANGE_LEN:
                for side in (lanes[ln].left, lanes[ln].right):
                    if side >= 0:
                        nbrs.append((side, LANE_CHANGE_COST))
            for nx, w in nbrs:
                nc = cost + w
                if nc < best.get(nx, np.inf):
                    best[nx] = nc
                    prev[nx] = ln
                    heapq.heappush(pq, (nc, counter, nx))
                    counter += 1
        return None
