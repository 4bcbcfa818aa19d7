"""The `idvs` command.

    idvs eval --agent expert --suite town_short [--seeds 1,2] [--workers 2] [--out DIR] [--fault K:S:ON:DUR[:P]]
    idvs routes --suite town_long [--png FILE]
    idvs profile sim --suite town_long [--steps N]
    idvs profile visibility --suite adverse [--seeds 1,2] [--every 5] [--workers 2] [--json F] [--figure F.png]
    idvs collect --recipe train --out DIR --workers 2 [--frames K] [--rig tiny] [--fault K:S:ON:DUR[:P]]
                 [--agent interfuser_dvs [--checkpoint F] [--expert-share B]]   (DAgger: the agent drives)
                          (exit 1 if an episode failed in this run: rerun with the same --out to retry it)
    idvs data check DIR
    idvs data union SRC SRC... --out DIR     (expert + DAgger data as one dataset, by links)
    idvs view sample DIR --index I --out FILE.png
    idvs train --model interfuser_dvs --config tiny --data DIR --out RUN [--resume] [--max-steps K]
    idvs val --checkpoint RUN --data DIR [--json]
    idvs profile model --model interfuser_dvs --config tiny|paper [--json F]
    idvs profile energy|latency --data DIR [--frames 32] [--checkpoint snn_aft=RUN] [--threads 1] [--json F]
    idvs profile detection --data DIR | --suite S [--models ...] [--checkpoint NAME=PATH] [--json F]

Bad input fails before anything runs or is written, in one line on stderr, exit 2 (argparse's usage
errors included: ``ArgumentParser.error`` prints one line, not the usage). SIGINT / SIGTERM stop the
workers too and print one line (exit 130 / 143); ``eval`` and ``collect`` then resume on a rerun with the
same ``--out``, which must have been made by the same agent, configs, seeds and step limits (its run
manifest, ``idvs.eval.run_manifest``), else a one-line error names the field that differs.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
from pathlib import Path
from typing import NoReturn

from idvs.configio import ConfigError
from idvs.eval.preflight import int_at_least, nonempty, output_file, seed_list

RESUMABLE = ("eval", "collect", "repro")  # commands an interrupted run of which a rerun resumes


class OneLineParser(argparse.ArgumentParser):
    """argparse whose usage errors are one line (the full usage stays in --help), exit 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see `{self.prog} --help`)\n")


def _faults(texts: list[str]) -> tuple:
    """The repeated ``--fault`` strings -> FaultSpecs (a bad one raises ConfigError, one line)."""
    from idvs.sensors.faults import parse_fault

    return tuple(parse_fault(t) for t in texts)


def _load_routes(suite: str, seeds: list[int] | None, world_config: str | None):
    """(world config, town, route specs of `suite` on `seeds`), every config checked (one-line errors)."""
    from idvs.eval.run import load_routes

    return load_routes(suite, seeds, world_config)


def cmd_eval(args: argparse.Namespace) -> int:
    """Validate everything (agent, its config and checkpoint, faults, configs, suite, --out), open or resume
    the run directory under its run manifest, run the routes, print the tables (``idvs.eval.run``)."""
    from idvs.eval.delay import resolve_delay_ms
    from idvs.eval.run import EvalRequest, report, run_eval

    req = EvalRequest(args.agent, args.suite, tuple(args.seeds) if args.seeds else None, args.workers, args.out,
                      args.world_config, args.agent_config, args.checkpoint, args.max_routes, args.max_steps,
                      _faults(args.fault), not args.quiet,
                      resolve_delay_ms(args.action_delay_ms, args.agent, args.latency_profile), args.backend,
                      args.address)
    outcome = run_eval(req)
    print(report(outcome, args.agent, args.suite))
    return 0


def cmd_routes(args: argparse.Namespace) -> int:
    from idvs.eval.preflight import check_output_file
    from idvs.sim.routes import interpolate_route
    from idvs.sim.world import lanemap_for

    _, town, specs = _load_routes(args.suite, args.seeds, args.world_config)
    for flag, path in (("--json", args.json), ("--png", args.png)):
        if path:
            check_output_file(path, flag)
    lm = lanemap_for(town)
    routes = [interpolate_route(town, lm, s) for s in specs]
    for s, r in zip(specs, routes, strict=True):
        sig = sum(j.kind == "signal" for j in r.junctions)
        print(f"{s.route_id:28s} seed {s.seed:6d} {r.length:7.1f} m  signalised {sig}  "
              f"scenarios {''.join(x.kind for x in s.scenarios) or '-':4s} lighting {s.lighting[0].preset:6s} "
              f"tunnel {'yes' if r.tunnels else 'no'}")
    if args.json:
        from idvs.fsio import atomic_write_text

        atomic_write_text(args.json, json.dumps([s.to_dict() for s in specs], indent=1))
        print(f"wrote {args.json}")
    if args.png:
        import cv2
        import numpy as np

        from idvs.sim.topdown import TopDown

        td = TopDown(town, px_per_m=1.5)
        img = td.frame()
        rng = np.random.default_rng(0)
        for r in routes:
            col = tuple(int(c) for c in rng.integers(60, 255, 3))
            td._poly(img, r.points[::3], col, filled=False, thick=2)
        if not cv2.imwrite(args.png, img):
            raise OSError(f"{args.png}: could not write the image")
        print(f"wrote {args.png}")
    return 0


def _agent_list(args: argparse.Namespace, default) -> list[str]:
    """--agent a,b -> [a, b]; none given: `default`, or no agent at all when --from supplies the columns."""
    if args.agent is not None:
        return [a for a in args.agent.split(",") if a]
    return [] if args.sources else list(default)


_REPRO_FLAG = {"quick": "--quick", "checkpoint": "--checkpoint", "sources": "--from", "records_dir": "--records-dir"}


def _refuse(args: argparse.Namespace, target: str, names: tuple[str, ...], why: str) -> None:
    """ConfigError naming the given repro options (args attributes `names`) that `target` does not take."""
    given = [_REPRO_FLAG[n] for n in names if getattr(args, n)]
    if given:
        raise ConfigError(f"repro {target}: {', '.join(given)} not for {target} ({why})")


def cmd_repro(args: argparse.Namespace) -> int:
    """`idvs repro table1|table2|energy|latency|attention|all`: the paper's tables from closed-loop runs and
    profiles of the shipped checkpoints (paper_repro/)."""
    if args.zero_from and args.target != "delay":
        raise ConfigError(f"repro {args.target}: --zero-from is for delay only")
    if args.target == "table2":
        from paper_repro.table2 import table2

        agents = _agent_list(args, ["interfuser_dvs"])
        table2(agents, args.suite, args.seeds, args.quick, args.workers, args.out or "runs/repro/table2",
               args.sources, args.checkpoint,
               args.max_routes, args.max_steps, not args.quiet, command=" ".join(sys.argv),
               records_dir=args.records_dir)
        return 0
    if args.target == "table1":
        from paper_repro.table1 import DEFAULT_AGENTS, DEFAULT_SEEDS, table1

        _refuse(args, "table1", ("quick", "checkpoint"), "they are for table2 (table1 runs every agent's shipped "
                "checkpoint on --seeds)")
        agents = _agent_list(args, DEFAULT_AGENTS)
        table1(agents, args.suite, args.seeds or DEFAULT_SEEDS, args.workers, args.out or "runs/repro/table1",
               args.sources, args.max_routes, args.max_steps, not args.quiet, command=" ".join(sys.argv),
               records_dir=args.records_dir)
        return 0
    if args.target == "delay":
        from paper_repro.delay import DEFAULT_AGENTS, DEFAULT_SUITE, delay_sweep

        _refuse(args, "delay", ("quick", "checkpoint", "sources"), "it drives every agent's shipped checkpoint; "
                "default suite town_short")
        agents = _agent_list(args, DEFAULT_AGENTS)
        delay_sweep(agents, args.delays, args.suite or DEFAULT_SUITE, args.seeds, args.workers,
                    args.out or "runs/repro/delay", args.max_routes, args.max_steps, not args.quiet,
                    command=" ".join(sys.argv), records_dir=args.records_dir, zero_from=args.zero_from)
        return 0
    if args.target == "ablation":
        from paper_repro.ablation import ablation

        _refuse(args, "ablation", ("quick", "checkpoint", "sources"), "its variants and their checkpoints are in "
                "--config (default configs/eval/ablation.yaml); --agent replaces them by shipped agents")
        ablation(args.config, _agent_list(args, []) or None, args.suite, args.seeds, args.workers,
                 args.out or "runs/repro/ablation", args.max_routes, args.max_steps, not args.quiet,
                 command=" ".join(sys.argv), records_only=args.records, records_dir=args.records_dir)
        return 0
    if args.target == "models":
        from paper_repro.ablation_models import train_models

        _refuse(args, "models", ("quick", "checkpoint", "sources", "records_dir"), "it trains the ablation's "
                "models by the recipe in --config (default configs/train/ablation_models.yaml)")
        if not args.data:
            raise ConfigError("repro models: --data DIR (a dataset collected on the tiny_focus rig) is required")
        train_models(args.data, args.config, args.out or "runs/repro/models",
                     [n for n in args.only.split(",") if n] if args.only else None, args.max_steps, not args.quiet)
        return 0
    if args.target == "scenarios":
        from paper_repro.scenarios import DEFAULT_AGENTS, scenarios

        _refuse(args, "scenarios", ("quick", "checkpoint"), "every agent drives its shipped checkpoint; default "
                "suite town_short")
        agents = _agent_list(args, DEFAULT_AGENTS)
        scenarios(agents, args.suite, args.seeds, args.workers, args.out or "runs/repro/scenarios", args.sources,
                  args.max_routes, args.max_steps, not args.quiet, command=" ".join(sys.argv),
                  records_dir=args.records_dir)
        return 0
    if args.target == "all":
        from paper_repro.all import run_all

        index = run_all(args.out or "runs/repro/all", args.quick, args.records, args.data, args.workers,
                        not args.quiet, records_dir=args.records_dir)
        print(f"wrote {index}")
        return 0
    _refuse(args, args.target, ("records_dir",), "it drives nothing")
    if args.target == "attention":
        from paper_repro.attention import measure, write

        if not args.data:
            raise ConfigError("repro attention: --data DIR (a collected dataset) is required")
        paths = write(measure(args.data, args.checkpoint, args.frames or 512), args.out or "runs/repro")
        print(paths["md"].read_text() + f"\nwrote {paths['md']}, {paths['csv']}, {paths['png']}")
        return 0
    if args.target in ("energy", "latency"):
        from paper_repro.energy import load_profile, write

        d = load_profile(args.profile, args.data, args.frames or 32)
        paths = write(args.target, d, args.out or "runs/repro")
        print(paths["md"].read_text() + f"\nwrote {paths['md']}, {paths['csv']}, {paths['png']}")
        return 0
    raise SystemExit(f"unknown repro target {args.target}")


def cmd_profile(args: argparse.Namespace) -> int:
    if args.target == "sim":
        from idvs.sim.benchmark import bench_sim

        print(bench_sim(args.suite, args.steps, args.routes))
        return 0
    if args.target == "controller":
        from idvs.control.profile import profile_controller

        r = profile_controller(n_steps=args.steps)
        print(json.dumps(r, indent=1))
        return 0
    if args.target in ("energy", "latency"):
        return _profile_energy(args)
    if args.target == "visibility":
        return _profile_visibility(args)
    if args.target == "model":
        return _profile_model(args)
    if args.target == "detection":
        return _profile_detection(args)
    raise SystemExit(f"unknown profile target {args.target}")


def cmd_export(args: argparse.Namespace) -> int:
    from idvs.train.export import CHECKPOINT_DIR, export_checkpoint

    rec = export_checkpoint(args.run, args.name, args.out_dir or CHECKPOINT_DIR)
    print(f"idvs export: {rec['file']} ({rec['bytes'] / 1e6:.2f} MB, step {rec['step']}, sha256 {rec['sha256'][:12]}) "
          f"and {args.name}.json in {args.out_dir or CHECKPOINT_DIR}")
    return 0


def _profile_model(args: argparse.Namespace) -> int:
    """Parameters and MACs per component (torch.utils.flop_counter) and CPU ms per forward of a model config."""
    from idvs.models import load_model_config
    from idvs.models.config import resolve_model_name
    from idvs.models.profile import format_profile, profile_model

    spec = load_model_config(resolve_model_name(args.model, args.config))
    d = profile_model(spec.model, threads=args.threads, repeats=args.repeats, train_batch_size=args.train_batch)
    d = {"model": args.model, **d}
    if args.json:
        from idvs.fsio import atomic_write_text

        atomic_write_text(Path(args.json), json.dumps(d, indent=1, default=str))
    print(format_profile(d))
    return 0


def _checkpoints_arg(args: argparse.Namespace) -> dict[str, str]:
    """The shipped checkpoints, with --checkpoint NAME=PATH overrides, restricted to --models."""
    from idvs.configio import ConfigError
    from idvs.models.energy import SHIPPED

    ckpts = dict(SHIPPED)
    for item in args.checkpoint or []:
        name, sep, path = item.partition("=")
        if not sep or name not in SHIPPED:
            raise ConfigError(f"--checkpoint {item!r}: expected NAME=PATH with NAME one of {sorted(SHIPPED)}")
        ckpts[name] = path
    if args.models:
        unknown = sorted(set(args.models) - set(SHIPPED))
        if unknown:
            raise ConfigError(f"--models: unknown {unknown}; known {sorted(SHIPPED)}")
        ckpts = {k: v for k, v in ckpts.items() if k in args.models}
    return ckpts


def _profile_detection(args: argparse.Namespace) -> int:
    """Open-loop detection latency of each model on scenario C (idvs.eval.detection)."""
    from idvs.eval.detection import format_detection, measure, shipped_val_routes, suite_clips, validation_clips

    ckpts = _checkpoints_arg(args)
    if args.data:
        clips = validation_clips(args.data, shipped_val_routes(ckpts))
    else:
        clips = suite_clips(_load_routes(args.suite, args.seeds, args.world_config)[2])
    if args.max_routes:
        clips = clips[: args.max_routes]

    def progress(r: dict) -> None:
        lat = {n: m["latency_ms"] for n, m in r["models"].items()}
        print(f"{r['clip_id']} ({r['lighting']}): visible at {r['t_visible_s']} s, latency ms {lat}, "
              f"{r['wall_s']:.0f} s", file=sys.stderr)

    d = measure(clips, ckpts, args.world_config, args.max_steps, progress)
    d["meta"].update({"data": args.data, "suite": None if args.data else args.suite, "seeds": args.seeds})
    if args.json:
        from idvs.fsio import atomic_write_text

        atomic_write_text(Path(args.json), json.dumps(d, indent=1, default=str))
    print(format_detection(d))
    return 0


def _profile_energy(args: argparse.Namespace) -> int:
    """MACs / ACs / energy (and latency) of interfuser, interfuser_dvs and snn_aft on the same real frames."""
    from idvs.configio import ConfigError
    from idvs.models.energy import format_energy, format_latency, profile_models

    if not args.data:
        raise ConfigError(f"profile {args.target}: --data DIR (a collected dataset with raw events) is required")
    ckpts = _checkpoints_arg(args)
    d = profile_models(ckpts, args.data, frames=args.frames, threads=args.threads, repeats=args.passes)
    if args.json:
        from idvs.fsio import atomic_write_text

        atomic_write_text(Path(args.json), json.dumps(d, indent=1, default=str))
    print(format_energy(d) if args.target == "energy" else format_latency(d))
    return 0


def _profile_visibility(args: argparse.Namespace) -> int:
    import numpy as np

    from idvs.eval.visibility import load_visibility_config, summarise
    from idvs.eval.visibility_report import format_table, results_dict, write_figure, write_json
    from idvs.eval.visibility_run import VisibilityJob, measure_suite, worst_moments
    from idvs.sensors.rig import load_rig

    load_rig(args.rig)  # a bad rig fails before any route runs
    cfg = load_visibility_config()
    _, _, specs = _load_routes(args.suite, args.seeds, args.world_config)
    if args.max_routes:
        specs = specs[: args.max_routes]
    jobs = [VisibilityJob(s, args.suite, args.rig, args.every, args.max_steps, args.world_config, cfg, args.sensors)
            for s in specs]

    def progress(r) -> None:
        print(f"{r.route_id} seed {r.seed}: {r.status}, {r.steps} steps, {len(r.observations)} observations, "
              f"{r.wall_s:.1f} s", file=sys.stderr)

    routes = measure_suite(jobs, args.workers, progress)
    meta = {"suite": args.suite, "seeds": sorted({s.seed for s in specs}), "rig": args.rig,
            "sensors": args.sensors or "rig default", "every": args.every, "max_steps": args.max_steps,
            "max_routes": args.max_routes}
    doc = results_dict(routes, cfg, meta)
    title = (f"visibility on {args.suite} ({len(routes)} routes, rig {args.rig}, every {args.every} steps, "
             f"commit {doc['commit'][:12]})")
    summary = summarise(np.concatenate([r.observations for r in routes]))
    print(format_table(summary, title))
    t = doc["timing"]
    print(f"\n{t['steps']} steps, {t['route_steps_per_s']} steps/s per route process (world, expert, sensors, "
          f"measurement), measurement {t['measure_ms_per_measured_step']} ms per measured step")
    if args.json:
        print(f"wrote {write_json(Path(args.json), doc)}")
        obs_path = Path(args.json).with_suffix(".obs.npy")  # every observation row (OBS_DTYPE), for re-analysis
        np.save(obs_path, np.concatenate([r.observations for r in routes]))
        print(f"wrote {obs_path}")
    if args.figure:
        print(f"wrote {write_figure(Path(args.figure), summary, worst_moments(routes), title)}")
    return 0


def cmd_collect(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from idvs.data.collect import load_collect_config
    from idvs.data.shards import ShardError, read_manifest
    from idvs.eval.collect_runner import collect
    from idvs.eval.preflight import check_out_path

    check_out_path(args.out)
    cfg = load_collect_config(args.config)
    cfg = replace(cfg, recipe=args.recipe or cfg.recipe, rig=args.rig or cfg.rig)
    if args.agent is not None or args.checkpoint is not None or args.agent_config is not None \
            or args.expert_share is not None:
        d = cfg.driver
        if args.agent is None and not d.dagger:
            raise ConfigError("collect: --checkpoint / --agent-config / --expert-share need --agent (a learned driver)")
        cfg = replace(cfg, driver=replace(d, agent=args.agent or d.agent,
                                          checkpoint=args.checkpoint if args.checkpoint is not None else d.checkpoint,
                                          agent_config=args.agent_config or d.agent_config,
                                          expert_share=d.expert_share if args.expert_share is None
                                          else args.expert_share))
    try:  # failures recorded by an earlier run (not retried when the --frames cap is already reached)
        before = read_manifest(Path(args.out)).get("failed", {})
    except ShardError:
        before = {}
    m = collect(Path(args.out), cfg, workers=args.workers, frames=args.frames, seeds=args.seeds,
                max_routes=args.max_routes, world_config=args.world_config, progress=not args.quiet,
                faults=_faults(args.fault))
    return 1 if any(before.get(k) != v for k, v in m["failed"].items()) else 0  # an episode failed in this run


def cmd_data(args: argparse.Namespace) -> int:
    """Validate every listed shard and report what the root holds that the manifest does not list."""
    from idvs.data.shards import MANIFEST, ShardError, check_dataset, read_manifest, unlisted_entries

    root = Path(args.dir)
    frames, problems = check_dataset(root, verify=not args.no_checksum)
    extra: list[str] = []
    if (root / MANIFEST).is_file():
        try:
            extra = unlisted_entries(root, read_manifest(root))
        except ShardError:  # an unreadable manifest is already the one problem listed
            pass
    for p in problems:
        print(f"DAMAGED {p}")
    for p in extra:
        print(f"UNLISTED {p}")
    if problems or extra:
        print(f"idvs data check: {len(problems)} damaged file(s), {len(extra)} unlisted in {args.dir}",
              file=sys.stderr)
        return 1
    print(f"idvs data check: {args.dir} OK, {frames} frames")
    return 0


def cmd_data_union(args: argparse.Namespace) -> int:
    """Join datasets of one rig (expert + DAgger collections) into one by links."""
    from idvs.data.shards import write_union

    m = write_union(Path(args.out), [Path(s) for s in args.sources])
    print(f"idvs data union: {args.out}: {len(m['episodes'])} episodes, {m['frames']} frames from "
          + ", ".join(f"{u['root']} ({u['frames']})" for u in m["union_of"]))
    return 0


def cmd_view_sample(args: argparse.Namespace) -> int:
    """Contact sheet of one frame; the index is checked against the manifest first."""
    from idvs.data.shards import read_manifest
    from idvs.eval.preflight import check_output_file

    n = int(read_manifest(Path(args.dir)).get("frames", 0))
    if not 0 <= args.index < n:
        raise ConfigError(f"--index {args.index}: dataset {args.dir} has {n} frames"
                          + (f" (indices 0 .. {n - 1})" if n else ""))
    check_output_file(args.out, "--out")
    from idvs.data.contact import write_contact_sheet  # torch: only once the arguments are known to be good

    print(f"wrote {write_contact_sheet(Path(args.dir), args.index, Path(args.out))}")
    return 0


def cmd_view(args: argparse.Namespace) -> int:
    missing = [f"--{n}" for n in ("agent", "route", "out") if getattr(args, n) is None]
    if missing:
        raise ConfigError(f"idvs view: the following arguments are required: {', '.join(missing)} "
                          "(or `idvs view sample DIR --index I --out FILE.png`)")
    from idvs.eval.preflight import check_output_file
    from idvs.eval.run_manifest import inspect_agent
    from idvs.eval.view import view_route

    inspect_agent(args.agent, args.agent_config, args.checkpoint)  # a bad agent, config or checkpoint fails first
    if args.max_steps is not None and args.max_steps < args.every:
        raise ConfigError(f"--max-steps {args.max_steps} is below --every {args.every}: no frame would be drawn")
    world_cfg, _, specs = _load_routes(args.suite, args.seeds, args.world_config)
    ids = [s.route_id for s in specs]
    if args.route not in ids:
        try:
            index = int(args.route)
            if index < 0:
                raise IndexError(index)
            spec = specs[index]
        except (ValueError, IndexError):
            raise ConfigError(f"--route {args.route!r}: not a route id or index of suite {args.suite}; ids: {ids}") \
                from None
    else:
        spec = specs[ids.index(args.route)]
    check_output_file(args.out, "--out")
    print(json.dumps(view_route(spec, args.agent, Path(args.out), every=args.every, max_steps=args.max_steps,
                                checkpoint=args.checkpoint, agent_config=args.agent_config,
                                world_config=world_cfg)))
    return 0


FAULT_METAVAR = "KIND:SENSOR:ONSET_S:DURATION_S[:PARAM]"
FAULT_HELP = ("sensor fault (repeatable): rgb_black | rgb_frozen | dvs_noise[:rate_hz per px] | "
              "lidar_dropout[:fraction] on a sensor id, e.g. rgb_black:rgb:10:5 (idvs.sensors.faults)")


def build_parser() -> argparse.ArgumentParser:
    p = OneLineParser(prog="idvs", description="InterFuserDVS reimplementation: closed-loop driving "
                                "on a highway-env town with RGB, LiDAR and event cameras.")
    sub = p.add_subparsers(dest="cmd", required=True)

    e = sub.add_parser("eval", help="closed-loop evaluation of an agent on a route suite (Leaderboard 1.0 rules)")
    e.add_argument("--agent", required=True, help="registered agent name (expert, lane_follow) or module:Class")
    e.add_argument("--suite", required=True, help="suite name in configs/routes/ or a path to a suite YAML")
    e.add_argument("--seeds", type=seed_list, default=None, help="comma-separated seeds: the suite's recipe on them")
    e.add_argument("--workers", type=int_at_least(1), default=1, help="routes in parallel, each in its own process")
    e.add_argument("--out", type=nonempty, default=None, help="results directory (rerun the same command with it "
                   "to resume: crashed and cut-short routes are retried; another agent / config / limit is refused)")
    e.add_argument("--world-config", type=nonempty, default=None,
                   help="town/traffic YAML (default configs/town/default.yaml)")
    e.add_argument("--agent-config", type=nonempty, default=None, help="passed to agent.setup()")
    e.add_argument("--checkpoint", type=nonempty, default=None,
                   help="learned agents: weights .safetensors or a training run (default: the shipped checkpoint)")
    e.add_argument("--max-routes", type=int_at_least(1), default=None, help="only the first K routes")
    e.add_argument("--max-steps", type=int_at_least(1), default=None,
                   help="stop each route after N steps (smoke tests)")
    e.add_argument("--fault", action="append", default=[], metavar=FAULT_METAVAR, help=FAULT_HELP)
    e.add_argument("--action-delay-ms", default=None, metavar="MS|measured",
                   help="each control acts MS after the readings it came from (rounded to 50 ms sim steps, the "
                        "previous control held); measured: the agent's step p50 from --latency-profile")
    e.add_argument("--latency-profile", type=nonempty, default=None, metavar="JSON",
                   help="for --action-delay-ms measured: an idvs eval results.json or idvs profile latency --json")
    e.add_argument("--backend", choices=["local", "ray"], default="local",
                   help="local: --workers spawn processes here; ray: each route a Ray task (the cluster extra)")
    e.add_argument("--address", type=nonempty, default=None, metavar="HOST:PORT",
                   help="--backend ray: join this Ray cluster (default: a local Ray of --workers CPUs)")
    e.add_argument("--quiet", action="store_true", help="no progress bar")
    e.set_defaults(fn=cmd_eval)

    rp = sub.add_parser("repro", help="the paper's tables from closed-loop runs: table1 (the leaderboard comparison, "
                                      "our agents over seeds), table2 (the detailed results beside the paper's)")
    rp.add_argument("target", choices=["table1", "table2", "energy", "latency", "attention", "delay", "scenarios",
                                           "ablation", "models", "all"])
    rp.add_argument("--agent", type=nonempty, default=None,
                    help="comma-separated agents, one column each (default interfuser_dvs, none with --from)")
    rp.add_argument("--suite", type=nonempty, default=None, help="default town_long (--quick: town_short)")
    rp.add_argument("--seeds", type=seed_list, default=None,
                    help="the suite's recipe on these seeds (table1 default 7001,7002,7003)")
    rp.add_argument("--quick", action="store_true", help="town_short instead of town_long (all: table2 only)")
    rp.add_argument("--records", action="store_true",
                    help="all: every table from the committed records in docs/results (no driving); ablation: "
                         "tabulate the cells finished or recorded in the config's `records` folder, drive none")
    rp.add_argument("--records-dir", type=nonempty, default=None, metavar="DIR",
                    help="table1 / table2 / delay / scenarios / ablation / all: a folder of run records (commit it): "
                         "each run recorded there is restored, not driven again (a stale one is dropped and "
                         "driven afresh), each finished run recorded there -- hours of driving over several "
                         "sessions or machines (all: one sub-folder per part; ablation: default its config's)")
    rp.add_argument("--workers", type=int_at_least(1), default=2)
    rp.add_argument("--out", type=nonempty, default=None,
                    help="tables and the runs (default runs/repro/<target>; rerun the same command to resume)")
    rp.add_argument("--from", dest="sources", action="append", default=[], metavar="RESULTS",
                    help="a recorded run (results JSON or eval --out directory) as a column, without driving")
    rp.add_argument("--checkpoint", type=nonempty, default=None,
                    help="table2: weights for the (single) --agent; attention: the model (default interfuser_dvs)")
    rp.add_argument("--max-routes", type=int_at_least(1), default=None, help="only the first K routes")
    rp.add_argument("--max-steps", type=int_at_least(1), default=None,
                    help="stop each route after N steps (smoke); models: each stage after N optimizer steps")
    rp.add_argument("--profile", type=nonempty, default=None,
                    help="energy / latency: an `idvs profile energy --json` file (default: docs/results/"
                         "energy_tiny.json)")
    rp.add_argument("--data", type=nonempty, default=None, help="models: the training data; energy / latency: "
                    "profile the models on this dataset now instead of reading --profile")
    rp.add_argument("--frames", type=int_at_least(1), default=None,
                    help="energy / latency with --data: frames (default 32); attention: frames (default 512)")
    rp.add_argument("--delays", type=nonempty, default=None, metavar="MS,...",
                    help="delay: action delays in ms and/or 'measured' (default 0,50,100,200)")
    rp.add_argument("--zero-from", type=nonempty, default=None, metavar="DIR",
                    help="delay: each agent's finished 0 ms run is copied from DIR (e.g. runs/repro/scenarios/runs: "
                         "the same plain run) instead of driven again; the evaluator checks it is the same run")
    rp.add_argument("--config", type=nonempty, default=None,
                    help="ablation: its conditions, faults and variants (default configs/eval/ablation.yaml); "
                         "models: the training recipe (default configs/train/ablation_models.yaml)")
    rp.add_argument("--only", type=nonempty, default=None, metavar="STAGE,...",
                    help="models: train only these stages of the recipe")
    rp.add_argument("--quiet", action="store_true", help="no progress bar")
    rp.set_defaults(fn=cmd_repro)

    r = sub.add_parser("routes", help="list (and draw) the routes of a suite")
    r.add_argument("--suite", required=True)
    r.add_argument("--seeds", type=seed_list, default=None)
    r.add_argument("--world-config", type=nonempty, default=None)
    r.add_argument("--png", type=output_file((".png",)), default=None, help="draw all routes over the town map")
    r.add_argument("--json", type=output_file((".json",)), default=None, help="write the materialised route specs")
    r.set_defaults(fn=cmd_routes)

    v = sub.add_parser("view", help="top-down video (.mp4/.gif) or PNG strip of one closed-loop drive")
    v.add_argument("--agent", default=None, help="required unless `view sample`")
    v.add_argument("--suite", default="town_short")
    v.add_argument("--route", default=None, help="route id or index within the suite")
    v.add_argument("--seeds", type=seed_list, default=None)
    v.add_argument("--world-config", type=nonempty, default=None)
    v.add_argument("--out", type=output_file((".mp4", ".gif", ".png")), default=None, help="output .mp4, .gif or .png")
    v.add_argument("--every", type=int_at_least(1), default=4, help="draw every k-th step")
    v.add_argument("--max-steps", type=int_at_least(1), default=None)
    v.add_argument("--checkpoint", type=nonempty, default=None, help="learned agents: weights (default: shipped)")
    v.add_argument("--agent-config", type=nonempty, default=None, help="agent config YAML, as for `idvs eval`")
    v.set_defaults(fn=cmd_view)
    vsub = v.add_subparsers(dest="view_what", required=False)
    vs = vsub.add_parser("sample", help="contact sheet of one dataset frame (views, DVS, LiDAR, labels)")
    vs.add_argument("dir", help="dataset directory (with manifest.json)")
    vs.add_argument("--index", type=int_at_least(0), default=0, help="frame index in the dataset")
    vs.add_argument("--out", type=output_file((".png",)), required=True, help="output .png")
    vs.set_defaults(fn=cmd_view_sample)

    c = sub.add_parser("collect", help="expert drives training routes with noise injection; writes shards")
    c.add_argument("--recipe", type=nonempty, default=None,
                   help="collection recipe suite (default from the config: train)")
    c.add_argument("--out", type=nonempty, required=True,
                   help="dataset directory (rerun with the same --out to resume)")
    c.add_argument("--workers", type=int_at_least(1), default=1, help="episodes in parallel, each in its own process "
                   "(a failing or killed one fails alone: exit 1, rerun with the same --out to retry it)")
    c.add_argument("--frames", type=int_at_least(1), default=None, help="stop after K saved frames in total")
    c.add_argument("--rig", type=nonempty, default=None,
                   help="sensor rig: tiny | paper | YAML path (default from the config)")
    c.add_argument("--config", type=nonempty, default=None, help="collection YAML (default configs/data/collect.yaml)")
    c.add_argument("--seeds", type=seed_list, default=None, help="route seeds (default: the recipe's)")
    c.add_argument("--max-routes", type=int_at_least(1), default=None, help="only the first M routes")
    c.add_argument("--world-config", type=nonempty, default=None)
    c.add_argument("--fault", action="append", default=[], metavar=FAULT_METAVAR,
                   help=FAULT_HELP + "; added to the rig's own faults")
    c.add_argument("--agent", type=nonempty, default=None, help="DAgger: this learned agent drives (in segments, "
                   "the expert driving a share of them) while the expert labels every frame (default: the config's "
                   "driver, expert)")
    c.add_argument("--checkpoint", type=nonempty, default=None,
                   help="the driver's checkpoint (default: its shipped one)")
    c.add_argument("--agent-config", type=nonempty, default=None, help="the driver's controller YAML")
    c.add_argument("--expert-share", type=float, default=None, help="DAgger beta: probability that a segment is "
                   "driven by the expert (default from the config)")
    c.add_argument("--quiet", action="store_true", help="no progress bar")
    c.set_defaults(fn=cmd_collect)

    from idvs.train.cli import add_train_args, add_val_args, run_train, run_val

    t = sub.add_parser("train", help="train a model (interfuser | interfuser_dvs | snn_aft) on a collected dataset")
    add_train_args(t)
    t.set_defaults(fn=run_train)
    ex = sub.add_parser("export", help="ship a finished training run as checkpoints/<name>.safetensors + <name>.json")
    ex.add_argument("--run", required=True, help="training run directory (finished)")
    ex.add_argument("--name", required=True, help="checkpoint name, e.g. interfuser_dvs_tiny")
    ex.add_argument("--out-dir", default=None, help="default: the repository's checkpoints/")
    ex.set_defaults(fn=cmd_export)

    va = sub.add_parser("val", help="open-loop evaluation of a checkpoint per lighting condition")
    add_val_args(va)
    va.set_defaults(fn=run_val)

    d = sub.add_parser("data", help="dataset tools: check, union")
    dsub = d.add_subparsers(dest="data_cmd", required=True)
    dc = dsub.add_parser("check", help="validate every shard (checksum, keys, shapes); non-zero exit if damaged")
    dc.add_argument("dir")
    dc.add_argument("--no-checksum", action="store_true", help="skip sha256 (structure checks only)")
    dc.set_defaults(fn=cmd_data)
    du = dsub.add_parser("union", help="join datasets of one rig (e.g. expert + DAgger collections) by links")
    du.add_argument("sources", nargs="+", help="dataset directories (at least two)")
    du.add_argument("--out", type=nonempty, required=True, help="new dataset directory (links to the sources' shards)")
    du.set_defaults(fn=cmd_data_union)

    pr = sub.add_parser("profile", help="measure speed: sim (steps/s), controller (ms per step); visibility: "
                        "which objects RGB and DVS see per lighting condition (idvs.eval.visibility)")
    pr.add_argument("target", choices=["sim", "controller", "visibility", "model", "energy", "latency", "detection"])
    pr.add_argument("--model", default="interfuser_dvs",
                    help="model: interfuser | interfuser_dvs (sized by --config), a config name (configs/model/) "
                    "or a YAML path")
    pr.add_argument("--config", default="tiny", help="model: size, tiny | paper")
    pr.add_argument("--data", default=None, help="energy / latency: dataset directory (real frames with raw events); "
                    "detection: its validation routes' scenario-C episodes (else --suite's scenario-C routes)")
    pr.add_argument("--frames", type=int_at_least(1), default=32, help="energy / latency: frames measured")
    pr.add_argument("--passes", type=int_at_least(1), default=3, help="latency: timed passes over the frames")
    pr.add_argument("--checkpoint", action="append", default=None, metavar="NAME=PATH",
                    help="energy / latency: a model's checkpoint instead of the shipped one (repeatable)")
    pr.add_argument("--models", type=lambda s: s.split(","), default=None,
                    help="energy / latency: comma-separated subset of interfuser,interfuser_dvs,snn_aft")
    pr.add_argument("--threads", type=int_at_least(1), default=2, help="model: torch CPU threads")
    pr.add_argument("--repeats", type=int_at_least(1), default=20, help="model: timed forwards (median reported)")
    pr.add_argument("--train-batch", type=int, default=0, help="model: > 0 also times training steps at this batch")
    pr.add_argument("--suite", default="town_long")
    pr.add_argument("--steps", type=int_at_least(1), default=2000)
    pr.add_argument("--routes", type=int_at_least(1), default=3)
    pr.add_argument("--seeds", type=seed_list, default=None, help="visibility: the suite's recipe on these seeds")
    pr.add_argument("--max-routes", type=int_at_least(1), default=None,
                    help="visibility: only the first K routes; detection: the first K clips")
    pr.add_argument("--max-steps", type=int_at_least(1), default=None,
                    help="visibility / detection: stop each route after N steps")
    pr.add_argument("--every", type=int_at_least(1), default=5,
                    help="visibility: measure every K-th step (sensors run every step)")
    pr.add_argument("--workers", type=int_at_least(1), default=1,
                    help="visibility: routes in parallel, each in its own process")
    pr.add_argument("--rig", default="tiny", help="visibility: sensor rig (tiny | paper | YAML path)")
    pr.add_argument("--sensors", default=None, help="visibility: camera + DVS preset instead of the rig's (ideal)")
    pr.add_argument("--world-config", type=nonempty, default=None, help="visibility: town/traffic YAML")
    pr.add_argument("--json", default=None,
                    help="visibility / model / energy / latency / detection: write the results JSON here")
    pr.add_argument("--figure", default=None, help="visibility: write the PNG (bars + worst-moment strip) here")
    pr.set_defaults(fn=cmd_profile)
    return p


def _one_line(e: BaseException) -> str:
    return " ".join(str(e).split()) or type(e).__name__


def main(argv: list[str] | None = None) -> int:
    """Run one command; bad input -> one line on stderr and 2, an interrupt -> one line and 130 / 143."""
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as e:  # usage error (one line, OneLineParser) or --help
        return e.code if isinstance(e.code, int) else 2
    from idvs.control.agent import AgentError
    from idvs.data.shards import ShardError
    from idvs.eval.pool import Interrupted, stop_on_signals
    from idvs.sim.routes import RouteError

    try:
        with stop_on_signals():
            return int(args.fn(args) or 0)
    except (ConfigError, RouteError, AgentError, ShardError) as e:
        print(f"idvs: error: {_one_line(e)}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # stdout closed early (`| head`): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except OSError as e:  # a file that cannot be read or written after the checks (disk full, permissions)
        print(f"idvs: error: {_one_line(e)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as e:
        resume = "; rerun the same command to resume" if args.cmd in RESUMABLE else ""
        print(f"idvs: interrupted{resume}", file=sys.stderr)
        return e.exit_code if isinstance(e, Interrupted) else 130


if __name__ == "__main__":
    sys.exit(main())
