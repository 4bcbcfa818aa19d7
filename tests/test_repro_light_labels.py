"""paper_repro.light_labels: frames per target state, standing vs moving, per driver -- on a real tiny
collection (every frame counted once, all the expert's) and on a copy whose per-frame arrays are set by hand
(the counts by hand, a DAgger driver told apart by its executed control, an expert's noise frames not)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from idvs.data.collect import DAGGER_TAG
from paper_repro import light_labels
from tests.data.test_collect import TINY, copy_dataset, make_tiny_dataset


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    return make_tiny_dataset(tmp_path_factory.mktemp("ds") / "tiny")


def _total(r: dict) -> int:
    return sum(c["standing"] + c["moving"] for d in ("expert", "agent") for c in r[d].values())


def test_expert_collection_counts_every_frame_once(tiny):
    for label in ("line", "braking", "range"):
        r = light_labels.count(tiny, label)
        assert r["frames"] == TINY and _total(r) == TINY
        assert all(c["standing"] + c["moving"] == 0 for c in r["agent"].values())


def test_counts_by_hand_and_agent_frames(tiny, tmp_path):
    ds = copy_dataset(tiny, tmp_path / "hand")
    m = json.loads((ds / "manifest.json").read_text())
    ((ep_id, ep),) = m["episodes"].items()
    (sh,) = ep["shards"]
    p = ds / sh["file"]
    n = TINY
    ahead = np.array([0, 0, 0, 2, 2, 1] + [3] * (n - 6), np.int64)  # red x3, green x2, yellow, no signal
    dist = np.array([3.0, 20.0, 30.0, 10.0, 24.0, 5.0] + [50.0] * (n - 6), np.float32)
    speed = np.array([0.0, 0.2, 5.0, 4.0, 0.1, 6.0] + [8.0] * (n - 6), np.float32)
    np.save(p / "light_ahead.npy", ahead.astype(np.load(p / "light_ahead.npy").dtype))
    np.save(p / "light_dist.npy", dist.astype(np.load(p / "light_dist.npy").dtype))
    np.save(p / "speed.npy", speed.astype(np.load(p / "speed.npy").dtype))
    ex = np.load(p / "control_expert.npy")
    run = ex.copy()
    run[[1, 4], 1] += 0.5  # frames 1 and 4 driven by a learned agent (its throttle differs)
    np.save(p / "control_executed.npy", run)
    np.save(p / "noise_active.npy", np.zeros_like(np.load(p / "noise_active.npy")))
    expert_only = light_labels.count(ds, "range")  # not a DAgger episode: a differing control is the expert's noise
    assert all(c["standing"] + c["moving"] == 0 for c in expert_only["agent"].values())
    m["episodes"] = {ep_id + DAGGER_TAG + "interfuser_dvs": ep}
    (ds / "manifest.json").write_text(json.dumps(m))
    r = light_labels.count(ds, "range")  # within 25 m: frames 0, 1 red, 3, 4 green, 5 yellow; frame 2 (30 m) none
    assert r["expert"]["red"] == {"standing": 1, "moving": 0}
    assert r["agent"]["red"] == {"standing": 1, "moving": 0}
    assert r["expert"]["green"] == {"standing": 0, "moving": 1}
    assert r["agent"]["green"] == {"standing": 1, "moving": 0}
    assert r["expert"]["yellow"] == {"standing": 0, "moving": 1}
    assert r["expert"]["none"] == {"standing": 0, "moving": n - 5}
    assert _total(r) == n
    b = light_labels.count(ds, "braking")  # 6 m + v^2 / 5: frame 0 (3 m, standing) red; frame 5 (5 m) yellow
    assert b["expert"]["red"]["standing"] == 1 and b["agent"]["red"]["standing"] == 0
    assert b["expert"]["green"]["moving"] == 0  # frame 3: 10 m > 6 + 16 / 5 = 9.2 m
    md = light_labels.markdown([r])
    assert "| agent |" in md and "| expert |" in md
