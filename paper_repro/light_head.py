"""The traffic-light head open loop: what each model says per true light state, standing vs moving.

    .venv/bin/python -m paper_repro.light_head --data DIR [--checkpoint A.safetensors ...] [--every 4]
                                               [--split val|train|all] [--label line|braking|range] [--json OUT]

Closed loop the learned agents run red lights they approach (P(red) ~0 while moving towards a red) and stand at
green ones they believe red (P(red) 0.92 for 25 s, the flight recorder of town_long route 0). This measures
the head on the dataset's frames: per true label (red / yellow / green / none) and ego state (standing:
speed < 0.5 m/s, moving), the frame count and the mean P(red) + P(yellow) (what §3.7's 0.7 threshold reads),
the share above 0.7, and the share with P(green) > 0.5 and P(none) > 0.5. The labels are the collector's
(idvs.data.labels: a light "affects" the ego within LIGHT_RANGE_M = 6 m before its stop line). ``--split val``
keeps the routes the checkpoint's record lists outside its training routes (its held-out split); ``--label
braking`` / ``range`` score against another target (idvs.data.labels.braking_light_label: the next signal's
state within 6 m + v^2 / (2 x 2.5 m/s^2) of its line; range_light_label: within 25 m; datasets from session 15
on); with
``--split-from RECORD.json`` every checkpoint is measured on the split of that one record (a fine-tuned model
and its parent on the same held-out frames). A model with the focus light path (``light_focus``,
idvs.models.heads.FocusLightHead) also gets the path's own mean logits (red, yellow, green, none) per row -- what
it adds to the traffic query's -- and the query's beside them. Every table ends with the AUC of P(R+Y) between
true red and true green frames, standing and moving (how well the head tells them apart at any threshold).

``--colour R0 R1 C0 C1`` measures no model: a hand colour feature of the focus view's window rows R0:R1, columns
C0:C1 (the max of R - max(G, B) minus the max of G - R, uint8 levels) and its red-vs-green AUC per lighting
preset -- what the pixels carry, for comparison with the learned heads (issue 13, session 23).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

STATES = ("red", "yellow", "green", "none")
STAND_MPS = 0.5  # [m/s] (idvs.eval.stops.STOP_SPEED_MPS)
SHIPPED = ("checkpoints/interfuser_tiny.safetensors", "checkpoints/interfuser_dvs_tiny.safetensors",
           "checkpoints/snn_aft_tiny.safetensors")


def measure(data: str | Path, checkpoint: str | Path, every: int = 4, split: str = "all", batch: int = 16,
            threads: int = 1, split_from: str | Path | None = None, label: str = "line") -> dict:
    """The table (module doc) of one checkpoint on `data`; `split` by the training routes of the record
    `split_from` (default: the checkpoint's own, <checkpoint>.json)."""
    import torch

    from idvs.data.dataset import DrivingDataset, collate
    from idvs.train.trainer import load_checkpoint

    ck = Path(checkpoint)
    model, _, _ = load_checkpoint(ck)
    model.eval()
    rec_path = Path(split_from) if split_from else ck.with_suffix(".json")
    train = set(json.loads(rec_path.read_text()).get("routes", {}).get("train_routes", [])) \
        if rec_path.exists() else set()
    ds = DrivingDataset(data, with_events=True, light_label=label)
    idx = list(range(0, len(ds), every))
    if split != "all":
        if not train:
            raise SystemExit(f"--split {split}: {rec_path} lists no training routes")

        def route_of(i: int) -> str:  # shard directories are named <route_id>__<lighting>__t<seed>.pNNN.shard
            return ds.shards[ds.locate(i)[0]].file.split("__")[0]

        idx = [i for i in idx if (route_of(i) in train) == (split == "train")]
    rows: list[tuple[int, float, np.ndarray, np.ndarray, np.ndarray]] = []
    path = getattr(getattr(model, "heads", None), "focus_light", None)  # the focus light path, if the model has one
    old = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        with torch.no_grad():
            for k in range(0, len(idx), batch):
                samples = [ds[i] for i in idx[k:k + batch]]
                b = collate(samples)
                if hasattr(model, "prepare_batch"):
                    b = model.prepare_batch(b)
                logits = model(b).traffic_light.float()
                p = torch.softmax(logits, -1).numpy()
                f = path(b.rgb_focus).float() if path is not None else torch.full_like(logits, float("nan"))
                rows += [(int(np.argmax(s.traffic_light.numpy())), float(s.speed), p[j], f[j].numpy(),
                          (logits - f)[j].numpy(), int(s.lighting)) for j, s in enumerate(samples)]
    finally:
        torch.set_num_threads(old)
    cells = []
    for c, name in enumerate(STATES):
        for standing in (True, False):
            sel = [r for r in rows if r[0] == c and (r[1] < STAND_MPS) == standing]
            P = np.array([r[2] for r in sel]).reshape(-1, 4)
            ry = P[:, 0] + P[:, 1]
            cells.append({"truth": name, "ego": "standing" if standing else "moving", "n": len(sel),
                          "mean_p_red_yellow": float(ry.mean()) if len(sel) else None,
                          "share_red_seen": float(np.mean(ry > 0.7)) if len(sel) else None,
                          "share_green": float(np.mean(P[:, 2] > 0.5)) if len(sel) else None,
                          "share_none": float(np.mean(P[:, 3] > 0.5)) if len(sel) else None})
            if path is not None:  # the focus path's logits and the query's (the rest of the sum), means over the row
                cells[-1]["focus_logits"] = np.mean([r[3] for r in sel], 0).round(3).tolist() if sel else None
                cells[-1]["query_logits"] = np.mean([r[4] for r in sel], 0).round(3).tolist() if sel else None
    from idvs.data.shards import LIGHTING_NAMES

    def red_vs_green(sel: list) -> dict[str, float | None]:  # how well P(R+Y) tells a red from a green per ego
        out = {}                                             # state, whatever the threshold (0.5: chance)
        for standing in (True, False):
            red = [r[2][0] + r[2][1] for r in sel if r[0] == 0 and (r[1] < STAND_MPS) == standing]
            green = [r[2][0] + r[2][1] for r in sel if r[0] == 2 and (r[1] < STAND_MPS) == standing]
            out["standing" if standing else "moving"] = rank_auc(red, green)
        return out

    auc = red_vs_green(rows)
    auc_lighting = {name: red_vs_green([r for r in rows if r[5] == k]) for k, name in enumerate(LIGHTING_NAMES)
                    if any(r[5] == k for r in rows)}
    return {"checkpoint": str(ck), "data": str(data), "every": every, "split": split, "label": label,
            "frames": len(rows), "auc_red_vs_green": auc,
            "auc_by_lighting": auc_lighting,
            "split_from": str(rec_path) if split != "all" else None, "cells": cells}


def rank_auc(pos: list[float], neg: list[float]) -> float | None:
    """P(a random `pos` score > a random `neg` one), ties counting half (the Mann-Whitney U / area under the ROC
    curve); None where either side is empty."""
    if not pos or not neg:
        return None
    a, b = np.asarray(pos, float)[:, None], np.asarray(neg, float)[None, :]
    return float(np.mean(a > b) + 0.5 * np.mean(a == b))


def colour(data: str | Path, window: tuple[int, int, int, int] | None = None, every: int = 4, split: str = "all",
           split_from: str | Path | None = None, label: str = "range") -> dict:
    """The hand colour feature (module doc) on `data`'s focus views: the red-vs-green AUC, standing and moving, over
    all frames and per lighting preset (idvs.data.shards.LIGHTING_NAMES), with the frame counts."""
    from idvs.control.config import LampCheckConfig
    from idvs.control.lamp_check import read_lamp
    from idvs.data.dataset import DrivingDataset
    from idvs.data.shards import LIGHTING_NAMES

    ds = DrivingDataset(data, with_events=False, light_label=label)
    train = set(json.loads(Path(split_from).read_text()).get("routes", {}).get("train_routes", [])) \
        if split_from else set()
    if split != "all" and not train:
        raise SystemExit(f"--split {split}: needs --split-from with training routes")
    r0, r1, c0, c1 = window or (0, 10 ** 6, 0, 10 ** 6)
    rows = []  # (truth, standing, lighting, feature)
    for i in range(0, len(ds), every):
        if split != "all" and (ds.shards[ds.locate(i)[0]].file.split("__")[0] in train) != (split == "train"):
            continue
        s = ds[i]
        truth = int(np.argmax(s.traffic_light.numpy()))
        if truth not in (0, 2):  # red, green
            continue
        img = ds.norm.rgb_inverse(s.rgb_focus)
        h, w = img.shape[:2]
        peaks = read_lamp(img, LampCheckConfig(window=(r0, min(r1, h), c0, min(c1, w))))
        rows.append((truth, float(s.speed) < STAND_MPS, int(s.lighting), peaks.red - peaks.green))
    groups: dict[str, dict] = {}
    for name in ("all",) + LIGHTING_NAMES:
        sel = [r for r in rows if name == "all" or LIGHTING_NAMES[r[2]] == name]
        if not sel:
            continue
        g = {}
        for ego, standing in (("standing", True), ("moving", False)):
            red = [r[3] for r in sel if r[0] == 0 and r[1] == standing]
            green = [r[3] for r in sel if r[0] == 2 and r[1] == standing]
            g[ego] = {"n_red": len(red), "n_green": len(green), "auc": rank_auc(red, green)}
        groups[name] = g
    return {"data": str(data), "window": list(window) if window else None, "every": every, "split": split,
            "label": label, "frames": len(rows), "groups": groups}


def markdown(results: list[dict]) -> str:
    lines = []
    for r in results:
        of = f" of {Path(r['split_from']).name}" if r.get("split_from") else ""
        path = any("focus_logits" in c for c in r["cells"])
        lines += [f"{Path(r['checkpoint']).stem} on {r['data']} ({r['frames']} frames, every {r['every']}th, "
                  f"split {r['split']}{of}, {r.get('label', 'line')} label)", "",
                  "| truth | ego | n | mean P(R+Y) | P(R+Y) > 0.7 | P(G) > 0.5 | P(none) > 0.5 |"
                  + (" focus path logits R / Y / G / N | query logits R / Y / G / N |" if path else ""),
                  "|---|---|---:|---:|---:|---:|---:|" + ("---|---|" if path else "")]

        def show(v: list[float] | None) -> str:
            return " / ".join(f"{x:+.2f}" for x in v) if v else "-"

        for c in r["cells"]:
            extra = f" {show(c.get('focus_logits'))} | {show(c.get('query_logits'))} |" if path else ""
            if not c["n"]:
                lines.append(f"| {c['truth']} | {c['ego']} | 0 | - | - | - | - |" + extra)
                continue
            lines.append(f"| {c['truth']} | {c['ego']} | {c['n']} | {c['mean_p_red_yellow']:.2f} | "
                         f"{c['share_red_seen']:.2f} | {c['share_green']:.2f} | {c['share_none']:.2f} |" + extra)
        auc = r.get("auc_red_vs_green") or {}
        if auc:
            def show_auc(a: dict) -> str:
                return ", ".join(f"{k} {'-' if v is None else f'{v:.2f}'}" for k, v in a.items())
            lines.append("AUC of P(R+Y), red vs green: " + show_auc(auc) + "".join(
                f"; {name}: {show_auc(a)}" for name, a in (r.get("auc_by_lighting") or {}).items()))
        lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", required=True)
    ap.add_argument("--checkpoint", nargs="+", default=list(SHIPPED))
    ap.add_argument("--every", type=int, default=4)
    ap.add_argument("--split", choices=["all", "train", "val"], default="all")
    ap.add_argument("--split-from", default=None, help="the record (JSON) whose training routes define --split "
                    "for every checkpoint (default: each checkpoint's own)")
    ap.add_argument("--label", choices=["line", "braking", "range"], default="line",
                    help="the truth: the stored 6 m label (line), the braking-distance target (braking) or the "
                         "state within 25 m of the line (range)")
    ap.add_argument("--json", default=None)
    ap.add_argument("--colour", type=int, nargs=4, default=None, metavar=("R0", "R1", "C0", "C1"),
                    help="no model: the hand colour feature's AUC over this window of the focus view (module doc)")
    a = ap.parse_args(argv)
    if a.colour:
        c = colour(a.data, tuple(a.colour), a.every, a.split, a.split_from, a.label)
        print(f"colour feature, window rows {a.colour[0]}:{a.colour[1]} cols {a.colour[2]}:{a.colour[3]} on "
              f"{a.data} ({c['frames']} red / green frames, every {a.every}th, split {a.split}, {a.label} label)")
        print("| lighting | standing: red / green frames | AUC | moving: red / green frames | AUC |")
        print("|---|---|---:|---|---:|")
        for name, g in c["groups"].items():
            st, mv = g["standing"], g["moving"]

            def f(v):
                return "-" if v is None else f"{v:.2f}"
            print(f"| {name} | {st['n_red']} / {st['n_green']} | {f(st['auc'])} | {mv['n_red']} / {mv['n_green']} | "
                  f"{f(mv['auc'])} |")
        if a.json:
            Path(a.json).write_text(json.dumps(c, indent=1))
        return
    res = [measure(a.data, c, a.every, a.split, split_from=a.split_from, label=a.label) for c in a.checkpoint]
    print(markdown(res))
    if a.json:
        Path(a.json).write_text(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
