"""Latency of one ``HybridController.step`` on a synthetic sequence (goal: < 1 ms p95, App. B).

``profile_controller`` is what ``idvs profile controller`` calls; ``benchmarks/bench_controller.py`` is a
standalone wrapper.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from idvs.control.config import ControllerConfig, load_controller_config
from idvs.control.controller import HybridController
from idvs.control.perception import (
    DENSITY_R,
    N_WAYPOINTS,
    Perception,
    objects_to_density,
)
from idvs.control.planner import Command, world_to_ego
from idvs.sim.config import DT
from idvs.sim.types import EgoState


@dataclass(frozen=True)
class SyntheticStep:
    perception: Perception
    ego: EgoState
    target_ego: np.ndarray  # (2,) [m]
    command: Command


def synthetic_sequence(
    n_steps: int = 500, seed: int = 0, min_objects: int = 5, max_objects: int = 15
) -> list[SyntheticStep]:
    """Ego driving a gentle curve at ~5 m/s among 5-15 objects moving at constant velocity.

    Objects that leave the density map's footprint respawn inside it, so every frame's density map holds
    ``min_objects``..``max_objects`` objects (with detection probabilities in [0.5, 1]).
    """
    rng = np.random.default_rng(seed)
    n_obj = int(rng.integers(min_objects, max_objects + 1))
    ego_x, ego_y, yaw, speed, yaw_rate = 0.0, 0.0, 0.0, 5.0, 0.02

    def spawn(k: int) -> np.ndarray:  # (k, 6) world [x, y, vx, vy, length, width]
        ex = rng.uniform(2.0, DENSITY_R - 2.0, k)
        ey = rng.uniform(-DENSITY_R / 2 + 1.0, DENSITY_R / 2 - 1.0, k)
        c, s = np.cos(yaw), np.sin(yaw)
        wx, wy = ego_x + c * ex - s * ey, ego_y + s * ex + c * ey
        h = rng.uniform(-np.pi, np.pi, k)
        v = rng.uniform(0.0, 6.0, k)
        ped = rng.random(k) < 0.3
        length = np.where(ped, 0.6, rng.uniform(3.5, 5.5, k))
        width = np.where(ped, 0.6, rng.uniform(1.6, 2.2, k))
        return np.stack([wx, wy, v * np.cos(h), v * np.sin(h), length, width], axis=1)

    objs = spawn(n_obj)
    out: list[SyntheticStep] = []
    for step in range(n_steps):
        ego_xy = world_to_ego(objs[:, :2], ego_x, ego_y, yaw)
        outside = (
            (ego_xy[:, 0] < 0.5)
            | (ego_xy[:, 0] > DENSITY_R - 0.5)
            | (np.abs(ego_xy[:, 1]) > DENSITY_R / 2 - 0.5)
        )
        if outside.any():
            objs[outside] = spawn(int(outside.sum()))
            ego_xy = world_to_ego(objs[:, :2], ego_x, ego_y, yaw)
        heading = np.arctan2(objs[:, 3], objs[:, 2]) - yaw
        obj = np.stack(
            [
                ego_xy[:, 0],
                ego_xy[:, 1],
                heading,
                objs[:, 4],
                objs[:, 5],
                np.linalg.norm(objs[:, 2:4], axis=1),
                rng.uniform(0.5, 1.0, n_obj),
            ],
            axis=1,
        )
        density = objects_to_density(obj)
        s = np.arange(1, N_WAYPOINTS + 1) * speed * 0.5
        wp = np.stack([s * np.cos(yaw_rate * s), s * np.sin(yaw_rate * s)], axis=1).astype(np.float32)
        tl = np.array([0.0, 0.0, 0.1, 0.9], np.float32)
        perception = Perception(waypoints=wp, traffic_light=tl, stop_sign=0.0, junction=0.1, density=density)
        ego = EgoState(x=ego_x, y=ego_y, yaw=yaw, speed=speed, steer_angle=0.0, t=step * DT)
        out.append(SyntheticStep(perception, ego, wp[-1].astype(np.float64), Command.LANEFOLLOW))
        ego_x += speed * np.cos(yaw) * DT
        ego_y += speed * np.sin(yaw) * DT
        yaw += yaw_rate * speed * DT
        objs[:, 0:2] += objs[:, 2:4] * DT
    return out


def profile_controller(
    n_steps: int = 500, seed: int = 0, config: ControllerConfig | None = None, warmup: int = 20
) -> dict[str, float]:
    """p50 / p95 / mean / max latency [ms] of ``HybridController.step`` over a synthetic sequence.

    The sequence is generated before timing; ``warmup`` extra steps run first and are not counted.
    """
    cfg = config if config is not None else load_controller_config()
    seq = synthetic_sequence(n_steps + warmup, seed)
    ctrl = HybridController(cfg)
    times = np.empty(n_steps)
    n_tracks = np.empty(n_steps)
    rules: dict[str, int] = {}
    for k, s in enumerate(seq):
        t0 = time.perf_counter()
        _, dbg = ctrl.step(s.perception, s.ego, s.target_ego, s.command)
        t1 = time.perf_counter()
        if k >= warmup:
            times[k - warmup] = (t1 - t0) * 1e3
            n_tracks[k - warmup] = len(dbg.tracks)
            rules[dbg.rule.value] = rules.get(dbg.rule.value, 0) + 1
    result = {
        "n_steps": float(n_steps),
        "p50_ms": float(np.percentile(times, 50)),
        "p95_ms": float(np.percentile(times, 95)),
        "mean_ms": float(times.mean()),
        "max_ms": float(times.max()),
        "mean_tracks": float(n_tracks.mean()),
    }
    result.update({f"rule_{k}_steps": float(v) for k, v in sorted(rules.items())})
    return result
