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


def test_a_model_with_the_focus_light_path_gets_its_logits_per_row(tiny, monkeypatch):
    """The shipped file has no focus path: no extra columns. Given one whose output is the constant (1, 2, 3, 4)
    (zero weights, that bias), every row shows it as the path's logits, and the query's are the total minus it."""
    from dataclasses import replace

    import torch

    from idvs.models.heads import FocusLightHead
    from idvs.train import trainer

    plain = light_head.measure(tiny, CKPT, every=2)
    assert all("focus_logits" not in c for c in plain["cells"]) and "focus path" not in light_head.markdown([plain])
    real = trainer.load_checkpoint
    bias = [1.0, 2.0, 3.0, 4.0]

    def with_path(path):
        model, meta, weights = real(path)
        head = FocusLightHead(3, 4)
        with torch.no_grad():
            head.out.bias.copy_(torch.tensor(bias))
        model.heads.focus_light = head
        model.cfg = replace(model.cfg, light_focus=4)
        return model, meta, weights

    monkeypatch.setattr(trainer, "load_checkpoint", with_path)
    r = light_head.measure(tiny, CKPT, every=2)
    seen = [c for c in r["cells"] if c["n"]]
    assert seen and all(c["focus_logits"] == [1.0, 2.0, 3.0, 4.0] for c in seen)
    assert "+1.00 / +2.00 / +3.00 / +4.00" in light_head.markdown([r])
    bias[:] = [0.0] * 4  # a path that adds nothing: the shipped file's table, its query logits those of the whole head
    r0 = light_head.measure(tiny, CKPT, every=2)
    for c, c0 in zip(plain["cells"], r0["cells"], strict=True):
        assert c["mean_p_red_yellow"] == pytest.approx(c0["mean_p_red_yellow"], abs=1e-6) if c["n"] else True
        assert c0["focus_logits"] == ([0.0] * 4 if c["n"] else None)


def test_rank_auc_by_hand():
    """P(a red score > a green one), ties half: 3 of 4 pairs above -> 0.75; a tie -> 0.5; one side empty -> None."""
    assert light_head.rank_auc([0.9, 0.4], [0.5, 0.1]) == pytest.approx(0.75)
    assert light_head.rank_auc([0.5], [0.5]) == pytest.approx(0.5)
    assert light_head.rank_auc([1.0, 2.0], [0.0]) == pytest.approx(1.0)
    assert light_head.rank_auc([], [0.3]) is None


def test_every_table_carries_its_red_vs_green_auc(tiny):
    r = light_head.measure(tiny, CKPT, every=1)
    assert set(r["auc_red_vs_green"]) == {"standing", "moving"}
    assert all(v is None or 0.0 <= v <= 1.0 for v in r["auc_red_vs_green"].values())
    assert "AUC of P(R+Y), red vs green: standing" in light_head.markdown([r])


def test_the_colour_feature_reads_a_lit_lamp_in_its_window(monkeypatch):
    """--colour on synthetic focus views (a stand-in dataset): a red 2 x 2 lamp inside the window at every red frame
    and a green one at every green frame give AUC 1.0; the same lamps outside the window read as nothing (AUC 0.5,
    all ties); frames per lighting preset add up to "all"; a held-out split needs a record."""
    import numpy as np
    import torch

    import idvs.data.dataset as dataset
    from idvs.data.dataset import Normalizer, load_norm_config

    norm = Normalizer(load_norm_config(), 8)

    class Frame:
        def __init__(self, state: int, speed: float, lighting: int, y: int, x: int):
            img = np.full((64, 64, 3), 90, np.uint8)
            img[y:y + 2, x:x + 2] = (250, 20, 10) if state == 0 else (20, 250, 90)
            self.rgb_focus = norm.rgb(img)
            self.traffic_light = torch.nn.functional.one_hot(torch.tensor(state), 4).float()
            self.speed, self.lighting = torch.tensor(speed), torch.tensor(lighting)

    class Fake:
        def __init__(self, data, with_events=False, light_label="range"):
            self.norm = norm
            self.frames = [Frame(st, sp, li, y, x) for st in (0, 2) for sp in (0.0, 3.0) for li in (0, 2)
                           for y, x in ((data[0], data[1]), (data[0] + 2, data[1] + 4))]

        def __len__(self):
            return len(self.frames)

        def __getitem__(self, i):
            return self.frames[i]

    monkeypatch.setattr(dataset, "DrivingDataset", Fake)
    inside = light_head.colour((16, 40), (8, 32, 32, 64), every=1)
    assert inside["frames"] == 16 and inside["window"] == [8, 32, 32, 64]
    g = inside["groups"]
    assert set(g) == {"all", "noon", "night"}
    assert g["all"]["standing"] == {"n_red": 4, "n_green": 4, "auc": 1.0}
    assert g["noon"]["moving"] == {"n_red": 2, "n_green": 2, "auc": 1.0}
    outside = light_head.colour((48, 10), (8, 32, 32, 64), every=1)
    assert outside["groups"]["all"]["standing"]["auc"] == 0.5
    with pytest.raises(SystemExit, match="needs --split-from"):
        light_head.colour((16, 40), None, split="val")
