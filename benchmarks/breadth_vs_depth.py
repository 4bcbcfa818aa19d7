"""Breadth or depth of training data at the same frame count and training time (issue 12, "Data for it").

    python benchmarks/breadth_vs_depth.py --breadth data/breadth --depth data/depth --work runs/bvd \
        [--model interfuser_tiny] [--epochs 5] [--json docs/results/breadth_vs_depth.json]

- depth: the dataset of configs/data/collect_depth.yaml (8 routes, 2 episodes each, 10 Hz, 300 frames per
  episode);
- breadth: a subset of the breadth dataset (configs/data/collect_breadth.yaml, 5 Hz, 150 frames per episode)
  with ONE episode from each of as many of its training routes as give the depth dataset's frame count
  (``shards.write_subset``: links, no copy); the two lighting episodes of successive routes alternate so
  that the presets stay balanced;
- both train the same model with the `tiny` train config (all frames: no validation split of their own)
  for the same number of epochs, hence the same number of steps; then both are scored open loop
  (``idvs.train.openloop.evaluate``) on the same held-out routes: the validation routes of the breadth
  dataset's default route split, which neither training set contains (the script checks this by route seed).

Resumable: a run with a summary is reused, a run with a state is resumed. Prints one markdown table.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path

from idvs.data import shards as sh
from idvs.data.dataset import DrivingDataset
from idvs.train.config import load_train_config
from idvs.train.openloop import evaluate
from idvs.train.split import split_dataset
from idvs.train.trainer import STATE, SUMMARY, train

COLUMNS = ("ade_m", "fde_m", "traffic_light_acc", "stop_sign_f1", "junction_f1", "vehicle_precision",
           "vehicle_recall", "pedestrian_precision", "pedestrian_recall")


def route_seed(ep: dict) -> int:
    return int(ep["route_seed"])


def breadth_subset(breadth: Path, out: Path, frames: int, exclude_seeds: set[int]) -> tuple[dict, list[str]]:
    """Write (or reuse) the breadth subset; returns its manifest and the held-out validation routes."""
    ds = DrivingDataset(breadth)
    tc = load_train_config("tiny")
    split = split_dataset(ds, tc.split)
    val_routes = list(split.val_routes)
    if (out / sh.MANIFEST).is_file():
        return sh.read_manifest(out), val_routes
    m = ds.manifest
    by_route: dict[str, list[str]] = {}
    for e in split.train_episodes:
        by_route.setdefault(m["episodes"][e]["route"]["route_id"], []).append(e)
    chosen, total = [], 0
    for i, r in enumerate(sorted(by_route)):
        if total >= frames:
            break
        eps = sorted(by_route[r])
        e = eps[i % len(eps)]
        chosen.append(e)
        total += m["episodes"][e]["frames"]
    val_seeds = {route_seed(m["episodes"][e]) for e in split.val_episodes}
    if val_seeds & exclude_seeds:
        raise SystemExit(f"the depth data drives validation routes (seeds {sorted(val_seeds & exclude_seeds)})")
    return sh.write_subset(breadth, out, chosen), val_routes


def run(model: str, data: Path, out: Path, epochs: int) -> dict:
    if (out / SUMMARY).is_file():
        s = json.loads((out / SUMMARY).read_text())
        if s.get("status") == "finished":
            return s
    tc = load_train_config("tiny")
    tc = replace(tc, epochs=epochs, split=replace(tc.split, val_fraction=0.0, val_routes=()))
    return train(model, tc, data, out, resume=(out / STATE).is_file())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--breadth", type=Path, required=True)
    ap.add_argument("--depth", type=Path, required=True)
    ap.add_argument("--work", type=Path, required=True, help="subset and run directories go here")
    ap.add_argument("--model", default="interfuser_tiny")
    ap.add_argument("--epochs", type=int, default=5)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    depth_m = sh.read_manifest(args.depth)
    depth_seeds = {route_seed(e) for e in depth_m["episodes"].values()}
    sub_m, val_routes = breadth_subset(args.breadth, args.work / "breadth_subset", int(depth_m["frames"]),
                                       depth_seeds)
    data = {"breadth": (args.work / "breadth_subset", sub_m), "depth": (args.depth, depth_m)}
    rows = {}
    for name, (root, m) in data.items():
        s = run(args.model, root, args.work / f"run_{name}", args.epochs)
        res = evaluate(args.work / f"run_{name}", args.breadth, routes=val_routes, batch_size=16)
        routes = {e["route"]["route_id"] for e in m["episodes"].values()}
        rows[name] = {"frames": int(m["frames"]), "episodes": len(m["episodes"]), "routes": len(routes),
                      "save_hz": m.get("save_hz"), "steps": s["steps"], "train_s": s["train_s"],
                      "samples_per_s": s["samples_per_s"], "val_frames": res["overall"]["frames"],
                      "overall": res["overall"], "per_lighting": res["per_lighting"]}
    head = "| data | routes | episodes | frames | Hz | steps | train s | " + " | ".join(COLUMNS) + " |"
    lines = [head, "|---" * (7 + len(COLUMNS)) + "|"]
    for name, r in rows.items():
        cells = [f"{r['overall'].get(c):.3f}" if r["overall"].get(c) is not None else "-" for c in COLUMNS]
        lines.append(f"| {name} | {r['routes']} | {r['episodes']} | {r['frames']} | {r['save_hz']:g} | {r['steps']} "
                     f"| {r['train_s']:.0f} | " + " | ".join(cells) + " |")
    print(f"validation: {len(val_routes)} held-out breadth routes, {rows['breadth']['val_frames']} frames")
    print("\n".join(lines))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"model": args.model, "epochs": args.epochs, "val_routes": val_routes,
                                         "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
