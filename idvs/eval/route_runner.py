"""One route, closed loop: world -> sensors -> agent -> control -> world, watched by the RouteMonitor."""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from idvs.configio import read_yaml
from idvs.control.agent import AutonomousAgent, GlobalPlan, make_agent
from idvs.eval.casestudy import CaseWatch
from idvs.eval.crossings import CrossoverLedger
from idvs.eval.delay import ActionDelay, delay_steps
from idvs.eval.evaluator import RouteCrash
from idvs.eval.flight import FlightRecorder
from idvs.eval.infractions import RouteMonitor, load_criteria
from idvs.eval.reaction import HazardWatch, load_reaction_config, reference_cameras
from idvs.eval.records import RouteRecord
from idvs.eval.stops import StopLedger, stand_off_text
from idvs.sensors.faults import FaultSpec
from idvs.sensors.rig import RigConfig, SensorSuite
from idvs.sim.config import load_world_config
from idvs.sim.routes import Route, RouteSpec
from idvs.sim.types import RoadOption
from idvs.sim.world import World

PLAN_SPACING_M = 10.0  # [m] spacing of the sparse global plan handed to the agent


@dataclass(frozen=True)
class RouteJob:
    """Everything a worker process needs to run one route (picklable)."""

    route_id: str
    seed: int
    spec: RouteSpec
    agent: str
    suite: str
    world_config: str | None = None
    agent_config: str | None = None
    max_steps: int | None = None  # cut the run short (tests); the record says "Failed - step limit"
    faults: tuple[FaultSpec, ...] = ()  # sensor faults injected into the agent's readings (seeded by `seed`)
    checkpoint: str | None = None  # a learned agent's weights (set as its checkpoint_path before setup)
    # the run manifest's agent_config hash: a worker whose agent resolves another config refuses to drive, so one
    # run never mixes two configs (the evaluator hands the workers the config it froze at the start,
    # run_manifest.freeze_agent_config; this catches an agent without a frozen form whose YAML was edited)
    agent_config_hash: str | None = None
    # [ms] latency in the loop: each control acts this long after the readings it came from (idvs.eval.delay)
    action_delay_ms: float = 0.0
    # write a figure strip per scenario A / B / C here (idvs.eval.casestudy; None: measures only, no pictures)
    scene_dir: str | None = None


def global_plan(route: Route, spacing: float = PLAN_SPACING_M) -> GlobalPlan:
    """Sparse plan: a point every `spacing` m plus every point where the command changes."""
    keep = [0]
    last_s = 0.0
    for i in range(1, len(route.points)):
        if route.s[i] - last_s >= spacing or route.command[i] != route.command[i - 1] or i == len(route.points) - 1:
            keep.append(i)
            last_s = route.s[i]
    idx = np.array(keep)
    return GlobalPlan(route.points[idx].copy(), route.command[idx].astype(np.int64))


def start_agent(world: World, name: str, agent_config: str | None = None,
                checkpoint: str | None = None) -> AutonomousAgent:
    """The registered agent `name`, set up (with `checkpoint` as its ``checkpoint_path`` when given) and given
    the route's sparse plan (and the world if privileged)."""
    agent = make_agent(name)
    if checkpoint is not None:
        agent.checkpoint_path = checkpoint
    agent.setup(agent_config)
    if agent.privileged:
        agent.set_privileged(world)
    agent.set_global_plan(global_plan(world.route))
    return agent


def sensor_suite(agent: AutonomousAgent, world: World, faults: list[FaultSpec], seed: int) -> SensorSuite:
    """The agent's sensors. An agent with a `rig` (a learned agent: the rig its training data came from) gets
    that rig exactly -- LiDAR, camera and DVS presets, substeps, scene radius -- plus the run's faults; any other
    agent the default sensor models for its `sensors()` list."""
    rig = getattr(agent, "rig", None)
    if isinstance(rig, RigConfig):
        return SensorSuite.from_rig(replace(rig, faults=[*rig.faults, *faults]), world, fault_seed=seed)
    return SensorSuite(agent.sensors(), world, faults=faults, fault_seed=seed)


class ConfigChanged(RuntimeError):
    """A route worker's agent config differs from the run manifest's (the route is not driven)."""


def check_agent_config(agent: AutonomousAgent, agent_config: str | None, expected: str | None,
                       role: str = "agent") -> None:
    """ConfigChanged (the agent destroyed) unless the set-up agent's resolved config hashes to `expected`, the
    run manifest's (None: no check): a config that changed since the run started never mixes into it."""
    if expected is None:
        return
    from idvs.eval.run_manifest import agent_resolved_config, config_hash

    raw = read_yaml(agent_config) if agent_config is not None else None
    have = config_hash(agent_resolved_config(agent, raw))
    if have != expected:
        agent.destroy()
        raise ConfigChanged(f"the {role}'s resolved config (hash {have}) is not the run's ({expected}): a config "
                            "file changed while the run went on; rerun after restoring it, or use a new --out")


def run_route(job: RouteJob, log_path: Path) -> RouteRecord:
    wall0 = time.perf_counter()
    cfg = load_world_config(job.world_config)
    world = World(job.spec, cfg, where=f"suite {job.suite}")
    agent = start_agent(world, job.agent, job.agent_config, job.checkpoint)
    check_agent_config(agent, job.agent_config, job.agent_config_hash)
    suite = sensor_suite(agent, world, job.faults, job.seed)
    criteria = load_criteria()
    monitor = RouteMonitor(world, criteria)
    stops = StopLedger(criteria.stop_speed_mps)
    reaction = load_reaction_config()
    hazards = HazardWatch(world, reference_cameras(agent, reaction), reaction)
    delay = ActionDelay(delay_steps(job.action_delay_ms))
    flight = FlightRecorder()  # the seconds before each infraction, into its context (idvs.eval.flight)
    crossings = CrossoverLedger()  # lamp releases, forced crossovers, lamp aborts (idvs.eval.crossings)
    cases = CaseWatch(world, scene_dir=job.scene_dir, hazards=hazards)  # scenarios A / B / C (idvs.eval.casestudy)
    status = ""
    try:
        while not monitor.done:
            if job.max_steps is not None and world.steps >= job.max_steps:
                status = "Failed - step limit"
                break
            readings = suite.read()
            control = delay.push(agent.run_step(readings, world.t))  # what acts now
            stops.update(agent, world)
            crossings.update(agent, world)
            hazards.update(agent, control)
            cases.update(agent, control, readings)
            flight.update(agent, world, control)
            world.step(control)
            monitor.update()
            flight.attach(monitor)
    except Exception as exc:
        hz = hazards.summary()
        rec = _record(job, world, monitor, "Started", wall0, _latency(agent), stops.summary(), hz, cases.summary(hz),
                      crossings.events, stops.stand_offs())
        raise RouteCrash(f"{type(exc).__name__}: {exc}", partial=rec) from exc
    finally:
        agent.destroy()
    hz = hazards.summary()
    rec = _record(job, world, monitor, status or monitor.end_reason, wall0, _latency(agent), stops.summary(), hz,
                  cases.summary(hz), crossings.events, stops.stand_offs())
    cases.write_strips(job.route_id)
    with open(log_path, "a") as f:
        f.write(f"{job.route_id} seed {job.seed}: {rec.status}, {world.steps} steps, "
                f"{rec.sim_steps / max(rec.wall_s, 1e-9):.1f} steps/s, completed {rec.completed_m:.1f}/"
                f"{rec.length_m:.1f} m, infractions {[i.type for i in rec.infractions]}"
                + (f", stopped {rec.stopped_s} s" if rec.stopped_s else "")
                + (f", stand-offs: {'; '.join(map(stand_off_text, rec.stand_offs))}" if rec.stand_offs else "")
                + "\n")
    return rec


def _latency(agent: AutonomousAgent) -> dict:
    """The agent's per-component step latency (``latency_summary()``) if it times itself, else {}."""
    f = getattr(agent, "latency_summary", None)
    return f() if callable(f) else {}


def _record(job: RouteJob, world: World, monitor: RouteMonitor, status: str, wall0: float,
            latency: dict | None = None, stopped: dict | None = None,
            scenario_c: list[dict] | None = None, scenarios: list[dict] | None = None,
            crossovers: list[dict] | None = None, stand_offs: list[dict] | None = None) -> RouteRecord:
    return RouteRecord(
        route_id=job.route_id, seed=job.seed, length_m=round(world.route.length, 3),
        completed_m=round(monitor.completed_m, 3), driven_km=round(world.ego.odometer / 1000.0, 5),
        outside_route_lanes_pct=round(monitor.outside_route_lanes_pct, 4), offroad_m=round(monitor.offroad_m, 3),
        infractions=list(monitor.infractions), reached_end=monitor.reached_end, status=status,
        wall_s=round(time.perf_counter() - wall0, 3), sim_steps=world.steps, sim_s=round(world.t, 3),
        agent=job.agent, suite=job.suite, faults=list(job.faults), latency_ms=latency or {},
        stopped_s=stopped or {}, scenario_c=scenario_c or [], scenarios=scenarios or [], crossovers=crossovers or [],
        stand_offs=stand_offs or [])


__all__ = ["RouteJob", "run_route", "global_plan", "RoadOption"]
