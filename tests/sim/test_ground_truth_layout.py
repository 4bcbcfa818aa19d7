"""GroundTruth rows: the named columns (idvs.sim.types) and id ranges match what the world puts there."""

import numpy as np

from idvs.sim.signals import GREEN, RED, YELLOW
from idvs.sim.types import XY, ActorId, Control, LightCol, PedestrianCol, SignCol, VehicleCol
from idvs.sim.world import World


def test_columns_name_the_world_rows(suites):
    w = World(suites["town_short"][0])
    for _ in range(5):
        w.step(Control(throttle=0.3))
    gt = w.ground_truth()
    assert gt.vehicles.shape[1] == len(VehicleCol) and gt.pedestrians.shape[1] == len(PedestrianCol)
    assert gt.lights.shape[1] == len(LightCol) and gt.stop_signs.shape[1] == len(SignCol)
    by_id = {int(r[VehicleCol.ID]): r for r in gt.vehicles}
    for npc in w.traffic.npcs:
        if npc.uid in by_id:
            r = by_id[npc.uid]
            assert np.allclose(r[XY], [npc.x, npc.y]) and r[VehicleCol.YAW] == npc.yaw
            assert (r[VehicleCol.LENGTH], r[VehicleCol.WIDTH], r[VehicleCol.SPEED]) == (npc.length, npc.width, npc.v)
            assert r[VehicleCol.STATIC] == 0 and ActorId.NPC_FIRST <= npc.uid < ActorId.PARKED_FIRST
    parked = gt.vehicles[gt.vehicles[:, VehicleCol.STATIC] > 0]
    assert len(parked) and (parked[:, VehicleCol.ID] >= ActorId.PARKED_FIRST).all()
    peds = {int(r[PedestrianCol.ID]): r for r in gt.pedestrians}
    assert peds
    for p in w.peds.peds:
        if p.uid in peds:
            assert np.allclose(peds[p.uid][XY], [p.x, p.y]) and p.uid >= ActorId.PEDESTRIAN_FIRST
    assert set(gt.lights[:, LightCol.STATE].astype(int)) <= {RED, YELLOW, GREEN}
    for row in gt.lights:
        arm = w.town.junctions[int(row[LightCol.JUNCTION])].arms[int(row[LightCol.ARM])]
        assert np.allclose(row[LightCol.HEAD_X:LightCol.HEAD_Z + 1], arm.light_head)
