"""Model / loss config loading and validation: every bad config is a one-line ConfigError."""

from __future__ import annotations

import dataclasses

import pytest
import yaml

from idvs.configio import ConfigError, load
from idvs.models.config import (
    MODEL_CONFIG_DIR,
    LossConfig,
    ModelConfig,
    load_model_config,
    model_config_path,
)

NAMES = ("interfuser_tiny", "interfuser_dvs_tiny", "interfuser_paper", "interfuser_dvs_paper")


@pytest.mark.parametrize("name", NAMES)
def test_shipped_configs_load(name):
    spec = load_model_config(name)
    cfg = spec.model
    if "tiny" in name:  # App. A's weights, and ours for the density existence term (models/config.py)
        assert spec.loss == LossConfig(density_prob="bce", density_balance="pos_weight")
    else:
        assert spec.loss == LossConfig()  # the YAML repeats the documented defaults (§4.2, App. A)
    assert ("dvs_front" in cfg.sources) == ("dvs" in name)
    assert cfg.sources[:5] == ("rgb_front", "rgb_left", "rgb_right", "rgb_focus", "lidar")


def test_paper_sizes():
    cfg = load_model_config("interfuser_dvs_paper").model  # §4.2: 6 layers, 8 heads, D 256, FFN x4
    assert (cfg.enc_layers, cfg.heads, cfg.embed_dim, cfg.ffn_mult, cfg.dec_layers) == (6, 8, 256, 4, 6)
    assert cfg.rgb_backbone == cfg.dvs_backbone == "resnet50d" and cfg.lidar_backbone == "resnet18d"
    assert cfg.density_grid == 20  # one query per density cell, as InterFuser


def test_tiny_pairs_differ_only_in_dvs():
    a, b = load_model_config("interfuser_tiny").model, load_model_config("interfuser_dvs_tiny").model
    diff = {k for k in vars(a) if getattr(a, k) != getattr(b, k)}
    # so interfuser_tiny checkpoints initialise interfuser_dvs_tiny (dvs_geometry only concerns DVS views)
    assert diff == {"name", "dvs_views", "dvs_geometry"}


def test_loader_ignores_other_sections(tmp_path):
    data = yaml.safe_load(model_config_path("interfuser_tiny").read_text())
    data["train"] = {"epochs": 50, "lr": 5e-4, "anything": [1, 2]}  # the trainer's section
    p = tmp_path / "m.yaml"
    p.write_text(yaml.safe_dump(data))
    assert load_model_config(p) == load_model_config("interfuser_tiny")  # .model and .loss
    assert load_model_config(str(p)).loss == load_model_config("interfuser_tiny").loss


def _bad(tmp_path, **over) -> str:
    data = yaml.safe_load(model_config_path("interfuser_dvs_tiny").read_text())
    data["model"].update(over)
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError) as e:
        load_model_config(p)
    msg = str(e.value)
    assert "\n" not in msg and str(p) in msg
    return msg


def test_unknown_key(tmp_path):
    assert "unknown field(s) ['embed_dims']" in _bad(tmp_path, embed_dims=64)


def test_unknown_timm_model(tmp_path):
    assert "unknown timm model 'resnet_does_not_exist'" in _bad(tmp_path, rgb_backbone="resnet_does_not_exist",
                                                                  dvs_backbone="resnet_does_not_exist")


def test_pretrained_missing(tmp_path):
    assert "file not found" in _bad(tmp_path, pretrained=str(tmp_path / "nope.safetensors"))


def test_pretrained_remote_refused(tmp_path):
    assert "not a local file" in _bad(tmp_path, pretrained="hf-hub:timm/resnet50d.a1_in1k")
    assert "not a local file" in _bad(tmp_path, pretrained="https://example.org/w.safetensors")


@pytest.mark.parametrize("over, needle", [
    ({"rgb_views": ["front", "rear"]}, "unknown view(s) ['rear']"),
    ({"dvs_backbone": "resnet18d"}, "dvs_backbone == rgb_backbone"),
    ({"density_grid": 3}, "must divide R = 20"),
    ({"heads": 5}, "heads: must divide embed_dim"),
    ({"dvs_init": "imagenet"}, "expected one of ['rgb', 'scratch']"),
    ({"rgb_stage": 5}, "rgb_stage"),
    ({"backbone_channels": [8, 8, 8]}, "expected 4 items"),
])
def test_invalid_fields(tmp_path, over, needle):
    assert needle in _bad(tmp_path, **over)


def test_widths_need_a_resnet():
    with pytest.raises(ConfigError, match="need a timm ResNet"):
        ModelConfig(rgb_backbone="test_efficientnet", dvs_views=(), backbone_stem_width=8)


def test_unknown_name_lists_known():
    with pytest.raises(ConfigError, match="known: .*interfuser_dvs_tiny"):
        load_model_config("interfuser_huge")


def test_bad_loss_section(tmp_path):
    p = tmp_path / "l.yaml"
    p.write_text("loss:\n  lambda_wp: -1.0\n")
    with pytest.raises(ConfigError, match="lambda_wp: must be >= 0"):
        load(LossConfig, p, section="loss")


def test_every_shipped_yaml_is_a_model_config():
    for p in MODEL_CONFIG_DIR.glob("*.yaml"):
        load_model_config(p)


def test_a_model_config_extends_another(tmp_path):
    from idvs.models.config import load_model_config

    over = tmp_path / "axis.yaml"
    over.write_text("extends: interfuser_dvs_tiny\nloss:\n  density_heading: axis\n")
    base, spec = load_model_config("interfuser_dvs_tiny"), load_model_config(over)
    assert spec.model == base.model and spec.loss.density_heading == "axis"
    assert dataclasses.replace(spec.loss, density_heading="direction") == base.loss
    loop = tmp_path / "loop.yaml"
    loop.write_text(f"extends: {loop}\nloss: {{}}\n")
    with pytest.raises(ConfigError, match="loops back"):
        load_model_config(loop)
    bad = tmp_path / "bad.yaml"
    bad.write_text("extends: interfuser_dvs_tiny\nloss:\n  density_heading: sideways\n")
    with pytest.raises(ConfigError, match="density_heading"):
        load_model_config(bad)
