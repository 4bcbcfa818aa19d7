"""The simulator: one route's world, stepped at 20 Hz.

    world = World(spec)              # builds (cached) town, interpolates the route, seeds everything
    world.reset()
    world.step(Control(...))         # ego kinematics, scenarios, pedestrians, NPCs; t += 0.05 s
    world.ego_state()                # what an ego-mounted GNSS/IMU/speedometer could measure
    world.ground_truth()             # PRIVILEGED: every actor, light and sign (expert, labels, evaluator)

Determinism: all randomness comes from `np.random.SeedSequence(spec.seed)`; the same spec and the same
controls give the same world, bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from highway_env.road.road import Road

from idvs.sim.config import DT, WorldConfig, load_world_config
from idvs.sim.ego import EgoVehicle
from idvs.sim.geometry import wrap_angle
from idvs.sim.lanemap import LaneMap
from idvs.sim.lighting import LightingConfig, LightingState, load_lighting_config
from idvs.sim.pedestrians import Pedestrians
from idvs.sim.routes import Route, RouteSpec, interpolate_route
from idvs.sim.scenarios import ScenarioManager, static_occupant
from idvs.sim.signals import SignalTiming
from idvs.sim.town import CONTROL_SIGNAL, CONTROL_STOP, Town, build_town
from idvs.sim.traffic import Traffic
from idvs.sim.types import ActorId, Control, EgoState, PedestrianCol, VehicleCol

GT_RADIUS_M = 90.0  # ground-truth actor lists cover this radius around the ego
RESPAWN_EVERY = 10  # steps between despawn / respawn passes
SIGNAL_AHEAD_M = 30.0  # [m] the ego signals a lane change its route makes within this distance


@dataclass(frozen=True)
class GroundTruth:
    """Privileged world state at one instant (world frame, metres, radians, m/s).

    Index the arrays' columns by name (`idvs.sim.types.VehicleCol`, `PedestrianCol`, `LightCol`, `SignCol`);
    actor ids fall in the ranges of `idvs.sim.types.ActorId`.
    """

    t: float  # [s]
    step: int
    ego: EgoState
    ego_size: tuple[float, float]  # length, width [m]
    vehicles: np.ndarray  # (n, 9) columns VehicleCol: id, x, y, yaw, length, width, speed, static, height
    pedestrians: np.ndarray  # (m, 7) columns PedestrianCol: id, x, y, yaw, speed, gait phase, mode
    lights: np.ndarray  # (k, 10) columns LightCol: stop line x0 y0 x1 y1, state, junction, arm, head xyz
    stop_signs: np.ndarray  # (j, 9) columns SignCol: stop line x0 y0 x1 y1, junction, arm, sign xyz
    lighting: LightingState
    route_index: int  # nearest route point
    route_progress_m: float
    ego_lanes: tuple[int, ...]  # lanes the ego's centre is on (several during a lane change)


_LANEMAPS: dict[int, LaneMap] = {}


def lanemap_for(town: Town) -> LaneMap:
    if id(town) not in _LANEMAPS:
        _LANEMAPS[id(town)] = LaneMap(town)
    return _LANEMAPS[id(town)]


class World:
    def __init__(self, spec: RouteSpec, cfg: WorldConfig | None = None, lighting: LightingConfig | None = None,
                 where: str = "route") -> None:
        self.cfg = cfg or load_world_config()
        self.lighting_cfg = lighting or load_lighting_config()
        self.town = build_town(self.cfg.town)
        self.lanemap = lanemap_for(self.town)
        self.spec = spec
        self.route: Route = interpolate_route(self.town, self.lanemap, spec, where=where)
        self.timing = SignalTiming(self.cfg.town.signal)
        self.reset()

    # ------------------------------------------------------------------------------------------- setup
    def reset(self) -> None:
        ss = np.random.SeedSequence(self.spec.seed)
        r_traffic, r_peds = (np.random.default_rng(s) for s in ss.spawn(2))
        for jn in self.town.junctions:  # scenario A may have shifted a phase offset: restore the town's
            jn.signal_offset = jn.base_offset
        self.t = 0.0
        self.steps = 0
        p0, p1 = self.route.points[0], self.route.points[min(3, len(self.route.points) - 1)]
        yaw = float(np.arctan2(p1[1] - p0[1], p1[0] - p0[0]))
        self._road = Road(network=self.town.network, vehicles=[], np_random=np.random.RandomState(0))
        self.ego = EgoVehicle(self._road, p0, yaw, 0.0)
        self.route_index = 0
        self.progress_m = 0.0
        self._parked = self.town.parked.copy()
        self.peds = Pedestrians(self.town, self.cfg.traffic, self.timing, r_peds)
        self.scenarios = ScenarioManager(self)
        self.scenarios.setup(self.route)
        self.traffic = Traffic(self.town, self.lanemap, self.cfg.traffic, self.timing, r_traffic,
                               self.scenarios.blocked_lanes)
        for it in self.scenarios.items:
            if it.spec.kind == "B":
                self.traffic.static_in_lane.setdefault(it.data["lane"], []).append(static_occupant(it.data["s"]))
        self._statics = np.array(self.scenarios.statics, dtype=float).reshape(-1, 9)
        n_parked = len(self._parked)  # rows in VehicleCol order: id, x, y, yaw, length, width, speed 0, static 1, h
        self._parked_rows = np.concatenate([np.arange(n_parked)[:, None] + ActorId.PARKED_FIRST, self._parked[:, :5],
                                            np.zeros((n_parked, 1)), np.ones((n_parked, 1)),
                                            np.full((n_parked, 1), 1.5)], axis=1)
        ego_xy = self.ego.position.copy()
        ahead = self.route.points[min(40, len(self.route.points) - 1)]
        self.traffic.spawn_around(ego_xy, min_dist=15.0, others=[ego_xy, ahead])
        self.peds.spawn_around(ego_xy, min_dist=8.0)
        self._ego_lanes: tuple[int, ...] = ()
        self._localise()

    def place_ego(self, route_s: float, speed: float = 0.0, lateral: float = 0.0) -> None:
        """Put the ego on the route at distance `route_s` (tests, mid-route starts), `lateral` m to the left."""
        i = int(np.clip(np.searchsorted(self.route.s, route_s), 0, len(self.route.points) - 2))
        p, q = self.route.points[i], self.route.points[i + 1]
        yaw = float(np.arctan2(q[1] - p[1], q[0] - p[0]))
        self.ego.position = p + lateral * np.array([-np.sin(yaw), np.cos(yaw)])
        self.ego.heading, self.ego.speed = yaw, float(speed)
        self.route_index = i
        self._localise()

    def remove_parked_near(self, points: list[np.ndarray], radius: float) -> None:
        if not points or len(self._parked) == 0:
            return
        keep = np.ones(len(self._parked), bool)
        for p in points:
            keep &= np.linalg.norm(self._parked[:, :2] - p, axis=1) > radius
        self._parked = self._parked[keep]

    # -------------------------------------------------------------------------------------------- step
    def step(self, control: Control) -> None:
        if not isinstance(control, Control):
            raise TypeError(f"World.step expects a Control, got {type(control).__name__}")
        self.ego.apply(control, DT)
        self._localise()
        self.scenarios.update(self.t, self.progress_m)
        self.peds.step(self.t, self.progress_m, self._vehicle_boxes())
        ego_xy = self.ego.position
        ego_lane_s = [(lp, s) for lp, s in self._ego_lane_s]
        self.traffic.step(self.t, ego_xy, self.ego.speed, self.ego.heading, ego_lane_s, self.ego.LENGTH / 2,
                          self.peds.positions(), self._signal())
        self.t += DT
        self.steps += 1
        if self.steps % RESPAWN_EVERY == 0:
            self.traffic.despawn_far(ego_xy)
            self.peds.despawn_far(ego_xy)
            self.traffic.spawn_around(ego_xy)
            self.peds.spawn_around(ego_xy)

    def _vehicle_boxes(self) -> np.ndarray:
        """(1, 5) x, y, yaw, length, width of the ego: what pedestrians must not walk into.

        Only the ego: NPCs already stop for pedestrians in their corridor, and a pedestrian that also waited
        for an NPC would deadlock with it."""
        return np.array([[self.ego.position[0], self.ego.position[1], self.ego.heading, self.ego.LENGTH,
                          self.ego.WIDTH]], float)

    def _signal(self) -> int:
        """The ego's indicator: the neighbour lane its route moves into within SIGNAL_AHEAD_M (-1: none).

        It comes from the route, which every agent is given, not from the agent's internals."""
        lanes = self.town.lanes
        i0 = self.route_index
        i1 = int(np.searchsorted(self.route.s, self.progress_m + SIGNAL_AHEAD_M))
        ahead = set(int(x) for x in np.unique(self.route.lane[i0:i1 + 1]))
        for ln in self._ego_lanes:
            for side in (lanes[ln].left, lanes[ln].right):
                if side >= 0 and side in ahead:
                    return int(side)
        return -1

    def _localise(self) -> None:
        xy = self.ego.position
        self.route_index, _ = self.route.project(xy, self.route_index, window=60)
        self.progress_m = float(self.route.s[self.route_index])
        cands = self.lanemap.candidates(xy, 2.4)
        out = []
        for c in cands:
            L = self.town.lanes[c.lane]
            h = float(np.interp(c.s, L.s, L.heading))
            if abs(float(wrap_angle(h - self.ego.heading))) < np.pi / 3 and c.dist < L.width / 2 + 0.6:
                out.append((c.lane, c.s))
        self._ego_lane_s = out
        self._ego_lanes = tuple(ln for ln, _ in out)

    # ------------------------------------------------------------------------------------------ access
    def ego_state(self) -> EgoState:
        return self.ego.state(self.t)

    def lighting(self) -> LightingState:
        base = self.route.preset_at(self.progress_m)
        params = self.lighting_cfg.presets[base]
        s = self.progress_m
        in_tunnel, to_exit, to_entry = False, np.inf, np.inf
        for a, b in self.route.tunnels:
            if a <= s <= b:
                in_tunnel, to_exit = True, b - s
            elif s < a:
                to_entry = min(to_entry, a - s)
        return LightingState("tunnel" if in_tunnel else base, base, params, in_tunnel,
                             self.lighting_cfg.tunnel_interior, float(to_exit), float(to_entry))

    def static_obstacles(self) -> np.ndarray:
        """(n, 9) parked cars and scenario objects (rows like GroundTruth.vehicles)."""
        return np.concatenate([self._parked_rows, self._statics]) if len(self._statics) else self._parked_rows

    def ground_truth(self, radius: float = GT_RADIUS_M) -> GroundTruth:
        """PRIVILEGED. Only the expert, the label generator and the evaluator may call this."""
        xy = self.ego.position
        veh = np.concatenate([self.traffic.arrays(), self.static_obstacles()])
        veh = veh[np.hypot(veh[:, VehicleCol.X] - xy[0], veh[:, VehicleCol.Y] - xy[1]) < radius]
        peds = self.peds.arrays()
        peds = peds[np.hypot(peds[:, PedestrianCol.X] - xy[0], peds[:, PedestrianCol.Y] - xy[1]) < radius]
        lights, signs = [], []
        for jn in self.town.junctions:
            if np.linalg.norm(jn.center - xy) > radius + 40.0:
                continue
            for a in jn.arms.values():
                if a.control == CONTROL_SIGNAL:
                    st = self.timing.state(a.group, self.t, jn.signal_offset)
                    lights.append([*a.stop_line.ravel(), st, jn.id, a.d, *a.light_head])
                elif a.control == CONTROL_STOP:
                    signs.append([*a.stop_line.ravel(), jn.id, a.d, *a.stop_sign])
        return GroundTruth(self.t, self.steps, self.ego_state(), (self.ego.LENGTH, self.ego.WIDTH), veh, peds,
                           np.array(lights).reshape(-1, 10), np.array(signs).reshape(-1, 9), self.lighting(),
                           self.route_index, self.progress_m, self._ego_lanes)
