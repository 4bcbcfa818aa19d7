"""Latency of one HybridController.step (goal < 1 ms p95, App. B).

python benchmarks/bench_controller.py --steps 500 --seed 0
"""

from __future__ import annotations

import argparse
import json

from idvs.control.config import load_controller_config
from idvs.control.profile import profile_controller


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=500)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--config", default=None, help="controller YAML (default configs/control/default.yaml)")
    args = ap.parse_args()
    result = profile_controller(
        n_steps=args.steps, seed=args.seed, config=load_controller_config(args.config)
    )
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
