from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path

import pytest

from idvs.train.config import AugmentConfig, SplitConfig, TrainConfig

ROUTES, FRAMES_PER_ROUTE = 3, 4  # the shared tiny dataset: 3 routes x 4 frames (noon, dusk, night)


def make_routes_dataset(root: Path) -> Path:
    """ROUTES short episodes of the train recipe with the tiny rig, via the project's collector (~6 s)."""
    from idvs.data.collect import load_collect_config
    from idvs.eval.collect_runner import collect

    cfg = replace(load_collect_config(), max_frames_per_route=FRAMES_PER_ROUTE)
    collect(root, cfg, workers=1, frames=ROUTES * FRAMES_PER_ROUTE, max_routes=ROUTES, progress=False)
    return root


@pytest.fixture(scope="session")
def routes_data(tmp_path_factory) -> Path:
    return make_routes_dataset(tmp_path_factory.mktemp("train_ds") / "tiny3")


def tiny_train_config(**kw) -> TrainConfig:
    """One held-out route (4 frames), 8 training frames, batch 2: 4 steps per epoch."""
    base = TrainConfig(batch_size=2, epochs=2, warmup_epochs=0.5, num_workers=0, log_every=2, checkpoint_every=3,
                       amp="off", split=SplitConfig(val_fraction=0.34), augment=AugmentConfig())
    return replace(base, **kw)


@contextmanager
def one_torch_thread() -> Iterator[None]:
    """The shared 2-core machine is often loaded: intra-op threads then spin; one thread is faster."""
    import torch

    n = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(n)


@pytest.fixture(autouse=True)
def _one_torch_thread():
    with one_torch_thread():
        yield


@pytest.fixture(scope="session")
def trained_run(routes_data, tmp_path_factory) -> tuple[Path, dict]:
    """One uninterrupted stand-in run on the shared dataset: (run directory, summary)."""
    from idvs.train.trainer import train
    from tests.train.standin import STANDIN

    run = tmp_path_factory.mktemp("runs") / "full"
    with one_torch_thread():
        return run, train("standin", tiny_train_config(), routes_data, run, progress=False, **STANDIN)
