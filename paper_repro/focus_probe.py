"""Is the light's colour learnable from the focus view? A small CNN probe, crop vs focus camera, same frames.

    .venv/bin/python -m paper_repro.focus_probe --data DATA --split-from RECORD.json [--epochs 4] [--json OUT]

On a dataset collected with the ``tiny_focus`` rig, every frame whose next signal is within 25 m of its line
(``range_light_label``: the light head's target) is labelled stop (red or yellow) or go (green). Two copies of a
small CNN (3 conv layers, global max pooling -- a lamp is a small blob anywhere in the view) learn that label from
one image each, on the training routes of ``--split-from`` (a checkpoint or run record), and are scored on its
held-out routes:

* ``focus``: the stored ``rgb_focus`` view (the focus camera's 96 px / 36 deg render, area-resized to 64);
* ``crop``: what the ``tiny`` rig's focus view would be on the same frame -- the 32 px centre of the raw 128 x 96
  front, upsampled x2 (the stored 96 px front view is the raw front's centre square at scale 1, so its centre
  32 px are exactly that crop).

Reported per ego state (standing: speed < 0.5 m/s, moving), near (the line <= 10 m ahead) / far, and truth: the
share classified right, and the balanced accuracy (mean of the stop and go recalls). An upper bound on what the
views carry for the binary decision the controller needs, not the light head's accuracy (that head reads every
view through the fused tokens and also predicts ``none``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from idvs.configio import require
from idvs.data.labels import derived_light_label
from idvs.data.shards import SHARD_SUFFIX, camera_roles
from idvs.sensors.rig import RGB, load_rig
from idvs.sim.signals import GREEN, RED, YELLOW
from idvs.train.config import TrainConfig
from paper_repro.light_head import STAND_MPS

RANGE_M = TrainConfig().light_range_m  # [m] the range target's reach (configs/train/tiny_range.yaml: the same 25)
NEAR_M = 10.0  # [m] ego centre to the line: the head <= ~30 m away, the lamp >= 1.3 rendered px in the focus camera


def load(data: str | Path, routes: set[str]) -> dict[str, np.ndarray]:
    """Frames of `routes` with a signal within RANGE_M: focus (n, 64, 64, 3) / crop (n, 32, 32, 3) uint8 views, go
    (n,) bool, speed [m/s], dist [m] to the line."""
    crop_rig = load_rig("tiny")
    raw = camera_roles(crop_rig, RGB)["front"]
    side, n_crop = crop_rig.views.front, crop_rig.views.focus_crop
    require(side == min(raw.width, raw.height), f"focus probe: rig tiny's front view ({side} px) is not its raw "
            f"front's centre square at scale 1 ({raw.width} x {raw.height}): the crop cannot be cut from it")
    out: dict[str, list] = {"focus": [], "crop": [], "go": [], "speed": [], "dist": []}
    for shard in sorted(Path(data).glob(f"*{SHARD_SUFFIX}")):
        route = shard.name.split("__")[0]
        if route not in routes:
            continue
        speed, dist = np.load(shard / "speed.npy"), np.load(shard / "light_dist.npy")
        onehot = derived_light_label("range", np.load(shard / "light_ahead.npy"), dist, speed, 0.0, RANGE_M)
        state = onehot.argmax(1)
        keep = np.isin(state, (RED, YELLOW, GREEN))
        if not keep.any():
            continue
        focus = np.load(shard / "rgb_focus.npy", mmap_mode="r")[keep]
        front = np.load(shard / "rgb_front.npy", mmap_mode="r")[keep]
        c0 = (front.shape[1] - n_crop) // 2
        crop = front[:, c0:c0 + n_crop, c0:c0 + n_crop]
        out["focus"].append(np.asarray(focus))
        out["crop"].append(np.asarray(crop))
        out["go"].append(state[keep] == GREEN)
        out["speed"].append(speed[keep])
        out["dist"].append(dist[keep])
    return {k: np.concatenate(v) for k, v in out.items()}


def _net():
    import torch.nn as nn

    return nn.Sequential(nn.Conv2d(3, 16, 3, padding=1), nn.ReLU(), nn.MaxPool2d(2),
                         nn.Conv2d(16, 32, 3, padding=1), nn.ReLU(), nn.MaxPool2d(2),
                         nn.Conv2d(32, 64, 3, padding=1), nn.ReLU(),
                         nn.AdaptiveMaxPool2d(1), nn.Flatten(), nn.Linear(64, 2))


def _tensor(img: np.ndarray, size: int):
    import torch
    import torch.nn.functional as F

    x = torch.from_numpy(np.ascontiguousarray(img)).permute(0, 3, 1, 2).float() / 255.0
    if x.shape[-1] != size:  # the crop: upsampled to the view size as make_views does (bilinear)
        x = F.interpolate(x, size=(size, size), mode="bilinear", align_corners=False)
    return x


def fit_and_score(train: dict, val: dict, view: str, epochs: int, seed: int = 0, batch: int = 64) -> dict:
    import torch

    torch.manual_seed(seed)
    net = _net()
    opt = torch.optim.Adam(net.parameters(), lr=2e-3)
    y = torch.from_numpy(train["go"].astype(np.int64))
    w = torch.tensor([1.0 / max(1, int((y == 0).sum())), 1.0 / max(1, int((y == 1).sum()))]) * len(y) / 2
    loss_fn = torch.nn.CrossEntropyLoss(weight=w)
    rng = np.random.default_rng(seed)
    size = train["focus"].shape[1]  # the focus view's size; the crop is upsampled to it
    for _ in range(epochs):
        for idx in np.array_split(rng.permutation(len(y)), max(1, len(y) // batch)):
            opt.zero_grad()
            loss_fn(net(_tensor(train[view][idx], size)), y[idx]).backward()
            opt.step()
    net.eval()
    with torch.no_grad():
        pred = np.concatenate([net(_tensor(val[view][i:i + 256], size)).argmax(1).numpy()
                               for i in range(0, len(val["go"]), 256)]).astype(bool)
    right = pred == val["go"]
    standing = val["speed"] < STAND_MPS
    res: dict = {}
    near = val["dist"] <= NEAR_M
    for ego, m in (("standing", standing), ("moving", ~standing), ("near", near), ("far", ~near),
                   ("all", np.ones_like(standing))):
        stop, go = m & ~val["go"], m & val["go"]
        recall = [float(right[s].mean()) if s.any() else float("nan") for s in (stop, go)]
        seen = [x for x in recall if np.isfinite(x)]
        res[ego] = {"n_stop": int(stop.sum()), "n_go": int(go.sum()), "stop_right": round(recall[0], 3),
                    "go_right": round(recall[1], 3),
                    "balanced": round(float(np.mean(seen)), 3) if seen else float("nan")}
    return res


def main(argv: list[str] | None = None) -> None:
    import torch

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", required=True)
    ap.add_argument("--split-from", required=True, help="a checkpoint / run record with routes.train_routes")
    ap.add_argument("--epochs", type=int, default=4)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--json")
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    rec = json.loads(Path(args.split_from).read_text())
    routes = rec.get("routes", rec)
    train, val = load(args.data, set(routes["train_routes"])), load(args.data, set(routes["val_routes"]))
    print(f"{args.data}: {len(train['go'])} train / {len(val['go'])} held-out frames with a signal within "
          f"{RANGE_M:.0f} m (go share {train['go'].mean():.2f} / {val['go'].mean():.2f})")
    res = {"data": str(args.data), "split_from": str(args.split_from), "epochs": args.epochs, "views": {}}
    print("| view | ego | n stop / go | stop right | go right | balanced |\n|---|---|---|---:|---:|---:|")
    for view in ("crop", "focus"):
        r = res["views"][view] = fit_and_score(train, val, view, args.epochs)
        for ego, x in r.items():
            print(f"| {view} | {ego} | {x['n_stop']} / {x['n_go']} | {x['stop_right']:.2f} | {x['go_right']:.2f} "
                  f"| {x['balanced']:.2f} |")
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=1) + "\n")


if __name__ == "__main__":
    main()
