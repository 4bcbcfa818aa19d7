"""The traffic-light targets: the stored 6 m label, the next signal's state and distance stored beside it, and the
braking-distance target derived from them (idvs.data.labels.braking_light_label, train.light_label: braking)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import torch

from idvs.configio import ConfigError
from idvs.data.dataset import DrivingDataset
from idvs.data.labels import (
    JUNCTION_RANGE_M,
    LIGHT_RANGE_M,
    NO_LIGHT_DIST_M,
    NONE,
    RouteContext,
    braking_light_label,
    derived_light_label,
    make_labels,
    range_light_label,
)
from idvs.sim.signals import GREEN, RED, YELLOW
from tests.data.test_collect import TINY, make_tiny_dataset


@pytest.fixture(scope="module")
def tiny_dataset(tmp_path_factory) -> Path:
    return make_tiny_dataset(tmp_path_factory.mktemp("ds") / "tiny")


def test_braking_label_reaches_6_m_plus_the_stopping_distance():
    # at 10 m/s and 2.5 m/s^2: 6 + 100 / 5 = 26 m; standing: the 6 m zone; no signal ahead: none at any distance
    ahead = np.array([RED, RED, YELLOW, GREEN, RED, NONE])
    dist = np.array([25.9, 26.1, 5.9, 6.1, 0.0, 1.0])
    speed = np.array([10.0, 10.0, 0.0, 0.0, 0.0, 10.0])
    got = braking_light_label(ahead, dist, speed, 2.5)
    assert got.dtype == np.float32 and got.shape == (6, 4)
    assert got.argmax(1).tolist() == [RED, NONE, YELLOW, NONE, RED, NONE]
    assert braking_light_label(np.array(GREEN), np.array(19.7), np.array(8.3), 2.5).argmax() == GREEN  # 19.78 m
    with pytest.raises(ValueError, match="brake_decel must be > 0"):
        braking_light_label(ahead, dist, speed, 0.0)


def test_range_label_is_the_state_within_a_fixed_distance_at_any_speed():
    ahead = np.array([RED, RED, GREEN, YELLOW, NONE, RED])
    dist = np.array([25.0, 25.1, 0.0, 12.0, 3.0, np.inf])
    got = range_light_label(ahead, dist)  # default: the junction head's 25 m
    assert JUNCTION_RANGE_M == 25.0 and got.dtype == np.float32 and got.shape == (6, 4)
    assert got.argmax(1).tolist() == [RED, NONE, GREEN, YELLOW, NONE, NONE]
    assert range_light_label(np.array(RED), np.array(12.0), 10.0).argmax() == NONE
    assert (range_light_label(ahead, dist, LIGHT_RANGE_M).argmax(1) == [NONE, NONE, GREEN, NONE, NONE, NONE]).all()
    with pytest.raises(ValueError, match="range_m must be >= 6"):
        range_light_label(ahead, dist, 5.0)


def test_derived_label_dispatches_to_the_two_targets():
    ahead, dist, speed = np.array([RED, GREEN]), np.array([20.0, 8.0]), np.array([10.0, 0.0])
    np.testing.assert_array_equal(derived_light_label("braking", ahead, dist, speed, 2.5, 25.0),
                                  braking_light_label(ahead, dist, speed, 2.5))
    np.testing.assert_array_equal(derived_light_label("range", ahead, dist, speed, 2.5, 10.0),
                                  range_light_label(ahead, dist, 10.0))
    with pytest.raises(ValueError, match="'braking' or 'range'"):
        derived_light_label("line", ahead, dist, speed, 2.5, 25.0)


def _gt():
    return SimpleNamespace(ego=SimpleNamespace(x=0.0, y=0.0, yaw=0.0), ego_size=(4.8, 2.0),
                           vehicles=np.zeros((0, 9)), pedestrians=np.zeros((0, 9)))


def test_make_labels_stores_the_next_signal_at_any_distance():
    wp = np.zeros((10, 2))
    far = make_labels(_gt(), wp, RouteContext(40.0, "signal", RED, False))
    assert far.traffic_light.argmax() == NONE  # the oracle's label: only within 6 m
    assert far.light_ahead == RED and far.light_dist_m == 40.0
    near = make_labels(_gt(), wp, RouteContext(LIGHT_RANGE_M - 0.1, "signal", GREEN, False))
    assert near.traffic_light.argmax() == GREEN and near.light_ahead == GREEN
    stop = make_labels(_gt(), wp, RouteContext(5.0, "stop", NONE, False))
    assert stop.light_ahead == NONE and stop.light_dist_m == NO_LIGHT_DIST_M


def test_collected_frames_carry_the_light_ahead_and_the_derived_targets(tiny_dataset):
    line = DrivingDataset(tiny_dataset)
    braking = DrivingDataset(tiny_dataset, light_label="braking", light_brake_decel=2.5)
    ranged = DrivingDataset(tiny_dataset, light_label="range", light_range_m=20.0)
    for i in range(TINY):
        raw = line.raw(i)
        ahead, dist = int(raw["light_ahead"]), float(raw["light_dist"])
        assert (ahead == NONE) == (not np.isfinite(dist))
        if np.argmax(raw["traffic_light"]) != NONE:  # the stored 6 m label agrees with the stored state
            assert ahead == np.argmax(raw["traffic_light"]) and dist <= LIGHT_RANGE_M
        want = braking_light_label(ahead, dist, float(raw["speed"]), 2.5)
        assert torch.equal(braking[i].traffic_light, torch.from_numpy(want))
        assert torch.equal(braking[i].waypoints, line[i].waypoints)  # only the light target differs
        assert torch.equal(ranged[i].traffic_light, torch.from_numpy(range_light_label(ahead, dist, 20.0)))


def test_braking_label_refuses_a_dataset_without_the_stored_light(tiny_dataset, tmp_path):
    old = tmp_path / "old"
    shutil.copytree(tiny_dataset, old)
    m = json.loads((old / "manifest.json").read_text())
    for k in ("light_ahead", "light_dist"):
        del m["keys"][k]
    (old / "manifest.json").write_text(json.dumps(m))
    DrivingDataset(old, verify=False)  # the 6 m label still loads
    with pytest.raises(ConfigError, match="needs the stored"):
        DrivingDataset(old, verify=False, light_label="braking")
    with pytest.raises(ConfigError, match="'range' needs the stored"):
        DrivingDataset(old, verify=False, light_label="range")
    with pytest.raises(ConfigError, match="light_label must be one of"):
        DrivingDataset(tiny_dataset, light_label="far")
