"""Open-loop evaluation of a driving model on dataset frames, per lighting condition and overall.

    results = evaluate("runs/dvs_tiny", "data/train", split="val")   # the run's held-out routes
    print(format_table(results))

Metrics (each frame's ``lighting`` indexes ``idvs.data.shards.LIGHTING_NAMES``; every metric is pooled
over the frames of a preset, and "overall" over all frames):

- waypoints: ADE [m] = mean over frames and the 10 waypoints of ``||pred - label||``; FDE [m] = mean over
  frames of the last waypoint's error;
- traffic light: 4-way accuracy of ``argmax(logits)`` against the one-hot label (red, yellow, green, none);
- stop sign, junction: F1 of ``sigmoid(logit) > 0.5`` against ``label > 0.5`` (pooled TP / FP / FN;
  ``None`` when there is neither a positive label nor a positive prediction);
- objects: both density maps (prediction: ``sigmoid(density_logit)`` + ``density_meta``; label as stored)
  are decoded with ``idvs.control.perception.density_to_objects`` at the controller's detection threshold
  (``tracker.detect_threshold``, configs/control/default.yaml), and only objects within ``range_m`` = 20 m
  of the ego centre are kept (on both sides, independently). Class by box length: ``length < 1.2 m`` is a
  pedestrian (the labels give pedestrians 0.8 x 0.8 m boxes), otherwise a vehicle -- for predictions by
  their predicted length. Per class, predictions are matched to true objects of the same class one-to-one,
  greedily by increasing centre distance, within ``match_radius_m`` = 1.5 m; precision = matches /
  predictions, recall = matches / true objects (pooled over frames; ``None`` when the denominator is 0).
- box axes: for the matched vehicles, the angle between the predicted and the true box axis,
  ``|wrap(2 (h - h^))| / 2`` in [0, pi/2] (a box's footprint does not tell 0 from pi; the safety check sees
  only the footprint): ``vehicle_axis_err_median`` [rad] and ``vehicle_axis_off`` = the share more than
  ``AXIS_OFF_RAD`` = 0.35 rad (20 deg) off -- boxes turned into the neighbouring lane.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn
from torch.utils.data import DataLoader, Subset

from idvs.configio import ConfigError, require
from idvs.data.dataset import DrivingDataset, Sample, collate
from idvs.data.density import OBJ_HEADING, OBJ_LENGTH, OBJ_X, OBJ_Y
from idvs.data.shards import LIGHTING_NAMES
from idvs.models.outputs import ModelOutput
from idvs.train.config import SplitConfig
from idvs.train.split import episode_frame_ranges, episode_routes, split_dataset
from idvs.train.trainer import (
    SPLIT,
    default_config_loader,
    default_model_factory,
    load_checkpoint,
    resolve_device,
)

MATCH_RADIUS_M = 1.5  # [m] a detection matches a true object within this centre distance
RANGE_M = 20.0  # [m] objects farther than this from the ego centre are not scored
AXIS_OFF_RAD = 0.35  # [rad] (20 deg) a matched vehicle box turned more than this is "off" (vehicle_axis_off)
PEDESTRIAN_MAX_LENGTH_M = 1.2  # [m] box length below this = pedestrian (labels: 0.8 x 0.8 m)
CLASSES = ("vehicle", "pedestrian")
SPLITS = ("val", "train", "all")


def default_detect_threshold() -> float:
    """The controller's density existence threshold (configs/control/default.yaml, tracker)."""
    from idvs.control.config import load_controller_config

    return float(load_controller_config().tracker.detect_threshold)


def density_prediction(out: ModelOutput) -> np.ndarray:
    """(B, R, R, 7) float32 density maps of a model output: [sigmoid(logit), meta...] (label layout)."""
    p = torch.sigmoid(out.density_logit.float()).unsqueeze(-1)
    return torch.cat([p, out.density_meta.float()], -1).detach().cpu().numpy().astype(np.float32)


def greedy_match(pred_xy: np.ndarray, true_xy: np.ndarray, radius: float) -> list[tuple[int, int]]:
    """One-to-one (pred, true) pairs within `radius` [m], greedily by increasing distance (stable ties)."""
    if len(pred_xy) == 0 or len(true_xy) == 0:
        return []
    d = np.linalg.norm(pred_xy[:, None, :] - true_xy[None, :, :], axis=-1)
    pi, ti = np.nonzero(d <= radius)
    order = np.argsort(d[pi, ti], kind="stable")
    used_p, used_t, pairs = set(), set(), []
    for k in order:
        a, b = int(pi[k]), int(ti[k])
        if a not in used_p and b not in used_t:
            used_p.add(a)
            used_t.add(b)
            pairs.append((a, b))
    return pairs


def _ratio(a: float, b: float) -> float | None:
    return a / b if b > 0 else None


def _f1(tp: int, fp: int, fn: int) -> float | None:
    return _ratio(2 * tp, 2 * tp + fp + fn)


class _Group:
    """Pooled sums of one lighting preset (or overall)."""

    def __init__(self) -> None:
        self.frames = 0
        self.ade = self.fde = 0.0
        self.tl_correct = 0
        self.cls = {k: [0, 0, 0] for k in ("stop_sign", "junction")}  # tp, fp, fn
        self.det = {c: [0, 0, 0] for c in CLASSES}  # matches, predictions, true objects
        self.axis_err: list[float] = []  # [rad] per matched vehicle

    def result(self) -> dict:
        r: dict[str, Any] = {"frames": self.frames, "ade_m": _ratio(self.ade, self.frames),
                             "fde_m": _ratio(self.fde, self.frames),
                             "traffic_light_acc": _ratio(self.tl_correct, self.frames)}
        for k, (tp, fp, fn) in self.cls.items():
            r[f"{k}_f1"] = _f1(tp, fp, fn)
            r[f"{k}_counts"] = {"tp": tp, "fp": fp, "fn": fn}
        for c, (m, npred, ntrue) in self.det.items():
            r[f"{c}_precision"] = _ratio(m, npred)
            r[f"{c}_recall"] = _ratio(m, ntrue)
            r[f"{c}_counts"] = {"matched": m, "predicted": npred, "true": ntrue}
        a = np.asarray(self.axis_err)
        r["vehicle_axis_err_median"] = float(np.median(a)) if len(a) else None
        r["vehicle_axis_off"] = float((a > AXIS_OFF_RAD).mean()) if len(a) else None
        return r


class OpenLoopMetrics:
    """Accumulate open-loop metrics batch by batch (module docstring: the definitions)."""

    def __init__(self, detect_threshold: float, match_radius_m: float = MATCH_RADIUS_M, range_m: float = RANGE_M,
                 pedestrian_max_length_m: float = PEDESTRIAN_MAX_LENGTH_M) -> None:
        require(0.0 <= detect_threshold < 1.0,
                f"open loop: detect_threshold must lie in [0, 1), got {detect_threshold}")
        self.thr, self.radius, self.range_m = detect_threshold, match_radius_m, range_m
        self.ped_len = pedestrian_max_length_m
        self.groups: dict[str, _Group] = {}
        self.overall = _Group()

    def _objects(self, density: np.ndarray) -> dict[str, np.ndarray]:
        from idvs.control.perception import density_to_objects

        o = density_to_objects(density, self.thr)
        o = o[np.hypot(o[:, OBJ_X], o[:, OBJ_Y]) <= self.range_m]
        ped = o[:, OBJ_LENGTH] < self.ped_len
        return {"vehicle": o[~ped], "pedestrian": o[ped]}

    def update(self, out: ModelOutput, batch: Sample) -> None:
        """Score one batch (prediction `out` against the labels of `batch`), CPU or GPU tensors."""
        wp_err = torch.linalg.vector_norm(out.waypoints.float() - batch.waypoints.float().to(out.waypoints.device),
                                          dim=-1).cpu()  # (B, L)
        ade, fde = wp_err.mean(-1).numpy(), wp_err[:, -1].numpy()
        tl_ok = (out.traffic_light.argmax(-1).cpu() == batch.traffic_light.argmax(-1).cpu()).numpy()
        cls = {"stop_sign": ((out.stop_sign.float().cpu() > 0).numpy(), (batch.stop_sign.cpu() > 0.5).numpy()),
               "junction": ((out.junction.float().cpu() > 0).numpy(), (batch.junction.cpu() > 0.5).numpy())}
        pred_d, true_d = density_prediction(out), batch.density.float().cpu().numpy()
        light = batch.lighting.cpu().numpy()
        for k in range(len(ade)):
            li = int(light[k])
            name = LIGHTING_NAMES[li] if 0 <= li < len(LIGHTING_NAMES) else f"lighting_{li}"
            pobj, tobj = self._objects(pred_d[k]), self._objects(true_d[k])
            for g in (self.groups.setdefault(name, _Group()), self.overall):
                g.frames += 1
                g.ade += float(ade[k])
                g.fde += float(fde[k])
                g.tl_correct += int(tl_ok[k])
                for key, (p, t) in cls.items():
                    c = g.cls[key]
                    c[0] += int(p[k] and t[k])
                    c[1] += int(p[k] and not t[k])
                    c[2] += int(t[k] and not p[k])
                for c in CLASSES:
                    d = g.det[c]
                    pairs = greedy_match(pobj[c][:, [OBJ_X, OBJ_Y]], tobj[c][:, [OBJ_X, OBJ_Y]], self.radius)
                    d[0] += len(pairs)
                    d[1] += len(pobj[c])
                    d[2] += len(tobj[c])
                    if c == "vehicle" and pairs:
                        i, j = np.asarray(pairs).T
                        dh = 2.0 * (pobj[c][i, OBJ_HEADING] - tobj[c][j, OBJ_HEADING])
                        g.axis_err.extend((np.abs(np.remainder(dh + np.pi, 2 * np.pi) - np.pi) / 2.0).tolist())

    def result(self) -> dict:
        order = [n for n in LIGHTING_NAMES if n in self.groups] + sorted(set(self.groups) - set(LIGHTING_NAMES))
        return {"per_lighting": {n: self.groups[n].result() for n in order}, "overall": self.overall.result(),
                "detect_threshold": self.thr, "match_radius_m": self.radius, "range_m": self.range_m,
                "pedestrian_max_length_m": self.ped_len}


# ------------------------------------------------------------------------------------------- evaluate
def _route_indices(ds: DrivingDataset, routes: set[str]) -> np.ndarray:
    ranges = episode_frame_ranges(ds.manifest, ds.starts)
    parts = [np.arange(*ranges[e], dtype=np.int64) for e, r in episode_routes(ds.manifest, str(ds.root)).items()
             if r in routes]
    return np.concatenate(parts) if parts else np.zeros(0, np.int64)


def evaluate(checkpoint_or_model: str | Path | nn.Module, data_dir: str | Path, split: str = "val", *,
             routes: list[str] | None = None, batch_size: int = 8, device: str | torch.device | None = None,
             detect_threshold: float | None = None, num_workers: int = 0,
             model_factory: Callable[[Any], nn.Module] | None = None,
             config_loader: Callable[[Any], Any] | None = None) -> dict:
    """Open-loop metrics of a model on the frames of `split` of `data_dir` (module docstring).

    `checkpoint_or_model`: a training run directory (``model.safetensors`` + ``model_config.yaml``), a
    ``.safetensors`` file with ``model_config.yaml`` beside it, or a model (``Sample -> ModelOutput``).
    `split`: ``val`` / ``train`` -- the routes the run's ``split.json`` lists (a bare model, or a run
    without one: the default route split of the data) -- or ``all`` frames. `routes` overrides the split
    with explicit route ids. The data's sensor hash must equal the checkpoint's (ConfigError otherwise).
    `model_factory`, `config_loader`: None = the ``idvs.models`` API.
    """
    require(split in SPLITS, f"open loop: split must be one of {list(SPLITS)}, got {split!r}")
    require(batch_size >= 1, f"open loop: batch_size must be >= 1, got {batch_size}")
    data_dir = Path(data_dir)
    if not data_dir.is_dir():
        raise ConfigError(f"{data_dir}: data directory not found")
    ds = DrivingDataset(data_dir)
    dev = resolve_device(device)
    run_dir: Path | None = None
    name = type(checkpoint_or_model).__name__
    if isinstance(checkpoint_or_model, nn.Module):
        model = checkpoint_or_model
    else:
        ckpt = Path(checkpoint_or_model)
        model, meta, weights = load_checkpoint(ckpt, model_factory or default_model_factory,
                                               config_loader or default_config_loader)
        run_dir = weights.parent
        recorded, have = meta.get("sensor_hash"), ds.manifest.get("sensor_hash")
        if recorded and recorded != have:
            raise ConfigError(f"{weights}: trained on data with sensor hash {recorded}, but {data_dir} has {have}; "
                              "evaluate on data from the same sensors")
        name = str(ckpt)
    cfg = getattr(model, "cfg", None)
    if getattr(cfg, "uses_events", False):
        ds.with_events = True  # an event model (idvs_snn) bins the frames' raw events itself
    if routes is not None:
        chosen, indices = sorted(routes), _route_indices(ds, set(routes))
    elif split == "all":
        chosen, indices = sorted(set(episode_routes(ds.manifest, str(ds.root)).values())), np.arange(len(ds))
    else:
        rec = None
        if run_dir is not None and (run_dir / SPLIT).is_file():
            rec = json.loads((run_dir / SPLIT).read_text())
        if rec is None:
            s = split_dataset(ds, SplitConfig())
            rec = s.to_dict()
        chosen = sorted(rec[f"{split}_routes"])
        indices = _route_indices(ds, set(chosen))
    if len(indices) == 0:
        known = sorted(set(episode_routes(ds.manifest, str(ds.root)).values()))
        raise ConfigError(f"{data_dir}: no frames of split '{split}' (routes {chosen}); the data's routes are "
                          f"{known} (use split 'all' for data the run never saw)")
    thr = default_detect_threshold() if detect_threshold is None else float(detect_threshold)
    metrics = OpenLoopMetrics(thr)
    loader = DataLoader(Subset(ds, indices.tolist()), batch_size=batch_size, shuffle=False, collate_fn=collate,
                        num_workers=num_workers)
    was = model.training
    model.to(dev).eval()
    with torch.no_grad():
        for batch in loader:
            batch = batch.to(dev)
            metrics.update(model(batch), batch)
    model.train(was)
    return {"checkpoint": name, "data": str(data_dir), "split": split if routes is None else "routes",
            "routes": chosen, "sensor_hash": ds.manifest.get("sensor_hash"), **metrics.result()}


# ------------------------------------------------------------------------------------------- output
_COLUMNS = (("frames", "frames", None), ("ADE [m]", "ade_m", 3), ("FDE [m]", "fde_m", 3),
            ("TL acc", "traffic_light_acc", 3), ("stop F1", "stop_sign_f1", 3), ("junction F1", "junction_f1", 3),
            ("veh P", "vehicle_precision", 3), ("veh R", "vehicle_recall", 3),
            ("ped P", "pedestrian_precision", 3), ("ped R", "pedestrian_recall", 3),
            ("veh axis off", "vehicle_axis_off", 3))


def _cell(v: Any, digits: int | None) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    return str(v) if digits is None else f"{v:.{digits}f}"


def format_table(results: dict) -> str:
    """Markdown table: one row per lighting preset, then overall; '-' where a metric is undefined."""
    head = "| lighting | " + " | ".join(c[0] for c in _COLUMNS) + " |"
    rule = "|---|" + "|".join("---:" for _ in _COLUMNS) + "|"
    rows = [(n, r) for n, r in results["per_lighting"].items()] + [("**overall**", results["overall"])]
    body = ["| " + n + " | " + " | ".join(_cell(r.get(k), d) for _, k, d in _COLUMNS) + " |" for n, r in rows]
    note = (f"\nObjects within {results['range_m']:g} m, matched within {results['match_radius_m']:g} m, "
            f"density threshold {results['detect_threshold']:g}; pedestrian = box length "
            f"< {results['pedestrian_max_length_m']:g} m.")
    return "\n".join([head, rule, *body]) + "\n" + note


def format_comparison(results: list[dict], names: list[str]) -> str:
    """Several models' results on the same frames side by side: per lighting preset (then overall) one row per
    model, in the order given."""
    require(len(results) == len(names) and len(results) >= 1, "open loop: one name per result")
    head = "| lighting | model | " + " | ".join(c[0] for c in _COLUMNS) + " |"
    rule = "|---|---|" + "|".join("---:" for _ in _COLUMNS) + "|"
    presets = list(dict.fromkeys(n for r in results for n in r["per_lighting"]))
    body = []
    for preset in [*presets, None]:
        for name, r in zip(names, results, strict=True):
            row = r["overall"] if preset is None else r["per_lighting"].get(preset, {})
            label = "**overall**" if preset is None else preset
            body.append(f"| {label} | {name} | " + " | ".join(_cell(row.get(k), d) for _, k, d in _COLUMNS) + " |")
    r0 = results[0]
    note = (f"\nObjects within {r0['range_m']:g} m, matched within {r0['match_radius_m']:g} m, "
            f"density threshold {r0['detect_threshold']:g}; pedestrian = box length "
            f"< {r0['pedestrian_max_length_m']:g} m.")
    return "\n".join([head, rule, *body]) + "\n" + note


def to_json(results: dict) -> str:
    return json.dumps(results, indent=1)
