"""Attention per sensor during dynamic manoeuvres vs steady driving: the paper's claim that the DVS-front
tokens get high attention, measured on the shipped InterFuserDVS.

    idvs repro attention --data DIR [--checkpoint checkpoints/interfuser_dvs_tiny.safetensors] [--frames 512]
                         [--out runs/repro]

Frames: `frames` evenly spaced over the dataset (every lighting and route it holds). Per frame, the model's
last-layer attention summed per sensor (``idvs.models.interfuser.attention_summary``, heads averaged):
``encoder`` (the attention every token receives, mean over query tokens) and the decoder's cross-attention
of its waypoint / density / traffic queries; each map's per-sensor shares sum to 1. A frame is *dynamic*
when its expert labels show a manoeuvre: a turn or lane-change command, or the labelled path turning by
>= ``TURN_DEG`` over its 10 waypoints (5 s), or the labelled speed changing by >= ``DV_MPS`` from the
measured speed (braking / pulling away); *steady* otherwise. Reported per class: the mean share per sensor,
the number of frames, and per sensor the dynamic / steady ratio. What "high" means is the reader's call: a
DVS view's share is shown beside its share of the tokens (what uniform attention would give it).
Writes ``attention.md``, ``attention.csv``, ``attention.json`` and ``attention.png`` (grouped bars).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from idvs.configio import ConfigError
from paper_repro.runs import dict_csv

DEFAULT_CHECKPOINT = "checkpoints/interfuser_dvs_tiny.safetensors"
TURN_DEG = 20.0  # [deg] the labelled path's heading change over its waypoints that makes a frame a manoeuvre (ours)
DV_MPS = 2.0  # [m/s] labelled speed change from the measured speed that makes it one (ours)
WAYPOINT_DT = 0.5  # [s] label waypoint spacing in time (idvs.data.labels)
MAPS = ("encoder", "decoder/waypoints", "decoder/density", "decoder/traffic")


def is_dynamic(command: int, waypoints: np.ndarray, speed: float) -> bool:
    """The manoeuvre rule of the module doc, from one frame's labels: (10, 2) ego-frame waypoints [m]."""
    from idvs.sim.types import RoadOption

    if command in (int(RoadOption.LEFT), int(RoadOption.RIGHT), int(RoadOption.CHANGELANELEFT),
                   int(RoadOption.CHANGELANERIGHT)):
        return True
    wp = np.concatenate([np.zeros((1, 2)), np.asarray(waypoints, float)])
    seg = np.diff(wp, axis=0)
    moving = np.hypot(seg[:, 0], seg[:, 1]) > 0.05
    if moving.sum() >= 2:
        h = np.unwrap(np.arctan2(seg[moving, 1], seg[moving, 0]))
        if abs(math.degrees(h[-1] - h[0])) >= TURN_DEG:
            return True
    v_first = float(np.hypot(*seg[0])) / WAYPOINT_DT
    v_last = float(np.hypot(*seg[-1])) / WAYPOINT_DT
    return max(abs(v_first - speed), abs(v_last - speed)) >= DV_MPS


def measure(data: str | Path, checkpoint: str | Path | None = None, frames: int = 512, batch: int = 8,
            threads: int = 1) -> dict:
    """Run the model over `frames` frames of `data` with attention on; per-class mean shares per sensor."""
    import torch

    from idvs.configio import REPO_ROOT
    from idvs.data.dataset import DrivingDataset, collate
    from idvs.data.shards import sha256_file
    from idvs.sensors.provenance import git_commit
    from idvs.train.trainer import load_checkpoint

    ck = Path(checkpoint or DEFAULT_CHECKPOINT)
    ck = ck if ck.exists() or ck.is_absolute() else REPO_ROOT / ck
    model, _, weights = load_checkpoint(ck)
    ds = DrivingDataset(data, with_events=True)
    if len(ds) == 0:
        raise ConfigError(f"{data}: no frames")
    idx = np.unique(np.linspace(0, len(ds) - 1, min(frames, len(ds))).round().astype(int))
    per: dict[str, list[dict[str, float]]] = {"steady": [], "dynamic": []}
    sources: list[str] = []
    token_share: dict[str, float] = {}
    old = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        with torch.no_grad():
            for k in range(0, len(idx), batch):
                samples = [ds[int(i)] for i in idx[k:k + batch]]
                b = collate(samples)
                if hasattr(model, "prepare_batch"):
                    b = model.prepare_batch(b)
                out = model(b, return_attention=True)
                att = out.attention
                if att is None:
                    raise ConfigError(f"{weights}: this model reports no attention (return_attention)")
                if not sources:
                    _, layout = model.tokenizer(model.feature_maps(b))  # the real token layout of these inputs
                    sources = [src.name for src in layout.sources]
                    # uniform attention's share: the sensor's token count over all tokens
                    token_share = {src.name: (src.stop - src.start) / layout.n_tokens for src in layout.sources}
                for j, s in enumerate(samples):
                    cls = "dynamic" if is_dynamic(int(s.command), s.waypoints.numpy(), float(s.speed)) else "steady"
                    per[cls].append({f"{m}/{src}": float(att[f"{m}/{src}"][j]) for m in MAPS for src in sources
                                     if f"{m}/{src}" in att})
    finally:
        torch.set_num_threads(old)
    summary = {cls: {key: float(np.mean([r[key] for r in rows])) for key in rows[0]} if rows else {}
               for cls, rows in per.items()}
    return {"checkpoint": {"path": str(weights), "sha256": sha256_file(weights)}, "data": str(data),
            "frames": int(len(idx)), "n": {c: len(r) for c, r in per.items()}, "sources": sources,
            "token_share": token_share, "mean_share": summary, "commit": git_commit(),
            "rule": {"turn_deg": TURN_DEG, "dv_mps": DV_MPS}}


def rows(d: dict) -> list[dict]:
    out = []
    for m in MAPS:
        for s in d["sources"]:
            key = f"{m}/{s}"
            st, dy = d["mean_share"].get("steady", {}).get(key), d["mean_share"].get("dynamic", {}).get(key)
            if st is None and dy is None:
                continue
            out.append({"map": m, "sensor": s, "uniform": d["token_share"].get(s), "steady": st, "dynamic": dy,
                        "dynamic_over_steady": (dy / st) if st and dy is not None else None})
    return out


def markdown(d: dict) -> str:
    def f(x, fmt=".3f"):
        return "-" if x is None else f"{x:{fmt}}"

    lines = [f"Attention share per sensor, {d['frames']} frames of {d['data']} ({d['n']['steady']} steady, "
             f"{d['n']['dynamic']} dynamic), checkpoint {d['checkpoint']['sha256'][:12]}, commit {d['commit']}.", "",
             "| map | sensor | uniform (token share) | steady | dynamic | dynamic / steady |",
             "|---|---|---|---|---|---|"]
    lines += [f"| {r['map']} | {r['sensor']} | {f(r['uniform'])} | {f(r['steady'])} | {f(r['dynamic'])} | "
              f"{f(r['dynamic_over_steady'], '.2f')} |" for r in rows(d)]
    lines += ["", f"dynamic: a turn / lane-change command, the labelled path turning >= {d['rule']['turn_deg']:g} deg, "
              f"or the labelled speed >= {d['rule']['dv_mps']:g} m/s off the measured one; steady: the rest."]
    return "\n".join(lines) + "\n"


def figure(d: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    maps = [m for m in MAPS if any(r["map"] == m for r in rows(d))]
    fig, axes = plt.subplots(1, len(maps), figsize=(4 * len(maps), 4), sharey=True, squeeze=False)
    for ax, m in zip(axes[0], maps, strict=True):
        rs = [r for r in rows(d) if r["map"] == m]
        x = np.arange(len(rs))
        ax.bar(x - 0.27, [r["uniform"] or 0 for r in rs], 0.27, label="uniform", color="0.75")
        ax.bar(x, [r["steady"] or 0 for r in rs], 0.27, label="steady")
        ax.bar(x + 0.27, [r["dynamic"] or 0 for r in rs], 0.27, label="dynamic")
        ax.set_xticks(x, [r["sensor"] for r in rs], rotation=45, ha="right")
        ax.set_title(m)
        ax.grid(axis="y", alpha=0.3)
    axes[0][0].set_ylabel("attention share")
    axes[0][0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def write(d: dict, out_dir: str | Path) -> dict[str, Path]:
    from idvs.fsio import atomic_write_text

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"md": out / "attention.md", "csv": out / "attention.csv", "json": out / "attention.json",
             "png": out / "attention.png"}
    atomic_write_text(paths["md"], markdown(d))
    atomic_write_text(paths["csv"], dict_csv(rows(d), ["map", "sensor", "uniform", "steady", "dynamic",
                                                       "dynamic_over_steady"]))
    atomic_write_text(paths["json"], json.dumps(d, indent=1) + "\n")
    figure(d, paths["png"])
    return paths
