"""`idvs profile sim`: world steps per second on a suite's traffic, no sensors, plus actor density."""

from __future__ import annotations

import time

import numpy as np

from idvs.sim.config import load_world_config
from idvs.sim.geometry import wrap_angle
from idvs.sim.routegen import load_suite
from idvs.sim.town import build_town
from idvs.sim.types import Control
from idvs.sim.world import World, lanemap_for


def follow_route(world: World, speed: float = 6.0) -> Control:
    """Privileged pure pursuit along the route at ~`speed` (ignores everything else). Benchmark driver."""
    e = world.ego
    i = min(world.route_index + 7, len(world.route.points) - 1)
    d = world.route.points[i] - e.position
    err = float(wrap_angle(np.arctan2(d[1], d[0]) - e.heading))
    steer = float(np.clip(-1.6 * err, -1.0, 1.0))
    return Control(steer, 0.6 if e.speed < speed else 0.0, 0.0)


def bench_sim(suite: str = "town_long", steps: int = 2000, routes: int = 3) -> str:
    cfg = load_world_config()
    town = build_town(cfg.town)
    specs = load_suite(town, lanemap_for(town), suite)[:routes]
    lines = [f"sim benchmark: suite {suite}, {len(specs)} routes x {steps} steps, no sensors, ego = route follower"]
    rates, veh, peds = [], [], []
    for spec in specs:
        w = World(spec, cfg)
        t0 = time.perf_counter()
        for k in range(steps):
            w.step(follow_route(w))
            if k % 20 == 0:
                t1 = time.perf_counter()
                gt = w.ground_truth(100.0)
                veh.append(int(np.sum(gt.vehicles[:, 7] == 0)))
                peds.append(len(gt.pedestrians))
                t0 += time.perf_counter() - t1  # density bookkeeping is not part of the step cost
        dt = time.perf_counter() - t0
        rates.append(steps / dt)
        lines.append(f"  {spec.route_id:24s} {steps / dt:7.1f} steps/s  ({1000 * dt / steps:.2f} ms/step)")
    lines.append(f"median {np.median(rates):.1f} steps/s; moving vehicles within 100 m: mean {np.mean(veh):.1f}; "
                 f"pedestrians within 100 m: mean {np.mean(peds):.1f}")
    return "\n".join(lines)
