"""Infraction detection from ground truth, after the Leaderboard 1.0 criteria (scenario_runner atomic_criteria).

CollisionTest   ego box vs vehicles (vehicle), pedestrians (pedestrian), parked cars / scenario props /
                buildings / tunnel walls / the roundabout island / mounting the kerb (layout). Like the
                Leaderboard, a collision is not registered again with the same actor within MAX_ID_TIME,
                nor within MIN_AREA of a remembered collision place (forgotten beyond MAX_AREA).
RunningRedLight the ego's front crosses the stop line of a red signal of the approach it drives along.
RunningStop     the ego crosses a stop-sign line without having been below 0.1 m/s in the stop zone.
OutsideRouteLanes  distance driven off the drivable surface or against the lane direction, outside
                junctions, as % of the route length.
InRouteTest     > 30 m from the route ends the route (route_deviation).
Blocked         no route progress for 180 s of simulated time ends the route (vehicle_blocked).
Timeout         simulated time > max(min_timeout, seconds_per_meter x route length) ends the route.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from idvs.configio import CONFIG_DIR, load
from idvs.eval.records import Infraction
from idvs.sim.geometry import box_corners, boxes_overlap, segments_cross
from idvs.sim.signals import RED
from idvs.sim.types import LINE_A, LINE_B, XY, LightCol, PedestrianCol, SignCol, VehicleCol
from idvs.sim.world import World

PED_RADIUS = 0.35  # [m]


@dataclass(frozen=True)
class CriteriaConfig:
    min_area_of_collision_m: float = 3.0  # CollisionTest.MIN_AREA_OF_COLLISION
    max_area_of_collision_m: float = 5.0  # CollisionTest.MAX_AREA_OF_COLLISION
    max_id_time_s: float = 5.0  # CollisionTest.MAX_ID_TIME
    route_deviation_m: float = 30.0  # InRouteTest: farther than this from the route ends it (issue 2)
    blocked_s: float = 180.0  # no route progress this long ends the route (issue 2)
    seconds_per_meter: float = 0.8  # ours; Leaderboard 1.0 used 0.4 s/m
    min_timeout_s: float = 60.0  # ours: short routes still get a minute
    stop_speed_mps: float = 0.1  # RunningStopTest.SPEED_THRESHOLD
    stop_zone_m: float = 6.0  # distance before a stop line that counts as the stop zone
    end_reached_m: float = 5.0  # within this of the last route point = route completed
    route_track_m: float = 6.0  # progress only counts while this close to the route


def load_criteria(path: str | Path | None = None) -> CriteriaConfig:
    return load(CriteriaConfig, path or CONFIG_DIR / "eval" / "criteria.yaml")


@dataclass
class _Collisions:
    last_id: object = None
    last_t: float = -1e9
    places: list[np.ndarray] = field(default_factory=list)


class RouteMonitor:
    """Watches one route run; call `update()` after every `world.step`. `done` ends the run."""

    def __init__(self, world: World, cfg: CriteriaConfig | None = None) -> None:
        self.w = world
        self.cfg = cfg or load_criteria()
        self.infractions: list[Infraction] = []
        self.completed_m = 0.0
        self.reached_end = False
        self.done = False
        self.end_reason = ""
        self.outside_m = 0.0
        self.offroad_m = 0.0
        self.timeout_s = max(self.cfg.min_timeout_s, self.cfg.seconds_per_meter * world.route.length)
        self._col = _Collisions()
        self._last_progress_t = 0.0
        self._prev_front = self._front()
        self._prev_xy = world.ego.position.copy()
        self._stop_min_v: dict[tuple[int, int], float] = {}
        self._raster = world.town.raster

    def _front(self) -> np.ndarray:
        e = self.w.ego
        return e.position + e.LENGTH / 2 * np.array([np.cos(e.heading), np.sin(e.heading)])

    def _add(self, kind: str) -> None:
        e = self.w.ego
        self.infractions.append(Infraction(kind, round(self.w.t, 3), round(float(e.position[0]), 2),
                                           round(float(e.position[1]), 2)))

    def update(self) -> None:
        if self.done:
            return
        w, c = self.w, self.cfg
        e = w.ego
        xy = e.position.copy()
        gt = w.ground_truth(radius=40.0)
        self._collisions(gt, xy)
        front = self._front()
        self._traffic_rules(gt, front)
        self._prev_front = front
        step_m = float(np.linalg.norm(xy - self._prev_xy))
        self._prev_xy = xy
        drivable = bool(self._raster.lookup(self._raster.drivable, xy)[0])
        in_junction = int(self._raster.lookup(self._raster.junction, xy)[0]) >= 0
        if not drivable:
            self.offroad_m += step_m
            self.outside_m += step_m
        elif not in_junction and not gt.ego_lanes:
            self.outside_m += step_m  # on the road but against every lane's direction
        # route progress
        i = gt.route_index
        d_route = float(np.linalg.norm(w.route.points[i] - xy))
        if d_route < c.route_track_m and w.route.s[i] > self.completed_m + 0.1:
            self.completed_m = float(w.route.s[i])
            self._last_progress_t = w.t
        if float(np.linalg.norm(w.route.points[-1] - xy)) < c.end_reached_m and \
                self.completed_m > w.route.length - 3 * c.end_reached_m:
            self.completed_m = w.route.length
            self.reached_end = True
            self._finish("Completed")
            return
        if d_route > c.route_deviation_m:
            self._add("route_deviation")
            self._finish("Failed - Agent deviated from the route")
        elif w.t - self._last_progress_t > c.blocked_s:
            self._add("vehicle_blocked")
            self._finish("Failed - Agent got blocked")
        elif w.t > self.timeout_s:
            self._add("route_timeout")
            self._finish("Failed - Agent timed out")

    def _finish(self, reason: str) -> None:
        self.done = True
        self.end_reason = reason

    @property
    def outside_route_lanes_pct(self) -> float:
        return 100.0 * self.outside_m / max(self.w.route.length, 1e-6)

    # --------------------------------------------------------------------------------------- collisions
    def _collisions(self, gt, xy: np.ndarray) -> None:
        c = self.cfg
        e = self.w.ego
        col = self._col
        col.places = [p for p in col.places if np.linalg.norm(p - xy) <= c.max_area_of_collision_m]
        if col.last_id is not None and self.w.t - col.last_t > c.max_id_time_s:
            col.last_id = None
        box = box_corners(e.position[0], e.position[1], e.heading, e.LENGTH, e.WIDTH)[0]
        hits: list[tuple[str, object]] = []
        v, V = gt.vehicles, VehicleCol
        if len(v):
            near = np.hypot(v[:, V.X] - xy[0], v[:, V.Y] - xy[1]) < 12.0
            if near.any():
                vb = box_corners(v[near, V.X], v[near, V.Y], v[near, V.YAW], v[near, V.LENGTH], v[near, V.WIDTH])
                for row in v[near][boxes_overlap(box, vb)]:
                    kind = "collision_layout" if row[V.STATIC] > 0 else "collision_vehicle"
                    hits.append((kind, ("veh", int(row[V.ID]))))
        p = gt.pedestrians
        if len(p):
            loc = _to_local(p[:, XY], e.position, e.heading)
            inside = (np.abs(loc[:, 0]) < e.LENGTH / 2 + PED_RADIUS) & (np.abs(loc[:, 1]) < e.WIDTH / 2 + PED_RADIUS)
            for row in p[inside]:
                hits.append(("collision_pedestrian", ("ped", int(row[PedestrianCol.ID]))))
        r = self._raster
        samples = np.concatenate([box, 0.5 * (box + np.roll(box, -1, axis=0))])
        if r.lookup(r.obstacle, samples).any():
            hits.append(("collision_layout", ("layout", "building")))
        elif r.lookup(r.sidewalk, xy)[0] and not r.lookup(r.drivable, xy)[0]:
            hits.append(("collision_layout", ("layout", "kerb")))
        for kind, other in hits:
            if col.last_id == other and self.w.t - col.last_t < c.max_id_time_s:
                continue
            if any(np.linalg.norm(q - xy) <= c.min_area_of_collision_m for q in col.places):
                continue
            self._add(kind)
            col.places.append(xy.copy())
            col.last_id, col.last_t = other, self.w.t

    # ------------------------------------------------------------------------------------ traffic rules
    def _traffic_rules(self, gt, front: np.ndarray) -> None:
        e = self.w.ego
        fwd = np.array([np.cos(e.heading), np.sin(e.heading)])
        town = self.w.town
        for row in gt.lights:
            a, b = row[LINE_A], row[LINE_B]
            if not drives_into(town, int(row[LightCol.JUNCTION]), int(row[LightCol.ARM]), fwd):
                continue
            if int(row[LightCol.STATE]) == RED and segments_cross(self._prev_front, front, a, b):
                self._add("red_light")
        for row in gt.stop_signs:
            a, b = row[LINE_A], row[LINE_B]
            key = (int(row[SignCol.JUNCTION]), int(row[SignCol.ARM]))
            arm = town.junctions[key[0]].arms[key[1]]
            if not drives_into(town, *key, fwd):
                continue
            dist = _point_segment_distance(front, a, b)
            before = float(np.dot(front - a, arm.u)) > 0  # still on the approach side
            if before and dist < self.cfg.stop_zone_m:
                self._stop_min_v[key] = min(self._stop_min_v.get(key, np.inf), e.speed)
            if segments_cross(self._prev_front, front, a, b):
                if self._stop_min_v.get(key, np.inf) > self.cfg.stop_speed_mps:
                    self._add("stop_sign")
                self._stop_min_v.pop(key, None)


def drives_into(town, junction: int, arm: int, fwd: np.ndarray) -> bool:
    """Whether a car heading `fwd` (unit, world frame) drives into `junction` along its approach `arm` (within
    60 deg of the arm's inbound direction): the arm's signal or sign governs it."""
    return float(np.dot(fwd, -town.junctions[junction].arms[arm].u)) >= 0.5


def _to_local(pts: np.ndarray, origin: np.ndarray, yaw: float) -> np.ndarray:
    d = pts - origin
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)


def _point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    t = float(np.clip(np.dot(p - a, ab) / max(float(np.dot(ab, ab)), 1e-9), 0.0, 1.0))
    return float(np.linalg.norm(p - (a + t * ab)))
