"""SNN-AFT on real collected frames: shapes, binning against the stored events, causality of the per-bin
outputs, ANN->SNN transfer, the registries, failure paths."""

from __future__ import annotations

from dataclasses import replace

import pytest
import torch

from idvs.configio import ConfigError
from idvs.control.agent import resolve_agent
from idvs.data.dataset import DrivingDataset, collate
from idvs.models import build_model, compute_losses, load_model_config
from idvs.models.config import model_config_from_json
from idvs.train.trainer import model_config_dict
from idvs_snn.config import SnnAftConfig
from idvs_snn.model import SnnAft
from tests.models.conftest import micro_config
from tests.snn.conftest import micro_snn_config


@pytest.fixture(scope="module")
def batch(event_data):
    ds = DrivingDataset(event_data, with_events=True)
    return collate([ds[i] for i in (1, 2, 3)])  # frames 1..3 of route 0 (frame 0 has half a window)


def test_forward_shapes_and_loss(batch):
    torch.manual_seed(0)
    model = build_model(micro_snn_config())
    assert isinstance(model, SnnAft)
    out = model(batch)
    assert out.waypoints.shape == (3, 10, 2) and out.density_logit.shape == (3, 20, 20)
    total, terms = compute_losses(out, batch, load_model_config("snn_aft_tiny").loss)
    total.backward()
    assert torch.isfinite(total)
    assert model.dvs_backbone.body.conv1[0].weight.grad.abs().sum() > 0  # gradients reach the SNN's first conv
    assert model.rates and all(0.0 <= r <= 2.0 for r in model.rates.values())


def test_bins_hold_exactly_the_stored_events(batch):
    """With the whole stored window, the T bins together hold every event of the frame (uncapped counts)."""
    model = build_model(micro_snn_config(bin_clip=1e9))
    prepared = model.prepare_batch(batch)
    for view in ("front", "left", "right"):
        bins = prepared.dvs_bins[view]  # (B, T, 2, H, W)
        assert bins.shape[1] == 4
        for b in range(3):
            ev = batch.events[view][b]
            assert float(bins[b].sum()) * 1e9 == pytest.approx(len(ev), rel=1e-6)
            hist = torch.zeros(2, *bins.shape[-2:])
            hist.index_put_((ev[:, 3], ev[:, 1], ev[:, 0]), torch.ones(len(ev)), accumulate=True)
            torch.testing.assert_close(bins[b].sum(0) * 1e9, hist)


def test_per_bin_outputs_are_causal(batch):
    """Output after bin k ignores the events of later bins: moving the last bin's events changes only the last."""
    torch.manual_seed(0)
    model = build_model(micro_snn_config())
    prep = model.prepare_batch(batch)
    with torch.no_grad():  # BatchNorm running statistics of real inputs (at init they silence every neuron)
        for _ in range(30):
            model(prep)
    model.eval()
    bins = {v: x.clone() for v, x in prep.dvs_bins.items()}
    for v in bins:
        bins[v][:, -1] = torch.rand_like(bins[v][:, -1])
    with torch.no_grad():
        a = model.forward_bins(prep)
        b = model.forward_bins(replace(prep, dvs_bins=bins))
        full = model(prep)
    for k in range(3):
        torch.testing.assert_close(a[k].waypoints, b[k].waypoints)
    assert not torch.allclose(a[3].waypoints, b[3].waypoints)
    torch.testing.assert_close(a[3].waypoints, full.waypoints)  # the last bin's output is the frame output


def test_cached_path_between_frames(batch):
    """forward_cached with a frame's own tokens and its own events at its own time is the frame output; a
    window ending one bin (25 ms) earlier bins the same events one bin later in the window."""
    torch.manual_seed(0)
    model = build_model(micro_snn_config()).eval()
    with torch.no_grad():
        slow = model.slow_tokens(batch)
        same = model.forward_cached(slow, batch, batch)
        full = model(batch)
    torch.testing.assert_close(same.waypoints, full.waypoints)
    torch.testing.assert_close(same.density_logit, full.density_logit)
    shifted = model.prepare_batch(replace(batch, time_us=batch.time_us - 25_000)).dvs_bins["front"]
    torch.testing.assert_close(shifted[:, 1:], model.prepare_batch(batch).dvs_bins["front"][:, :-1])


def test_ann_to_snn_transfer():
    from idvs.models.interfuser import build_model as build_interfuser

    torch.manual_seed(0)
    ann = build_interfuser(micro_config())
    sd = ann.state_dict()
    snn = build_model(micro_snn_config())
    rep = snn.init_from_state(sd)
    dvs_keys = [k for k in snn.state_dict() if k.startswith("dvs_backbone.")]
    assert dvs_keys and all(k in rep.loaded for k in dvs_keys)
    torch.testing.assert_close(snn.dvs_backbone.body.conv1[0].weight, ann.dvs_backbone.body.conv1[0].weight)
    assert any(k.startswith("rgb_backbone.") for k in rep.loaded) and any(k.startswith("heads.") for k in rep.loaded)
    scratch = build_model(micro_snn_config(snn_init="scratch"))
    rep2 = scratch.init_from_state(sd)
    assert not any(k.startswith("dvs_backbone.") for k in rep2.loaded)
    assert not any(k.startswith("aft.layers.") for k in rep.loaded)  # aft_init: scratch (the default)


def test_aft_init_from_the_ann_encoder():
    """aft_init: encoder -- the AFT's fusion layers start as the ANN's trained encoder layers, tensor for tensor."""
    from idvs.models.interfuser import build_model as build_interfuser

    torch.manual_seed(0)
    ann = build_interfuser(micro_config())
    snn = build_model(micro_snn_config(aft_init="encoder"))
    rep = snn.init_from_state(ann.state_dict())
    aft = {k.removeprefix("aft.layers."): v for k, v in snn.state_dict().items() if k.startswith("aft.layers.")}
    enc = {k.removeprefix("encoder.layers."): v for k, v in ann.state_dict().items() if k.startswith("encoder.layers.")}
    assert aft and aft.keys() == enc.keys()
    for k, v in aft.items():
        torch.testing.assert_close(v, enc[k])
    assert all(f"aft.layers.{k}" in rep.loaded for k in aft)
    assert "AFT layer tensors: " + str(len(aft)) in snn.init_log[-1]
    src = snn.aft.source
    assert not any(p.abs().sum() for p in (src.pose.weight, src.pose.bias, src.time.weight, src.time.bias))
    fresh = build_model(micro_snn_config())  # aft_init: scratch keeps the random projections
    fresh.init_from_state(ann.state_dict())
    assert fresh.aft.source.pose.weight.abs().sum() > 0
    with pytest.raises(ConfigError, match="aft_init"):
        micro_snn_config(aft_init="ann")


def test_config_roundtrip_and_registries():
    cfg = micro_snn_config()
    back = model_config_from_json(__import__("json").dumps(model_config_dict(
        type("S", (), {"model": cfg, "loss": load_model_config("snn_aft_tiny").loss})())), "test")
    assert isinstance(back, SnnAftConfig) and back == cfg
    spec = load_model_config("snn_aft_tiny")
    assert isinstance(spec.model, SnnAftConfig) and spec.model.uses_events and spec.model.bins == 4
    assert resolve_agent("snn_aft").__name__ == "SnnAftAgent"


def test_bad_configs_fail_clearly(batch):
    with pytest.raises(ConfigError, match="DVS views"):
        micro_snn_config(dvs_views=())
    with pytest.raises(ConfigError, match="dvs_init"):
        micro_snn_config(dvs_init="rgb")
    with pytest.raises(ConfigError, match="window_us"):
        build_model(micro_snn_config(window_us=150_000))
    model = build_model(micro_snn_config())
    with pytest.raises(ConfigError, match="raw events"):
        model(replace(batch, events=None))


def test_inference_fusion_keeps_the_outputs(batch):
    """fuse_for_inference folds the ANN backbones' and the SEW-ResNet's BatchNorms: same outputs, no BN left."""
    from idvs.models.interfuser import fuse_for_inference

    torch.manual_seed(0)
    model = build_model(micro_snn_config())
    prep = model.prepare_batch(batch)
    with torch.no_grad():
        for _ in range(30):  # real running statistics, so that neurons fire
            model(prep)
    model.eval()
    fused = fuse_for_inference(model)
    assert not any(isinstance(m, torch.nn.BatchNorm2d) for m in fused.dvs_backbone.modules())
    with torch.no_grad():
        a, b = model(prep), fused(prep)
    assert sum(model.rates.values()) > 0
    torch.testing.assert_close(a.waypoints, b.waypoints, rtol=1e-4, atol=1e-4)
    torch.testing.assert_close(a.density_logit, b.density_logit, rtol=1e-4, atol=1e-4)


def test_open_loop_metrics_load_the_events_an_snn_needs(event_data):
    from idvs.train.openloop import evaluate

    torch.manual_seed(0)
    d = evaluate(build_model(micro_snn_config()), event_data, split="all", batch_size=4)
    assert d["overall"]["frames"] == 12 and d["overall"]["ade_m"] > 0
