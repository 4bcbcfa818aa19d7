"""Train config: paper YAML = dataclass defaults (the §4.2 values), strict loading, the LR schedule."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from idvs.configio import ConfigError
from idvs.train.config import TrainConfig, load_train_config
from idvs.train.trainer import WarmupCosine


def test_paper_yaml_equals_defaults_and_paper_values():
    c = load_train_config("paper")
    assert c == TrainConfig()
    assert (c.batch_size, c.epochs, c.lr, c.weight_decay) == (32, 50, 5e-4, 0.01)
    assert (c.grad_clip, c.warmup_epochs) == (0.1, 5.0)
    a = c.augment
    assert (a.flip_p, a.scale, a.rotation_deg) == (0.5, (0.9, 1.1), 10.0)
    t = load_train_config("tiny")
    assert (t.lr, t.weight_decay, t.grad_clip) == (c.lr, c.weight_decay, c.grad_clip)
    # tiny drops only the geometric augmentations (the issue-13 A/B), keeps flip and the photometric ones
    assert t.augment == replace(c.augment, scale=(1.0, 1.0), rotation_deg=0.0)


def test_unknown_key_and_bad_values_name_file_and_field(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("train:\n  batch_size: 4\n  bogus: 1\n")
    with pytest.raises(ConfigError, match=r"bad\.yaml.*bogus"):
        load_train_config(p)
    p.write_text("train:\n  augment:\n    flip_p: 1.5\n")
    with pytest.raises(ConfigError, match=r"bad\.yaml.*flip_p"):
        load_train_config(p)
    p.write_text("train:\n  amp: fp16\n")
    with pytest.raises(ConfigError, match="amp"):
        load_train_config(p)
    with pytest.raises(ConfigError, match="unknown train config .nope."):
        load_train_config("nope")


def test_extends_lays_a_train_config_over_another(tmp_path):
    base, ranged = load_train_config("tiny_dagger"), load_train_config("tiny_range")
    assert base.light_label == "line" and ranged.light_label == "range"
    assert ranged == replace(base, light_label="range", light_range_m=25.0)
    from idvs.data.labels import JUNCTION_RANGE_M, LIGHT_RANGE_M  # the defaults and bound are the labels' constants
    assert TrainConfig().light_range_m == JUNCTION_RANGE_M
    assert TrainConfig(light_range_m=LIGHT_RANGE_M).light_range_m == LIGHT_RANGE_M
    with pytest.raises(ConfigError):
        TrainConfig(light_range_m=LIGHT_RANGE_M - 0.1)
    p = tmp_path / "over.yaml"
    p.write_text("extends: tiny\ntrain:\n  epochs: 3\n  augment:\n    flip_p: 0.0\n")
    tiny = load_train_config("tiny")
    assert load_train_config(p) == replace(tiny, epochs=3, augment=replace(tiny.augment, flip_p=0.0))
    p.write_text("extends: over\ntrain: {}\n")
    with pytest.raises(ConfigError, match="unknown train config .over."):
        load_train_config(p)
    p.write_text("other: 1\n")
    with pytest.raises(ConfigError, match="missing section 'train'"):
        load_train_config(p)


def test_lr_schedule_warmup_then_cosine():
    s = WarmupCosine(base_lr=1e-3, min_lr=1e-5, warmup_steps=4, total_steps=14)
    assert [s.lr_at(k) for k in range(4)] == pytest.approx([2.5e-4, 5e-4, 7.5e-4, 1e-3])
    # cosine over the 10 steps after warm-up: min + (base - min) (1 + cos(pi t)) / 2, t = (k - 4) / 10
    assert s.lr_at(4) == pytest.approx(1e-3)
    assert s.lr_at(9) == pytest.approx(1e-5 + 0.5 * (1e-3 - 1e-5))  # half way: t = 0.5
    assert s.lr_at(6) == pytest.approx(1e-5 + 0.5 * 0.99e-3 * (1 + math.cos(math.pi * 0.2)))
    assert s.lr_at(13) == pytest.approx(1e-5 + 0.5 * 0.99e-3 * (1 + math.cos(math.pi * 0.9)))
    assert s.lr_at(14) == pytest.approx(1e-5)
    lrs = [s.lr_at(k) for k in range(4, 15)]
    assert all(a > b for a, b in zip(lrs, lrs[1:], strict=False))
    assert WarmupCosine(1.0, 0.0, 0, 2).lr_at(0) == 1.0  # no warm-up
    # the paper's schedule with 100 steps per epoch: warm-up ends at step 500, then cosine to 0 at 5000
    p = WarmupCosine(5e-4, 0.0, 500, 5000)
    assert p.lr_at(499) == pytest.approx(5e-4) and p.lr_at(2750) == pytest.approx(2.5e-4)


def test_every_shipped_train_config_loads_and_its_trainable_names_parameters():
    """A typo in a shipped train YAML (or a `trainable` prefix naming no layer of the model it is written for)
    fails here rather than after a data collection, when its `idvs train` starts."""
    from idvs.models.config import load_model_config
    from idvs.models.registry import build_model
    from idvs.train.config import TRAIN_CONFIG_DIR
    from idvs.train.trainer import freeze_except

    # the light-head stages and the models they are run on (their YAML headers)
    models = {"tiny_focus_light_head": "interfuser_dvs_tiny_focus_light",
              "tiny_focus_light_only": "interfuser_dvs_tiny_focus_light",
              "tiny_snn_light_head": "snn_aft_tiny_focus_light"}
    # ablation_models.yaml is `idvs repro models`' recipe (stages naming these configs), not a train config
    names = sorted(p.stem for p in TRAIN_CONFIG_DIR.glob("*.yaml") if p.stem != "ablation_models")
    assert set(models) <= set(names)
    for name in names:
        cfg = load_train_config(name)
        if cfg.trainable:
            assert name in models, f"{name}: a trainable list without a model to check it on"
            model = build_model(load_model_config(models[name]).model)
            total = sum(1 for _ in model.parameters())
            frozen = freeze_except(model, cfg.trainable)
            assert 0 < frozen < total
            assert all(p.requires_grad == any(n.startswith(q) for q in cfg.trainable)
                       for n, p in model.named_parameters())
