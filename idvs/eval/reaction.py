"""Scenario C in the closed loop: when the pedestrian behind the truck became visible, was detected, and the
car braked (issue 14: "pedestrian first visible -> brake onset, in sim time", for every agent).

For each scenario-C pedestrian of the route (``ScenarioManager`` records her uid), every control step, on the
world state the agent's sensors read at that step (before ``world.step``):

- ``t_visible``: the first step at which she covers >= ``min_pixels`` unoccluded pixels of one of the
  reference rig's RGB cameras within ``max_range_m`` of it (``configs/eval/visibility.yaml``), by the id
  buffer the cameras cast (``idvs.eval.actors``). This is geometric line of sight -- whether a camera with
  a perfect exposure could see her -- the same moment for every agent and every lighting; the reference rig
  is the learned agents' (``configs/eval/reaction.yaml``), so the expert, who reads no camera, is timed
  against the same moment.
- ``t_detected``: the first step at which the agent's own tracks (``ControllerDebug.tracks``, what the
  controller acted on) hold an object whose centre lies within ``detect_radius_m`` of her true position and
  nearer to her than to any other actor's box (``claims_her``: a track on the truck's end is the truck's).
  It may precede ``t_visible`` (the expert's perception is the ground truth; LiDAR may see her first).
- ``t_brake``: the first step at or after ``t_visible`` whose control has ``brake > 0``; if the car was
  already braking at ``t_visible`` the record says so (``braking_at_visible``) and the reaction is 0.
- ``min_dist_m``: the least ego-centre to pedestrian distance after she stepped out (``t_trigger``).

The watch ends when she has crossed (walks on as a normal pedestrian), left the world, or the car's route
progress passed her by ``pass_margin_m``; a time never reached stays None. The id buffer is cast only while
she is within ``max_range_m + cast_margin_m`` of the ego and not yet seen (a few seconds per route).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from idvs.configio import CONFIG_DIR, ConfigError, load
from idvs.control.planner import world_to_ego
from idvs.eval.actors import actor_scene, id_buffer
from idvs.eval.stops import PEDESTRIAN_SIZE_M
from idvs.eval.visibility import KIND_PEDESTRIAN, VisibilityConfig, load_visibility_config
from idvs.sensors.camera import Intrinsics, RenderConfig, camera_pose, load_camera_config
from idvs.sensors.rig import RGB, RigConfig, load_rig
from idvs.sensors.spec import SensorSpec
from idvs.sim.pedestrians import HIDDEN, JAYWALK
from idvs.sim.types import Control, PedestrianCol, VehicleCol


@dataclass(frozen=True)
class ReactionConfig:
    """The watch's rules (sources in configs/eval/reaction.yaml)."""

    rig: str = "tiny"
    detect_radius_m: float = 2.0
    pass_margin_m: float = 10.0
    cast_margin_m: float = 3.0

    def __post_init__(self) -> None:
        if not self.detect_radius_m > 0 or self.pass_margin_m < 0 or self.cast_margin_m < 0:
            raise ConfigError(f"detect_radius_m must be > 0, pass_margin_m and cast_margin_m >= 0: {self}")


def load_reaction_config(path: str | Path | None = None) -> ReactionConfig:
    return load(ReactionConfig, path or CONFIG_DIR / "eval" / "reaction.yaml")


@dataclass
class HazardTiming:
    """One scenario-C pedestrian's times [s of sim time] on one route (None: never happened)."""

    kind: str
    ped_uid: int
    t_trigger_s: float | None = None  # she stepped out from behind the truck
    t_visible_s: float | None = None
    t_detected_s: float | None = None
    t_brake_s: float | None = None
    camera: str | None = None  # the camera that saw her first
    dist_at_visible_m: float | None = None  # ego centre to her
    speed_at_visible_mps: float | None = None
    braking_at_visible: bool | None = None
    min_dist_m: float | None = None  # after t_trigger
    done: bool = field(default=False, repr=False)

    @property
    def reaction_s(self) -> float | None:
        """Visible -> brake onset."""
        return None if self.t_visible_s is None or self.t_brake_s is None else self.t_brake_s - self.t_visible_s

    @property
    def detection_s(self) -> float | None:
        """Visible -> first detection (negative: detected before any camera could see her)."""
        return None if self.t_visible_s is None or self.t_detected_s is None else self.t_detected_s - self.t_visible_s

    def to_json(self) -> dict:
        d = asdict(self)
        d.pop("done")
        d["reaction_s"], d["detection_s"] = self.reaction_s, self.detection_s
        return {k: (round(v, 3) if isinstance(v, float) else v) for k, v in d.items()}


def reference_cameras(agent, cfg: ReactionConfig) -> list[SensorSpec]:
    """The RGB cameras that define "visible": the agent's rig if it has one, else ``cfg.rig``'s."""
    rig = getattr(agent, "rig", None)
    rig = rig if isinstance(rig, RigConfig) else load_rig(cfg.rig)
    cams = [s for s in rig.sensors if s.type == RGB]
    if not cams:
        raise ConfigError(f"rig {rig.name!r} has no RGB camera to define scenario C's visible moment")
    return cams


class LineOfSight:
    """Does one of `cameras` see an actor: >= ``min_pixels`` unoccluded pixels within ``max_range_m``
    (``configs/eval/visibility.yaml``), by the id buffer the cameras cast (``idvs.eval.actors``)."""

    def __init__(self, cameras: list[SensorSpec], visibility: VisibilityConfig | None = None,
                 render: RenderConfig | None = None) -> None:
        self.vis = visibility or load_visibility_config()
        self.render = render or load_camera_config().render
        self.cameras = list(cameras)
        self.intr = [Intrinsics(c.width, c.height, c.fov) for c in self.cameras]
        self.rays = [i.rays() for i in self.intr]

    def seen_by(self, world, uid: int) -> str | None:
        """The first camera in which pedestrian `uid` has >= min_pixels pixels within range, or None."""
        vis = self.vis
        gt = world.ground_truth()
        sc = actor_scene(world.town, gt, self.render, vis.max_range_m + vis.occluder_margin_m)
        who = np.flatnonzero((sc.kind == KIND_PEDESTRIAN) & (sc.uid == uid))
        if len(who) == 0:
            return None
        k = int(who[0])
        for cam, intr, rays in zip(self.cameras, self.intr, self.rays, strict=True):
            o, R = camera_pose((gt.ego.x, gt.ego.y, gt.ego.yaw), cam)
            if np.hypot(*(sc.xy[k] - o[:2])) >= vis.max_range_m:
                continue
            if int((id_buffer(sc, o, R, intr, rays, 2 * vis.max_range_m + 100.0) == k).sum()) >= vis.min_pixels:
                return cam.id
        return None


def scenario_c_pedestrians(world) -> list[tuple[int, float]]:
    """(uid, route distance) of every scenario-C pedestrian of the world's route."""
    return [(int(it.data["ped_uid"]), float(it.data["s_ped"])) for it in world.scenarios.items
            if it.spec.kind == "C" and "ped_uid" in it.data]


def box_distance(pts: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """(N, M) distance [m] from each point (N, 2) to each oriented box (M, 5: x, y, yaw, length, width); 0 inside."""
    d = pts[:, None, :] - boxes[None, :, :2]
    c, s = np.cos(boxes[:, 2]), np.sin(boxes[:, 2])
    along, across = d[..., 0] * c + d[..., 1] * s, -d[..., 0] * s + d[..., 1] * c
    return np.hypot(np.maximum(np.abs(along) - boxes[:, 3] / 2, 0.0), np.maximum(np.abs(across) - boxes[:, 4] / 2, 0.0))


def claims_her(objs: np.ndarray, her: np.ndarray, others: np.ndarray, radius: float) -> bool:
    """Any of the decoded objects (N, >= 2: x, y, ...) within `radius` of `her` and nearer to her than to every
    box of `others` (M, 5)."""
    if not len(objs):
        return False
    mine = np.hypot(objs[:, 0] - her[0], objs[:, 1] - her[1])
    theirs = box_distance(objs[:, :2], others).min(axis=1) if len(others) else np.full(len(objs), np.inf)
    return bool(np.any((mine <= radius) & (mine < theirs)))


NEAR_M = 40.0  # [m] actors farther than this from the ego cannot claim a detection in the 20 m density map


def other_boxes(world, uid: int, frame: tuple[float, float, float] | None = None) -> np.ndarray:
    """(M, 5) x, y, yaw, length, width of every vehicle (parked and scenario ones included) and every other
    pedestrian within NEAR_M of the ego: world frame, or the frame of the pose (x, y, yaw) `frame`."""
    gt = world.ground_truth(radius=NEAR_M)
    v, p = gt.vehicles, gt.pedestrians
    p = p[p[:, PedestrianCol.ID] != uid]
    xy = np.concatenate([v[:, [VehicleCol.X, VehicleCol.Y]], p[:, [PedestrianCol.X, PedestrianCol.Y]]]).reshape(-1, 2)
    yaw = np.concatenate([v[:, VehicleCol.YAW], p[:, PedestrianCol.YAW]])
    if frame is not None:
        xy, yaw = world_to_ego(xy, *frame), yaw - frame[2]
    size = np.concatenate([v[:, [VehicleCol.LENGTH, VehicleCol.WIDTH]], np.full((len(p), 2), PEDESTRIAN_SIZE_M)])
    return np.column_stack([xy, yaw, size]).reshape(-1, 5)


class HazardWatch:
    """Times every scenario-C pedestrian of one route (module docstring)."""

    def __init__(self, world, cameras: list[SensorSpec], cfg: ReactionConfig | None = None,
                 visibility: VisibilityConfig | None = None, render: RenderConfig | None = None) -> None:
        self.world = world
        self.cfg = cfg or load_reaction_config()
        self.sight = LineOfSight(cameras, visibility, render)
        self.vis = self.sight.vis
        self.items = [(HazardTiming("C", uid), s) for uid, s in scenario_c_pedestrians(world)]

    def update(self, agent, control: Control) -> None:
        """Book the step just computed by `agent` (call after ``run_step``, before ``world.step``)."""
        if not self.items or all(h.done for h, _ in self.items):
            return
        w = self.world
        t, ego = float(w.t), w.ego.position
        peds = {p.uid: p for p in w.peds.peds}
        tracks = None
        for h, s_ped in self.items:
            if h.done:
                continue
            p = peds.get(h.ped_uid)
            if p is None or (h.t_trigger_s is not None and p.mode not in (HIDDEN, JAYWALK)) \
                    or w.progress_m > s_ped + self.cfg.pass_margin_m:
                h.done = True
                continue
            xy = np.array([p.x, p.y])
            d = float(np.hypot(*(xy - ego)))
            if h.t_trigger_s is None and p.mode != HIDDEN:
                h.t_trigger_s = t
            if h.t_trigger_s is not None:
                h.min_dist_m = d if h.min_dist_m is None else min(h.min_dist_m, d)
            if h.t_visible_s is None and d < self.vis.max_range_m + self.cfg.cast_margin_m:
                cam = self.sight.seen_by(w, h.ped_uid)
                if cam is not None:
                    h.t_visible_s, h.camera, h.dist_at_visible_m = t, cam, d
                    h.speed_at_visible_mps = float(w.ego.speed)
                    h.braking_at_visible = control.brake > 0
            if h.t_detected_s is None and d < self.vis.max_range_m + self.cfg.cast_margin_m:
                if tracks is None:
                    f = getattr(agent, "controller_debug", None)
                    dbg = f() if callable(f) else None
                    tracks = dbg.tracks.xy if dbg is not None else np.zeros((0, 2))
                r = self.cfg.detect_radius_m
                near = len(tracks) and float(np.hypot(*(tracks - xy).T).min()) <= r  # else no need for the boxes
                if near and claims_her(tracks, xy, other_boxes(w, h.ped_uid), r):
                    h.t_detected_s = t
            if h.t_visible_s is not None and h.t_brake_s is None and control.brake > 0:
                h.t_brake_s = t

    def summary(self) -> list[dict]:
        return [h.to_json() for h, _ in self.items]

