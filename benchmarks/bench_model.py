"""CPU cost of the InterFuser / InterFuserDVS models against the tiny budget.

python benchmarks/bench_model.py [--rounds 3] [--threads 2] [--no-paper] [--json results.json]

Budget for the `tiny` models (2 threads): training >= 20 samples/s (forward + loss + backward + AdamW step,
batch 16) and one batch-1 forward <= 30 ms (p50), for interfuser_tiny and interfuser_dvs_tiny. Inputs are
random `Sample`s at the tiny rig's sizes (RGB front 96, sides 64, focus 64, LiDAR 96, DVS at sensor resolution:
front 96 x 128, sides 72 x 96); the DVS model is run with both ``dvs_geometry`` values: "sensor" (the backbone
sees the sensor's frame) and "view" (mapped onto the RGB views' squares, 96 / 64; the shipped configs).
The paper models get forward timings only (batch 1).

Each round builds every model and measures it (forward: p50 of --fwd-repeats after warm-up; training: the
median of --train-steps steps); the table gives the median over rounds (best round in parentheses),
interleaved so that a burst of load from other processes hits all rows alike. Columns: "folded" = the
Conv-BN-folded inference copy (``fuse_for_inference``), "1 thread" = the plain forward on one thread. The
machine's load average is printed: on a shared machine a descheduled second OpenMP thread stalls every
parallel region, which inflates the 2-thread batch-1 forward most (compare the 1-thread column).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
from dataclasses import replace

import torch

from idvs.models.config import load_model_config
from idvs.models.profile import format_profile, profile_model

TRAIN_BATCH = 16
BUDGET_SAMPLES_PER_S = 20.0
BUDGET_FWD_MS = 30.0
ROWS = [  # (config, dvs_geometry, timed training?)
    ("interfuser_tiny", "-", True),
    ("interfuser_dvs_tiny", "sensor", True),
    ("interfuser_dvs_tiny", "view", True),
    ("interfuser_paper", "-", False),
    ("interfuser_dvs_paper", "view", False),
    ("interfuser_dvs_paper", "sensor", False),
]


def model_config(name: str, dvs: str):
    cfg = load_model_config(name).model
    return cfg if dvs == "-" else replace(cfg, dvs_geometry=dvs)


def run_round(rows: list[tuple[str, str, bool]], threads: int, fwd_repeats: int, train_steps: int,
              ) -> list[dict]:
    out = []
    for name, dvs, train in rows:
        paper = name.endswith("_paper")
        d = profile_model(model_config(name, dvs), batch_size=1, threads=threads,
                          repeats=3 if paper else fwd_repeats, warmup=1 if paper else 3,
                          train_batch_size=TRAIN_BATCH if train else 0, train_repeats=train_steps, fused=not paper,
                          loss_cfg=load_model_config(name).loss)
        d["config"] = name
        if not paper and threads != 1:  # the same forward on one thread: no OpenMP barriers between ops
            one = profile_model(model_config(name, dvs), batch_size=1, threads=1, repeats=fwd_repeats,
                                fused=False)
            d["fwd_1thread_ms"] = one["fwd_ms"]
        out.append(d)
        print(f"  {name} ({dvs}): fwd {d['fwd_ms']['p50']:.1f} ms"
              + (f", {d['train_samples_per_s']:.1f} samples/s" if train else ""), flush=True)
    return out


def over_rounds(rounds: list[list[dict]], i: int, *keys: str) -> list[float]:
    """The value at `keys` of row `i` in every round (absent values skipped)."""
    vals = []
    for r in rounds:
        v = r[i]
        for k in keys:
            v = v.get(k) if isinstance(v, dict) else None
        if v is not None:
            vals.append(v)
    return vals


def table(rounds: list[list[dict]]) -> str:
    """Medians over rounds (best round in parentheses: the least disturbed by other processes)."""
    head = (f"{'model':<21}{'dvs':>7}{'tokens':>7}{'params M':>9}{'GMAC':>7}{'fwd ms (best)':>16}"
            f"{'folded':>7}{'1 thread':>9}{'train/s (best)':>16}{'cpu ms/sample':>14}  budget")
    lines = [head, "-" * len(head)]
    for i, d in enumerate(rounds[0]):
        fwd, sps = over_rounds(rounds, i, "fwd_ms", "p50"), over_rounds(rounds, i, "train_samples_per_s")
        fused, tcpu = over_rounds(rounds, i, "fwd_fused_ms", "p50"), over_rounds(rounds, i, "train_cpu_ms_per_sample")
        one = over_rounds(rounds, i, "fwd_1thread_ms", "p50")
        med = statistics.median
        train = f"{med(sps):.1f} ({max(sps):.1f})" if sps else "-"
        ok = ""
        if d["config"].endswith("_tiny"):
            ok = "ok" if med(fwd) <= BUDGET_FWD_MS and med(sps) >= BUDGET_SAMPLES_PER_S else "MISS"
        lines.append(f"{d['config']:<21}{d['dvs_geometry']:>7}{d['tokens']:>7}{d['params']['total'] / 1e6:>9.2f}"
                     f"{d['macs']['total'] / 1e9:>7.2f}{f'{med(fwd):.1f} ({min(fwd):.1f})':>16}"
                     f"{f'{med(fused):.1f}' if fused else '-':>7}{f'{med(one):.1f}' if one else '-':>9}{train:>16}"
                     f"{f'{med(tcpu):.1f}' if tcpu else '-':>14}  {ok}")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--fwd-repeats", type=int, default=30)
    ap.add_argument("--train-steps", type=int, default=5)
    ap.add_argument("--no-paper", action="store_true", help="skip the paper-size forward timings")
    ap.add_argument("--details", action="store_true", help="print every model's per-component table")
    ap.add_argument("--json", default=None, help="write all rounds' raw results here")
    args = ap.parse_args()
    rows = [r for r in ROWS if not (args.no_paper and r[0].endswith("_paper"))]
    load0 = os.getloadavg()[0]
    print(f"torch {torch.__version__}, {args.threads} threads, {os.cpu_count()} cpus, load average {load0:.2f}")
    rounds = []
    for k in range(max(1, args.rounds)):
        print(f"round {k + 1}/{args.rounds}", flush=True)
        rounds.append(run_round(rows, args.threads, args.fwd_repeats, args.train_steps))
    if args.details:
        for d in rounds[-1]:
            print("\n" + format_profile(d))
    print(f"\nload average {load0:.2f} -> {os.getloadavg()[0]:.2f}; medians over {len(rounds)} round(s); "
          f"budget (tiny): train >= {BUDGET_SAMPLES_PER_S:g} samples/s at batch {TRAIN_BATCH}, "
          f"fwd <= {BUDGET_FWD_MS:g} ms at batch 1\n")
    print(table(rounds))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rounds, f, indent=1)


if __name__ == "__main__":
    main()
