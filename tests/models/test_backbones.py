"""Cross-modal transfer init (§3.7), local-only pretrained weights, and checkpoint initialisation."""

from __future__ import annotations

import socket
from dataclasses import replace

import pytest
import timm
import torch
from safetensors.torch import save_file

from idvs.configio import ConfigError
from idvs.models import backbones
from idvs.models.backbones import adapt_first_conv, init_from_checkpoint
from idvs.models.interfuser import build_model
from tests.models.conftest import micro_config


def _split(model):
    rgb, dvs = model.rgb_backbone, model.dvs_backbone
    first = f"body.{dvs.first_conv}"
    return rgb.state_dict(), dvs.state_dict(), first


def test_adapt_first_conv_is_scaled_channel_mean():
    w = torch.arange(2 * 3 * 1 * 1, dtype=torch.float32).reshape(2, 3, 1, 1)  # [[0, 1, 2], [3, 4, 5]]
    out = adapt_first_conv(w, 2)
    expect = torch.tensor([[1.5, 1.5], [6.0, 6.0]]).reshape(2, 2, 1, 1)  # mean * 3 / 2
    torch.testing.assert_close(out, expect)
    x = torch.rand(1, 1, 4, 4)  # the same signal on every channel keeps its pre-activation
    torch.testing.assert_close(torch.conv2d(x.expand(1, 2, 4, 4), out), torch.conv2d(x.expand(1, 3, 4, 4), w))


def test_dvs_initialised_from_rgb():
    torch.manual_seed(0)
    model = build_model(micro_config(dvs_init="rgb"))
    rgb, dvs, first = _split(model)
    assert rgb[first].shape[1] == 3 and dvs[first].shape[1] == 2
    torch.testing.assert_close(dvs[first], rgb[first].mean(1, keepdim=True).expand_as(dvs[first]) * 1.5)
    deeper = [k for k in dvs if k != first]
    assert len(deeper) > 10
    for k in deeper:
        assert torch.equal(dvs[k], rgb[k]), k
    assert any("dvs_backbone: " in line for line in model.init_log)


def test_dvs_from_scratch_differs():
    torch.manual_seed(0)
    model = build_model(micro_config(dvs_init="scratch"))
    rgb, dvs, first = _split(model)
    weights = [k for k in dvs if k.endswith("weight") and dvs[k].ndim == 4 and k != first]
    assert not torch.allclose(dvs[first], adapt_first_conv(rgb[first], 2))
    assert all(not torch.equal(dvs[k], rgb[k]) for k in weights)
    assert model.init_log == []


def test_two_stage_checkpoint_init():
    torch.manual_seed(0)
    stage1 = build_model(micro_config(dvs_views=()))  # "trained" interfuser
    with torch.no_grad():
        for p in stage1.parameters():
            p.add_(0.5)  # make its weights distinguishable from any fresh init
    stage2 = build_model(micro_config(dvs_init="rgb"))
    report = init_from_checkpoint(stage2, stage1.state_dict())
    sd1, sd2 = stage1.state_dict(), stage2.state_dict()
    assert set(report.loaded) == set(sd1)  # everything of interfuser exists in interfuser_dvs
    assert all(k.startswith("dvs_backbone.") for k in report.transferred) and report.transferred
    assert report.skipped == ()
    for k in report.loaded:
        assert torch.equal(sd2[k], sd1[k]), k
    first = f"dvs_backbone.body.{stage2.dvs_backbone.first_conv}"
    rgb_first = first.replace("dvs_backbone", "rgb_backbone")
    torch.testing.assert_close(sd2[first], adapt_first_conv(sd1[rgb_first], 2))
    deeper = [k for k in report.transferred if k != first]
    assert all(torch.equal(sd2[k], sd1[k.replace("dvs_backbone", "rgb_backbone")]) for k in deeper)
    # left at init: only what interfuser lacks (DVS projection and DVS source embeddings)
    assert report.missing and all(".dvs" in k for k in report.missing), report.missing
    assert "loaded" in report.summary()


def test_checkpoint_with_dvs_is_not_overwritten():
    a = build_model(micro_config())
    b = build_model(micro_config(dvs_init="scratch"))
    report = init_from_checkpoint(a, b.state_dict())  # a dvs checkpoint: keep its DVS weights
    assert report.transferred == () and report.missing == ()
    first = f"dvs_backbone.body.{a.dvs_backbone.first_conv}"
    assert torch.equal(a.state_dict()[first], b.state_dict()[first])


def _no_network(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("network access attempted")

    monkeypatch.setattr(socket, "socket", refuse)
    monkeypatch.setattr(socket, "create_connection", refuse)


def test_pretrained_is_local_and_never_downloads(tmp_path, monkeypatch):
    cfg = micro_config()
    donor = timm.create_model("test_resnet", pretrained=False, stem_width=8, channels=(8, 16, 16, 16))
    sd = {k: v.contiguous() for k, v in donor.state_dict().items()}  # timm classification keys incl. fc.*
    path = tmp_path / "rgb.safetensors"
    save_file(sd, str(path))
    calls = []
    real = timm.create_model

    def spy(*args, **kwargs):
        calls.append(kwargs.get("pretrained"))
        return real(*args, **kwargs)

    monkeypatch.setattr(backbones.timm, "create_model", spy)
    _no_network(monkeypatch)
    model = build_model(replace(cfg, pretrained=str(path)))
    assert calls and all(p is False for p in calls)
    own = model.rgb_backbone.body.state_dict()
    assert all(torch.equal(own[k], sd[k]) for k in own)
    first = f"body.{model.dvs_backbone.first_conv}"  # and the DVS backbone got the transferred weights
    torch.testing.assert_close(model.dvs_backbone.state_dict()[first], adapt_first_conv(sd[first[5:]], 2))


def test_pretrained_wrong_architecture(tmp_path):
    donor = timm.create_model("resnet10t", pretrained=False)
    path = tmp_path / "other.safetensors"
    save_file({k: v.contiguous() for k, v in donor.state_dict().items()}, str(path))
    with pytest.raises(ConfigError, match="pretrained: .*(lacks|shape)"):
        build_model(replace(micro_config(), pretrained=str(path)))
