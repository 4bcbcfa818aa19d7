"""The torch Dataset: consistent typed samples, collate, one normalisation, errors name the shard."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch
from torch.utils.data import DataLoader

from idvs.configio import ConfigError
from idvs.data import shards as sh
from idvs.data.dataset import DrivingDataset, Sample, collate, load_norm_config
from idvs.sensors.event_frames import polarity_histogram
from idvs.sensors.provenance import sensor_hash
from idvs.sensors.rig import load_rig
from tests.data.test_collect import TINY, copy_dataset, make_tiny_dataset


@pytest.fixture(scope="module")
def tiny_dataset(tmp_path_factory) -> Path:
    return make_tiny_dataset(tmp_path_factory.mktemp("ds") / "tiny")


def test_sample_shapes_dtypes_and_values(tiny_dataset):
    ds = DrivingDataset(tiny_dataset, with_events=True)
    assert len(ds) == TINY
    s = ds[5]
    assert isinstance(s, Sample)
    assert s.rgb_front.shape == (3, 96, 96) and s.rgb_front.dtype == torch.float32
    assert s.rgb_left.shape == (3, 64, 64) and s.rgb_focus.shape == (3, 64, 64)
    assert s.dvs_front.shape == (2, 96, 128) and s.dvs_left.shape == (2, 72, 96)
    assert s.lidar.shape == (2, 96, 96) and 0 <= s.lidar.min() and s.lidar.max() <= 1
    assert s.waypoints.shape == (10, 2) and s.density.shape == (20, 20, 7) and s.traffic_light.sum() == 1
    assert s.command.dtype == torch.int64 and s.speed.shape == () and s.target_point.shape == (2,)
    raw = ds.raw(5)
    assert np.array_equal(ds.norm.rgb_inverse(s.rgb_front), raw["rgb_front"])  # one normalisation, invertible
    assert torch.equal(s.lidar, torch.from_numpy(raw["lidar_bev"].astype(np.float32) / 5))
    ev = s.events["front"]  # raw events agree with the stored event frame
    rec = np.zeros(len(ev), sh.EVENT_DTYPE)
    rec["x"], rec["y"], rec["p"] = ev[:, 0].numpy(), ev[:, 1].numpy(), ev[:, 3].numpy().astype(bool)
    assert np.array_equal(np.minimum(polarity_histogram(rec, 96, 128), 255), raw["evframe_front"])
    m = load_norm_config().event_clip
    assert torch.allclose(s.dvs_front, torch.from_numpy(np.array(raw["evframe_front"])).float().clamp(0, m) / m)


def test_dataloader_batches(tiny_dataset):
    dl = DataLoader(DrivingDataset(tiny_dataset), batch_size=4, shuffle=True, collate_fn=collate,
                    generator=torch.Generator().manual_seed(0))
    seen = []
    for b in dl:
        assert b.rgb_front.shape == (4, 3, 96, 96) and b.density.shape == (4, 20, 20, 7) and b.events is None
        seen += b.index.tolist()
    assert sorted(seen) == list(range(TINY))


def test_same_index_same_sample(tiny_dataset):
    a, b = DrivingDataset(tiny_dataset)[3], DrivingDataset(tiny_dataset, verify=False)[3]
    assert torch.equal(a.rgb_front, b.rgb_front) and torch.equal(a.waypoints, b.waypoints)


def test_damaged_shard_raises_naming_file(tiny_dataset, tmp_path):
    root = copy_dataset(tiny_dataset, tmp_path / "ds")
    ds = DrivingDataset(root)
    p = root / ds.shards[0].file / "rgb_front.npy"
    raw = bytearray(p.read_bytes())
    raw[-5000] ^= 0x01
    p.write_bytes(bytes(raw))
    with pytest.raises(sh.ShardError, match=p.name):
        ds[0]
    with pytest.raises(IndexError):
        ds[len(ds)]


def test_dataset_refuses_data_from_other_sensors(tiny_dataset, tmp_path):
    """The manifest records the hash of the resolved sensor configs; serving another rig is a one-line error."""
    m = sh.read_manifest(tiny_dataset)
    rig = load_rig(m["rig"]["name"])
    assert m["sensor_hash"] == sensor_hash(rig) and m["commit"]
    assert len(DrivingDataset(tiny_dataset, rig=rig)) == TINY
    with pytest.raises(ConfigError, match="sensor hash"):
        DrivingDataset(tiny_dataset, rig=replace(rig, camera="ideal"))  # the pre-issue-9 camera
    root = copy_dataset(tiny_dataset, tmp_path / "old")
    m.pop("sensor_hash")
    sh.write_manifest(root, m)
    with pytest.raises(ConfigError, match="no sensor hash recorded"):
        DrivingDataset(root)
    assert len(DrivingDataset(root, check_sensors=False)) == TINY
