"""Dataset subsets (``shards.write_subset``) and hashing each shard once per process."""

from __future__ import annotations

import pickle
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from idvs.configio import ConfigError
from idvs.data import shards as sh
from idvs.data.collect import load_collect_config
from idvs.data.dataset import DrivingDataset
from idvs.eval.collect_runner import collect
from tests.train.conftest import make_routes_dataset


@pytest.fixture(scope="module")
def three_routes(tmp_path_factory) -> Path:
    return make_routes_dataset(tmp_path_factory.mktemp("sub") / "src")


def test_subset_links_the_chosen_episodes(three_routes, tmp_path):
    src = sh.read_manifest(three_routes)
    eps = list(src["episodes"])
    assert len(eps) == 3
    sub = sh.write_subset(three_routes, tmp_path / "sub", [eps[2], eps[0]])  # kept in the source's order
    assert list(sub["episodes"]) == [eps[0], eps[2]]
    assert sub["subset_of"] == {"root": str(three_routes.resolve()), "episodes": 2}
    a, b = DrivingDataset(three_routes), DrivingDataset(tmp_path / "sub")
    n0 = sum(s["frames"] for s in src["episodes"][eps[0]]["shards"])
    assert len(b) == sub["frames"] == len(a) - sum(s["frames"] for s in src["episodes"][eps[1]]["shards"])
    for i_sub, i_src in [(0, 0), (n0, len(a) - len(b) + n0)]:  # first frame of each kept episode
        ra, rb = a.raw(i_src), b.raw(i_sub)
        assert all(np.array_equal(ra[k], rb[k]) for k in ra)
    assert all((tmp_path / "sub" / s["file"]).is_symlink() for ep in sub["episodes"].values() for s in ep["shards"])
    assert sh.check_dataset(tmp_path / "sub")[1] == []


def test_subset_refusals(three_routes, tmp_path):
    with pytest.raises(sh.ShardError, match="no episode"):
        sh.write_subset(three_routes, tmp_path / "x", ["nope"])
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "f").write_text("")
    with pytest.raises(sh.ShardError, match="not empty"):
        sh.write_subset(three_routes, tmp_path / "full", [])
    ep = next(iter(sh.read_manifest(three_routes)["episodes"]))
    sh.write_subset(three_routes, tmp_path / "sub", [ep])
    cfg = replace(load_collect_config(), max_frames_per_route=4)
    with pytest.raises(ConfigError, match="subset of"):  # collecting into it would write beside the links
        collect(tmp_path / "sub", cfg, workers=1, frames=4, max_routes=1, progress=False)


def test_each_shard_is_hashed_once_per_process(three_routes, monkeypatch):
    calls: list[str] = []
    real = sh.sha256_file
    monkeypatch.setattr(sh, "sha256_file", lambda p, *a, **k: calls.append(str(p)) or real(p, *a, **k))
    ds = DrivingDataset(three_routes, max_open=1)  # every switch of shard evicts the other one
    last = len(ds) - 1
    for _ in range(3):
        ds[0], ds[last]
    members = {k: len(ds.shards[k].members) for k in (0, len(ds.shards) - 1)}
    assert len(calls) == sum(members.values()) and len(set(calls)) == len(calls)
    calls.clear()
    ds2 = DrivingDataset(three_routes)
    ds2.verify_all()
    assert len(calls) == sum(len(s.members) for s in ds2.shards)
    calls.clear()
    worker_copy = pickle.loads(pickle.dumps(ds2))  # what a spawned loader worker gets
    worker_copy[0], worker_copy[last]
    assert calls == []
