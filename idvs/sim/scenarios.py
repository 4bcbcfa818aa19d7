"""Scenarios placed along a route (SPEC §2, the paper's "Qualitative Analysis").

A  unprotected left turn: the light turns green as the ego arrives and a platoon of oncoming cars goes
   straight through; the ego has to wait for a gap.
B  double-parked vehicle: a stopped car in the ego's lane on a two-way single-lane road; oncoming cars
   arrive as the ego gets there, so the overtake through the oncoming lane needs clearance.
C  pedestrian behind a parked truck: a truck in the kerbside strip hides a pedestrian who steps out
   across the road when the ego is `C_TRIGGER_M` away.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from idvs.sim.routes import Route, ScenarioSpec
from idvs.sim.traffic import Occupant
from idvs.sim.types import XY, ActorId, RoadOption

if TYPE_CHECKING:
    from idvs.sim.world import World

A_TRIGGER_M = 75.0  # [m] before the junction entry
A_PLATOON = (22.0, 36.0, 50.0, 64.0, 78.0)  # [m] oncoming cars upstream of their stop line
A_SPEED = 7.0  # [m/s]
B_TRIGGER_M = 90.0  # [m] before the obstacle
B_ONCOMING = (55.0, 85.0)  # [m] beyond the obstacle, driving towards the ego
C_TRIGGER_M = 17.0  # [m] ego distance to the pedestrian when she steps out
C_SPEED = 1.6  # [m/s]
TRUCK = (8.0, 2.5, 3.4)  # length, width, height [m]
DOUBLE_PARKED = (4.7, 1.95, 1.5)


@dataclass
class ActiveScenario:
    spec: ScenarioSpec
    trigger_s: float
    triggered: bool = False
    data: dict = field(default_factory=dict)


class ScenarioManager:
    def __init__(self, world: World) -> None:
        self.world = world
        self.items: list[ActiveScenario] = []
        self.statics: list[list[float]] = []  # rows of GroundTruth.vehicles (columns VehicleCol)
        self.blocked_lanes: set[int] = set()

    def setup(self, route: Route) -> None:
        """Place static scenario objects (before traffic spawns, so NPCs avoid blocked lanes)."""
        w = self.world
        for k, sc in enumerate(route.spec.scenarios):
            at = np.array(sc.at)
            if sc.kind == "A":
                jp = min(route.junctions, key=lambda j: np.linalg.norm(w.town.junctions[j.junction].center - at))
                self.items.append(ActiveScenario(sc, jp.s_entry - A_TRIGGER_M, data={"jp": jp}))
            elif sc.kind == "B":
                lp = w.lanemap.locate(at, radius=1.5)
                if lp is None:
                    raise ValueError(f"scenario B at {sc.at} is not on a lane")
                L = w.town.lanes[lp.lane]
                yaw = float(np.interp(lp.s, L.s, L.heading))
                self.statics.append([ActorId.DOUBLE_PARKED_FIRST + k, at[0], at[1], yaw, DOUBLE_PARKED[0],
                                     DOUBLE_PARKED[1], 0.0, 1.0, DOUBLE_PARKED[2]])
                self.blocked_lanes.add(lp.lane)
                # the scenario owns the oncoming lane too: background traffic does not route into it,
                # only the scenario's own oncoming cars use it (as CARLA's background activity clears
                # scenario lanes)
                e = w.town.edges[L.edge]
                self.blocked_lanes.update(e.bwd if lp.lane in e.fwd else e.fwd)
                s_route = float(route.s[route.project(at, 0, len(route.points))[0]])
                self.items.append(ActiveScenario(sc, s_route - B_TRIGGER_M, data={"lane": lp.lane, "s": lp.s}))
            elif sc.kind == "C":
                i, _ = route.project(at, 0, len(route.points))
                lane = w.town.lanes[int(route.lane[i])]
                yaw = float(np.interp(route.s[i], route.s, np.unwrap(_route_yaw(route))))
                fwd = np.array([np.cos(yaw), np.sin(yaw)])
                left = np.array([-fwd[1], fwd[0]])
                self.statics.append([ActorId.TRUCK_FIRST + k, at[0], at[1], yaw, TRUCK[0], TRUCK[1], 0.0, 1.0,
                                     TRUCK[2]])
                ped_xy = at + fwd * (TRUCK[0] / 2 + 0.8)
                cross = lane.width / 2 + w.town.cfg.parking_width_m / 2 + 2 * lane.width + w.town.cfg.parking_width_m \
                    + w.town.cfg.sidewalk_width_m / 2 + 0.5
                s_ped = float(route.s[route.project(ped_xy, 0, len(route.points))[0]])
                ped = w.peds.add_hidden(ped_xy, ped_xy + left * cross, s_ped - C_TRIGGER_M, C_SPEED)
                self.items.append(ActiveScenario(sc, s_ped - C_TRIGGER_M, triggered=True,
                                                 data={"ped_uid": ped.uid, "s_ped": s_ped}))
        w.remove_parked_near([np.array(s[XY]) for s in self.statics], radius=9.0)

    def update(self, t: float, progress_m: float) -> None:
        for it in self.items:
            if it.triggered or progress_m < it.trigger_s:
                continue
            it.triggered = True
            if it.spec.kind == "A":
                self._trigger_a(t, progress_m, it)
            elif it.spec.kind == "B":
                self._trigger_b(it)

    def _trigger_a(self, t: float, progress_m: float, it: ActiveScenario) -> None:
        w = self.world
        jp = it.data["jp"]
        jn = w.town.junctions[jp.junction]
        arm = jn.arms[jp.arm_in]
        eta = max(jp.s_entry - progress_m, 0.0) / 5.5
        jn.signal_offset = w.timing.offset_for_green(arm.group, t + eta - 6.0, min_green_left=10.0)
        opp = jn.arms.get((jp.arm_in + 2) % 4)
        if opp is None:
            return
        straight = [c for c in jn.connectors if w.town.lanes[c].arm_in == opp.d
                    and w.town.lanes[c].turn == RoadOption.STRAIGHT]
        for ci in straight:
            conn = w.town.lanes[ci]
            lane = next(ln for ln in opp.in_lanes if ci in w.town.lanes[ln].successors)
            L = w.town.lanes[lane]
            for d in A_PLATOON:
                s = L.length - d
                if s > 2.0:
                    w.traffic.add_npc(lane, s, A_SPEED, [ci] + conn.successors[:1])

    def _trigger_b(self, it: ActiveScenario) -> None:
        w = self.world
        L = w.town.lanes[it.data["lane"]]
        e = w.town.edges[L.edge]
        other = e.bwd if L.idx in e.fwd else e.fwd
        O = w.town.lanes[other[0]]
        s_obs_other = O.length - it.data["s"]  # the same place seen from the oncoming lane
        for d in B_ONCOMING:
            s = s_obs_other - d
            if s > 3.0:
                w.traffic.add_npc(O.idx, s, 6.0, [])


def _route_yaw(route: Route) -> np.ndarray:
    d = np.gradient(route.points, axis=0)
    return np.arctan2(d[:, 1], d[:, 0])


def static_occupant(s: float) -> Occupant:
    return Occupant(s, 0.0, DOUBLE_PARKED[0] / 2, -2)
