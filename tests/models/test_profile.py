"""profile_model: parameters and MACs per component (FlopCounterMode) and latency fields."""

from __future__ import annotations

import dataclasses

from idvs.models import profile as prof
from idvs.models.inputs import random_batch
from idvs.models.interfuser import build_model
from tests.models.conftest import MICRO_SHAPES, micro_config


def test_component_macs_and_params():
    model = build_model(micro_config())
    batch = random_batch(MICRO_SHAPES, 1)
    macs = prof.component_macs(model, batch)
    for c in prof.COMPONENTS:
        assert macs[c] > 0, c  # encoder included: the fused inference kernels are switched off for counting
    assert abs(sum(macs[c] for c in prof.COMPONENTS) - macs["total"]) < 1e-6 * macs["total"]
    params = prof.component_params(model)
    assert sum(params[c] for c in prof.COMPONENTS) == params["total"]


def test_absent_branch_is_zero():
    model = build_model(micro_config(dvs_views=()))
    macs = prof.component_macs(model, random_batch(MICRO_SHAPES, 1))
    assert macs["dvs_backbone"] == 0 and prof.component_params(model)["dvs_backbone"] == 0


def test_profile_model_and_table(monkeypatch):
    monkeypatch.setattr(prof, "input_shapes", lambda rig: dict(MICRO_SHAPES))
    cfg = dataclasses.replace(micro_config(), name="micro")
    d = prof.profile_model(cfg, batch_size=1, threads=1, repeats=2, warmup=1, train_batch_size=2, train_repeats=1)
    assert d["tokens"] == build_model(cfg).token_layout(MICRO_SHAPES).n_tokens
    assert d["fwd_ms"]["p50"] > 0 and d["train_samples_per_s"] > 0
    assert set(d["fwd_component_ms"]) == set(prof.COMPONENTS)
    table = prof.format_profile(d)
    assert "dvs_backbone" in table and "samples/s" in table and "micro" in table
