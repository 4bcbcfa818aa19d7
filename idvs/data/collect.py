"""Data collection: the privileged expert drives training routes, its sensors and clean labels are saved.

    idvs collect --recipe train --out DIR --workers 2 [--frames K] [--rig tiny]

One *episode* = one training route under one lighting preset and one traffic seed: route k's episode e
gets ``lighting_cycle[(k E + e) % len]`` (``dataclasses.replace(spec, lighting=...)``) and the traffic seed
``spec.seed * traffic_seed_stride + e`` (``replace(spec, seed=...)``; the seed only drives traffic and
pedestrians once the route's keypoints and scenarios are fixed). Only recipe suites (a suite file with
``exclude_suites``, whose routes never coincide lane by lane with an evaluation route) are accepted.

Noise injection (InterFuser / LBC-style recoveries): every U(interval_s) s, for duration_s, the executed
steer is ``clip(expert_steer + a sin(pi tau / duration_s), -1, 1)`` with ``|a| ~ U(steer_min, steer_max)``
and a random sign; the saved labels are always the expert's clean ones, computed from the disturbed
state, so the data shows how to recover. ``control_expert`` / ``control_executed`` / ``noise_active`` are
saved per frame.

A frame is saved every ``save_every`` steps (default 2 = 10 Hz): the rig's views (``make_views``), the
LiDAR BEV (``bev_from_config``, stored as uint8 counts), each DVS camera's raw events since the previous
saved frame (the per-step reads concatenated) and their (OFF, ON) polarity histogram, measurements and
labels (``idvs.data.shards.shard_schema``). Episodes run in worker processes; the parent keeps the
manifest (``idvs.data.shards``) and a progress bar. ``--frames K`` caps the dataset's total frames: the
episode the cap cuts is kept (status "truncated") and a rerun skips every episode already listed.
This module drives the expert, so it imports ``idvs.control`` lazily (it sits at the end of the data path
like the evaluator).
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import os
import queue
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from tqdm import tqdm

from idvs.configio import CONFIG_DIR, ConfigError, load, require, to_dict
from idvs.data import shards as sh
from idvs.sensors.event_frames import polarity_histogram
from idvs.sensors.faults import FaultSpec, check_faults
from idvs.sensors.lidar import bev_from_config
from idvs.sensors.provenance import git_commit, resolved_sensor_configs, sensor_hash
from idvs.sensors.rig import DVS, RGB, RigConfig, load_rig
from idvs.sensors.views import make_views
from idvs.sim.config import DT
from idvs.sim.routes import LIGHTING_PRESETS, LightingSegment, RouteSpec
from idvs.sim.types import Control

log = logging.getLogger(__name__)
EVAL_SUITES = ("town_long", "town_short", "adverse")
UNLIMITED = -1


@dataclass(frozen=True)
class NoiseConfig:
    enabled: bool = True
    interval_s: tuple[float, float] = (6.0, 14.0)  # [s] gap between two disturbances, uniform
    duration_s: float = 1.0  # [s] one disturbance
    steer_min: float = 0.15  # |a|, peak steer offset (Control.steer units, [-1, 1])
    steer_max: float = 0.35
    min_speed: float = 2.0  # [m/s] a disturbance only starts above this speed


@dataclass(frozen=True)
class CollectConfig:
    recipe: str = "train"  # route suite (a collection recipe, never an evaluation suite)
    rig: str = "tiny"
    save_every: int = 2  # [steps] 20 Hz / 2 = 10 Hz
    frames_per_part: int = 500  # a route episode longer than this is split into several shard files
    max_frames_per_route: int = 3000  # stop an episode after this many saved frames (status "frame cap")
    episodes_per_route: int = 1
    lighting_cycle: tuple[str, ...] = ("noon", "dusk", "night", "glare")
    traffic_seed_stride: int = 1000
    compress: bool = False  # deflate shard members (smaller; the Dataset then cannot memory-map them)
    noise: NoiseConfig = field(default_factory=NoiseConfig)

    def __post_init__(self) -> None:
        require(self.save_every >= 1 and self.frames_per_part >= 1 and self.max_frames_per_route >= 1,
                "collect: need save_every, frames_per_part and max_frames_per_route >= 1")
        bad = [p for p in self.lighting_cycle if p not in LIGHTING_PRESETS]
        if bad or not self.lighting_cycle:
            raise ValueError(f"lighting_cycle: {bad or 'empty'}; presets are {LIGHTING_PRESETS}")


def load_collect_config(path: str | Path | None = None) -> CollectConfig:
    return load(CollectConfig, path or CONFIG_DIR / "data" / "collect.yaml", section="collect")


@dataclass(frozen=True)
class Episode:
    """One route under one lighting preset and traffic seed (picklable: sent to a worker)."""

    episode_id: str
    spec: RouteSpec
    preset: str
    traffic_seed: int
    route_seed: int


@dataclass(frozen=True)
class EpisodeResult:
    episode_id: str
    status: str  # monitor end reason | "frame cap" | "truncated" (the --frames budget ran out)
    shards: list[sh.ShardInfo]
    frames: int
    steps: int
    noise_frames: int
    wall_s: float


class SteeringNoise:
    """offset(t) = a sin(pi (t - t0) / duration) during a disturbance, 0 between them (see module doc)."""

    def __init__(self, cfg: NoiseConfig, rng: np.random.Generator) -> None:
        self.cfg, self.rng = cfg, rng
        self.next_start = float(rng.uniform(*cfg.interval_s))
        self.start: float | None = None
        self.amp = 0.0

    def offset(self, t: float, speed: float) -> float:
        c = self.cfg
        if not c.enabled:
            return 0.0
        if self.start is None and t >= self.next_start and speed >= c.min_speed:
            self.start = t
            self.amp = float(self.rng.choice([-1.0, 1.0]) * self.rng.uniform(c.steer_min, c.steer_max))
        if self.start is None:
            return 0.0
        tau = t - self.start
        if tau >= c.duration_s:
            self.start = None
            self.next_start = t + float(self.rng.uniform(*c.interval_s))
            return 0.0
        return self.amp * float(np.sin(np.pi * (tau + DT) / (c.duration_s + DT)))  # > 0 from the first step

    def apply(self, control: Control, t: float, speed: float) -> tuple[Control, bool]:
        """The executed control and whether a disturbance is active."""
        off = self.offset(t, speed)
        if off == 0.0:
            return control, False
        return replace(control, steer=float(np.clip(control.steer + off, -1.0, 1.0))), True


def make_episodes(specs: list[RouteSpec], cfg: CollectConfig) -> list[Episode]:
    out = []
    E = cfg.episodes_per_route
    for k, spec in enumerate(specs):
        for e in range(E):
            preset = cfg.lighting_cycle[(k * E + e) % len(cfg.lighting_cycle)]
            ts = spec.seed * cfg.traffic_seed_stride + e
            ep_spec = replace(spec, lighting=(LightingSegment(0.0, preset),), seed=ts)
            out.append(Episode(f"{spec.route_id}__{preset}__t{ts}", ep_spec, preset, ts, spec.seed))
    return out


def load_recipe_routes(recipe: str, seeds: list[int] | None = None, world_config: str | None = None) -> list[RouteSpec]:
    """The routes of a collection recipe; evaluation suites are refused."""
    from idvs.sim.config import load_world_config
    from idvs.sim.routegen import load_suite, load_suite_file
    from idvs.sim.town import build_town
    from idvs.sim.world import lanemap_for

    sf, path = load_suite_file(recipe)
    if sf.suite in EVAL_SUITES or not sf.exclude_suites:
        raise ConfigError(f"{path}: suite '{sf.suite}' is not a collection recipe (it needs exclude_suites, and "
                          f"evaluation suites {EVAL_SUITES} are never collected on)")
    town = build_town(load_world_config(world_config).town)
    return load_suite(town, lanemap_for(town), recipe, seeds)


# ------------------------------------------------------------------------------------------ one frame
class FrameBuffer:
    """Accumulates frames of one episode, writes a shard part every `frames_per_part` frames."""

    def __init__(self, root: Path, episode: Episode, rig: RigConfig, cfg: CollectConfig) -> None:
        self.root, self.ep, self.rig, self.cfg = root, episode, rig, cfg
        self.schema = sh.shard_schema(rig)
        self.rgb = sh.camera_roles(rig, RGB)
        self.dvs = sh.camera_roles(rig, DVS)
        self.rows: dict[str, list] = {k: [] for k in self.schema if self.schema[k].kind == "frame"}
        self.events: dict[str, list[np.ndarray]] = {r: [] for r in self.dvs}
        self.shards: list[sh.ShardInfo] = []

    def __len__(self) -> int:
        return len(self.rows["t"])

    def add(self, data: dict[str, tuple[int, Any]], expert, control: Control, executed: Control, noise: bool,
            t: float, step: int, lighting: str, events: dict[str, list[np.ndarray]]) -> None:
        from idvs.control.planner import world_to_ego

        v, r = self.rig.views, self.rows
        views = make_views(data[self.rgb["front"].id][1], data[self.rgb["left"].id][1],
                           data[self.rgb["right"].id][1], v.front, v.side, v.focus_crop, v.focus)
        for role in ("front", "left", "right", "focus"):
            r[f"rgb_{role}"].append(views[role])
        bev = bev_from_config(data["lidar"][1], self.rig.lidar)  # (2, B, B) in [0, 1] = count / max_per_cell
        r["lidar_bev"].append(np.rint(bev * self.rig.lidar.bev_max_per_cell).astype(np.uint8))
        for role, s in self.dvs.items():
            ev = np.concatenate(events[role]) if events[role] else np.zeros(0, sh.EVENT_DTYPE)
            self.events[role].append(ev)
            r[f"evframe_{role}"].append(np.minimum(polarity_histogram(ev, s.height, s.width), 255).astype(np.uint8))
        gps = np.asarray(data["gps"][1], np.float64)
        compass = float(data["imu"][1][6])
        lab = expert.labels
        r["speed"].append(data["speed"][1])
        r["command"].append(expert.command)
        r["target_point"].append(world_to_ego(expert.target_world[None], gps[0], gps[1], compass)[0])
        r["gps"].append(gps)
        r["compass"].append(compass)
        r["lighting"].append(sh.LIGHTING_NAMES.index(lighting))
        r["t"].append(t)
        r["step"].append(step)
        r["control_expert"].append((control.steer, control.throttle, control.brake))
        r["control_executed"].append((executed.steer, executed.throttle, executed.brake))
        r["noise_active"].append(noise)
        r["waypoints"].append(lab.waypoints)
        r["traffic_light"].append(lab.traffic_light)
        r["stop_sign"].append(lab.stop_sign)
        r["junction"].append(lab.junction)
        r["density"].append(lab.density)
        if len(self) >= self.cfg.frames_per_part:
            self.flush()

    def flush(self) -> None:
        n = len(self)
        if n == 0:
            return
        arrays: dict[str, np.ndarray] = {}
        for k, spec in self.schema.items():
            if spec.kind == "frame":
                arrays[k] = np.asarray(self.rows[k], dtype=spec.dtype).reshape(n, *spec.shape)
        for role, evs in self.events.items():
            arrays[f"events_{role}"] = np.concatenate(evs).astype(sh.EVENT_DTYPE)
            arrays[f"events_{role}_offsets"] = np.concatenate([[0], np.cumsum([len(e) for e in evs])]).astype(np.int64)
        path = self.root / f"{self.ep.episode_id}.p{len(self.shards):03d}{sh.SHARD_SUFFIX}"
        header = {"episode": self.ep.episode_id, "part": len(self.shards), "frames": n, "rig": self.rig.name}
        self.shards.append(sh.write_shard(path, arrays, header, self.cfg.compress))
        for v in self.rows.values():
            v.clear()
        for v in self.events.values():
            v.clear()


# ---------------------------------------------------------------------------------------- one episode
_BUDGET = None  # multiprocessing.Value: frames left (UNLIMITED = no cap), set per worker process
_PROGRESS = None  # multiprocessing.Queue of saved-frame counts


def _init_worker(budget, progress) -> None:
    """Worker process setup: shared frame budget and progress queue; one thread per process (N workers = N cores)."""
    global _BUDGET, _PROGRESS
    import cv2

    cv2.setNumThreads(1)
    _BUDGET, _PROGRESS = budget, progress


def _claim(budget) -> bool:
    with budget.get_lock():
        if budget.value == UNLIMITED:
            return True
        if budget.value <= 0:
            return False
        budget.value -= 1
        return True


def run_episode(ep: Episode, root: Path, cfg: CollectConfig, world_config: str | None = None,
                budget=None, progress: Callable[[int], None] | None = None,
                rig: RigConfig | None = None) -> EpisodeResult:
    """Drive one episode with the expert and write its shards (stale parts of an earlier try are removed).

    `rig`: the resolved rig, faults included (default ``load_rig(cfg.rig)``); its faults are seeded by the
    episode's traffic seed.
    """
    from idvs.control.agent import make_agent
    from idvs.eval.infractions import RouteMonitor, load_criteria
    from idvs.eval.route_runner import global_plan
    from idvs.sensors.rig import SensorSuite
    from idvs.sim.config import load_world_config
    from idvs.sim.world import World

    wall0 = time.perf_counter()
    budget = budget if budget is not None else _BUDGET
    if budget is not None and budget.value == 0:  # the --frames cap is reached: nothing to build
        return EpisodeResult(ep.episode_id, "truncated", [], 0, 0, 0, 0.0)
    for stale in root.glob(f"{ep.episode_id}.p*{sh.SHARD_SUFFIX}"):
        stale.unlink()
    rig = rig or load_rig(cfg.rig)
    world = World(ep.spec, load_world_config(world_config), where=f"episode {ep.episode_id}")
    sensors = SensorSuite.from_rig(rig, world, fault_seed=ep.traffic_seed)
    agent = make_agent("expert")
    agent.setup()
    agent.set_privileged(world)
    agent.set_global_plan(global_plan(world.route))
    monitor = RouteMonitor(world, load_criteria())
    noise = SteeringNoise(cfg.noise, np.random.default_rng(np.random.SeedSequence([ep.traffic_seed, 0x401])))
    buf = FrameBuffer(root, ep, rig, cfg)
    dvs_ids = {role: s.id for role, s in buf.dvs.items()}
    pending: dict[str, list[np.ndarray]] = {r: [] for r in dvs_ids}
    frames = noise_frames = 0
    status = ""
    try:
        while not monitor.done:
            data = sensors.read()
            for role, sid in dvs_ids.items():
                pending[role].append(data[sid][1])
            control = agent.run_step(data, world.t)
            executed, noisy = noise.apply(control, world.t, float(data["speed"][1]))
            if world.steps % cfg.save_every == 0:
                if frames >= cfg.max_frames_per_route:
                    status = "frame cap"
                    break
                if budget is not None and not _claim(budget):
                    status = "truncated"
                    break
                buf.add(data, agent.last, control, executed, noisy, world.t, world.steps,
                        world.lighting().preset, pending)
                pending = {r: [] for r in dvs_ids}
                frames += 1
                noise_frames += noisy
                if progress is not None:
                    progress(1)
                elif _PROGRESS is not None:
                    _PROGRESS.put(1)
            world.step(executed)
            monitor.update()
        buf.flush()
    finally:
        agent.destroy()
    return EpisodeResult(ep.episode_id, status or monitor.end_reason or "Completed", list(buf.shards), frames,
                         world.steps, noise_frames, round(time.perf_counter() - wall0, 3))


def _worker_run(ep: Episode, root: Path, cfg: CollectConfig, world_config: str | None,
                rig: RigConfig) -> EpisodeResult:
    return run_episode(ep, root, cfg, world_config, rig=rig)


# -------------------------------------------------------------------------------------------- driver
def _new_manifest(rig: RigConfig, cfg: CollectConfig) -> dict:
    return {"schema_version": sh.SCHEMA_VERSION, "format": sh.FORMAT, "rig": {"name": rig.name, **to_dict(rig)},
            "config": to_dict(cfg), "save_hz": 1.0 / (DT * cfg.save_every),
            "keys": {k: s.to_dict() for k, s in sh.shard_schema(rig).items()},
            "lighting_names": list(sh.LIGHTING_NAMES), "sensor_hash": sensor_hash(rig),
            "sensor_configs": resolved_sensor_configs(rig), "commit": git_commit(),
            "episodes": {}, "frames": 0, "bytes": 0}


def _check_compatible(m: dict, fresh: dict, root: Path) -> None:
    for key in ("rig", "keys", "save_hz", "sensor_hash"):
        old = {"faults": [], **m["rig"]} if key == "rig" and isinstance(m.get("rig"), dict) else m.get(key)
        if old != fresh[key]:  # a manifest from before faults existed has none
            raise ConfigError(f"{root / sh.MANIFEST}: collected with a different {key} than this run asks for; "
                              f"use another --out")


def collect(root: Path, cfg: CollectConfig, workers: int = 1, frames: int | None = None,
            seeds: list[int] | None = None, max_routes: int | None = None, world_config: str | None = None,
            progress: bool = True, faults: tuple[FaultSpec, ...] = ()) -> dict:
    """Collect (or resume) a dataset in `root`; returns the final manifest.

    `faults` are added to the rig's own; the manifest's ``rig.faults`` lists them all.
    """
    rig = load_rig(cfg.rig)
    rig = replace(rig, faults=[*rig.faults, *faults])
    check_faults(rig.faults, rig.sensors, f"rig '{rig.name}'")
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    sh.remove_temporaries(root)
    specs = load_recipe_routes(cfg.recipe, seeds, world_config)
    if max_routes:
        specs = specs[:max_routes]
    episodes = make_episodes(specs, cfg)
    manifest = _new_manifest(rig, cfg)
    if (root / sh.MANIFEST).is_file():
        old = sh.read_manifest(root)
        _check_compatible(old, manifest, root)
        manifest["episodes"] = old["episodes"]
    (root / "collect_config.yaml").write_text(yaml.safe_dump({"collect": to_dict(cfg), "rig": cfg.rig,
                                                              "faults": to_dict(rig.faults)}))
    done = set(manifest["episodes"])
    todo = [e for e in episodes if e.episode_id not in done]
    have = sum(e["frames"] for e in manifest["episodes"].values())
    left = UNLIMITED if frames is None else max(0, frames - have)
    total = (frames - have if frames is not None else None) if left != 0 else 0
    print(f"collect: {len(episodes)} episodes, {len(done)} already done ({have} frames), {len(todo)} to run"
          + (f", {left} frames to go" if frames is not None else ""))
    if not todo or left == 0:
        sh.write_manifest(root, manifest)
        return manifest
    ctx = mp.get_context("spawn")
    budget = ctx.Value("q", left)
    bar = tqdm(total=total, unit="frame", disable=not progress, desc="collect")
    errors: list[str] = []

    def record(ep: Episode, res: EpisodeResult) -> None:
        if res.frames == 0:
            return
        manifest["episodes"][ep.episode_id] = {
            "status": res.status, "frames": res.frames, "steps": res.steps, "noise_frames": res.noise_frames,
            "wall_s": res.wall_s, "lighting": ep.preset, "traffic_seed": ep.traffic_seed,
            "route_seed": ep.route_seed, "route": ep.spec.to_dict(), "shards": [s.to_dict() for s in res.shards]}
        manifest["frames"] = sum(e["frames"] for e in manifest["episodes"].values())
        manifest["bytes"] = sum(s["bytes"] for e in manifest["episodes"].values() for s in e["shards"])
        sh.write_manifest(root, manifest)

    t0 = time.perf_counter()
    n0 = have
    if workers <= 1:
        for ep in todo:
            record(ep, run_episode(ep, root, cfg, world_config, budget, progress=bar.update, rig=rig))
            if budget.value == 0:
                break
    else:
        q = ctx.Queue()
        for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):  # inherited by the workers
            os.environ.setdefault(var, "1")
        with ProcessPoolExecutor(workers, mp_context=ctx, initializer=_init_worker, initargs=(budget, q)) as ex:
            futs = {ex.submit(_worker_run, ep, root, cfg, world_config, rig): ep for ep in todo}
            pending = set(futs)
            while pending:
                finished, pending = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
                pending = {f for f in pending if not f.cancelled()}
                _drain(q, bar)
                if budget.value == 0:
                    for f in pending:
                        f.cancel()
                for f in finished:
                    if f.cancelled():
                        continue
                    try:
                        record(futs[f], f.result())
                    except Exception as e:  # one broken episode must not lose the others
                        errors.append(f"{futs[f].episode_id}: {type(e).__name__}: {e}")
                        log.error("episode %s crashed: %s", futs[f].episode_id, e)
            _drain(q, bar)
    bar.close()
    wall = time.perf_counter() - t0
    sh.write_manifest(root, manifest)
    new = manifest["frames"] - n0
    print(f"collect: {new} new frames in {wall:.1f} s ({new / max(wall, 1e-9):.1f} frames/s), dataset "
          f"{manifest['frames']} frames, {manifest['bytes'] / 1e6:.1f} MB -> {root / sh.MANIFEST}")
    if errors:
        raise RuntimeError("episodes crashed: " + "; ".join(errors))
    return manifest


def _drain(q, bar: tqdm) -> None:
    try:
        while True:
            bar.update(q.get_nowait())
    except queue.Empty:
        pass
