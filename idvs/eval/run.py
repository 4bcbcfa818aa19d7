"""One closed-loop evaluation run, as a function: what `idvs eval` does, callable by `idvs repro`.

    outcome = run_eval(EvalRequest(agent="interfuser_dvs", suite="town_short", workers=2, out="runs/x"))
    outcome.suite  # SuiteScore (Table 2 block); outcome.records: the run's RouteRecords

Everything is validated before anything is written (agent, its config and checkpoint, faults, configs,
suite, the run directory); the run directory is opened or resumed under its run manifest
(``idvs.eval.run_manifest``: a directory made by another agent / config / limit is refused), the routes run
(``idvs.eval.evaluator.evaluate``: atomic per-route files, crashed and cut-short routes retried on a rerun).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from idvs.configio import ConfigError
from idvs.eval.records import RouteRecord
from idvs.eval.scoring import SuiteScore


@dataclass(frozen=True)
class EvalRequest:
    """What to evaluate: the arguments of `idvs eval`."""

    agent: str
    suite: str
    seeds: tuple[int, ...] | None = None  # the suite's recipe on these seeds (default: the suite's own)
    workers: int = 1
    out: str | None = None  # default: runs/eval/<agent>_<suite>[_seeds...][_faults...]
    world_config: str | None = None
    agent_config: str | None = None
    checkpoint: str | None = None  # a learned agent's weights (default: its shipped checkpoint)
    max_routes: int | None = None
    max_steps: int | None = None
    faults: tuple = ()  # idvs.sensors.faults.FaultSpec
    progress: bool = True
    action_delay_ms: float = 0.0  # [ms] each control acts this long after its readings (idvs.eval.delay)
    backend: str = "local"  # "ray": each route a Ray task (idvs.eval.ray_backend); same records and resume
    address: str | None = None  # the Ray cluster to join (backend "ray"; default: a local Ray of `workers` CPUs)
    scenes: bool = False  # write a figure strip per scenario A / B / C into OUT/scenes (idvs.eval.casestudy)


@dataclass
class EvalOutcome:
    """A finished (or resumed-to-the-end) run: where it is and what it scored."""

    out: Path
    suite: SuiteScore
    records: list[RouteRecord]
    table_row: bool  # False for test-fixture agents (not a results-table row)
    manifest: dict = field(repr=False)


def load_routes(suite: str, seeds: Sequence[int] | None, world_config: str | None):
    """(world config, town, route specs of `suite` on `seeds`), every config checked (one-line errors)."""
    from idvs.eval.preflight import build_checked_town, load_world_checked
    from idvs.sim.routegen import load_suite, load_suite_file
    from idvs.sim.world import lanemap_for

    load_suite_file(suite)  # a bad suite name or file fails before the town is built
    cfg = load_world_checked(world_config)
    town = build_checked_town(cfg, world_config)
    return cfg, town, load_suite(town, lanemap_for(town), suite, list(seeds) if seeds is not None else None)


def default_out(req: EvalRequest) -> str:
    """runs/eval/<agent>_<suite stem>[_seeds<a-b-c>][_<fault>...]: one directory per distinct request."""
    tag = Path(req.suite).stem + (f"_seeds{'-'.join(map(str, req.seeds))}" if req.seeds else "")
    tag += "".join(f"_{f.to_cli().replace(':', '-')}" for f in req.faults)
    tag += f"_delay{req.action_delay_ms:g}ms" if req.action_delay_ms else ""
    return f"runs/eval/{req.agent.replace(':', '_')}_{tag}"


def request_manifest(req: EvalRequest) -> dict:
    """The run manifest ``run_eval(req)`` would open its run directory with, computed the same way -- nothing
    written, nothing driven (``idvs repro ... --records`` checks a committed run's whole identity against it)."""
    return _prepare(req)[-1]


def _prepare(req: EvalRequest):
    """`req` validated and resolved: (seeds, agent, world, specs to run, criteria, scoring, evaluator config,
    manifest); every bad input a ConfigError before anything is written."""
    from idvs.eval.evaluator import load_evaluator_config
    from idvs.eval.infractions import load_criteria
    from idvs.eval.run_manifest import eval_manifest, inspect_agent
    from idvs.eval.scoring import load_scoring_config
    from idvs.sensors.faults import check_faults

    seeds = list(req.seeds) if req.seeds is not None else None
    if req.backend == "ray":
        from idvs.eval.ray_backend import check_address, import_ray

        import_ray()  # ConfigError before anything is written when the cluster extra is missing
        if req.address is not None:
            check_address(req.address)
    elif req.address is not None:
        raise ConfigError("--address is for --backend ray")
    agent = inspect_agent(req.agent, req.agent_config, req.checkpoint)  # before anything is written
    check_faults(list(req.faults), list(agent.sensors), f"agent '{req.agent}'")
    world, _, all_specs = load_routes(req.suite, seeds, req.world_config)
    criteria, scoring, eval_cfg = load_criteria(), load_scoring_config(), load_evaluator_config()
    specs = all_specs[: req.max_routes] if req.max_routes else all_specs
    manifest = eval_manifest(agent, world, req.suite, all_specs, seeds, req.max_steps, req.faults, criteria,
                             scoring, req.action_delay_ms)
    return seeds, agent, world, specs, criteria, scoring, eval_cfg, manifest


def run_eval(req: EvalRequest, say: Callable[[str], Any] = print) -> EvalOutcome:
    """Validate `req`, open or resume its run directory, run the routes; the run's SuiteScore and records."""
    from idvs.configio import to_dict
    from idvs.eval.evaluator import evaluate
    from idvs.eval.preflight import check_out_path
    from idvs.eval.results import load_route_records
    from idvs.eval.route_runner import RouteJob, run_route
    from idvs.eval.run_manifest import freeze_agent_config, freeze_world_config, open_run

    seeds, agent, world, specs, criteria, scoring, eval_cfg, manifest = _prepare(req)
    out = check_out_path(req.out or default_out(req))
    for note in open_run(out, manifest):  # refuses an --out made by another agent / config / limit
        say(note)
    # the configs resolved above, written once: every route's worker reads these, never the files they came from
    agent_config, world_config = freeze_agent_config(agent, out), freeze_world_config(world, out)
    jobs = [RouteJob(s.route_id, s.seed, s, req.agent, req.suite, world_config, agent_config,
                     req.max_steps, tuple(req.faults), agent.checkpoint_path, manifest["identity"]["agent_config"],
                     req.action_delay_ms, str(out / "scenes") if req.scenes else None)
            for s in specs]
    meta = {"agent": req.agent, "suite": req.suite, "seeds_arg": seeds, "run_manifest": "run_manifest.json",
            "action_delay_ms": req.action_delay_ms,
            "config": {"world": to_dict(world), "agent": req.agent,
                       "agent_config": req.agent_config, "routes": [s.to_dict() for s in specs],
                       "faults": to_dict(tuple(req.faults))}}
    suite = evaluate(jobs, run_route, out, workers=req.workers, progress=req.progress, meta=meta,
                     scoring=scoring, config=eval_cfg, say=say, backend=req.backend, address=req.address)
    keys = {(j.route_id, j.seed) for j in jobs}
    records = [r for r in load_route_records(out) if (r.route_id, r.seed) in keys]
    return EvalOutcome(out, suite, records, bool(agent.table_row), manifest)


def report(outcome: EvalOutcome, agent: str, suite_name: str) -> str:
    """What `idvs eval` prints: Table 2 beside the paper's column, the route table, speed, latency, stops."""
    from idvs.eval.table import format_route_table, format_table2, load_paper_table2

    suite, records = outcome.suite, outcome.records
    note = "" if outcome.table_row else "  [test fixture: not a results-table row]"
    lines = [format_table2(suite, f"{agent} on {suite_name} (idvs town, highway-env){note}", load_paper_table2()),
             "", format_route_table(records)]
    steps = sum(r.sim_steps for r in records)
    wall = sum(r.wall_s for r in records)
    lines.append(f"\nsim steps/s (closed loop, agent included): {steps / max(wall, 1e-9):.1f} over {steps} steps; "
                 f"results: {outcome.out / 'results.json'}")
    if suite.latency_ms:  # a learned agent: per-component ms (median over routes of each route's p50 / p95)
        lines.append("agent latency [ms] p50 / p95: " + ", ".join(f"{k} {v['p50']:.1f} / {v['p95']:.1f}"
                                                               for k, v in suite.latency_ms.items()))
    if suite.stopped_s:  # where the car stood, and why (idvs.eval.stops)
        lines.append("stopped [s] by cause (summed over routes): "
                     + ", ".join(f"{k} {v:.1f}" for k, v in suite.stopped_s.items()))
    return "\n".join(lines)
