"""SNN-AFT through idvs's trainer: binned events augmented exactly like the event frames, a few steps, and an
exact resume of an SNN run."""

from __future__ import annotations

from dataclasses import replace

import torch
from safetensors.torch import load_file

from idvs.data.dataset import DrivingDataset, collate
from idvs.models import build_model, load_model_config
from idvs.models.config import ModelSpec
from idvs.train.augment import Augmenter, AugmentParams, ViewGeometry
from idvs.train.config import AugmentConfig
from idvs.train.trainer import train
from tests.snn.conftest import micro_snn_config
from tests.train.conftest import tiny_train_config


def test_binned_events_get_the_event_frames_augmentation(event_data):
    ds = DrivingDataset(event_data, with_events=True)
    model = build_model(micro_snn_config(bin_clip=1e6))
    b = model.prepare_batch(collate([ds[i] for i in (1, 2, 3)]))
    # event frames := the bins' sum, so both must agree after any geometric / polarity augmentation
    b = replace(b, **{f"dvs_{v}": x.sum(1) for v, x in b.dvs_bins.items()})
    aug = Augmenter(AugmentConfig(), ViewGeometry.from_rig(ds.manifest["rig"]), ds.norm.cfg)
    p = AugmentParams(flip=torch.tensor([True, False, True]), yaw=torch.tensor([0.1, -0.15, 0.0]),
                      zoom=torch.tensor([1.05, 0.92, 1.0]), brightness=torch.ones(3), contrast=torch.ones(3),
                      saturation=torch.ones(3), drop_polarity=torch.tensor([[0, -1, 1], [-1, -1, -1], [1, 0, -1]]))
    out = aug.apply(b, p)
    for v in ("front", "left", "right"):
        torch.testing.assert_close(out.dvs_bins[v].sum(1), getattr(out, f"dvs_{v}"))
        assert out.dvs_bins[v].shape == b.dvs_bins[v].shape
    assert float(out.dvs_bins["front"][0, :, 0].sum()) == 0.0  # frame 0 lost the OFF channel of its front view
    assert float(out.dvs_bins["front"][0, :, 1].sum()) > 0.0


def test_snn_run_resumes_exactly(event_data, tmp_path):
    spec = ModelSpec(model=micro_snn_config(), loss=load_model_config("snn_aft_tiny").loss)
    tc = tiny_train_config(epochs=1)  # 8 training frames, batch 2: 4 steps
    full = train(spec, tc, event_data, tmp_path / "full", progress=False)
    assert full["steps"] == 4
    part = train(spec, tc, event_data, tmp_path / "part", max_steps=2, progress=False)
    assert part["status"] == "stopped at max_steps"
    done = train(spec, tc, event_data, tmp_path / "part", resume=True, progress=False)
    assert done["steps"] == 4 and done["resumed"]
    a = load_file(str(tmp_path / "full" / "model.safetensors"))
    b = load_file(str(tmp_path / "part" / "model.safetensors"))
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    assert any(k.startswith("dvs_backbone.body.") for k in a)
