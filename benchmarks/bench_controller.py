"""Latency of one HybridController.step (goal < 1 ms p95, App. B).

python benchmarks/bench_controller.py --steps 500 --seed 0 [--repeat 5]

With --repeat N the sequence is timed N times (fresh controller each) and the median of every statistic
is reported, which is steadier on a shared CPU.
"""

from __future__ import annotations

import argparse
import json
import statistics

from idvs.control.config import load_controller_config
from idvs.control.profile import profile_controller


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=500)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--config", default=None, help="controller YAML (default configs/control/default.yaml)")
    ap.add_argument("--repeat", type=int, default=1, help="time the sequence N times, report medians")
    args = ap.parse_args()
    cfg = load_controller_config(args.config)
    runs = [profile_controller(n_steps=args.steps, seed=args.seed, config=cfg) for _ in range(max(1, args.repeat))]
    result = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
    if len(runs) > 1:
        result["repeats"] = float(len(runs))
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
