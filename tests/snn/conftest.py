"""Shared fixtures: a micro SNN-AFT config and a 3-route dataset with raw events (the project's collector)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
import torch

from idvs_snn.config import SnnAftConfig
from tests.models.conftest import micro_config


def micro_snn_config(**over) -> SnnAftConfig:
    """tests/models' micro InterFuserDVS with the event path of snn_aft (T 4 over the stored 100 ms)."""
    base = {f.name: getattr(micro_config(), f.name) for f in dataclasses.fields(micro_config())}
    base.update(name="snn_aft", dvs_init="scratch", dvs_geometry="view")
    base.update(over)
    return SnnAftConfig(**base)


@pytest.fixture(scope="session")
def event_data(tmp_path_factory) -> Path:
    from tests.train.conftest import make_routes_dataset

    return make_routes_dataset(tmp_path_factory.mktemp("snn_ds") / "tiny3")


@pytest.fixture(autouse=True)
def one_thread():
    old = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(old)
