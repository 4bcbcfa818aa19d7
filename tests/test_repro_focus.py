"""paper_repro.focus_geometry / focus_probe on hand-made cases."""

import numpy as np
import pytest

from idvs.sim.signals import GREEN, RED
from paper_repro.focus_geometry import colour_margin, lamp_view_px
from paper_repro.focus_probe import fit_and_score, load


def _shard(root, route, n, rng):
    d = root / f"{route}__noon__t1.p000.shard"
    d.mkdir(parents=True)
    state = np.where(np.arange(n) % 2 == 0, RED, GREEN)
    focus = np.full((n, 64, 64, 3), 90, np.uint8)
    front = rng.integers(0, 255, (n, 96, 96, 3), dtype=np.uint8)
    for k in range(n):  # a 2 x 2 px lamp of the state's colour at a random place
        i, j = rng.integers(4, 60, 2)
        focus[k, i:i + 2, j:j + 2] = (250, 20, 20) if state[k] == RED else (20, 250, 90)
    np.save(d / "rgb_focus.npy", focus)
    np.save(d / "rgb_front.npy", front)
    np.save(d / "light_ahead.npy", state)
    dist = np.full(n, 10.0)
    dist[-2:] = 80.0  # beyond the 25 m reach: not a probe frame
    np.save(d / "light_dist.npy", dist)
    np.save(d / "speed.npy", np.where(np.arange(n) % 3 == 0, 0.0, 5.0))
    return front


def test_the_probe_reads_the_range_frames_crops_the_front_and_learns_a_lamp(tmp_path):
    rng = np.random.default_rng(0)
    front = _shard(tmp_path, "r_train", 130, rng)
    _shard(tmp_path, "r_val", 42, rng)
    train, val = load(tmp_path, {"r_train"}), load(tmp_path, {"r_val"})
    assert len(train["go"]) == 128 and len(val["go"]) == 40  # the 2 frames 80 m out are left out
    assert np.array_equal(train["crop"][0], front[0, 32:64, 32:64])  # the raw front's centre 32 px
    assert train["go"].mean() == pytest.approx(0.5)
    r = fit_and_score(train, val, "focus", epochs=6)
    assert r["all"]["balanced"] > 0.9 and r["all"]["n_stop"] + r["all"]["n_go"] == 40
    for a, b in (("standing", "moving"), ("near", "far")):
        assert r[a]["n_stop"] + r[a]["n_go"] + r[b]["n_stop"] + r[b]["n_go"] == 40
    assert r["far"]["n_stop"] + r["far"]["n_go"] == 0  # every frame of the case is 10 m from its line


def test_colour_margin_and_the_view_projection_by_hand():
    assert colour_margin(np.array([250, 60, 30]), RED) == 190
    assert colour_margin(np.array([40, 200, 90]), GREEN) == 160
    from idvs.sensors.rig import load_rig

    rig = load_rig("tiny_focus")  # the focus camera: 96 px at 36 deg -> the 64 px view, x 2/3
    u, v = lamp_view_px(rig, (0.0, 0.0, 0.0), np.array([1.3 + 20.0, 0.0, 2.3]))  # 20 m dead ahead at camera height
    assert (u, v) == pytest.approx((32.0, 32.0))
    f = 48 / np.tan(np.radians(18.0))
    u, v = lamp_view_px(rig, (0.0, 0.0, 0.0), np.array([21.3, -2.0, 3.3]))  # 2 m right, 1 m up
    assert u == pytest.approx((48 + f * 2 / 20) * 2 / 3) and v == pytest.approx((48 - f * 1 / 20) * 2 / 3)
    tiny = load_rig("tiny")  # the crop: 32 px of the 128 x 96 front (focal 53.7), upsampled x 2
    u, v = lamp_view_px(tiny, (0.0, 0.0, 0.0), np.array([21.3, -2.0, 3.3]))
    f0 = 64 / np.tan(np.radians(50.0))
    assert u == pytest.approx((64 + f0 * 0.1 - 48) * 2) and v == pytest.approx((48 - f0 * 0.05 - 32) * 2)
