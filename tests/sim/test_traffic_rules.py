"""Junction rules of the NPC traffic on staged occupancies (no simulation loop)."""

import numpy as np

from idvs.sim.config import NPCBehaviour
from idvs.sim.traffic import Occupant
from idvs.sim.types import RoadOption
from idvs.sim.world import World

STANDING_V = NPCBehaviour().standing_v


def _stop_junction(w):
    return next(j for j in w.town.junctions if j.kind == "stop")


def _through_lane(jn):
    d, arm = next((d, a) for d, a in jn.arms.items() if a.control != "stop" and a.in_lanes)
    stem = next(d for d, a in jn.arms.items() if a.control == "stop")
    return stem, arm.in_lanes[0]


def test_priority_traffic_counts_only_the_first_car_of_an_approach(suites):
    w = World(suites["town_short"][0])
    tr, jn = w.traffic, _stop_junction(w)
    stem, ln = _through_lane(jn)
    L = w.town.lanes[ln].length
    # a car coming at 6 m/s 20 m from the line: priority traffic (20 < 10 + 4 x 6)
    assert tr.priority_traffic(jn, stem, {ln: [Occupant(L - 20.0, 6.0, 2.3, 0)]})
    # the same car behind a first car that stands at the line (letting the stem car in): not coming
    occ = {ln: [Occupant(L - 20.0, 6.0, 2.3, 0), Occupant(L - 2.0, 0.0, 2.3, 1)]}
    assert not tr.priority_traffic(jn, stem, occ)
    # a first car creeping to its line below STANDING_V is standing
    assert not tr.priority_traffic(jn, stem, {ln: [Occupant(L - 3.0, 0.8 * STANDING_V, 2.3, 0)]})


def test_waiting_left_turners_do_not_block_the_oncoming_arm(suites):
    w = World(suites["town_short"][0])
    tr = w.traffic
    jn = next(j for j in w.town.junctions if j.kind == "signal" and len(j.arms) == 4)
    left = next(c for c in jn.connectors if w.town.lanes[c].turn == RoadOption.LEFT)
    C = w.town.lanes[left]
    opp_arm = (C.arm_in + 2) % 4
    # standing with its front bumper at its waiting point: it yields to traffic from the opposite arm
    assert left in tr.yielding_lefts(jn, opp_arm, {left: [Occupant(C.wait_s - 2.3, 0.0, 2.3, 0)]})
    # a metre past it: it blocks (its body may reach into the oncoming path)
    assert left not in tr.yielding_lefts(jn, opp_arm, {left: [Occupant(C.wait_s - 1.3, 0.0, 2.3, 0)]})
    # past its waiting point (turning): it blocks
    assert left not in tr.yielding_lefts(jn, opp_arm, {left: [Occupant(0.8 * C.length, 4.0, 2.3, 0)]})
    # it is not a "yielding left" for its own arm's neighbours
    assert left not in tr.yielding_lefts(jn, C.arm_in, {left: [Occupant(1.0, 0.0, 2.3, 0)]})


def test_a_waiting_signalling_ego_is_let_in(suites):
    """An NPC in the lane the ego's route moves into stops behind a slow ego waiting beside that lane."""
    w = World(suites["town_short"][0])
    tr = w.traffic
    tr.npcs.clear()
    lane = next(L for L in w.town.lanes if L.kind == "road" and L.right >= 0 and L.length > 80)
    dst = w.town.lanes[lane.right]
    k = int(np.searchsorted(lane.s, 50.0))
    ego_xy, yaw = lane.pts[k], float(lane.heading[k])
    npc = tr.add_npc(dst.idx, 35.0, 5.0, list(dst.successors[:1]))
    got = tr._merging_ego(ego_xy, 0.0, yaw, 2.45, dst.idx)
    assert 0 in got and abs(got[0] - (50.0 - 35.0 - 2.45)) < 1.0
    assert tr._merging_ego(ego_xy, 0.0, yaw, 2.45, -1) == {}  # no indicator: no courtesy
    assert tr._merging_ego(ego_xy, 5.0, yaw, 2.45, dst.idx) == {}  # a moving ego merges on its own gap
    npc.s = 49.0  # already beside the ego: it does not stop
    assert tr._merging_ego(ego_xy, 0.0, yaw, 2.45, dst.idx) == {}


def _npc_at(tr, lane, s, length, route):
    npc = tr.add_npc(lane, s, 0.0, route)
    npc.length, npc.v = length, 0.0
    return npc


def test_a_long_truck_registers_its_stop_at_a_stop_sign(suites):
    w = World(suites["town_short"][0])
    tr, jn = w.traffic, _stop_junction(w)
    tr.npcs.clear()
    arm = next(a for a in jn.arms.values() if a.control == "stop")
    ln = arm.in_lanes[0]
    L = w.town.lanes[ln]
    conn = next(c for c in L.successors if w.town.lanes[c].junction == jn.id)
    truck = _npc_at(tr, ln, L.length - 7.5 / 2 - 0.6, 7.5, [conn])  # front bumper 0.6 m from the line
    tr._junction_stop(truck, 0.0, {ln: [Occupant(truck.s, 0.0, 3.75, 0)]}, set())
    assert truck.stopped_at_sign


def test_a_left_turn_off_the_through_road_yields_to_oncoming_traffic(suites):
    w = World(suites["town_short"][0])
    tr = w.traffic
    tr.npcs.clear()
    lanes = w.town.lanes
    for jn in (j for j in w.town.junctions if j.kind == "stop"):
        for d, arm in jn.arms.items():
            opp = jn.arms.get((d + 2) % 4)
            if arm.control == "stop" or opp is None or not opp.in_lanes:
                continue
            for ln in arm.in_lanes:
                lefts = [c for c in lanes[ln].successors if lanes[c].turn == RoadOption.LEFT]
                if lefts:
                    break
            else:
                continue
            L = lanes[ln]
            npc = _npc_at(tr, ln, L.length - 8.0, 4.6, [lefts[0]])
            npc.v = 3.0
            own = Occupant(npc.s, 3.0, 2.3, 0)
            o_ln = opp.in_lanes[0]
            coming = Occupant(lanes[o_ln].length - 20.0, 6.0, 2.3, -1)  # the ego, 20 m out at 6 m/s
            assert tr._junction_stop(npc, 0.0, {ln: [own], o_ln: [coming]}, set()) is not None
            assert tr._junction_stop(npc, 0.0, {ln: [own]}, set()) is None
            return
    raise AssertionError("no stop junction with a left turn off its through road")
