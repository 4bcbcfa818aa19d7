"""Validation on whole held-out routes: every episode of a route on one side, deterministic selection."""

from __future__ import annotations

import numpy as np
import pytest

from idvs.configio import ConfigError
from idvs.data.dataset import DrivingDataset
from idvs.train.config import SplitConfig
from idvs.train.split import select_val_routes, split_by_route, split_dataset


def _manifest(routes: list[str], shards: list[int]) -> dict:
    eps = {f"{r}__{k}": {"route": {"route_id": r}, "shards": [{}] * n}
           for k, (r, n) in enumerate(zip(routes, shards, strict=True))}
    return {"episodes": eps}


def test_routes_never_straddle_and_indices_follow_shards():
    m = _manifest(["a", "b", "a", "c"], [1, 2, 1, 1])  # route a has two episodes (two lighting presets)
    starts = np.array([0, 3, 5, 9, 10, 14])  # frames per shard: 3, 2, 4, 1, 4
    s = split_by_route(m, starts, SplitConfig(val_routes=("a",)))
    assert s.val_routes == ("a",) and s.train_routes == ("b", "c")
    assert s.val_indices.tolist() == [0, 1, 2, 9] and s.train_indices.tolist() == [3, 4, 5, 6, 7, 8, 10, 11, 12, 13]
    assert s.to_dict()["val_episodes"] == ["a__0", "a__2"]


def test_fraction_selection_is_deterministic_and_bounded():
    routes = [f"r{k:02d}" for k in range(20)]
    v = select_val_routes(routes, SplitConfig(val_fraction=0.1, seed=0))
    assert len(v) == 2 and v == select_val_routes(list(reversed(routes)), SplitConfig(val_fraction=0.1, seed=0))
    assert v != select_val_routes(routes, SplitConfig(val_fraction=0.1, seed=1))
    assert len(select_val_routes(["a", "b"], SplitConfig(val_fraction=0.9))) == 1  # never every route
    assert select_val_routes(routes, SplitConfig(val_fraction=0.0)) == []
    assert select_val_routes(["only"], SplitConfig(val_fraction=0.5)) == []


def test_bad_explicit_routes_are_one_line_errors():
    with pytest.raises(ConfigError, match=r"\['zz'\] are not in the data"):
        select_val_routes(["a", "b"], SplitConfig(val_routes=("zz",)))
    with pytest.raises(ConfigError, match="every route"):
        select_val_routes(["a", "b"], SplitConfig(val_routes=("a", "b")))
    with pytest.raises(ConfigError, match="no route.route_id"):
        split_by_route({"episodes": {"e": {"shards": [{}]}}}, np.array([0, 1]), SplitConfig())


def test_split_of_a_collected_dataset(routes_data):
    ds = DrivingDataset(routes_data)
    s = split_dataset(ds, SplitConfig(val_fraction=0.34))
    assert len(s.val_routes) == 1 and len(s.train_routes) == 2 and not set(s.val_routes) & set(s.train_routes)
    assert sorted([*s.train_indices.tolist(), *s.val_indices.tolist()]) == list(range(len(ds)))
    ep_of = {}
    for ep, e in ds.manifest["episodes"].items():
        ep_of[e["route"]["route_id"]] = ep
    for i in s.val_indices.tolist():  # every val frame comes from a val-route episode
        assert ds.raw(int(i))["episode"].item().startswith(ep_of[s.val_routes[0]])
