"""train.trainable: a head fine-tuned alone leaves every other tensor -- BatchNorm statistics included -- as it was."""

from __future__ import annotations

import pytest
import torch

from idvs.configio import ConfigError
from idvs.models.inputs import random_batch
from idvs.models.interfuser import build_model
from idvs.train.trainer import freeze_except
from tests.models.conftest import MICRO_SHAPES, micro_config


def test_only_the_named_parameters_move_and_frozen_batchnorm_stays_in_eval():
    torch.manual_seed(0)
    model = build_model(micro_config(light_focus=8))
    before = {k: v.clone() for k, v in model.state_dict().items()}
    n = freeze_except(model, ["heads.focus_light", "heads.light"])
    assert n == sum(1 for k, _ in model.named_parameters() if not k.startswith(("heads.focus_light", "heads.light")))
    model.train()
    assert not model.rgb_backbone.training and model.heads.focus_light.training
    opt = torch.optim.AdamW([p for p in model.parameters() if p.requires_grad], lr=1e-2)
    for _ in range(3):
        batch = random_batch(MICRO_SHAPES, 2)
        opt.zero_grad()
        torch.nn.functional.cross_entropy(model(batch).traffic_light, torch.tensor([0, 2])).backward()
        opt.step()
    after = model.state_dict()
    moved = sorted(k for k in after if not torch.equal(after[k], before[k]))
    assert moved and all(k.startswith(("heads.focus_light", "heads.light")) for k in moved)  # no BN statistic


def test_an_unknown_prefix_is_refused():
    with pytest.raises(ConfigError, match="name no parameter"):
        freeze_except(build_model(micro_config()), ["heads.nope"])
    assert freeze_except(build_model(micro_config()), []) == 0
