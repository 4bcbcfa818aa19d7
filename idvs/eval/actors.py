"""Which actor each camera pixel shows: the id buffer of the visibility measurement (``idvs.eval.visibility``)
and of the scenario-C reaction watch (``idvs.eval.reaction``).

The boxes are the ones the cameras render (``render.vehicle_boxes`` / ``pedestrian_boxes``) with the town's
static boxes, signal poles and the ground as occluders, ray cast as the camera casts (``camera.cast``) at the
frame's instant.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from idvs.eval.visibility import KIND_PEDESTRIAN, KIND_VEHICLE
from idvs.sensors.camera import Intrinsics, RenderConfig, cast
from idvs.sensors.render import Boxes, pedestrian_boxes, signal_boxes, static_scene, vehicle_boxes
from idvs.sim.types import PedestrianCol, VehicleCol
from idvs.sim.world import GroundTruth


@dataclass
class ActorScene:
    """The boxes ray cast for the id buffer, with the actor each belongs to."""

    boxes: Boxes
    owner: np.ndarray  # (B,) int64 index into kind / uid / xy; -1 for occluders (buildings, tunnels, signals)
    kind: np.ndarray  # (n,) int64 KIND_VEHICLE | KIND_PEDESTRIAN
    uid: np.ndarray  # (n,) int64 the actor's id in the ground truth
    xy: np.ndarray  # (n, 2) [m] world position of its centre


OWNER_SHIFT_M = 1000.0  # [m] row k moves k times this in the second build of owned_boxes (ours)


def owned_boxes(build: Callable[[np.ndarray], Boxes], rows: np.ndarray, x_col: int) -> tuple[Boxes, np.ndarray]:
    """``build(rows)`` and (B,) the row each of its boxes comes from.

    The owner comes from a second build with row k moved ``k OWNER_SHIFT_M`` along x: a box's centre moves
    with its row, so owner = round(dx / OWNER_SHIFT_M). Two vectorised builds instead of one per row, and no
    assumption on how many boxes a row makes or in which order ``build`` concatenates them.
    """
    boxes = build(rows)
    moved = rows.copy()
    moved[:, x_col] += OWNER_SHIFT_M * np.arange(len(rows))
    owner = np.rint((build(moved).centre[:, 0] - boxes.centre[:, 0]) / OWNER_SHIFT_M).astype(np.int64)
    if len(owner) and (owner.min() < 0 or owner.max() >= len(rows)):
        raise RuntimeError("owned_boxes: box centres do not follow their rows' positions")
    return boxes, owner


def actor_scene(town, gt: GroundTruth, render: RenderConfig, radius: float) -> ActorScene:
    """Actors and occluders within `radius` of the ego (geometry as the cameras render it)."""
    ex, ey = gt.ego.x, gt.ego.y
    base, _ = static_scene(town, render.tunnel_lamp_spacing_m, render.tunnel_lamp_radiance)
    near = np.hypot(base.centre[:, 0] - ex, base.centre[:, 1] - ey) - np.hypot(base.half[:, 0], base.half[:, 1])
    occluders = Boxes.cat([base.select(near < radius), signal_boxes(gt.lights, gt.stop_signs, 0.0)])
    veh, ped = gt.vehicles, gt.pedestrians
    veh = veh[np.hypot(veh[:, VehicleCol.X] - ex, veh[:, VehicleCol.Y] - ey) < radius]
    ped = ped[np.hypot(ped[:, PedestrianCol.X] - ex, ped[:, PedestrianCol.Y] - ey) < radius]
    vb, v_owner = owned_boxes(lambda r: vehicle_boxes(r, False, 0.0), veh, VehicleCol.X)
    pb, p_owner = owned_boxes(pedestrian_boxes, ped, PedestrianCol.X)
    owner = np.r_[np.full(len(occluders), -1), v_owner, len(veh) + p_owner].astype(np.int64)
    kind = np.r_[np.full(len(veh), KIND_VEHICLE), np.full(len(ped), KIND_PEDESTRIAN)].astype(np.int64)
    uid = np.r_[veh[:, VehicleCol.ID], ped[:, PedestrianCol.ID]].astype(np.int64)
    xy = np.r_[veh[:, [VehicleCol.X, VehicleCol.Y]], ped[:, [PedestrianCol.X, PedestrianCol.Y]]].reshape(-1, 2)
    return ActorScene(Boxes.cat([occluders, vb, pb]), owner, kind, uid, xy)


def id_buffer(sc: ActorScene, origin: np.ndarray, R: np.ndarray, intr: Intrinsics, rays_cam: np.ndarray,
              max_ground_m: float) -> np.ndarray:
    """(H, W) int64 actor index seen at each pixel (-1: ground, sky or an occluder), as the camera casts."""
    c = cast(sc.boxes, origin, R, intr, rays_cam, max_ground_m)
    owner = np.r_[sc.owner[c.kept], -1]  # box_id -1 -> the appended -1
    return owner[c.box_id].reshape(intr.height, intr.width)
