"""When may a forced crossover go? The junction-traffic gate measured against the truth light (issue 13, ours).

A learned light head that believes red at a green line holds the car until the Forced Crossover (§3.7; 25 s in
configs/control/learned.yaml); the crossover then waits for ``cross_clear_steps`` steps with no track crossing
the path ahead (``idvs.control.safety.junction_scene``). Session 21's town_long: 14 of 16 red lights were such
crossovers released at a red. This measures, for a gate "no track crossing faster than S m/s for N s", how often
the release falls in the ego's green with time to clear the line.

``log``: drive a learned agent on a suite (default: the approach routes, training-side data); at the first signal
line it stands at (the truth's governing light within 12 m, speed < 0.3 m/s) hold it ``--stand-s`` seconds under
full brake and record every step: the truth light state, the agent's P(red) + P(yellow), its tracks and the truth
vehicles (ego frame, the truth pose). One pickle per route in ``--out`` (a cache; regenerate with this command).

``sweep``: for every gate (``--speeds`` x ``--clear-s``), with the agent's tracks and with the truth vehicles as
perfect tracks: for each moment ``o`` of a stand (every 1 s from 5 s to the last 15 s) at which the hold's count
could expire, the first later step the gate allows is the release; it is *good* when the truth light is green
there and does not turn red within ``--cross-s`` (the time to reach the line from a stand). Prints and writes
good %, the median wait after ``o`` and the moments with no release before the stand ended.

    python -m paper_repro.crossover_gate log --seeds 5001-5016 --out runs/crossover_gate [--checkpoint PATH]
    python -m paper_repro.crossover_gate sweep runs/crossover_gate --json docs/results/crossover_gate/sweep.json
"""

from __future__ import annotations

import argparse
import json
import pickle
import time
from pathlib import Path

import numpy as np

from idvs.control.config import TrafficRuleConfig
from idvs.control.tracker import TrackSet
from idvs.sim.config import DT

STAND_NEAR_M = 12.0  # [m] a stand counts within this distance of the governing line (truth)
OFFSET_FIRST_S, OFFSET_EVERY_S, TAIL_S = 5.0, 1.0, 15.0  # [s] sweep moments o: from 5 s, every 1 s, to end - 15 s


def _seeds(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        out += list(range(int(a), int(b) + 1)) if b else [int(a)]
    return out


def log(args: argparse.Namespace) -> None:
    from idvs.control.planner import world_to_ego
    from idvs.eval.flight import governing_light
    from idvs.eval.route_runner import sensor_suite, start_agent
    from idvs.eval.run import load_routes
    from idvs.sim.types import Control, VehicleCol
    from idvs.sim.world import World

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cfg, _, specs = load_routes(args.suite, _seeds(args.seeds), None)
    for spec in specs:
        path = out / f"{spec.route_id}.pkl"
        if path.exists():  # resumable: a route already logged is kept
            continue
        wall = time.perf_counter()
        world = World(spec, cfg)
        agent = start_agent(world, args.agent, None, args.checkpoint)
        suite = sensor_suite(agent, world, [], spec.seed)
        rows, stand0 = [], None
        try:
            while world.steps < args.max_s / DT:
                control = agent.run_step(suite.read(), world.t)
                light, light_m = governing_light(world)
                e = world.ego
                if stand0 is None and light and light_m is not None and light_m <= STAND_NEAR_M and e.speed < 0.3:
                    stand0 = world.t
                if stand0 is not None:
                    if world.t - stand0 >= args.stand_s:
                        break
                    control = Control(steer=0.0, throttle=0.0, brake=1.0)
                    ex, ey, yaw = float(e.position[0]), float(e.position[1]), float(e.heading)
                    c, s = np.cos(yaw), np.sin(yaw)
                    rot = np.array([[c, -s], [s, c]])
                    tr = agent.controller_debug().tracks
                    v = world.ground_truth().vehicles
                    vxy = world_to_ego(v[:, [VehicleCol.X, VehicleCol.Y]], ex, ey, yaw)
                    ang = v[:, VehicleCol.YAW] - yaw
                    vv = v[:, VehicleCol.SPEED, None] * np.c_[np.cos(ang), np.sin(ang)]
                    near = np.hypot(vxy[:, 0], vxy[:, 1]) < 45.0
                    rows.append({
                        "t": world.t, "light": light, "light_m": light_m,
                        "p_red": float(agent.last_perception().p_red_or_yellow),
                        "tracks": np.c_[world_to_ego(tr.xy, ex, ey, yaw), tr.v @ rot] if len(tr) else np.zeros((0, 4)),
                        "truth": np.c_[vxy[near], vv[near]],
                    })
                world.step(control)
        finally:
            agent.destroy()
        with open(path.with_suffix(".tmp"), "wb") as f:
            pickle.dump({"route": spec.route_id, "rows": rows}, f)
        path.with_suffix(".tmp").replace(path)
        print(f"{spec.route_id}: {len(rows) * DT:.1f} s stood at a line, {time.perf_counter() - wall:.0f} s wall",
              flush=True)


def crossing_flags(rows: list[dict], key: str, min_speed: float) -> np.ndarray:
    """Per step: a track (or truth vehicle, `key`) crossing the path ahead faster than `min_speed`, by the
    controller's own ``junction_scene`` (ego-frame arrays, so the ego pose is the origin)."""
    from idvs.control.safety import junction_scene

    cfg = TrafficRuleConfig(scene_min_speed=min_speed)
    out = np.zeros(len(rows), bool)
    for k, r in enumerate(rows):
        a = r[key]
        if len(a):
            n = len(a)
            ts = TrackSet(np.arange(n), a[:, :2], a[:, 2:4], np.arctan2(a[:, 3], a[:, 2]), np.full(n, 4.5),
                          np.full(n, 2.0), np.ones(n), np.zeros(n, np.int64))
            out[k] = junction_scene(ts, 0.0, 0.0, 0.0, cfg).crossing
    return out


def gate_outcome(light: np.ndarray, crossing: np.ndarray, clear_steps: int, cross_s: float) -> dict:
    """Good / bad / never releases of the gate over the sweep moments of one stand (module docstring)."""
    run = np.zeros(len(crossing), np.int64)  # consecutive steps without a crosser, as TrafficRules counts them
    c = 0
    for k, x in enumerate(crossing):
        c = 0 if x else c + 1
        run[k] = c
    ok = np.flatnonzero(run >= clear_steps)
    n_cross = int(round(cross_s / DT))
    good = bad = never = 0
    waits = []
    for o in range(int(OFFSET_FIRST_S / DT), len(light) - int(TAIL_S / DT), int(OFFSET_EVERY_S / DT)):
        k = ok[np.searchsorted(ok, o)] if np.searchsorted(ok, o) < len(ok) else None
        if k is None:
            never += 1
            continue
        waits.append((k - o) * DT)
        if light[k] == "G" and not (light[k:k + n_cross] == "R").any():
            good += 1
        else:
            bad += 1
    return {"good": good, "bad": bad, "never": never, "waits": waits}


def sweep(args: argparse.Namespace) -> dict:
    stands = []
    for f in sorted(Path(args.dir).glob("*.pkl")):
        with open(f, "rb") as fh:
            d = pickle.load(fh)
        if len(d["rows"]) * DT >= OFFSET_FIRST_S + TAIL_S + 10.0:
            stands.append(d)
    if not stands:
        raise SystemExit(f"crossover_gate sweep: no logged stands in {args.dir} (run `log` first)")
    result = {"stands": [d["route"] for d in stands], "stood_s": round(sum(len(d["rows"]) for d in stands) * DT, 1),
              "cross_s": args.cross_s, "gates": []}
    for key in ("tracks", "truth"):
        for speed in args.speeds:
            flags = [crossing_flags(d["rows"], key, speed) for d in stands]
            for clear_s in args.clear_s:
                tot = {"good": 0, "bad": 0, "never": 0, "waits": []}
                for d, fl in zip(stands, flags, strict=True):
                    light = np.array([r["light"] for r in d["rows"]])
                    o = gate_outcome(light, fl, int(round(clear_s / DT)), args.cross_s)
                    for k in tot:
                        tot[k] += o[k]
                n = tot["good"] + tot["bad"]
                row = {"source": key, "min_speed": speed, "clear_s": clear_s, "good": tot["good"], "bad": tot["bad"],
                       "never": tot["never"], "good_pct": round(100.0 * tot["good"] / max(n, 1), 1),
                       "wait_median_s": round(float(np.median(tot["waits"])), 2) if tot["waits"] else None}
                result["gates"].append(row)
                print(f"{key:6s} crossers > {speed:3.1f} m/s, clear {clear_s:4.1f} s: good {row['good_pct']:5.1f} % "
                      f"({row['good']}/{n}), wait median {row['wait_median_s']} s, never {row['never']}", flush=True)
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(result, indent=1) + "\n")
    return result


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    lg = sub.add_parser("log")
    lg.add_argument("--suite", default="approach")
    lg.add_argument("--seeds", default="5001-5016")
    lg.add_argument("--agent", default="interfuser_dvs")
    lg.add_argument("--checkpoint", default=None)
    lg.add_argument("--stand-s", type=float, default=75.0, help="[s] held at the line (two signal cycles)")
    lg.add_argument("--max-s", type=float, default=240.0, help="[s] sim time limit per route")
    lg.add_argument("--out", required=True)
    sw = sub.add_parser("sweep")
    sw.add_argument("dir")
    sw.add_argument("--speeds", type=float, nargs="+", default=[1.0, 1.5, 2.0, 3.0])
    sw.add_argument("--clear-s", type=float, nargs="+", default=[2.0, 4.0, 6.0, 8.0, 10.0])
    sw.add_argument("--cross-s", type=float, default=2.5, help="[s] from the release to the line")
    sw.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    log(args) if args.cmd == "log" else sweep(args)


if __name__ == "__main__":
    main()
