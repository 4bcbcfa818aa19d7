"""Open-loop detection latency on scenario C (issue 14): from the moment the pedestrian behind the truck
becomes visible to a model's first density-map detection of her, in ms of sensor time.

    idvs profile detection --data data/breadth [--models interfuser,interfuser_dvs,snn_aft] [--json F]
    idvs profile detection --suite town_short                  # the suite's scenario-C routes instead

Clips. ``--data``: the scenario-C episodes of the validation routes of the shipped checkpoints (their
records name the split; every checkpoint measured must have the same one): the data manifest holds each
episode's route, lighting and traffic seed, so the episode is driven again exactly, at 20 Hz (the data keeps
5 Hz frames of at most 30 s, which miss most scenario-C moments). ``--suite``: the suite's routes with C.

Per clip the privileged expert drives (no steering noise): the models only watch (open loop), all on the
same sensor readings (the data rig's; every model must have been trained on it). Sensors are read from
``lead_m + warm_m`` before her route position (the DVS's first read after a gap is a burst; the event
window flushes it) and the models run from ``lead_m`` before her until she has crossed or the car is
``pass_margin_m`` past her.

- ``t_visible``: first step at which a reference RGB camera has line of sight to her
  (``idvs.eval.reaction.LineOfSight``: the same rule as the closed-loop reaction watch).
- A model's outputs: a frame model (``interfuser``, ``interfuser_dvs``) gives one output per control step at
  the step's sensor time t_n. A model with ``forward_cached`` (``snn_aft``) gives, besides its frame output at
  t_n, one output per event bin between frames: at tau = t_(n-1) + k w (w = window / bins, tau < t_n) the
  cached RGB / LiDAR tokens of frame n-1 with the event bins of the window ending at tau (events up to t_n
  are read at step n; the discretizer drops the ones after tau).
- Detected: the output's density map (``to_perception``), decoded as the controller does
  (``density_to_objects`` at the agent's ``tracker.detect_threshold``), holds an object within
  ``detect_radius_m`` (configs/eval/reaction.yaml) of her true position at that step, in the true ego frame,
  that lies nearer to her than to any other actor's box (the truck she stands 0.8 m in front of, other
  cars and pedestrians): a peak on the truck's end is the truck's, not a detection of her.
- Latency = first detected output at or after ``t_visible`` minus ``t_visible`` (a model that already has
  her at ``t_visible`` scores 0; ``detected_before_visible`` says whether it had her before any camera
  could see her: LiDAR, or a blob at the truck's front corner where she stands). A single output can be a
  flicker, so ``latency_held_ms`` also takes the first detection that holds, without a miss, for
  ``HOLD_S`` of sensor time (the same span for every output rate).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch

from idvs.configio import ConfigError
from idvs.control.perception import density_to_objects
from idvs.control.planner import world_to_ego
from idvs.data.features import EventWindow
from idvs.eval.reaction import (
    LineOfSight,
    claims_her,
    load_reaction_config,
    other_boxes,
    reference_cameras,
    scenario_c_pedestrians,
)
from idvs.eval.route_runner import start_agent
from idvs.models.decode import to_perception
from idvs.sensors.provenance import sensor_hash
from idvs.sensors.rig import SensorSuite
from idvs.sim.config import load_world_config
from idvs.sim.pedestrians import HIDDEN, JAYWALK
from idvs.sim.routes import RouteSpec
from idvs.sim.world import World

LEAD_M = 30.0  # [m] the models run from this far (route distance) before her: she steps out at C_TRIGGER_M (17 m)
WARM_M = 10.0  # [m] sensors are read this much earlier still (the event window fills, the DVS burst flushes)
MAX_CLIP_STEPS = 400  # 20 s of measurement at most per clip
HOLD_S = 0.1  # [s] "held" detection: a run of detections spanning 100 ms of sensor time (ours; 3 frames at 20 Hz)


@dataclass(frozen=True)
class Clip:
    clip_id: str
    spec: RouteSpec
    lighting: str


def validation_clips(data_dir: str | Path, val_routes: Sequence[str]) -> list[Clip]:
    """The scenario-C episodes of `val_routes` in the dataset's manifest, in manifest order."""
    path = Path(data_dir) / "manifest.json"
    if not path.is_file():
        raise ConfigError(f"{data_dir}: no manifest.json (a dataset written by idvs collect)")
    episodes = json.loads(path.read_text()).get("episodes", {})
    want = set(val_routes)
    clips = [Clip(eid, RouteSpec.from_dict(e["route"], "train"), e["lighting"]) for eid, e in episodes.items()
             if e["route"]["route_id"] in want and any(s["kind"] == "C" for s in e["route"]["scenarios"])]
    if not clips:
        raise ConfigError(f"{data_dir}: none of the validation routes {sorted(want)} has a scenario-C episode")
    return clips


def suite_clips(specs: Sequence[RouteSpec]) -> list[Clip]:
    return [Clip(f"{s.route_id}_s{s.seed}", s, s.lighting[0].preset if s.lighting else "noon") for s in specs
            if any(sc.kind == "C" for sc in s.scenarios)]


def shipped_val_routes(checkpoints: dict[str, str]) -> list[str]:
    """The validation routes every checkpoint held out (``<name>.json`` beside each): the intersection of their
    recorded splits, in the first one's order -- a fine-tuned model's own split may hold more routes (session 16's
    interfuser_dvs: the 13 of the others plus 6 of data/approach). ConfigError when no route is common to all."""
    splits: dict[str, list[str]] = {}
    for name, ck in checkpoints.items():
        rec = Path(ck).with_suffix(".json")
        if not rec.is_file():
            raise ConfigError(f"{ck}: no training record {rec.name} beside it to name its validation routes")
        splits[name] = list(json.loads(rec.read_text()).get("routes", {}).get("val_routes", []))
    first = next(iter(splits.values()), [])
    common = [r for r in first if all(r in v for v in splits.values())]
    if not common:
        raise ConfigError(f"the checkpoints share no validation route: {({k: len(v) for k, v in splits.items()})} "
                          f"held-out routes, none common to all")
    return common


@dataclass
class ModelClip:
    """One model on one clip: every output time [s] and whether it had her."""

    times: list[float] = field(default_factory=list)
    hits: list[bool] = field(default_factory=list)

    def add(self, t: float, hit: bool) -> None:
        self.times.append(round(float(t), 4))
        self.hits.append(bool(hit))

    def result(self, t_visible: float | None) -> dict[str, Any]:
        t = np.asarray(self.times)
        h = np.asarray(self.hits, bool)
        out: dict[str, Any] = {"outputs": len(t), "detections": int(h.sum()),
                               "t_first_hit_s": float(t[h][0]) if h.any() else None}
        if t_visible is None:
            return {**out, "t_detected_s": None, "latency_ms": None, "detected_before_visible": None}
        after = np.flatnonzero(h & (t >= t_visible - 1e-9))
        first = float(t[after[0]]) if len(after) else None
        held = next((float(t[i]) for i in after if _held(t, h, i)), None)

        def ms(x: float | None) -> float | None:
            return None if x is None else round((x - t_visible) * 1e3, 1)

        return {**out, "t_detected_s": first, "latency_ms": ms(first), "latency_held_ms": ms(held),
                "detected_before_visible": bool((h & (t < t_visible - 1e-9)).any())}


def _held(t: np.ndarray, h: np.ndarray, i: int) -> bool:
    """Output i starts a run of detections with no miss that spans >= HOLD_S of sensor time."""
    j = i
    while j + 1 < len(t) and h[j + 1]:
        j += 1
    return t[j] - t[i] >= HOLD_S - 1e-9


def _hit(out, threshold: float, her: np.ndarray, others: np.ndarray, radius: float) -> bool:
    """A decoded object within `radius` of her (ego frame) that lies nearer to her than to every other actor's
    box (`others`: the truck she hides behind, other vehicles and pedestrians): a peak on the truck's end is
    the truck's."""
    return claims_her(density_to_objects(to_perception(out, 0).density, threshold), her, others, radius)


def run_clip(clip: Clip, models: dict[str, str], world_config: str | None = None,
             max_steps: int | None = None) -> dict[str, Any]:
    """Drive `clip` with the expert; every model (name -> checkpoint) watches; times per module docstring."""
    wall0 = time.perf_counter()
    rcfg = load_reaction_config()
    world = World(clip.spec, load_world_config(world_config), where=f"clip {clip.clip_id}")
    peds = scenario_c_pedestrians(world)
    if len(peds) != 1:
        raise ConfigError(f"clip {clip.clip_id}: expected one scenario-C pedestrian, found {len(peds)}")
    uid, s_ped = peds[0]
    expert = start_agent(world, "expert")
    own = SensorSuite(expert.sensors(), world)
    agents = {n: start_agent(world, n, checkpoint=ck) for n, ck in models.items()}
    rigs = {sensor_hash(a.rig) for a in agents.values()}
    if len(rigs) != 1:
        raise ConfigError(f"the models were trained on different sensors ({sorted(rigs)}); they cannot share readings")
    rig = next(iter(agents.values())).rig
    cached = {n for n, a in agents.items() if callable(getattr(a.model, "forward_cached", None))}
    for n in cached:  # the window ending between frames reaches one step further back
        a = agents[n]
        a.window = EventWindow(a.rig, a.window.steps + 1)
    sensors = SensorSuite.from_rig(rig, world)
    sight = LineOfSight(reference_cameras(next(iter(agents.values())), rcfg))
    tl = {n: ModelClip() for n in agents}
    prev: dict[str, tuple[Any, Any, float]] = {}  # name -> (slow tokens, frame batch, t) of the last frame
    t_trigger = t_visible = camera = dist_visible = None
    steps = 0
    try:
        while True:
            if max_steps is not None and world.steps >= max_steps:
                break
            p = next((q for q in world.peds.peds if q.uid == uid), None)
            gone = p is None or (t_trigger is not None and p.mode not in (HIDDEN, JAYWALK))
            if gone or world.progress_m > s_ped + rcfg.pass_margin_m or steps >= MAX_CLIP_STEPS:
                break
            t = float(world.t)
            if world.progress_m >= s_ped - LEAD_M - WARM_M:
                data = sensors.read()
                measure = world.progress_m >= s_ped - LEAD_M
                if t_trigger is None and p.mode != HIDDEN:
                    t_trigger = t
                if measure:
                    steps += 1
                    e = world.ego
                    her = world_to_ego(np.array([[p.x, p.y]]), e.position[0], e.position[1], e.heading)[0]
                    others = other_boxes(world, uid, (e.position[0], e.position[1], e.heading))
                    if t_visible is None:
                        camera = sight.seen_by(world, uid)
                        if camera is not None:
                            t_visible, dist_visible = t, float(np.hypot(p.x - e.position[0], p.y - e.position[1]))
                for n, a in agents.items():
                    ob = a.observe(data, t)
                    if not measure:
                        continue
                    thr = a.cfg.tracker.detect_threshold
                    with torch.inference_mode():
                        if n in cached and n in prev:
                            slow, frame, t0 = prev[n]
                            spec = a.model.cfg.bin_spec
                            w_s = spec.window_us / spec.bins / 1e6
                            for tau in np.arange(t0 + w_s, t - 1e-6, w_s):
                                ev = replace(ob.batch, time_us=torch.tensor([int(round(tau * 1e6))]), dvs_bins=None)
                                tl[n].add(tau, _hit(a.model.forward_cached(slow, frame, ev), thr, her, others,
                                                    rcfg.detect_radius_m))
                        tl[n].add(t, _hit(a.model(ob.batch), thr, her, others, rcfg.detect_radius_m))
                        if n in cached:
                            prev[n] = (a.model.slow_tokens(ob.batch), ob.batch, t)
            world.step(expert.run_step(own.read(), world.t))
    finally:
        expert.destroy()
        for a in agents.values():
            a.destroy()
    return {"clip_id": clip.clip_id, "route_id": clip.spec.route_id, "seed": clip.spec.seed, "lighting": clip.lighting,
            "t_trigger_s": t_trigger, "t_visible_s": t_visible, "camera": camera,
            "dist_at_visible_m": None if dist_visible is None else round(dist_visible, 2), "steps": steps,
            "wall_s": round(time.perf_counter() - wall0, 1),
            "models": {n: m.result(t_visible) for n, m in tl.items()}}


def summarise(clips: Sequence[dict]) -> dict[str, dict[str, Any]]:
    """Per model: clips with a visible moment, detected after it, and the median / mean / max latency [ms]."""
    names = list(dict.fromkeys(n for c in clips for n in c["models"]))
    out = {}
    for n in names:
        rows = [c["models"][n] for c in clips if c["t_visible_s"] is not None and n in c["models"]]
        lat = [r["latency_ms"] for r in rows if r["latency_ms"] is not None]
        held = [r["latency_held_ms"] for r in rows if r["latency_held_ms"] is not None]
        out[n] = {"clips": len(rows), "detected": len(lat),
                  "detected_before_visible": sum(bool(r["detected_before_visible"]) for r in rows),
                  "latency_ms_median": float(np.median(lat)) if lat else None,
                  "latency_ms_mean": round(float(np.mean(lat)), 1) if lat else None,
                  "latency_ms_max": float(np.max(lat)) if lat else None,
                  "held": len(held), "latency_held_ms_median": float(np.median(held)) if held else None}
    return out


def measure(clips: Sequence[Clip], models: dict[str, str], world_config: str | None = None,
            max_steps: int | None = None, progress: Callable[[dict], None] | None = None) -> dict[str, Any]:
    rows = []
    for c in clips:
        r = run_clip(c, models, world_config, max_steps)
        rows.append(r)
        if progress is not None:
            progress(r)
    return {"models": summarise(rows), "clips": rows,
            "meta": {"checkpoints": dict(models), "lead_m": LEAD_M, "warm_m": WARM_M,
                     "detect_radius_m": load_reaction_config().detect_radius_m}}


def format_detection(d: dict[str, Any]) -> str:
    head = f"{'clip':38} {'lighting':>8}  {'visible_s':>9}  "
    lines = [head + "  ".join(f"{n:>15}" for n in d["models"])]
    for c in d["clips"]:
        vis = "never" if c["t_visible_s"] is None else f"{c['t_visible_s']:.2f}"
        cells = []
        for n in d["models"]:
            m = c["models"].get(n, {})
            lat, held = m.get("latency_ms"), m.get("latency_held_ms")
            cell = ("miss" if lat is None else f"{lat:.0f}") + "/" + ("miss" if held is None else f"{held:.0f}")
            cells.append(f"{cell:>15}")
        lines.append(f"{c['clip_id'][:38]:38} {c['lighting']:>8}  {vis:>9}  " + "  ".join(cells))
    lines.append("latency [ms] per model: first detection / first held detection after visible")
    for n, s in d["models"].items():
        med = "n/a" if s["latency_ms_median"] is None else f"{s['latency_ms_median']:.0f} ms"
        hm = "n/a" if s["latency_held_ms_median"] is None else f"{s['latency_held_ms_median']:.0f} ms"
        lines.append(f"{n}: detected {s['detected']}/{s['clips']} after visible, median latency {med} (held "
                     f"{HOLD_S * 1e3:.0f} ms: {s['held']}/{s['clips']}, median {hm}), had her before visible in "
                     f"{s['detected_before_visible']}")
    return "\n".join(lines)
