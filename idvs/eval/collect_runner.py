"""Data collection: the privileged expert drives training routes, its sensors and clean labels are saved.

    idvs collect --recipe train --out DIR --workers 2 [--frames K] [--rig tiny]

This is the driving half of collection, beside the evaluator's route runner (it runs the expert and
the RouteMonitor); what is saved, the episode list (route k's episode e gets ``lighting_cycle[(k E + e)
% len]``) and the manifest entries are ``idvs.data.collect``, the shard format ``idvs.data.shards``.

Noise injection (InterFuser / LBC-style recoveries): every U(interval_s) s, for duration_s, the executed
steer is ``clip(expert_steer + a sin(pi tau / duration_s), -1, 1)`` with ``|a| ~ U(steer_min, steer_max)``
and a random sign; the saved labels are always the expert's clean ones (``ExpertAgent.step_labels``),
computed from the disturbed state, so the data shows how to recover. ``control_expert`` /
``control_executed`` / ``noise_active`` are saved per frame.

DAgger (Ross et al. 2011; ``collect.driver``, ``idvs collect --agent interfuser_dvs``): a learned agent
drives instead, in segments of ``segment_s`` of which the expert drives a share ``expert_share`` (beta), so
the data hold the states the learner reaches -- its drift, its stops behind phantom boxes -- each labelled
by the expert from that state. Both agents run every step (each keeps its own temporal state); the
learner reads the same sensor readings, so its rig must be the collection's (``check_driver_rig``). Its
episodes are tagged ``__dagger-<agent>`` and count ``agent_frames``; ``idvs data union`` joins them
with the expert data for training.

Episodes run in worker processes (``idvs.eval.pool.run_isolated``, the evaluator's pool: one 'spawn'
process per episode, its output in ``DIR/logs/<episode>.log``); the parent keeps the manifest and a
progress bar. An episode that raises, or whose worker dies, fails alone: it is listed in the manifest's
``failed`` (status "Crashed - <ExcType>: <message>", its log), its partial shard parts are deleted, the
frames it had taken from the ``--frames`` budget are given back, and the other episodes go on; a rerun
with the same ``--out`` retries it. ``--frames K`` caps the dataset's total frames: the episode the cap
cuts is kept (status "truncated") and a rerun skips every episode already listed in ``episodes``.
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import os
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from tqdm import tqdm

from idvs.configio import ConfigError, to_dict
from idvs.control.agent import AutonomousAgent, make_agent
from idvs.control.expert import ExpertAgent
from idvs.control.planner import world_to_ego
from idvs.data import shards as sh
from idvs.data.collect import (
    CollectConfig,
    DriverConfig,
    Episode,
    EpisodeFailure,
    EpisodeResult,
    FrameBuffer,
    FrameLabels,
    NoiseConfig,
    check_compatible,
    episode_entry,
    failure_entry,
    load_recipe_routes,
    make_episodes,
    new_manifest,
    remove_episode_parts,
    update_totals,
)
from idvs.data.features import EventWindow, frame_features
from idvs.eval.evaluator import crash_status
from idvs.eval.infractions import RouteMonitor, load_criteria
from idvs.eval.pool import WorkerDeath, append_log, run_isolated
from idvs.eval.preflight import check_out_path, load_world_checked, make_out_dir
from idvs.eval.route_runner import check_agent_config, global_plan, start_agent
from idvs.eval.run_manifest import check_identity, collect_run, freeze_agent_config, freeze_world_config, inspect_agent
from idvs.fsio import atomic_write_text
from idvs.sensors.faults import FaultSpec, check_faults
from idvs.sensors.provenance import sensor_hash
from idvs.sensors.rig import RigConfig, SensorSuite, load_rig
from idvs.sim.config import DT, load_world_config
from idvs.sim.types import Control
from idvs.sim.world import World

log = logging.getLogger(__name__)
UNLIMITED = -1  # budget value: no --frames cap
LOGS_DIR = "logs"


class DriverSchedule:
    """Which of the two drives each step of a DAgger episode: segments of ``segment_s``, each the expert's
    with probability ``expert_share`` (drawn from the episode's own seed, so a rerun repeats it)."""

    def __init__(self, cfg: DriverConfig, rng: np.random.Generator) -> None:
        self.cfg, self.rng = cfg, rng
        self.segment_end = -1.0
        self.expert = True

    def expert_drives(self, t: float) -> bool:
        if not self.cfg.dagger:
            return True
        if t >= self.segment_end:
            self.expert = bool(self.rng.random() < self.cfg.expert_share)
            self.segment_end = t + self.cfg.segment_s
        return self.expert


class SteeringNoise:
    """offset(t) = a sin(pi (t - t0) / duration) during a disturbance, 0 between them (see module doc)."""

    def __init__(self, cfg: NoiseConfig, rng: np.random.Generator) -> None:
        self.cfg, self.rng = cfg, rng
        self.next_start = float(rng.uniform(*cfg.interval_s))
        self.start: float | None = None
        self.amp = 0.0

    def offset(self, t: float, speed: float) -> float:
        """Steer offset at sim time `t` [s] and ego `speed` [m/s] (Control.steer units)."""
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


def frame_labels(expert: ExpertAgent, data: dict[str, tuple[int, Any]]) -> FrameLabels:
    """The expert's clean labels of this step, its target mapped into the ego frame by GNSS + compass."""
    step = expert.step_labels()
    gps = np.asarray(data["gps"][1], np.float64)
    compass = float(data["imu"][1][6])
    return FrameLabels(step.labels, step.command, world_to_ego(step.target_world[None], gps[0], gps[1], compass)[0])


# ---------------------------------------------------------------------------------------- one episode
def _claim(budget) -> bool:
    """Take one frame from the shared --frames budget (a multiprocessing.Value); False once it is spent."""
    with budget.get_lock():
        if budget.value == UNLIMITED:
            return True
        if budget.value <= 0:
            return False
        budget.value -= 1
        return True


def _refund(budget, n: int) -> None:
    """Give `n` frames of a failed episode back to the budget."""
    if n <= 0:
        return
    with budget.get_lock():
        if budget.value != UNLIMITED:
            budget.value += n


@dataclass(frozen=True)
class RunConfigs:
    """What a collection resolved once at its start, for its episodes: the config files their agents are set up
    from (``root/frozen/``, ``run_manifest.freeze_agent_config``; None: the defaults) and the run manifest's
    hashes those must resolve to (None: not checked)."""

    expert: str | None = None  # hashes
    driver: str | None = None
    expert_config: str | None = None  # files
    driver_config: str | None = None


def run_episode(ep: Episode, root: Path, cfg: CollectConfig, world_config: str | None = None,
                budget=None, progress: Callable[[int], None] | None = None,
                rig: RigConfig | None = None, config_hashes: RunConfigs | None = None) -> EpisodeResult:
    """Drive one episode with the expert and write its shards (stale parts of an earlier try are removed).

    budget: the shared frame budget (``multiprocessing.Value``, UNLIMITED = no cap) or None. progress(1)
    is called per saved frame. rig: the resolved rig, faults included (default ``load_rig(cfg.rig)``);
    its faults are seeded by the episode's traffic seed. config_hashes: the expert / driver config files the
    collection froze at its start and the run manifest's hashes of them; an agent that resolves another config
    (a frozen file altered by hand) raises ConfigChanged before the episode drives.
    """
    wall0 = time.perf_counter()
    if budget is not None and budget.value == 0:  # the --frames cap is reached: nothing to build
        return EpisodeResult(ep.episode_id, "truncated", [], 0, 0, 0, 0.0)
    remove_episode_parts(root, ep.episode_id)
    rig = rig or load_rig(cfg.rig)
    world = World(ep.spec, load_world_config(world_config), where=f"episode {ep.episode_id}")
    sensors = SensorSuite.from_rig(rig, world, fault_seed=ep.traffic_seed)
    hashes = config_hashes or RunConfigs()
    agent = make_agent("expert")
    agent.setup(hashes.expert_config)
    check_agent_config(agent, hashes.expert_config, hashes.expert, "expert")
    agent.set_privileged(world)
    agent.set_global_plan(global_plan(world.route))
    dc = cfg.driver
    driver_config = hashes.driver_config or dc.agent_config
    driver = start_agent(world, dc.agent, driver_config, dc.checkpoint) if dc.dagger else None
    if driver is not None:
        check_agent_config(driver, driver_config, hashes.driver, "driver")
        check_driver_rig(driver, rig)
    schedule = DriverSchedule(dc, np.random.default_rng(np.random.SeedSequence([ep.traffic_seed, 0xDA6])))
    monitor = RouteMonitor(world, load_criteria())
    noise = SteeringNoise(cfg.noise, np.random.default_rng(np.random.SeedSequence([ep.traffic_seed, 0x401])))
    buf = FrameBuffer(root, ep, rig, cfg)
    window = EventWindow(rig, cfg.event_window_steps)  # the same ring of reads an agent keeps
    frames = noise_frames = agent_frames = 0
    status = ""
    try:
        while not monitor.done:
            data = sensors.read()
            window.push(data)
            control = agent.run_step(data, world.t)
            learned = None if driver is None else driver.run_step(data, world.t)  # every step: its state runs on
            by_agent = learned is not None and not schedule.expert_drives(world.t)
            executed, noisy = noise.apply(learned if by_agent else control, world.t, float(data["speed"][1]))
            if world.steps % cfg.save_every == 0:
                if frames >= cfg.max_frames_per_route:
                    status = "frame cap"
                    break
                if budget is not None and not _claim(budget):
                    status = "truncated"
                    break
                buf.add(data, frame_features(data, rig, window.reads()), frame_labels(agent, data), control,
                        executed, noisy, world.t, world.steps, world.lighting().preset)
                frames += 1
                noise_frames += noisy
                agent_frames += by_agent
                if progress is not None:
                    progress(1)
            world.step(executed)
            monitor.update()
        buf.flush()
    finally:
        agent.destroy()
        if driver is not None:
            driver.destroy()
    return EpisodeResult(ep.episode_id, status or monitor.end_reason or "Completed", list(buf.shards), frames,
                         world.steps, noise_frames, round(time.perf_counter() - wall0, 3), agent_frames)


def check_driver_rig(driver: AutonomousAgent, rig: RigConfig) -> None:
    """A learned driver reads the collection's sensors: its rig (the one its training data came from) must
    have the same sensors, or it would see inputs unlike those it was trained on."""
    have = getattr(driver, "rig", None)
    if not isinstance(have, RigConfig):
        raise ConfigError(f"collect: driver '{type(driver).__name__}' has no sensor rig (only a learned agent "
                          "can drive a DAgger collection)")
    if sensor_hash(replace(have, faults=[])) != sensor_hash(replace(rig, faults=[])):
        raise ConfigError(f"collect: the driver's rig '{have.name}' (sensor hash {sensor_hash(have)}) is not the "
                          f"collection rig '{rig.name}' ({sensor_hash(rig)}); collect with --rig {have.name}")


def log_path(root: Path, episode_id: str) -> Path:
    """``DIR/logs/<episode>.log``: a worker's output, a failed episode's traceback."""
    return Path(root) / LOGS_DIR / f"{episode_id}.log"


def run_episode_guarded(ep: Episode, root: Path, cfg: CollectConfig, world_config: str | None, budget,
                        progress: Callable[[int], None] | None, rig: RigConfig,
                        config_hashes: RunConfigs | None = None) -> EpisodeResult | EpisodeFailure:
    """``run_episode``, an exception (or SystemExit) turned into an EpisodeFailure (traceback -> its log)."""
    t0 = time.perf_counter()
    try:
        return run_episode(ep, root, cfg, world_config, budget, progress, rig, config_hashes)
    except (Exception, SystemExit) as e:
        append_log(log_path(root, ep.episode_id), f"[idvs collect] episode {ep.episode_id} crashed after "
                   f"{time.perf_counter() - t0:.1f} s:\n" + traceback.format_exc())
        return EpisodeFailure(ep.episode_id, crash_status(type(e).__name__, str(e)), time.perf_counter() - t0)


@dataclass(frozen=True)
class _EpisodeJob:
    """One episode for a worker process; `claimed` (a lock-free RawValue only this worker writes) counts
    the frames it took from the budget, so the parent can show progress and refund them if it dies."""

    episode: Episode
    claimed: Any  # multiprocessing.sharedctypes c_longlong


def _episode_worker(root: Path, cfg: CollectConfig, world_config: str | None, rig: RigConfig, budget,
                    config_hashes: RunConfigs, job: _EpisodeJob) -> EpisodeResult | EpisodeFailure:
    """Worker process body (output already redirected to the episode's log); one thread per process."""
    import cv2

    cv2.setNumThreads(1)
    ep = job.episode
    append_log(log_path(root, ep.episode_id), f"[idvs collect] episode {ep.episode_id} in worker pid {os.getpid()}")

    def progress(n: int) -> None:
        job.claimed.value += n

    return run_episode_guarded(ep, root, cfg, world_config, budget, progress, rig, config_hashes)


# -------------------------------------------------------------------------------------------- driver
def collect(root: Path, cfg: CollectConfig, workers: int = 1, frames: int | None = None,
            seeds: list[int] | None = None, max_routes: int | None = None, world_config: str | None = None,
            progress: bool = True, faults: tuple[FaultSpec, ...] = ()) -> dict:
    """Collect (or resume) a dataset in `root`; returns the final manifest.

    `faults` are added to the rig's own; the manifest's ``rig.faults`` lists them all. Failed episodes
    are in the returned manifest's ``failed`` (a rerun retries them); this function does not raise for them.
    """
    rig = load_rig(cfg.rig)
    rig = replace(rig, faults=[*rig.faults, *faults])
    check_faults(rig.faults, rig.sensors, f"rig '{rig.name}'")
    root = check_out_path(root)
    world = load_world_checked(world_config)
    specs = load_recipe_routes(cfg.recipe, seeds, world_config)
    dc = cfg.driver
    driver = inspect_agent(dc.agent, dc.agent_config, dc.checkpoint) if dc.dagger else None
    expert = inspect_agent("expert")
    run = collect_run(expert, world, cfg.recipe, specs, seeds, load_criteria(), driver)
    if max_routes:
        specs = specs[:max_routes]
    episodes = make_episodes(specs, cfg)
    manifest = new_manifest(rig, cfg, run)
    if (root / sh.MANIFEST).is_file():
        old = sh.read_manifest(root)
        if "subset_of" in old:
            raise ConfigError(f"--out {root}: a subset of {old['subset_of'].get('root')} (links to its shards), "
                              "not a collection to resume; use another --out")
        check_compatible(old, manifest, root)
        if isinstance(old.get("run"), dict):
            check_identity(old["run"].get("identity"), run["identity"], root / sh.MANIFEST, "--out (another directory)")
        else:
            print(f"collect: {root / sh.MANIFEST} predates run sections; recording this run's (expert, world, "
                  "criteria, recipe routes, seeds) from now on")
        manifest["episodes"] = old["episodes"]
        manifest["failed"] = {k: v for k, v in old.get("failed", {}).items() if k not in old["episodes"]}
        update_totals(manifest)  # a resume with nothing left to do rewrites the manifest with these totals
    elif root.is_dir() and any(root.iterdir()):
        raise ConfigError(f"--out {root}: not empty and has no {sh.MANIFEST} (not a dataset directory), so nothing "
                          f"says what produced it; use another --out")
    make_out_dir(root)
    sh.remove_temporaries(root)
    sh.write_manifest(root, manifest)  # the run's identity is on disk before any episode runs
    # the configs resolved above, written once: every episode's worker reads these, never the files they came from
    hashes = RunConfigs(run["identity"]["agent_config"], run["identity"].get("driver_config"),
                        freeze_agent_config(expert, root, "expert"),
                        freeze_agent_config(driver, root, "driver") if driver is not None else None)
    world_config = freeze_world_config(world, root)
    atomic_write_text(root / "collect_config.yaml", yaml.safe_dump({"collect": to_dict(cfg), "rig": cfg.rig,
                                                                   "faults": to_dict(rig.faults)}))
    done = set(manifest["episodes"])
    todo = [e for e in episodes if e.episode_id not in done]
    retry = sum(e.episode_id in manifest["failed"] for e in todo)
    have = sum(e["frames"] for e in manifest["episodes"].values())
    left = UNLIMITED if frames is None else max(0, frames - have)
    total = (frames - have if frames is not None else None) if left != 0 else 0
    print(f"collect: {len(episodes)} episodes, {len(done)} already done ({have} frames), {len(todo)} to run"
          + (f" ({retry} failed before)" if retry else "")
          + (f", {left} frames to go" if frames is not None else ""))
    if not todo or left == 0:
        if retry:
            print(f"collect: the --frames cap is reached; {retry} failed episode(s) not retried (a larger "
                  "--frames retries them)")
        sh.write_manifest(root, manifest)
        return manifest
    ctx = mp.get_context("spawn")
    budget = ctx.Value("q", left)
    bar = tqdm(total=total, unit="frame", disable=not progress, desc="collect")

    def record(ep: Episode, res: EpisodeResult | EpisodeFailure, claimed: int) -> None:
        if isinstance(res, EpisodeFailure):
            remove_episode_parts(root, ep.episode_id)
            _refund(budget, claimed)
            lf = log_path(root, ep.episode_id)
            manifest["failed"][ep.episode_id] = failure_entry(ep, res, str(lf.relative_to(root)))
            log.error("episode %s %s (log: %s)", ep.episode_id, res.status, lf)
            sh.write_manifest(root, manifest)
            return
        if res.frames == 0:
            return
        manifest["failed"].pop(ep.episode_id, None)
        manifest["episodes"][ep.episode_id] = episode_entry(ep, res)
        update_totals(manifest)
        sh.write_manifest(root, manifest)

    t0 = time.perf_counter()
    n0 = have
    if workers <= 1:
        for ep in todo:
            claimed = [0]  # frames this episode took from the budget

            def step(n: int, claimed: list[int] = claimed) -> None:
                claimed[0] += n
                bar.update(n)

            res = run_episode_guarded(ep, root, cfg, world_config, budget, step, rig, hashes)
            record(ep, res, claimed[0])
            if budget.value == 0:
                break
    else:
        for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):  # inherited by the workers
            os.environ.setdefault(var, "1")
        jobs = [_EpisodeJob(ep, ctx.RawValue("q", 0)) for ep in todo]
        shown = 0

        def tick() -> None:
            nonlocal shown
            n = sum(j.claimed.value for j in jobs)
            if n > shown:
                bar.update(n - shown)
                shown = n

        def died(job: _EpisodeJob, death: WorkerDeath) -> None:
            ep = job.episode
            append_log(log_path(root, ep.episode_id), f"[idvs collect] worker pid {death.pid} for episode "
                       f"{ep.episode_id} died ({death.description}) after {death.elapsed_s:.1f} s")
            fail = EpisodeFailure(ep.episode_id, crash_status("WorkerDied", f"worker process {death.description}"),
                                  death.elapsed_s)
            record(ep, fail, job.claimed.value)

        run_isolated(jobs, partial(_episode_worker, root, cfg, world_config, rig, budget, hashes), workers,
                     on_result=lambda job, res: record(job.episode, res, job.claimed.value), on_death=died,
                     log_file=lambda job: log_path(root, job.episode.episode_id),
                     name=lambda job: f"idvs-collect-{job.episode.episode_id}",
                     stop=lambda: budget.value == 0, tick=tick)
        tick()
    bar.close()
    wall = time.perf_counter() - t0
    sh.write_manifest(root, manifest)
    new = manifest["frames"] - n0
    print(f"collect: {new} new frames in {wall:.1f} s ({new / max(wall, 1e-9):.1f} frames/s), dataset "
          f"{manifest['frames']} frames, {manifest['bytes'] / 1e6:.1f} MB -> {root / sh.MANIFEST}")
    if manifest["failed"]:
        print(f"collect: {len(manifest['failed'])} episode(s) failed (manifest 'failed', logs in {root / LOGS_DIR}); "
              "rerun with the same --out to retry them: "
              + "; ".join(f"{k}: {v['status']}" for k, v in manifest["failed"].items()))
    return manifest
