"""Open-loop detection latency on scenario C (idvs.eval.detection)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from idvs.configio import ConfigError
from idvs.eval import detection as D
from idvs.eval.reaction import box_distance, claims_her
from idvs.models.energy import SHIPPED
from idvs.sim.routes import LightingSegment, RouteSpec, ScenarioSpec


def _timeline(times, hits) -> D.ModelClip:
    m = D.ModelClip()
    for t, h in zip(times, hits, strict=True):
        m.add(t, h)
    return m


def test_latency_first_and_held_by_hand():
    # 20 Hz outputs; visible at 1.00 s; a flicker at 1.05, then a run from 1.20 to 1.35 (150 ms)
    t = np.round(np.arange(0.80, 1.50, 0.05), 2)
    hits = [x in (0.85, 1.05, 1.20, 1.25, 1.30, 1.35) for x in t]
    r = _timeline(t, hits).result(1.0)
    assert r["t_first_hit_s"] == 0.85 and r["detected_before_visible"] is True
    assert r["t_detected_s"] == 1.05 and r["latency_ms"] == 50.0
    assert r["latency_held_ms"] == 200.0  # 1.05 alone does not hold for 100 ms; 1.20 .. 1.35 does
    assert r["outputs"] == len(t) and r["detections"] == 6
    r = _timeline([1.0, 1.025, 1.05, 1.075, 1.1], [True] * 5).result(1.0)  # per-bin rate: 100 ms = 5 outputs
    assert r["latency_ms"] == 0.0 and r["latency_held_ms"] == 0.0 and r["detected_before_visible"] is False
    r = _timeline([1.0, 1.05], [False, False]).result(None)  # never visible
    assert r["latency_ms"] is None and r["detected_before_visible"] is None


def test_box_distance_and_who_claims_a_detection_by_hand():
    truck = np.array([[0.0, 0.0, 0.0, 8.0, 2.5]])  # 8 x 2.5 m along x, centred at the origin
    pts = np.array([[0.0, 0.0], [5.0, 0.0], [4.0, 3.25], [0.0, -2.25]])
    np.testing.assert_allclose(box_distance(pts, truck)[:, 0], [0.0, 1.0, 2.0, 1.0])
    rotated = np.array([[0.0, 0.0, np.pi / 2, 8.0, 2.5]])  # now along y
    np.testing.assert_allclose(box_distance(np.array([[0.0, 5.0], [2.25, 0.0]]), rotated)[:, 0], [1.0, 1.0])
    her = np.array([4.8, 0.0])  # 0.8 m beyond the truck's front end
    assert not claims_her(np.array([[4.2, 0.0]]), her, truck, 2.0)  # a peak 0.2 m off the truck: the truck's
    assert claims_her(np.array([[4.2, 0.0], [5.0, 0.3]]), her, truck, 2.0)  # 0.36 m from her, 1.04 m off it
    assert not claims_her(np.array([[7.5, 0.0]]), her, truck, 2.0)  # nearest to her but 2.7 m away
    assert claims_her(np.array([[5.5, 0.0]]), her, np.zeros((0, 5)), 2.0)
    assert not claims_her(np.zeros((0, 7)), her, truck, 2.0)


def test_summary_by_hand():
    clips = [{"t_visible_s": 1.0, "models": {"a": {"latency_ms": 50.0, "latency_held_ms": 100.0,
                                                   "detected_before_visible": True}}},
             {"t_visible_s": 2.0, "models": {"a": {"latency_ms": 150.0, "latency_held_ms": None,
                                                   "detected_before_visible": False}}},
             {"t_visible_s": 3.0, "models": {"a": {"latency_ms": None, "latency_held_ms": None,
                                                   "detected_before_visible": False}}},
             {"t_visible_s": None, "models": {"a": {"latency_ms": None, "latency_held_ms": None,
                                                    "detected_before_visible": None}}}]
    s = D.summarise(clips)["a"]
    assert (s["clips"], s["detected"], s["held"], s["detected_before_visible"]) == (3, 2, 1, 1)
    assert s["latency_ms_median"] == 100.0 and s["latency_ms_max"] == 150.0 and s["latency_held_ms_median"] == 100.0


def test_route_spec_round_trips_through_its_dict():
    spec = RouteSpec("r_00", 7, ((0.0, 1.5), (10.25, 3.0)), (ScenarioSpec("C", (5.0, 2.0)),),
                     (LightingSegment(0.0, "night"), LightingSegment(40.0, "glare")), "train")
    assert RouteSpec.from_dict(spec.to_dict(), "train") == spec


def test_validation_clips_come_from_the_manifest(tmp_path: Path):
    route = {"route_id": "train_02_s3", "seed": 3000, "keypoints": [[0, 0], [100, 0]],
             "scenarios": [{"kind": "C", "at": [50, 0]}], "lighting": [{"from_m": 0.0, "preset": "night"}]}
    other = {**route, "route_id": "train_01_s2", "scenarios": [{"kind": "B", "at": [50, 0]}]}
    eps = {"train_02_s3__night__t3000": {"route": route, "lighting": "night"},
           "train_01_s2__noon__t2000": {"route": other, "lighting": "noon"},
           "train_05_s6__dusk__t6000": {"route": {**route, "route_id": "train_05_s6"}, "lighting": "dusk"}}
    (tmp_path / "manifest.json").write_text(json.dumps({"episodes": eps}))
    (c,) = D.validation_clips(tmp_path, ["train_02_s3", "train_01_s2"])
    assert c.clip_id == "train_02_s3__night__t3000" and c.lighting == "night" and c.spec.seed == 3000
    assert c.spec.scenarios == (ScenarioSpec("C", (50.0, 0.0)),)
    with pytest.raises(ConfigError, match="has a scenario-C episode"):
        D.validation_clips(tmp_path, ["train_01_s2"])
    with pytest.raises(ConfigError, match="no manifest.json"):
        D.validation_clips(tmp_path / "nowhere", ["x"])


def test_shipped_checkpoints_held_out_routes_are_the_common_ones(tmp_path: Path):
    val = D.shipped_val_routes(dict(SHIPPED))
    assert len(val) >= 3 and all(v.startswith("train_") for v in val)
    fake = tmp_path / "other.safetensors"
    (tmp_path / "other.json").write_text(json.dumps({"routes": {"val_routes": ["train_99_s1"]}}))
    with pytest.raises(ConfigError, match="share no validation route"):
        D.shipped_val_routes({"interfuser": SHIPPED["interfuser"], "other": str(fake)})
    (tmp_path / "other.json").write_text(json.dumps({"routes": {"val_routes": ["train_99_s1", *val[:2]]}}))
    assert D.shipped_val_routes({"other": str(fake), "interfuser": SHIPPED["interfuser"]}) == val[:2]
    with pytest.raises(ConfigError, match="no training record"):
        D.shipped_val_routes({"x": str(tmp_path / "missing.safetensors")})


@pytest.mark.slow
def test_a_clip_gives_frame_outputs_and_per_bin_outputs_between_frames(suites):
    """town_short's scenario-C route, interfuser_dvs and snn_aft (both on the tiny_focus rig since session 29)
    watching the expert drive: she becomes visible after she steps out; interfuser_dvs has one output per 50 ms
    step, snn_aft one more per 25 ms event bin between frames (its cached path), on the same steps."""
    (clip,) = D.suite_clips(suites["town_short"])[:1]
    r = D.run_clip(clip, {"interfuser_dvs": SHIPPED["interfuser_dvs"], "snn_aft": SHIPPED["snn_aft"]},
                   max_steps=200)
    assert r["t_trigger_s"] is not None and r["t_visible_s"] > r["t_trigger_s"] and r["camera"] == "rgb"
    n_frame, n_snn = r["models"]["interfuser_dvs"]["outputs"], r["models"]["snn_aft"]["outputs"]
    assert n_frame == r["steps"] > 20 and n_snn == 2 * n_frame - 1
