"""The whole model + loss can fit one fixed batch (gradient flow through every head and branch)."""

from __future__ import annotations

import pytest
import torch

from idvs.models.config import LossConfig
from idvs.models.inputs import random_batch
from idvs.models.interfuser import build_model
from idvs.models.losses import compute_losses
from tests.models.conftest import MICRO_SHAPES, micro_config


def _fit(steps: int, lr: float, one_cycle: bool) -> tuple[dict[str, float], dict[str, float]]:
    torch.manual_seed(0)
    model = build_model(micro_config())  # InterFuserDVS: RGB x4 + LiDAR + DVS x3
    batch = random_batch(MICRO_SHAPES, 4, seed=1)
    opt = torch.optim.AdamW(model.parameters(), lr=lr, weight_decay=0.0)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=lr, total_steps=steps, pct_start=0.1) if one_cycle \
        else None
    first: dict[str, float] = {}
    for _ in range(steps):
        loss, terms = compute_losses(model(batch), batch, LossConfig())
        first = first or {k: v.item() for k, v in terms.items()}
        opt.zero_grad()
        loss.backward()
        opt.step()
        if sched is not None:
            sched.step()
    model.eval()
    with torch.no_grad():
        _, terms = compute_losses(model(batch), batch, LossConfig())
    return first, {k: v.item() for k, v in terms.items()}


def test_loss_halves_in_30_steps():
    first, last = _fit(30, 3e-3, one_cycle=False)
    assert last["loss"] < 0.5 * first["loss"], (first["loss"], last["loss"])


@pytest.mark.slow
def test_overfit_one_batch_to_near_zero():
    first, last = _fit(500, 3e-3, one_cycle=True)
    assert last["loss"] < 0.01 * first["loss"], (first, last)
    assert last["prob"] < 0.05 and last["meta"] < 0.1 and last["tf"] < 0.2, last  # every head fits
