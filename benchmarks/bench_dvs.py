"""Benchmark EventSimulator.step on a moving-edge scene: median ms per step and event rates.

Scene (same content at every resolution): a background texture (relative radiance 0.05..0.35, a few
sinusoids) scrolling at 1 px/step (ego-motion) and 6 bright bars (radiance +2, log contrast up to
~3.7) with 2-px soft edges translating 1 px/step, at 160 px width (speeds and sizes scale with the
width). The DVS input is ``log(k I + eps)`` with the camera's ``dvs_radiance_scale`` k (day: 50..2350
DVS units, mostly above ``intensity_ref``) or 1000x darker (night: 0.05..2.35 units, a street-lit road).
Variants: the ``ideal`` and ``realistic`` presets (``configs/sensors/dvs.yaml``) and a fixed mix of
explicit arguments. The output line reports the resulting event rate (events per pixel per second).
Steps are 50 ms (20 Hz control). Images are rendered before timing; only ``step`` is timed.

    /work/main/.venv/bin/python benchmarks/bench_dvs.py [--steps 60]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from idvs.sensors.camera import load_camera_config
from idvs.sensors.dvs import EventSimulator, load_dvs_config, log_radiance

STEP_US = 50_000  # [us] 20 Hz control step
SIZES = [(96, 128), (120, 160), (600, 800)]  # (H, W)


def render_scene(h: int, w: int, n_steps: int, radiance_scale: float, seed: int = 0) -> list[np.ndarray]:
    """(n_steps + 1) log images ``log(radiance_scale I + eps)`` (H, W) float32 of the moving-edge scene."""
    rng = np.random.default_rng(seed)
    scale = w / 160.0
    # Background: sum of a few sinusoids, radiance in [0.05, 0.35].
    kx = rng.uniform(2, 12, size=4) * 2 * np.pi / w
    ky = rng.uniform(1, 6, size=4) * 2 * np.pi / h
    ph = rng.uniform(0, 2 * np.pi, size=4)
    y, x = np.mgrid[0:h, 0:w].astype(np.float64)
    bars_x0 = rng.uniform(0, w, size=6)
    bars_w = rng.uniform(4, 12, size=6) * scale
    bars_y = np.sort(rng.uniform(0, h, size=(6, 2)), axis=1)
    edge = 2.0 * scale  # [px] soft edge width
    frames = []
    for k in range(n_steps + 1):
        xs = x + scale * k
        bg = 0.2 + 0.15 * np.mean([np.sin(kx[i] * xs + ky[i] * y + ph[i]) for i in range(4)], axis=0)
        img = bg
        for i in range(6):
            c = (bars_x0[i] + scale * k) % (w + 2 * bars_w[i]) - bars_w[i]
            cover_x = np.clip(np.minimum(x - c, c + bars_w[i] - x) / edge + 0.5, 0.0, 1.0)
            cover_y = ((y >= bars_y[i, 0]) & (y <= bars_y[i, 1])).astype(np.float64)
            img = img + 2.0 * cover_x * cover_y
        frames.append(log_radiance(radiance_scale * img).astype(np.float32))
    return frames


def bench(h: int, w: int, n_steps: int, make, radiance_scale: float) -> dict[str, float]:
    frames = render_scene(h, w, n_steps, radiance_scale)
    sim = make(h, w)
    times, n_events = [], []
    for rep in range(2):  # first pass warms caches; the second is measured
        times, n_events = [], []
        t_base = rep * (n_steps + 1) * STEP_US
        sim.reset(frames[0], t_base)
        for k in range(1, n_steps + 1):
            t0 = time.perf_counter()
            ev = sim.step(frames[k], t_base + k * STEP_US)
            times.append(time.perf_counter() - t0)
            n_events.append(ev.size)
    ms = np.array(times) * 1e3
    ev_step = float(np.mean(n_events))
    return {
        "median_ms": float(np.median(ms)),
        "p90_ms": float(np.percentile(ms, 90)),
        "ev_per_step": ev_step,
        "sim_mev_s": ev_step / (STEP_US * 1e-6) / 1e6,  # event rate of the scene in sim time
        "ev_px_s": ev_step / (STEP_US * 1e-6) / (h * w),  # [events / pixel / s] sim time
        "proc_mev_s": float(np.sum(n_events) / np.sum(times) / 1e6),  # events generated per CPU second
    }


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--steps", type=int, default=60)
    args = parser.parse_args()
    day = load_camera_config().model.dvs_radiance_scale
    ideal, realistic = load_dvs_config("ideal"), load_dvs_config("realistic")
    mix = {"sigma": 0.05, "refractory_us": 1000, "shot_noise_rate_hz": 1.0}
    variants = [
        ("ideal", lambda h, w: EventSimulator.from_config(ideal, h, w), day),
        ("sigma0.05+refr1ms+shot1Hz", lambda h, w: EventSimulator(h, w, **mix), day),
        ("realistic day", lambda h, w: EventSimulator.from_config(realistic, h, w), day),
        ("realistic night", lambda h, w: EventSimulator.from_config(realistic, h, w), day * 1e-3),
    ]
    print(f"EventSimulator.step, moving-edge scene, {STEP_US} us steps, {args.steps} timed steps")
    print(
        f"{'size':>9} {'variant':>26} {'median ms':>10} {'p90 ms':>8} {'ev/step':>9} "
        f"{'scene Mev/s':>12} {'ev/px/s':>8} {'gen Mev/s':>10}"
    )
    for h, w in SIZES:
        for name, make, scale in variants:
            r = bench(h, w, args.steps, make, scale)
            print(
                f"{w:>4}x{h:<4} {name:>26} {r['median_ms']:>10.3f} {r['p90_ms']:>8.3f} "
                f"{r['ev_per_step']:>9.0f} {r['sim_mev_s']:>12.3f} {r['ev_px_s']:>8.2f} "
                f"{r['proc_mev_s']:>10.1f}"
            )


if __name__ == "__main__":
    main()
