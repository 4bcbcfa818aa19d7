"""Benchmark the training Dataset: samples/s through a DataLoader (2 workers by default), shuffled.

Uses the dataset in DIR, or collects a small tiny-rig one there first (``--collect K`` frames). Prints the
dataset size per 1000 frames and samples/s for 0 and N workers (first pass includes each worker's shard
sha256 verification; the steady-state figure is over the following epochs, persistent workers).

    /work/main/.venv/bin/python benchmarks/bench_dataset.py --dir /tmp/idvs_bench_ds [--collect 100] \
        [--workers 2] [--batch 8] [--epochs 3]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import torch
from torch.utils.data import DataLoader

from idvs.data import shards as sh
from idvs.data.collect import load_collect_config
from idvs.data.dataset import DrivingDataset, collate
from idvs.eval.collect_runner import collect


def samples_per_s(ds: DrivingDataset, workers: int, batch: int, epochs: int) -> tuple[float, float]:
    """(first epoch, later epochs) samples/s."""
    dl = DataLoader(ds, batch_size=batch, shuffle=True, num_workers=workers, collate_fn=collate,
                    persistent_workers=workers > 0, generator=torch.Generator().manual_seed(0))
    rates = []
    for _ in range(epochs):
        t0, n = time.perf_counter(), 0
        for b in dl:
            n += len(b.index)
        rates.append(n / (time.perf_counter() - t0))
    later = rates[1:] or rates
    return rates[0], sum(later) / len(later)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--dir", default="/tmp/idvs_bench_ds")
    ap.add_argument("--collect", type=int, default=100, help="frames to collect when DIR has no manifest")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--batch", type=int, default=8)
    ap.add_argument("--epochs", type=int, default=3)
    args = ap.parse_args()
    root = Path(args.dir)
    if not (root / sh.MANIFEST).is_file():
        collect(root, load_collect_config(), workers=1, frames=args.collect, progress=False)
    m = sh.read_manifest(root)
    print(f"dataset {root}: {m['frames']} frames, {m['bytes'] / 1e6:.1f} MB = "
          f"{m['bytes'] / max(m['frames'], 1) * 1000 / 1e6:.1f} MB per 1000 frames (rig {m['rig']['name']})")
    ds = DrivingDataset(root)
    for w in sorted({0, args.workers}):
        first, steady = samples_per_s(ds, w, args.batch, args.epochs)
        print(f"DataLoader workers={w} batch={args.batch}: {steady:.0f} samples/s steady "
              f"(first epoch {first:.0f} samples/s incl. sha256 verification)")


if __name__ == "__main__":
    main()
