"""The visibility measurement's drive: the expert on each route, the rig's cameras every step.

    routes = measure_suite([VisibilityJob(spec, "adverse") for spec in specs], workers=2)
    summarise(np.concatenate([r.observations for r in routes]))      # idvs.eval.visibility

Each route runs in a 'spawn' process when workers > 1 (a ProcessPoolExecutor: every route is needed, so a
dying worker fails the measurement, unlike ``idvs.eval.pool``'s evaluator / collection runs); a worker returns
its observations (``OBS_DTYPE`` rows) and its worst frame per condition, small enough to pickle. The
rules and equations are in ``idvs.eval.visibility``.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field, replace

import numpy as np

from idvs.configio import ConfigError
from idvs.eval.actors import actor_scene, id_buffer
from idvs.eval.infractions import RouteMonitor, load_criteria
from idvs.eval.route_runner import start_agent
from idvs.eval.visibility import (
    CONDITIONS,
    OBS_DTYPE,
    CameraContext,
    ObjectStats,
    TunnelExitClock,
    VisibilityConfig,
    camera_in_tunnel,
    condition_mask,
    condition_names,
    measure_objects,
    oncoming_headlights,
)
from idvs.sensors.camera import Intrinsics, RenderConfig, camera_pose
from idvs.sensors.event_frames import polarity_histogram
from idvs.sensors.provenance import sensor_hash
from idvs.sensors.rig import DVS, RGB, SensorSuite, load_rig
from idvs.sensors.spec import SensorSpec
from idvs.sim.config import load_world_config
from idvs.sim.routes import RouteSpec
from idvs.sim.world import World


@dataclass(frozen=True)
class CameraPair:
    """An RGB camera and the DVS computed on its render (same pose, size and fov)."""

    rgb: SensorSpec
    dvs: SensorSpec


def camera_pairs(specs: Sequence[SensorSpec]) -> list[CameraPair]:
    def key(s: SensorSpec) -> tuple:
        return (s.x, s.y, s.z, s.roll, s.pitch, s.yaw, s.width, s.height, s.fov)

    dvs = {key(s): s for s in specs if s.type == DVS}
    pairs = [CameraPair(s, dvs[key(s)]) for s in specs if s.type == RGB and key(s) in dvs]
    if not pairs:
        raise ConfigError("the rig has no RGB camera with a DVS of the same pose, size and fov")
    return pairs


@dataclass(frozen=True)
class Moment:
    """One camera frame kept for the figure: the worst of its condition so far."""

    key: tuple[int, float, int, int]  # (DVS sees none, RGB visible fraction, -DVS visible, -objects): min = worst
    route_id: str
    seed: int
    step: int
    camera: str
    image: np.ndarray  # (H, W, 3) uint8 RGB
    events: np.ndarray  # (2, H, W) int32 OFF / ON event counts of the step
    rect: np.ndarray  # (n, 4) r0, r1, c0, c1 of its objects
    rgb_visible: np.ndarray  # (n,) bool
    dvs_visible: np.ndarray  # (n,) bool


@dataclass(frozen=True)
class VisibilityJob:
    """One route to measure (picklable)."""

    spec: RouteSpec
    suite: str
    rig: str = "tiny"
    every: int = 5  # measure every k-th step (the sensors run every step)
    max_steps: int | None = None
    world_config: str | None = None
    config: VisibilityConfig = field(default_factory=VisibilityConfig)
    sensors: str | None = None  # camera + DVS preset for the rig (e.g. "ideal"); None = the rig's own

    def __post_init__(self) -> None:
        if self.every < 1:
            raise ConfigError(f"every must be >= 1, got {self.every}")


@dataclass(frozen=True)
class RouteVisibility:
    route_id: str
    seed: int
    status: str  # why the drive ended
    cameras: tuple[str, ...]  # RGB sensor ids; OBS_DTYPE camera indexes this
    observations: np.ndarray  # (N,) OBS_DTYPE
    moments: dict[str, Moment]  # condition -> its worst frame on this route
    steps: int
    measured_steps: int
    wall_s: float  # [s] the whole route: world, expert, sensors, measurement
    measure_s: float  # [s] the measurement alone
    sensor_hash: str  # idvs.sensors.provenance.sensor_hash of the rig (resolved camera / DVS / lighting)


class _Meter:
    """Measures each camera of one route's world; holds the tunnel clocks, observations and worst frames."""

    def __init__(self, world: World, pairs: list[CameraPair], render: RenderConfig, job: VisibilityJob,
                 resample: Callable[[str], np.ndarray]) -> None:
        self.world, self.pairs, self.render, self.job, self.cfg = world, pairs, render, job, job.config
        self.resample = resample  # sensor id -> an independent noise draw of its last frame
        self.intr = [Intrinsics(p.rgb.width, p.rgb.height, p.rgb.fov) for p in pairs]
        self.rays = [i.rays() for i in self.intr]
        self.clocks = [TunnelExitClock() for _ in pairs]
        self.rows: list[np.ndarray] = []
        self.moments: dict[str, Moment] = {}
        self.measured, self.seconds = 0, 0.0

    def update(self, data: dict, measure: bool) -> None:
        w = self.world
        lt = w.lighting()
        since = [c.update(w.t, camera_in_tunnel(lt, p.rgb.x)) for c, p in zip(self.clocks, self.pairs, strict=True)]
        if not measure:
            return
        t0 = time.perf_counter()
        cfg = self.cfg
        gt = w.ground_truth()
        sc = actor_scene(w.town, gt, self.render, cfg.max_range_m + cfg.occluder_margin_m)
        for ci, (p, intr) in enumerate(zip(self.pairs, self.intr, strict=True)):
            o, R = camera_pose((gt.ego.x, gt.ego.y, gt.ego.yaw), p.rgb)
            inside = camera_in_tunnel(lt, p.rgb.x)
            ctx = CameraContext(lt, R[:, 0], inside, since[ci], oncoming_headlights(gt.vehicles, o, R, intr, cfg))
            mask = condition_mask(ctx, cfg)
            dist = np.hypot(sc.xy[:, 0] - o[0], sc.xy[:, 1] - o[1])
            lut = np.r_[np.where(dist < cfg.max_range_m, np.arange(len(dist)), -1), -1]
            ids = lut[id_buffer(sc, o, R, intr, self.rays[ci], 2 * cfg.max_range_m + 100.0)]
            image, events = data[p.rgb.id][1], polarity_histogram(data[p.dvs.id][1], intr.height, intr.width)
            st = measure_objects(image, events.sum(0), ids, cfg, self.resample(p.rgb.id))
            if len(st.actor) == 0:
                continue
            rows = np.zeros(len(st.actor), OBS_DTYPE)
            rows["step"], rows["camera"], rows["conditions"], rows["ego_speed"] = w.steps, ci, mask, w.ego.speed
            rows["kind"], rows["uid"], rows["dist_m"] = sc.kind[st.actor], sc.uid[st.actor], dist[st.actor]
            for name in ("pixels", "cnr", "saturated", "events", "ring_events", "rgb_visible", "dvs_visible",
                         "dvs_visible_guard"):
                rows[name] = getattr(st, name)
            self.rows.append(rows)
            self._keep_worst(mask, st, p.rgb.id, image, events)
        self.measured += 1
        self.seconds += time.perf_counter() - t0

    def _keep_worst(self, mask: int, st: ObjectStats, camera: str, image: np.ndarray, events: np.ndarray) -> None:
        n, n_dvs = len(st.actor), int(st.dvs_visible.sum())
        key = (int(n_dvs == 0), float(st.rgb_visible.mean()), -n_dvs, -n)
        for name in condition_names(mask):
            old = self.moments.get(name)
            if old is None or key < old.key:
                self.moments[name] = Moment(key, self.job.spec.route_id, self.job.spec.seed, self.world.steps,
                                            camera, image.copy(), events, st.rect, st.rgb_visible, st.dvs_visible)


def measure_route(job: VisibilityJob) -> RouteVisibility:
    """Drive the route with the expert, reading the rig's cameras every step; measure every job.every."""
    wall0 = time.perf_counter()
    world = World(job.spec, load_world_config(job.world_config), where=f"suite {job.suite}")
    rig = load_rig(job.rig)
    if job.sensors is not None:
        rig = replace(rig, camera=job.sensors, dvs=job.sensors)
    pairs = camera_pairs(rig.sensors)
    sensors = SensorSuite.from_rig(rig, world)
    agent = start_agent(world, "expert")
    own = SensorSuite(agent.sensors(), world)  # the expert's own (non-camera) sensors
    monitor = RouteMonitor(world, load_criteria())
    meter = _Meter(world, pairs, sensors.camera_cfg.render, job, sensors.resample)
    status = ""
    try:
        while not monitor.done:
            if job.max_steps is not None and world.steps >= job.max_steps:
                status = "step limit"
                break
            data = sensors.read()
            meter.update(data, measure=world.steps > 0 and world.steps % job.every == 0)  # step 0: no events yet
            world.step(agent.run_step(own.read(), world.t))
            monitor.update()
    finally:
        agent.destroy()
    obs = np.concatenate(meter.rows) if meter.rows else np.zeros(0, OBS_DTYPE)
    return RouteVisibility(job.spec.route_id, job.spec.seed, status or monitor.end_reason or "Completed",
                           tuple(p.rgb.id for p in pairs), obs, meter.moments, world.steps, meter.measured,
                           round(time.perf_counter() - wall0, 3), round(meter.seconds, 3),
                           sensor_hash(rig))


def measure_suite(jobs: Sequence[VisibilityJob], workers: int = 1,
                  progress: Callable[[RouteVisibility], None] | None = None) -> list[RouteVisibility]:
    """measure_route for every job (in `workers` processes when > 1), in job order."""
    if workers <= 1 or len(jobs) <= 1:
        out = []
        for j in jobs:
            out.append(measure_route(j))
            if progress is not None:
                progress(out[-1])
        return out
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):  # inherited by the workers
        os.environ.setdefault(var, "1")
    done: dict[int, RouteVisibility] = {}
    with ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn")) as ex:
        futs = {ex.submit(measure_route, j): i for i, j in enumerate(jobs)}
        for f in as_completed(futs):
            done[futs[f]] = f.result()
            if progress is not None:
                progress(done[futs[f]])
    return [done[i] for i in range(len(jobs))]


def worst_moments(routes: Sequence[RouteVisibility]) -> dict[str, Moment]:
    """Per condition, the worst frame over all routes (Moment.key; the first route wins ties)."""
    best: dict[str, Moment] = {}
    for r in routes:
        for name, m in r.moments.items():
            if name not in best or m.key < best[name].key:
                best[name] = m
    return {c: best[c] for c in CONDITIONS if c in best}
