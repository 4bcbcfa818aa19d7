"""Open-loop metrics against hand-built cases, and `evaluate` on a trained stand-in run."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
import torch

from idvs.configio import ConfigError
from idvs.data.density import objects_to_density
from idvs.data.shards import LIGHTING_NAMES
from idvs.models.outputs import ModelOutput
from idvs.train.openloop import OpenLoopMetrics, evaluate, format_table, greedy_match
from idvs.train.trainer import load_weights, save_weights, weights_metadata
from tests.train.standin import build_standin, load_standin_config, random_batch

CAR, PED = (4.5, 1.8), (0.8, 0.8)
TRUE = [  # frame 0 (noon): a car and two pedestrians; frame 1 (night): a car, and a car beyond 20 m
    [(8.3, 4.2, *CAR), (12.6, -3.3, *PED), (5.4, 1.2, *PED)],
    [(15.2, -6.1, *CAR), (19.5, 9.5, *CAR)],
]


def _density(objs: list[tuple]) -> torch.Tensor:
    a = np.array([[x, y, 0.1, ln, w, 2.0, 1.0] for x, y, ln, w in objs]).reshape(-1, 7)
    return torch.from_numpy(objects_to_density(a))


def _batch():
    b = random_batch(2, seed=0)
    b.density = torch.stack([_density(o) for o in TRUE])
    b.lighting = torch.tensor([0, 2])
    b.stop_sign, b.junction = torch.tensor([1.0, 0.0]), torch.tensor([0.0, 1.0])
    return b


def _prediction(b, objs: list[list[tuple]] | None = None) -> ModelOutput:
    d = b.density if objs is None else torch.stack([_density(o) for o in objs])
    logit = torch.where(d[..., 0] > 0, 30.0, -30.0)
    return ModelOutput(waypoints=b.waypoints.clone(), traffic_light=b.traffic_light * 20 - 10,
                       stop_sign=b.stop_sign * 20 - 10, junction=b.junction * 20 - 10, density_logit=logit,
                       density_meta=d[..., 1:].clone())


def _score(out, b) -> dict:
    m = OpenLoopMetrics(detect_threshold=0.3)
    m.update(out, b)
    return m.result()


def test_perfect_prediction():
    b = _batch()
    r = _score(_prediction(b), b)
    o = r["overall"]
    assert o["frames"] == 2 and o["ade_m"] == 0 and o["fde_m"] == 0 and o["traffic_light_acc"] == 1
    assert o["stop_sign_f1"] == 1 and o["junction_f1"] == 1
    assert o["vehicle_precision"] == o["vehicle_recall"] == o["pedestrian_precision"] == o["pedestrian_recall"] == 1
    assert o["vehicle_counts"] == {"matched": 2, "predicted": 2, "true": 2}  # the car at 21.7 m is not scored
    assert list(r["per_lighting"]) == ["noon", "night"] and r["per_lighting"]["night"]["pedestrian_recall"] is None


def test_one_missed_pedestrian_a_false_car_and_offsets():
    b = _batch()
    pred = [[(8.3, 4.2, *CAR), (12.6, -3.3, *PED), (3.2, -8.0, *CAR)],  # pedestrian (5.4, 1.2) missed, false car
            [(15.2 + 1.4, -6.1, *CAR)]]  # 1.4 m off: still a match
    o = _score(_prediction(b, pred), b)["overall"]
    assert o["pedestrian_recall"] == 0.5 and o["pedestrian_precision"] == 1.0
    assert o["vehicle_recall"] == 1.0 and o["vehicle_precision"] == pytest.approx(2 / 3)
    pred[1] = [(15.2 + 1.6, -6.1, *CAR)]  # 1.6 m off: a miss and a false detection
    o = _score(_prediction(b, pred), b)["overall"]
    assert o["vehicle_recall"] == 0.5 and o["vehicle_precision"] == pytest.approx(1 / 3)
    pred[0][1] = (12.6, -3.3, *CAR)  # right place, car-sized box: a pedestrian miss and a false car
    o = _score(_prediction(b, pred), b)["overall"]
    assert o["pedestrian_recall"] == 0 and o["pedestrian_precision"] is None and o["vehicle_counts"]["predicted"] == 4


def test_waypoint_errors_classification_and_per_lighting():
    b = _batch()
    out = _prediction(b)
    out.waypoints[0] += torch.tensor([3.0, 4.0])  # frame 0: every waypoint 5 m off
    out.waypoints[1, -1] += torch.tensor([0.0, 2.0])  # frame 1: only the last, 2 m off
    out.traffic_light[1] = -out.traffic_light[1]  # frame 1: wrong light
    out.stop_sign[0] = -10.0  # a missed stop sign (the only positive)
    r = _score(out, b)
    assert r["overall"]["ade_m"] == pytest.approx((5.0 + 0.2) / 2) and r["overall"]["fde_m"] == pytest.approx(3.5)
    assert r["per_lighting"]["noon"]["ade_m"] == pytest.approx(5.0) and r["per_lighting"]["night"]["fde_m"] == 2.0
    assert r["overall"]["traffic_light_acc"] == 0.5 and r["overall"]["stop_sign_f1"] == 0.0
    assert r["per_lighting"]["night"]["stop_sign_f1"] is None  # no positive label, no positive prediction


def test_greedy_matching_is_one_to_one_by_distance():
    p = np.array([[0.0, 0.0], [1.0, 0.0]])
    t = np.array([[0.9, 0.0], [2.2, 0.0]])
    assert greedy_match(p, t, 1.5) == [(1, 0)]  # the nearest pair first; (0, 1) is 2.2 m apart
    assert greedy_match(p, t[:0], 1.5) == []


def test_table_lists_presets_and_overall():
    b = _batch()
    table = format_table(_score(_prediction(b), b))
    lines = table.splitlines()
    assert lines[0].startswith("| lighting | frames | ADE [m]") and lines[2].startswith("| noon | 1 | 0.000")
    assert "**overall**" in lines[4] and "| - |" in lines[3] and "pedestrian = box length < 1.2 m" in table


def test_evaluate_a_trained_run(trained_run, routes_data, tmp_path):
    run, summary = trained_run
    kw = {"model_factory": build_standin, "config_loader": load_standin_config}
    r = evaluate(run, routes_data, split="val", **kw)
    assert r["routes"] == summary["routes"]["val_routes"] and r["overall"]["frames"] == 4
    assert set(r["per_lighting"]) <= set(LIGHTING_NAMES) and r["detect_threshold"] == 0.3
    assert sum(g["frames"] for g in r["per_lighting"].values()) == 4 and r["overall"]["ade_m"] > 0
    json.dumps(r)
    model = build_standin(load_standin_config(run / "model_config.yaml").model)
    model.load_state_dict(load_weights(run))
    assert evaluate(model, routes_data, split="all")["overall"]["frames"] == 12
    # weights from other sensors are refused
    other = tmp_path / "other"
    shutil.copytree(run, other)
    w = other / "model.safetensors"
    save_weights(w, load_weights(w), {**weights_metadata(w), "sensor_hash": "0123456789abcdef"})
    with pytest.raises(ConfigError, match="sensor hash 0123456789abcdef"):
        evaluate(other, routes_data, **kw)
    with pytest.raises(ConfigError, match="checkpoint not found"):
        evaluate(tmp_path / "nope", routes_data, **kw)


def test_vehicle_box_axis_error():
    """The two matched cars: one turned pi (same footprint: 0 error), one turned 0.5 rad (off by 0.5)."""
    b = _batch()
    out = _prediction(b)
    assert _score(out, b)["overall"]["vehicle_axis_err_median"] == pytest.approx(0.0, abs=1e-6)
    meta = out.density_meta.clone()
    h = 2  # density_meta channel of the heading (the map's channel 3)
    car0 = (b.density[0, ..., 0] > 0) & (b.density[0, ..., 3] != 0) & (b.density[0, ..., 4] > 2)
    car1 = (b.density[1, ..., 0] > 0) & (b.density[1, ..., 4] > 2)
    meta[0][car0, h] += np.pi
    meta[1][car1, h] += 0.5
    out.density_meta = meta
    o = _score(out, b)["overall"]
    assert o["vehicle_axis_off"] == pytest.approx(0.5)  # 0.5 rad > 0.35: one of the two
    assert o["vehicle_axis_err_median"] == pytest.approx(0.25, abs=1e-5)  # median of 0 and 0.5
