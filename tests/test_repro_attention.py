"""`idvs repro attention`: the manoeuvre rule by hand, and per-sensor attention shares of the shipped
InterFuserDVS on real (tiny) collected frames that sum to one per map and class."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from idvs.sim.types import RoadOption
from paper_repro.attention import MAPS, is_dynamic, measure, write


def _straight(v: float, n: int = 10) -> np.ndarray:
    s = np.arange(1, n + 1) * v * 0.5
    return np.stack([s, np.zeros(n)], 1)


def test_the_manoeuvre_rule_by_hand():
    lf = int(RoadOption.LANEFOLLOW)
    assert not is_dynamic(lf, _straight(5.0), 5.0)  # cruising straight at the measured speed
    assert is_dynamic(int(RoadOption.LEFT), _straight(5.0), 5.0)  # a turn command
    assert is_dynamic(int(RoadOption.CHANGELANERIGHT), _straight(5.0), 5.0)
    a = np.radians(np.linspace(0, 30, 10))  # the path turning 30 deg over its waypoints
    arc = np.cumsum(np.stack([np.cos(a), np.sin(a)], 1) * 2.5, axis=0)
    assert is_dynamic(lf, arc, 5.0)
    a = np.radians(np.linspace(0, 10, 10))  # ... 10 deg: a bend, not a manoeuvre
    assert not is_dynamic(lf, np.cumsum(np.stack([np.cos(a), np.sin(a)], 1) * 2.5, axis=0), 5.0)
    assert is_dynamic(lf, _straight(2.0), 5.0)  # braking from 5 to 2 m/s
    assert is_dynamic(lf, np.zeros((10, 2)), 2.5)  # stopping
    assert not is_dynamic(lf, np.zeros((10, 2)), 0.0)  # standing


@pytest.fixture(scope="module")
def frames(tmp_path_factory):
    from tests.train.conftest import make_routes_dataset

    return make_routes_dataset(tmp_path_factory.mktemp("att") / "tiny3")


def test_attention_shares_sum_to_one_per_map_and_class(frames, tmp_path):
    d = measure(frames, frames=6, batch=3)
    assert d["frames"] == 6 and d["n"]["steady"] + d["n"]["dynamic"] == 6
    assert d["sources"][:1] == ["rgb_front"] and "dvs_front" in d["sources"] and "lidar" in d["sources"]
    assert sum(d["token_share"].values()) == pytest.approx(1.0)
    for cls, shares in d["mean_share"].items():
        if not d["n"][cls]:
            continue
        for m in MAPS:
            assert math.fsum(shares[f"{m}/{s}"] for s in d["sources"]) == pytest.approx(1.0, abs=1e-4), (cls, m)
    paths = write(d, tmp_path)
    md = paths["md"].read_text()
    assert "| decoder/waypoints | dvs_front |" in md and paths["png"].stat().st_size > 10_000
    assert json.loads(paths["json"].read_text())["checkpoint"]["sha256"] == d["checkpoint"]["sha256"]
