"""Shared fixtures: a micro InterFuser(DVS) config and small input shapes (fast on 2 CPU cores)."""

from __future__ import annotations

import dataclasses

import pytest
import torch

from idvs.models.config import DVS_VIEWS, ModelConfig

# tiny inputs of the real layout: square RGB views, DVS at a 4:3 "sensor" resolution, square LiDAR BEV
MICRO_SHAPES = {"rgb_front": (3, 48, 48), "rgb_left": (3, 32, 32), "rgb_right": (3, 32, 32), "rgb_focus": (3, 32, 32),
                "dvs_front": (2, 48, 64), "dvs_left": (2, 36, 48), "dvs_right": (2, 36, 48), "lidar": (2, 48, 48)}


def micro_config(**over) -> ModelConfig:
    """The smallest sensible model: test_resnet slimmed, D 32, one encoder and one decoder layer."""
    base = ModelConfig(name="micro", rig="tiny", dvs_views=DVS_VIEWS, rgb_backbone="test_resnet",
                       lidar_backbone="test_resnet", dvs_backbone="test_resnet", rgb_stage=3, lidar_stage=3,
                       dvs_stage=3, backbone_stem_width=8, backbone_channels=(8, 16, 16, 16), embed_dim=32,
                       heads=2, enc_layers=1, dec_layers=1, ffn_mult=2, dropout=0.0, density_grid=5,
                       density_hidden=32, density_cell_dim=16, gru_hidden=32)
    return dataclasses.replace(base, **over)


@pytest.fixture
def micro_cfg() -> ModelConfig:
    return micro_config()


@pytest.fixture(autouse=True)
def one_thread():
    """One intra-op thread: these models are tiny, and on a shared 2-core machine a second OpenMP thread
    that is descheduled stalls every parallel region (10-20x slower forwards observed)."""
    old = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(old)
