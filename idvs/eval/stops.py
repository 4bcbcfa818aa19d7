"""Why the ego stood still: seconds stopped per cause, with the ground truth's verdict on obstacle stops.

A learned agent that does not finish a route mostly stands somewhere (blocked, timed out). For every step
the ego is below the criteria's ``stop_speed_mps`` the route runner asks the agent's controller which rule
held it (``AutonomousAgent.controller_debug``) and books the step to one cause:

- ``obstacle_true``: the collision check (emergency brake or App. B slow-down) stopped the car and the same
  check on the ground-truth objects (boxes, headings and velocities from the world, along the agent's own
  planned path) would have stopped it too (App. B speed below ``STOP_SPEED_MPS``);
- ``obstacle_false``: the collision check stopped the car but the ground truth would not have: a false
  positive or a misplaced / mis-oriented / mis-timed box of the perception;
- ``red_light``, ``stop_sign``: the traffic rules (§3.7) held it;
- ``waypoints``: no safety rule was active, but the nominal speed from the predicted waypoints was below
  ``STOP_SPEED_MPS`` (the model itself asked to stand);
- ``starting``: none of these (the step the car pulls away, a PID lag).

Agents without a controller debug (test fixtures) book nothing. The record's ``stopped_s`` maps cause ->
seconds; ``sum(stopped_s.values())`` is the time spent below the stop speed.
"""

from __future__ import annotations

from collections import defaultdict

import numpy as np

from idvs.control.controller import ControllerDebug
from idvs.control.safety import SafetyRule, collision_check
from idvs.control.tracker import TrackSet
from idvs.sim.config import DT
from idvs.sim.types import PedestrianCol, VehicleCol

STOP_CAUSES = ("obstacle_true", "obstacle_false", "red_light", "stop_sign", "waypoints", "starting")
STOP_SPEED_MPS = 0.5  # [m/s] below this, a desired speed means "stand" (ours)
PEDESTRIAN_SIZE_M = 0.8  # [m] the density label's pedestrian box (idvs.data.labels.objects_in_grid)
NEAR_M = 45.0  # [m] ground-truth objects farther from the ego than this cannot reach the checked path in 2 s
PATH_EVERY = 4  # the ground-truth check follows every 4th sample of the agent's path (1 m at 0.25 m steps)


def ground_truth_tracks(gt, near: float = NEAR_M) -> TrackSet:
    """The vehicles and pedestrians of the world's ground truth within `near` m of the ego as a TrackSet
    (world frame, true velocity)."""
    e = gt.ego
    v, p = gt.vehicles, gt.pedestrians
    v = v[np.hypot(v[:, VehicleCol.X] - e.x, v[:, VehicleCol.Y] - e.y) < near]
    p = p[np.hypot(p[:, PedestrianCol.X] - e.x, p[:, PedestrianCol.Y] - e.y) < near]
    xy = np.concatenate([v[:, [VehicleCol.X, VehicleCol.Y]], p[:, [PedestrianCol.X, PedestrianCol.Y]]]).astype(float)
    yaw = np.concatenate([v[:, VehicleCol.YAW], p[:, PedestrianCol.YAW]]).astype(float)
    speed = np.concatenate([v[:, VehicleCol.SPEED], p[:, PedestrianCol.SPEED]]).astype(float)
    n = len(xy)
    return TrackSet(
        ids=np.arange(n, dtype=np.int64), xy=xy.reshape(n, 2),
        v=(speed[:, None] * np.stack([np.cos(yaw), np.sin(yaw)], axis=1)).reshape(n, 2), heading=yaw,
        length=np.concatenate([v[:, VehicleCol.LENGTH], np.full(len(p), PEDESTRIAN_SIZE_M)]).astype(float),
        width=np.concatenate([v[:, VehicleCol.WIDTH], np.full(len(p), PEDESTRIAN_SIZE_M)]).astype(float),
        confidence=np.ones(n), misses=np.zeros(n, dtype=np.int64))


def stop_cause(debug: ControllerDebug, gt, ego_speed: float) -> str:
    """The cause (``STOP_CAUSES``) of one stopped step, from the controller's debug and the ground truth."""
    rule = debug.rule
    if rule in (SafetyRule.EMERGENCY_BRAKE, SafetyRule.COLLISION_SLOWDOWN):
        e = gt.ego
        truth = collision_check(ground_truth_tracks(gt), e.x, e.y, e.yaw, ego_speed,
                                debug.path_xy[PATH_EVERY::PATH_EVERY], debug.collision.config)
        return "obstacle_true" if truth.emergency or truth.v_cmd < STOP_SPEED_MPS else "obstacle_false"
    if rule is SafetyRule.RED_LIGHT:
        return "red_light"
    if rule is SafetyRule.STOP_SIGN:
        return "stop_sign"
    if min(debug.v_waypoints, debug.v_curve) < STOP_SPEED_MPS:
        return "waypoints"
    return "starting"


class StopLedger:
    """Seconds below `stop_speed` per cause over one route (module docstring)."""

    def __init__(self, stop_speed: float) -> None:
        self.stop_speed = float(stop_speed)
        self.seconds: dict[str, float] = defaultdict(float)

    def update(self, agent, world) -> None:
        """Book the step just taken by `agent` (call after ``run_step``, before ``world.step``)."""
        speed = float(world.ego.speed)
        if speed >= self.stop_speed:
            return
        f = getattr(agent, "controller_debug", None)
        debug = f() if callable(f) else None
        if debug is None:
            return
        self.seconds[stop_cause(debug, world.ground_truth(), speed)] += DT

    def summary(self) -> dict[str, float]:
        return {k: round(self.seconds[k], 2) for k in STOP_CAUSES if self.seconds.get(k)}
