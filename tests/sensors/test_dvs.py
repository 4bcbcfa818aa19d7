"""EventSimulator: hand-computed crossings, refractory, mismatch, noise, ordering and a moving edge."""

from __future__ import annotations

import numpy as np
import pytest

from idvs.configio import to_dict
from idvs.sensors.dvs import (
    EVENT_DTYPE,
    MIN_THRESHOLD,
    DVSConfig,
    EventSimulator,
    load_dvs_config,
    log_radiance,
)


def _const(value: float, h: int = 1, w: int = 1) -> np.ndarray:
    return np.full((h, w), value, dtype=np.float64)


def _single_step(l0: float, l1: float, t0: int, t1: int, **kw) -> tuple[np.ndarray, EventSimulator]:
    sim = EventSimulator(1, 1, **kw)
    sim.reset(_const(l0), t0)
    return sim.step(_const(l1), t1), sim


def test_rising_ramp_emits_on_events_at_threshold_crossings() -> None:
    # log rises by 1.0 over 50 ms, C = 0.3: levels 0.3, 0.6, 0.9 at 0.3, 0.6, 0.9 of the interval.
    ev, sim = _single_step(0.0, 1.0, 1_000, 51_000)
    assert ev.dtype == EVENT_DTYPE
    assert ev["t"].tolist() == [16_000, 31_000, 46_000]
    assert ev["p"].tolist() == [True, True, True]
    assert ev["x"].tolist() == [0, 0, 0] and ev["y"].tolist() == [0, 0, 0]
    assert sim.reference[0, 0] == pytest.approx(0.9)  # moves by k thresholds, not to L1


def test_falling_ramp_emits_off_events() -> None:
    ev, sim = _single_step(2.0, 1.0, 0, 50_000)
    assert ev["t"].tolist() == [15_000, 30_000, 45_000]
    assert not ev["p"].any()
    assert sim.reference[0, 0] == pytest.approx(1.1)


def test_asymmetric_thresholds() -> None:
    ev, _ = _single_step(0.0, 1.0, 0, 100_000, threshold_pos=0.5, threshold_neg=0.1)
    assert ev["t"].tolist() == [50_000, 100_000]  # the crossing at exactly L1 counts
    ev, _ = _single_step(0.0, -0.25, 0, 100_000, threshold_pos=0.5, threshold_neg=0.1)
    assert ev["t"].tolist() == [40_000, 80_000] and not ev["p"].any()


def test_static_scene_without_noise_is_silent() -> None:
    rng = np.random.default_rng(3)
    img = rng.normal(0.0, 2.0, size=(12, 16))
    sim = EventSimulator(12, 16, sigma=0.1, seed=1)
    sim.reset(img, 0)
    for k in range(1, 6):
        assert sim.step(img, k * 50_000).size == 0


def test_reference_carries_over_between_steps() -> None:
    # +0.2 then +0.2 (and -0.2, -0.2): nothing, then one event where the line crosses 0.3 (mid-step).
    sim = EventSimulator(1, 2)
    sim.reset(np.zeros((1, 2)), 0)
    assert sim.step(np.array([[0.2, -0.2]]), 50_000).size == 0
    ev = sim.step(np.array([[0.4, -0.4]]), 100_000)
    assert ev.tolist() == [(0, 0, 75_000, True), (1, 0, 75_000, False)]
    np.testing.assert_allclose(sim.reference, [[0.3, -0.3]])


def test_sub_steps_equal_one_step_on_a_linear_ramp() -> None:
    for refractory in (0, 7_000):
        one, _ = _single_step(0.0, 2.0, 0, 80_000, refractory_us=refractory)
        sim = EventSimulator(1, 1, refractory_us=refractory)
        sim.reset(_const(0.0), 0)
        parts = [sim.step(_const(2.0 * k / 8), 10_000 * k) for k in range(1, 9)]
        np.testing.assert_array_equal(np.concatenate(parts), one)


def test_refractory_drops_crossings_and_resets_reference_at_release() -> None:
    # log 0 -> 3.0 over 100 ms: slope a = 3e-5 /us, C / |a| = 10 ms; R = 15 ms.
    # Events at 10 ms; blind to 25 ms, L_ref <- L(25 ms) = 0.75; next crossing 1.05 at 35 ms; then
    # 60 ms (ref 1.5), 85 ms (ref 2.25); release at 100 ms = t1 sets L_ref = L(100 ms) = 3.0.
    ev, sim = _single_step(0.0, 3.0, 0, 100_000, refractory_us=15_000)
    assert ev["t"].tolist() == [10_000, 35_000, 60_000, 85_000]
    assert ev["p"].all()
    assert sim.reference[0, 0] == pytest.approx(3.0)  # not 4 * 0.3 = 1.2
    # Next interval 3.0 -> 3.6: crossing 3.3 at +50 ms, release at +65 ms (ref 3.39), 3.69 not reached.
    ev = sim.step(_const(3.6), 200_000)
    assert ev["t"].tolist() == [150_000]
    assert sim.reference[0, 0] == pytest.approx(3.39)
    # Without the refractory period the same ramp gives all 10 crossings.
    ev0, _ = _single_step(0.0, 3.0, 0, 100_000)
    assert ev0.size == 10


def test_refractory_release_carries_across_steps() -> None:
    # Slope 3e-5 /us, R = 15 ms. Step 1 (0 -> 20 ms): event at 10 ms, release at 25 ms (next step).
    # Step 2 (20 -> 40 ms): released at 25 ms with L_ref = 0.75, crossing 1.05 at 35 ms.
    sim = EventSimulator(1, 1, refractory_us=15_000)
    sim.reset(_const(0.0), 0)
    assert sim.step(_const(0.6), 20_000)["t"].tolist() == [10_000]
    assert sim.step(_const(1.2), 40_000)["t"].tolist() == [35_000]
    # Step 3 (40 -> 60 ms) falls back to 1.2 flat: release at 50 ms, L_ref = 1.2, silent.
    assert sim.step(_const(1.2), 60_000).size == 0
    assert sim.reference[0, 0] == pytest.approx(1.2)


def test_threshold_mismatch_is_seeded_and_sets_event_counts() -> None:
    a = EventSimulator(8, 8, sigma=0.2, seed=7)
    b = EventSimulator(8, 8, sigma=0.2, seed=7)
    c = EventSimulator(8, 8, sigma=0.2, seed=8)
    np.testing.assert_array_equal(a.c_pos, b.c_pos)
    np.testing.assert_array_equal(a.c_neg, b.c_neg)
    assert not np.array_equal(a.c_pos, c.c_pos)
    assert not np.array_equal(a.c_pos, a.c_neg)
    assert np.std(a.c_pos) > 0.01 and np.all(a.c_pos >= MIN_THRESHOLD)
    flat = EventSimulator(8, 8, sigma=0.0)
    assert np.all(flat.c_pos == 0.3) and np.all(flat.c_neg == 0.3)
    # A rise of 1.0 gives floor(1.0 / C) ON events per pixel with each pixel's own threshold.
    a.reset(np.zeros((8, 8)), 0)
    ev = a.step(np.ones((8, 8)), 50_000)
    counts = np.bincount(ev["y"].astype(int) * 8 + ev["x"], minlength=64).reshape(8, 8)
    np.testing.assert_array_equal(counts, np.floor(1.0 / a.c_pos + 1e-9))
    tiny = EventSimulator(4, 4, sigma=50.0, seed=0)
    assert tiny.c_pos.min() == MIN_THRESHOLD  # clipped to the positive minimum


def test_output_sorted_by_t_then_y_then_x() -> None:
    rng = np.random.default_rng(0)
    sim = EventSimulator(20, 30, sigma=0.05)
    sim.reset(np.zeros((20, 30)), 0)
    # Quantised changes so that many events share a timestamp.
    ev = sim.step(rng.integers(-4, 5, size=(20, 30)) * 0.3, 10)
    assert ev.size > 100
    order = np.lexsort((ev["x"], ev["y"], ev["t"]))
    np.testing.assert_array_equal(order, np.arange(ev.size))
    assert len(np.unique(ev["t"])) < ev.size  # ties really occurred
    noisy = EventSimulator(20, 30, shot_noise_rate_hz=2_000.0, seed=1)  # the other sort path
    noisy.reset(np.zeros((20, 30)), 0)
    ev = noisy.step(rng.integers(-4, 5, size=(20, 30)) * 0.3, 1_000)
    assert ev.size > 1_000 + 100
    np.testing.assert_array_equal(np.lexsort((ev["x"], ev["y"], ev["t"])), np.arange(ev.size))


def test_dtype_equals_tonic() -> None:
    tonic_io = pytest.importorskip("tonic.io")
    assert EVENT_DTYPE == tonic_io.events_struct
    assert EVENT_DTYPE.names == ("x", "y", "t", "p")


def test_bad_input_raises_value_error() -> None:
    sim = EventSimulator(4, 5)
    with pytest.raises(ValueError, match="before reset"):
        sim.step(np.zeros((4, 5)), 10)
    with pytest.raises(ValueError, match="shape"):
        sim.reset(np.zeros((5, 4)), 0)
    sim.reset(np.zeros((4, 5)), 100)
    with pytest.raises(ValueError, match="shape"):
        sim.step(np.zeros((4, 5, 1)), 200)
    bad = np.zeros((4, 5))
    bad[1, 2] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        sim.step(bad, 200)
    bad[1, 2] = np.inf
    with pytest.raises(ValueError, match="non-finite"):
        sim.step(bad, 200)
    with pytest.raises(ValueError, match="float"):
        sim.step(np.zeros((4, 5), dtype=np.uint8), 200)
    for t in (100, 50):
        with pytest.raises(ValueError, match="increase"):
            sim.step(np.zeros((4, 5)), t)
    with pytest.raises(ValueError):
        EventSimulator(4, 5, threshold_pos=0.0)
    assert sim.step(np.zeros((4, 5), dtype=np.float32), 200).size == 0  # state intact after errors


def test_moving_edge_events_only_at_edges_with_expected_polarity() -> None:
    # A bright bar (columns [c, c + 4)) moves +1 px per 50 ms step over a dark background.
    h, w, bar = 6, 24, 4
    dark, bright = log_radiance(np.float64(0.05)), log_radiance(np.float64(1.0))

    def frame(c: int) -> np.ndarray:
        img = np.full((h, w), dark)
        img[:, c : c + bar] = bright
        return img

    sim = EventSimulator(h, w)
    sim.reset(frame(2), 0)
    contrast = bright - dark
    for k in range(1, 10):
        c_prev = 2 + k - 1
        ev = sim.step(frame(2 + k), k * 50_000)
        leading, trailing = c_prev + bar, c_prev
        assert set(np.unique(ev["x"]).tolist()) == {leading, trailing}
        assert ev["p"][ev["x"] == leading].all()  # dark -> bright: ON
        assert not ev["p"][ev["x"] == trailing].any()  # bright -> dark: OFF
        assert set(np.unique(ev["y"]).tolist()) == set(range(h))
        # The first step makes floor(contrast / C) events per edge pixel; later steps fire the same
        # number or one more (the remainder left behind by the previous edge pass differs by pixel).
        per_px = np.bincount(ev["y"].astype(int) * w + ev["x"]).max()
        assert int(contrast / 0.3) <= per_px <= int(contrast / 0.3) + 1
        assert np.all((ev["t"] > (k - 1) * 50_000) & (ev["t"] <= k * 50_000))


def test_shot_noise_rate_seed_and_interval() -> None:
    h, w, rate = 32, 32, 20.0
    img = np.zeros((h, w))
    sims = [EventSimulator(h, w, seed=s, shot_noise_rate_hz=rate) for s in (4, 4, 5)]
    outs = []
    for sim in sims:
        sim.reset(img, 0)
        outs.append(np.concatenate([sim.step(img, k * 50_000) for k in range(1, 21)]))  # 1 s
    np.testing.assert_array_equal(outs[0], outs[1])
    assert not np.array_equal(outs[0], outs[2])
    n, expected = outs[0].size, rate * h * w * 1.0
    assert abs(n - expected) < 5 * np.sqrt(expected)
    assert 0.4 < outs[0]["p"].mean() < 0.6
    assert np.all(np.diff(outs[0]["t"]) >= 0) and outs[0]["t"].min() > 0 and outs[0]["t"].max() <= 1_000_000
    quiet = EventSimulator(h, w, seed=4)
    quiet.reset(img, 0)
    assert quiet.step(img, 50_000).size == 0  # noise off by default


def test_leak_gives_on_events_at_the_leak_rate() -> None:
    h, w = 8, 8
    img = np.zeros((h, w))
    sim = EventSimulator(h, w, leak_rate_hz=2.0, leak_rate_cov_decades=0.0, seed=2)
    sim.reset(img, 0)
    ev = np.concatenate([sim.step(img, k * 100_000) for k in range(1, 51)])  # 5 s at 2 Hz
    assert ev["p"].all()
    per_px = np.bincount(ev["y"].astype(int) * w + ev["x"], minlength=h * w)
    assert per_px.min() >= 9 and per_px.max() <= 10  # 10 periods of 0.5 s, random initial phase
    # Per pixel, successive leak events are one period (0.5 s) apart.
    first = ev[(ev["x"] == 3) & (ev["y"] == 5)]["t"]
    np.testing.assert_allclose(np.diff(first), 500_000, atol=1)


def test_config_file_matches_dataclass_defaults() -> None:
    cfg = load_dvs_config()
    assert to_dict(cfg) == to_dict(DVSConfig())
    sim = EventSimulator.from_config(cfg, 3, 4)
    assert sim.c_pos.shape == (3, 4) and np.all(sim.c_pos == 0.3) and sim.refractory_us == 0
