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

A *stand-off* is one stop of at least ``STANDOFF_MIN_S`` (stops parted by less than ``STANDOFF_GAP_S`` count as
one, a creep between them included): the record's ``stand_offs`` lists each with its start, duration, place, the
seconds per cause, and the ground-truth object that stood first along the agent's planned path when the stop began
and when it ended (``path_blocker``: vehicle / static / pedestrian, its id, distance along the path, offset from it
and speed). The same blocker standing still for the whole stand-off is a queue or a deadlock; another one at the
end, a stream of traffic the agent waited out.
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass, field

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
STANDOFF_MIN_S = 30.0  # [s] a stop at least this long is a stand-off, recorded with its blocker (ours)
STANDOFF_GAP_S = 1.0  # [s] stops parted by less than this (a creep between them) are one stand-off (ours)
MAX_STANDOFFS = 10  # the longest this many stand-offs of a route are recorded
BLOCKER_REACH_M = 25.0  # [m] along the planned path: where a blocker is looked for (ours)
BLOCKER_LATERAL_M = 3.0  # [m] an object's centre this near the path stands on it (~ a lane's half width + margin)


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


def path_blocker(gt, path_xy: np.ndarray, reach_m: float = BLOCKER_REACH_M,
                 lateral_m: float = BLOCKER_LATERAL_M) -> dict | None:
    """The ground-truth object that stands first along the planned path `path_xy` ((n, 2), ego frame, from the
    ego forward): among the vehicles and pedestrians whose centre is within `lateral_m` of a path point no
    farther than `reach_m` along it, the one nearest along the path. {"kind": "vehicle" | "static" (parked or
    scenario object) | "pedestrian", "id", "along_m", "offset_m", "speed_mps", "heading_deg" (its heading less the
    ego's, in (-180, 180]: ~0 a car ahead in the same direction, ~+-90 crossing, ~180 oncoming)}; None when the
    path is clear."""
    path = np.asarray(path_xy, float).reshape(-1, 2)
    if not len(path):
        return None
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))]) + float(np.hypot(*path[0]))
    path, arc = path[arc <= reach_m], arc[arc <= reach_m]
    e, v, p = gt.ego, gt.vehicles, gt.pedestrians
    kinds = ["static" if st else "vehicle" for st in v[:, VehicleCol.STATIC]] + ["pedestrian"] * len(p)
    ids = np.concatenate([v[:, VehicleCol.ID], p[:, PedestrianCol.ID]])
    xy = np.concatenate([v[:, [VehicleCol.X, VehicleCol.Y]], p[:, [PedestrianCol.X, PedestrianCol.Y]]]).astype(float)
    speed = np.concatenate([v[:, VehicleCol.SPEED], p[:, PedestrianCol.SPEED]]).astype(float)
    yaw = np.concatenate([v[:, VehicleCol.YAW], p[:, PedestrianCol.YAW]]).astype(float)
    if not len(xy) or not len(path):
        return None
    c, s = np.cos(e.yaw), np.sin(e.yaw)
    d = xy - (e.x, e.y)
    local = np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)  # world -> ego frame
    gap = np.hypot(local[:, None, 0] - path[None, :, 0], local[:, None, 1] - path[None, :, 1])  # (objects, points)
    j = gap.argmin(axis=1)
    off = gap[np.arange(len(j)), j]
    on = np.flatnonzero(off <= lateral_m)
    if not len(on):
        return None
    k = int(on[np.argmin(arc[j[on]])])
    return {"kind": kinds[k], "id": int(ids[k]), "along_m": round(float(arc[j[k]]), 2),
            "offset_m": round(float(off[k]), 2), "speed_mps": round(float(speed[k]), 2),
            "heading_deg": round(-((180.0 - math.degrees(float(yaw[k]) - e.yaw)) % 360.0) + 180.0, 1)}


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


@dataclass
class _StandOff:
    """One stop in the making (``StopLedger``)."""

    t0: float  # [s] sim time of its first stopped step
    t1: float  # [s] of its last
    x: float  # [m] the ego's place at the start, world frame
    y: float
    causes: dict[str, float] = field(default_factory=lambda: defaultdict(float))
    first: dict | None = None  # path_blocker() at the first stopped step that had one
    last: dict | None = None  # ... at the last

    @property
    def long_enough(self) -> bool:
        return self.t1 - self.t0 + DT >= STANDOFF_MIN_S - 1e-9

    def to_dict(self, open_at_end: bool) -> dict:
        same = self.first is not None and self.last is not None and (self.first["kind"], self.first["id"]) == (
            self.last["kind"], self.last["id"])
        return {"t_s": round(self.t0, 2), "duration_s": round(self.t1 - self.t0 + DT, 2), "x_m": round(self.x, 2),
                "y_m": round(self.y, 2), "causes": {k: round(self.causes[k], 2) for k in STOP_CAUSES
                                                    if self.causes.get(k)},
                "blocker_first": self.first, "blocker_last": self.last, "same_blocker": same,
                "open_at_end": open_at_end}


class StopLedger:
    """Seconds below `stop_speed` per cause over one route, and its stand-offs (module docstring)."""

    def __init__(self, stop_speed: float) -> None:
        self.stop_speed = float(stop_speed)
        self.seconds: dict[str, float] = defaultdict(float)
        self._current: _StandOff | None = None
        self._done: list[dict] = []

    def update(self, agent, world) -> None:
        """Book the step just taken by `agent` (call after ``run_step``, before ``world.step``)."""
        speed, t = float(world.ego.speed), float(world.t)
        if self._current is not None and t - self._current.t1 > STANDOFF_GAP_S:
            self._close(open_at_end=False)
        if speed >= self.stop_speed:
            return
        f = getattr(agent, "controller_debug", None)
        debug = f() if callable(f) else None
        if debug is None:
            return
        gt = world.ground_truth()
        cause = stop_cause(debug, gt, speed)
        self.seconds[cause] += DT
        ep = self._current
        if ep is None:
            ep = self._current = _StandOff(t, t, float(gt.ego.x), float(gt.ego.y))
        ep.t1 = t
        ep.causes[cause] += DT
        if cause not in ("red_light", "stop_sign"):  # a rule's stop has no blocker to name
            b = path_blocker(gt, debug.path_xy)
            if b is not None:
                ep.first = ep.first or b
                ep.last = b

    def _close(self, open_at_end: bool) -> None:
        ep, self._current = self._current, None
        if ep is not None and ep.long_enough:
            self._done.append(ep.to_dict(open_at_end))

    def summary(self) -> dict[str, float]:
        return {k: round(self.seconds[k], 2) for k in STOP_CAUSES if self.seconds.get(k)}

    def stand_offs(self) -> list[dict]:
        """Every stand-off so far (one still going counts, ``open_at_end``), the longest ``MAX_STANDOFFS`` in time
        order."""
        done = list(self._done)
        ep = self._current
        if ep is not None and ep.long_enough:
            done.append(ep.to_dict(open_at_end=True))
        keep = sorted(done, key=lambda d: -d["duration_s"])[:MAX_STANDOFFS]
        return sorted(keep, key=lambda d: d["t_s"])


def stand_off_text(d: dict) -> str:
    """One stand-off in a few words: "190 s at t 400 (obstacle_true 185) behind vehicle 17 at 6.2 m, 0.0 m/s"."""
    top = max(d["causes"], key=d["causes"].get) if d["causes"] else "?"
    b = d.get("blocker_last")
    who = "" if b is None else (f" behind {b['kind']} {b['id']} at {b['along_m']:.1f} m, {b['speed_mps']:.1f} m/s"
                                + (f", heading {b['heading_deg']:+.0f} deg" if b.get("heading_deg") is not None else "")
                                + (" (the same from the start)" if d.get("same_blocker") else ""))
    return f"{d['duration_s']:.0f} s at t {d['t_s']:.0f} ({top} {d['causes'].get(top, 0.0):.0f}){who}"
