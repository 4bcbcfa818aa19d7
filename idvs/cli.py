"""The `idvs` command.

    idvs eval --agent expert --suite town_short [--seeds 1,2] [--workers 2] [--out DIR] [--fault K:S:ON:DUR[:P]]
    idvs routes --suite town_long [--png FILE]
    idvs profile sim --suite town_long [--steps N]
    idvs profile visibility --suite adverse [--seeds 1,2] [--every 5] [--workers 2] [--json F] [--figure F.png]
    idvs collect --recipe train --out DIR --workers 2 [--frames K] [--rig tiny] [--fault K:S:ON:DUR[:P]]
    idvs data check DIR
    idvs view sample DIR --index I --out FILE.png
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

from idvs.configio import ConfigError


def _seeds(text: str) -> list[int]:
    try:
        return [int(s) for s in text.split(",") if s.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"--seeds expects comma-separated integers, got {text!r}") from None


def _faults(texts: list[str]) -> tuple:
    """The repeated ``--fault`` strings -> FaultSpecs (a bad one raises ConfigError, one line)."""
    from idvs.sensors.faults import parse_fault

    return tuple(parse_fault(t) for t in texts)


def _check_agent_faults(agent_cls, name: str, agent_config: str | None, faults: tuple) -> None:
    """Every fault hits a sensor the agent requests (checked before anything runs)."""
    from idvs.sensors.faults import check_faults

    agent = agent_cls()
    agent.setup(agent_config)
    try:
        check_faults(faults, agent.sensors(), f"agent '{name}'")
    finally:
        agent.destroy()


def _check_resume_faults(out: Path, faults: tuple) -> None:
    """Resuming `out` is only allowed with the faults its recorded routes ran with."""
    from idvs.eval.results import scan_routes

    for rec in scan_routes(out).records.values():
        if tuple(rec.faults) != faults:
            raise ConfigError(f"{out}: route {rec.route_id} seed {rec.seed} ran with faults "
                              f"{[f.to_cli() for f in rec.faults]}, this run asks for {[f.to_cli() for f in faults]}"
                              "; use another --out")


def _load_routes(suite: str, seeds: list[int] | None, world_config: str | None):
    from idvs.sim.config import load_world_config
    from idvs.sim.routegen import load_suite
    from idvs.sim.town import build_town
    from idvs.sim.world import lanemap_for

    cfg = load_world_config(world_config)
    town = build_town(cfg.town)
    return town, load_suite(town, lanemap_for(town), suite, seeds)


def cmd_eval(args: argparse.Namespace) -> int:
    from idvs.configio import to_dict
    from idvs.control.agent import resolve_agent
    from idvs.eval.evaluator import evaluate
    from idvs.eval.results import load_route_records
    from idvs.eval.route_runner import RouteJob, run_route
    from idvs.eval.table import format_route_table, format_table2, load_paper_table2
    from idvs.sim.config import load_world_config

    agent_cls = resolve_agent(args.agent)  # fail on a bad name before anything is written
    faults = _faults(args.fault)
    if faults:
        _check_agent_faults(agent_cls, args.agent, args.agent_config, faults)
    town, specs = _load_routes(args.suite, args.seeds, args.world_config)
    if args.max_routes:
        specs = specs[: args.max_routes]
    tag = args.suite + (f"_seeds{'-'.join(map(str, args.seeds))}" if args.seeds else "")
    tag += "".join(f"_{f.to_cli().replace(':', '-')}" for f in faults)
    out = Path(args.out or f"runs/eval/{args.agent.replace(':', '_')}_{tag}")
    _check_resume_faults(out, faults)
    jobs = [RouteJob(s.route_id, s.seed, s, args.agent, args.suite, args.world_config, args.agent_config,
                     args.max_steps, faults) for s in specs]
    meta = {"agent": args.agent, "suite": args.suite, "seeds_arg": args.seeds,
            "config": {"world": to_dict(load_world_config(args.world_config)), "agent": args.agent,
                       "agent_config": args.agent_config, "routes": [s.to_dict() for s in specs],
                       "faults": to_dict(faults)}}
    suite = evaluate(jobs, run_route, out, workers=args.workers, progress=not args.quiet, meta=meta)
    keys = {(j.route_id, j.seed) for j in jobs}
    records = [r for r in load_route_records(out) if (r.route_id, r.seed) in keys]
    note = "" if agent_cls.table_row else "  [test fixture: not a results-table row]"
    print(format_table2(suite, f"{args.agent} on {args.suite} (idvs town, highway-env){note}", load_paper_table2()))
    print()
    print(format_route_table(records))
    steps = sum(r.sim_steps for r in records)
    wall = sum(r.wall_s for r in records)
    print(f"\nsim steps/s (closed loop, agent included): {steps / max(wall, 1e-9):.1f} over {steps} steps; "
          f"results: {out / 'results.json'}")
    return 0


def cmd_routes(args: argparse.Namespace) -> int:
    from idvs.sim.routes import interpolate_route
    from idvs.sim.world import lanemap_for

    town, specs = _load_routes(args.suite, args.seeds, args.world_config)
    lm = lanemap_for(town)
    routes = [interpolate_route(town, lm, s) for s in specs]
    for s, r in zip(specs, routes, strict=True):
        sig = sum(j.kind == "signal" for j in r.junctions)
        print(f"{s.route_id:28s} seed {s.seed:6d} {r.length:7.1f} m  signalised {sig}  "
              f"scenarios {''.join(x.kind for x in s.scenarios) or '-':4s} lighting {s.lighting[0].preset:6s} "
              f"tunnel {'yes' if r.tunnels else 'no'}")
    if args.json:
        Path(args.json).write_text(json.dumps([s.to_dict() for s in specs], indent=1))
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
        cv2.imwrite(args.png, img)
        print(f"wrote {args.png}")
    return 0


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
    if args.target == "visibility":
        return _profile_visibility(args)
    raise SystemExit(f"unknown profile target {args.target}")


def _profile_visibility(args: argparse.Namespace) -> int:
    import numpy as np

    from idvs.eval.visibility import load_visibility_config, summarise
    from idvs.eval.visibility_report import format_table, results_dict, write_figure, write_json
    from idvs.eval.visibility_run import VisibilityJob, measure_suite, worst_moments
    from idvs.sensors.rig import load_rig

    if args.every < 1:
        raise ConfigError(f"--every must be >= 1, got {args.every}")
    load_rig(args.rig)  # a bad rig fails before any route runs
    cfg = load_visibility_config()
    _, specs = _load_routes(args.suite, args.seeds, args.world_config)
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

    from idvs.data.collect import collect, load_collect_config

    cfg = load_collect_config(args.config)
    cfg = replace(cfg, recipe=args.recipe or cfg.recipe, rig=args.rig or cfg.rig)
    if args.frames is not None and args.frames < 1:
        raise ConfigError(f"--frames must be >= 1, got {args.frames}")
    collect(Path(args.out), cfg, workers=args.workers, frames=args.frames, seeds=args.seeds,
            max_routes=args.max_routes, world_config=args.world_config, progress=not args.quiet,
            faults=_faults(args.fault))
    return 0


def cmd_data(args: argparse.Namespace) -> int:
    from idvs.data.shards import check_dataset

    frames, problems = check_dataset(Path(args.dir), verify=not args.no_checksum)
    for p in problems:
        print(f"DAMAGED {p}")
    if problems:
        print(f"idvs data check: {len(problems)} damaged file(s) in {args.dir}", file=sys.stderr)
        return 1
    print(f"idvs data check: {args.dir} OK, {frames} frames")
    return 0


def cmd_view_sample(args: argparse.Namespace) -> int:
    from idvs.data.contact import write_contact_sheet

    print(f"wrote {write_contact_sheet(Path(args.dir), args.index, Path(args.out))}")
    return 0


def cmd_view(args: argparse.Namespace) -> int:
    from idvs.control.agent import resolve_agent

    missing = [f"--{n}" for n in ("agent", "route", "out") if getattr(args, n) is None]
    if missing:
        raise ConfigError(f"idvs view: the following arguments are required: {', '.join(missing)} "
                          "(or `idvs view sample DIR --index I --out FILE.png`)")
    from idvs.eval.view import view_route

    resolve_agent(args.agent)
    _, specs = _load_routes(args.suite, args.seeds, args.world_config)
    ids = [s.route_id for s in specs]
    if args.route not in ids:
        try:
            spec = specs[int(args.route)]
        except (ValueError, IndexError):
            raise ConfigError(f"--route {args.route!r}: not a route id or index of suite {args.suite}; ids: {ids}") \
                from None
    else:
        spec = specs[ids.index(args.route)]
    print(json.dumps(view_route(spec, args.agent, Path(args.out), every=args.every, max_steps=args.max_steps)))
    return 0


FAULT_METAVAR = "KIND:SENSOR:ONSET_S:DURATION_S[:PARAM]"
FAULT_HELP = ("sensor fault (repeatable): rgb_black | rgb_frozen | dvs_noise[:rate_hz per px] | "
              "lidar_dropout[:fraction] on a sensor id, e.g. rgb_black:rgb:10:5 (idvs.sensors.faults)")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="idvs", description="InterFuserDVS reimplementation: closed-loop driving "
                                "on a highway-env town with RGB, LiDAR and event cameras.")
    sub = p.add_subparsers(dest="cmd", required=True)

    e = sub.add_parser("eval", help="closed-loop evaluation of an agent on a route suite (Leaderboard 1.0 rules)")
    e.add_argument("--agent", required=True, help="registered agent name (expert, lane_follow) or module:Class")
    e.add_argument("--suite", required=True, help="suite name in configs/routes/ or a path to a suite YAML")
    e.add_argument("--seeds", type=_seeds, default=None, help="comma-separated seeds: the suite's recipe on them")
    e.add_argument("--workers", type=int, default=1, help="routes in parallel, each in its own process")
    e.add_argument("--out", default=None, help="results directory (rerun with the same --out to resume)")
    e.add_argument("--world-config", default=None, help="town/traffic YAML (default configs/town/default.yaml)")
    e.add_argument("--agent-config", default=None, help="passed to agent.setup()")
    e.add_argument("--max-routes", type=int, default=None, help="only the first K routes")
    e.add_argument("--max-steps", type=int, default=None, help="stop each route after N steps (smoke tests)")
    e.add_argument("--fault", action="append", default=[], metavar=FAULT_METAVAR, help=FAULT_HELP)
    e.add_argument("--quiet", action="store_true", help="no progress bar")
    e.set_defaults(fn=cmd_eval)

    r = sub.add_parser("routes", help="list (and draw) the routes of a suite")
    r.add_argument("--suite", required=True)
    r.add_argument("--seeds", type=_seeds, default=None)
    r.add_argument("--world-config", default=None)
    r.add_argument("--png", default=None, help="draw all routes over the town map")
    r.add_argument("--json", default=None, help="write the materialised route specs")
    r.set_defaults(fn=cmd_routes)

    v = sub.add_parser("view", help="top-down video (.mp4/.gif) or PNG strip of one closed-loop drive")
    v.add_argument("--agent", default=None, help="required unless `view sample`")
    v.add_argument("--suite", default="town_short")
    v.add_argument("--route", default=None, help="route id or index within the suite")
    v.add_argument("--seeds", type=_seeds, default=None)
    v.add_argument("--world-config", default=None)
    v.add_argument("--out", default=None, help="output .mp4, .gif or .png")
    v.add_argument("--every", type=int, default=4, help="draw every k-th step")
    v.add_argument("--max-steps", type=int, default=None)
    v.set_defaults(fn=cmd_view)
    vsub = v.add_subparsers(dest="view_what", required=False)
    vs = vsub.add_parser("sample", help="contact sheet of one dataset frame (views, DVS, LiDAR, labels)")
    vs.add_argument("dir", help="dataset directory (with manifest.json)")
    vs.add_argument("--index", type=int, default=0, help="frame index in the dataset")
    vs.add_argument("--out", required=True, help="output .png")
    vs.set_defaults(fn=cmd_view_sample)

    c = sub.add_parser("collect", help="expert drives training routes with noise injection; writes shards")
    c.add_argument("--recipe", default=None, help="collection recipe suite (default from the config: train)")
    c.add_argument("--out", required=True, help="dataset directory (rerun with the same --out to resume)")
    c.add_argument("--workers", type=int, default=1, help="episodes in parallel, each in its own process")
    c.add_argument("--frames", type=int, default=None, help="stop after K saved frames in total")
    c.add_argument("--rig", default=None, help="sensor rig: tiny | paper | YAML path (default from the config)")
    c.add_argument("--config", default=None, help="collection YAML (default configs/data/collect.yaml)")
    c.add_argument("--seeds", type=_seeds, default=None, help="route seeds (default: the recipe's)")
    c.add_argument("--max-routes", type=int, default=None, help="only the first M routes")
    c.add_argument("--world-config", default=None)
    c.add_argument("--fault", action="append", default=[], metavar=FAULT_METAVAR,
                   help=FAULT_HELP + "; added to the rig's own faults")
    c.add_argument("--quiet", action="store_true", help="no progress bar")
    c.set_defaults(fn=cmd_collect)

    d = sub.add_parser("data", help="dataset tools: check")
    dsub = d.add_subparsers(dest="data_cmd", required=True)
    dc = dsub.add_parser("check", help="validate every shard (checksum, keys, shapes); non-zero exit if damaged")
    dc.add_argument("dir")
    dc.add_argument("--no-checksum", action="store_true", help="skip sha256 (structure checks only)")
    dc.set_defaults(fn=cmd_data)

    pr = sub.add_parser("profile", help="measure speed: sim (steps/s), controller (ms per step); visibility: "
                        "which objects RGB and DVS see per lighting condition (idvs.eval.visibility)")
    pr.add_argument("target", choices=["sim", "controller", "visibility"])
    pr.add_argument("--suite", default="town_long")
    pr.add_argument("--steps", type=int, default=2000)
    pr.add_argument("--routes", type=int, default=3)
    pr.add_argument("--seeds", type=_seeds, default=None, help="visibility: the suite's recipe on these seeds")
    pr.add_argument("--max-routes", type=int, default=None, help="visibility: only the first K routes")
    pr.add_argument("--max-steps", type=int, default=None, help="visibility: stop each route after N steps")
    pr.add_argument("--every", type=int, default=5, help="visibility: measure every K-th step (sensors run every step)")
    pr.add_argument("--workers", type=int, default=1, help="visibility: routes in parallel, each in its own process")
    pr.add_argument("--rig", default="tiny", help="visibility: sensor rig (tiny | paper | YAML path)")
    pr.add_argument("--sensors", default=None, help="visibility: camera + DVS preset instead of the rig's (ideal)")
    pr.add_argument("--world-config", default=None, help="visibility: town/traffic YAML")
    pr.add_argument("--json", default=None, help="visibility: write the results JSON here")
    pr.add_argument("--figure", default=None, help="visibility: write the PNG (bars + worst-moment strip) here")
    pr.set_defaults(fn=cmd_profile)
    return p


def main(argv: list[str] | None = None) -> int:
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    args = build_parser().parse_args(argv)
    from idvs.control.agent import AgentError
    from idvs.data.shards import ShardError
    from idvs.sim.routes import RouteError

    try:
        return int(args.fn(args) or 0)
    except (ConfigError, RouteError, AgentError, ShardError) as e:
        print(f"idvs: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
