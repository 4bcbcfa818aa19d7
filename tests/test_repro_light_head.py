"""paper_repro.light_head: the traffic-light head's table per true state and ego state, on real frames of a tiny
collection with the shipped checkpoint; --split by a given record's training routes."""

from __future__ import annotations

import json

import pytest

from paper_repro import light_head
from tests.data.test_collect import TINY, make_tiny_dataset

CKPT = "checkpoints/interfuser_tiny.safetensors"


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    return make_tiny_dataset(tmp_path_factory.mktemp("ds") / "tiny")


def _route(tiny) -> str:
    from idvs.data.dataset import DrivingDataset

    return DrivingDataset(tiny).shards[0].file.split("__")[0]


def test_table_counts_every_frame_once_and_probabilities_are_shares(tiny, tmp_path):
    r = light_head.measure(tiny, CKPT, every=1)
    assert r["frames"] == TINY and sum(c["n"] for c in r["cells"]) == TINY
    assert [(c["truth"], c["ego"]) for c in r["cells"][:2]] == [("red", "standing"), ("red", "moving")]
    for c in r["cells"]:
        if c["n"]:
            assert 0.0 <= c["mean_p_red_yellow"] <= 1.0
            assert all(0.0 <= c[k] <= 1.0 for k in ("share_red_seen", "share_green", "share_none"))
        else:
            assert c["mean_p_red_yellow"] is None
    md = light_head.markdown([r])
    assert f"({TINY} frames, every 1th, split all, line label)" in md
    assert md.count("\n| ") == 1 + 8  # the header, 4 states x 2 ego states


def test_split_from_a_record_selects_its_training_or_held_out_routes(tiny, tmp_path):
    rec = tmp_path / "other.json"
    rec.write_text(json.dumps({"routes": {"train_routes": [_route(tiny)]}}))
    assert light_head.measure(tiny, CKPT, every=3, split="train", split_from=rec)["frames"] == TINY // 3
    held_out = light_head.measure(tiny, CKPT, every=3, split="val", split_from=rec)
    assert held_out["frames"] == 0 and held_out["split_from"] == str(rec)
    assert "split val of other.json" in light_head.markdown([held_out])
    rec.write_text(json.dumps({"routes": {}}))
    with pytest.raises(SystemExit, match="lists no training routes"):
        light_head.measure(tiny, CKPT, split="val", split_from=rec)


def test_braking_label_is_the_truth_on_request(tiny):
    line, braking = (light_head.measure(tiny, CKPT, every=1, label=k) for k in ("line", "braking"))
    assert braking["label"] == "braking" and sum(c["n"] for c in braking["cells"]) == TINY

    def n(r, truth):
        return sum(c["n"] for c in r["cells"] if c["truth"] == truth)

    # the braking zone holds the 6 m zone: a frame with a light under the line label keeps one under braking
    assert n(braking, "none") <= n(line, "none")
    assert "line label)" not in light_head.markdown([braking]) and "braking label)" in light_head.markdown([braking])
