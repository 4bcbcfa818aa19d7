"""EventSimulator: hand-computed crossings, both refractory semantics, mismatch, low-pass, noise, ordering,
a moving edge, and the presets."""

from __future__ import annotations

import numpy as np
import pytest

from idvs.configio import ConfigError, read_yaml, to_dict
from idvs.sensors.dvs import (
    DVS_CONFIG,
    EVENT_DTYPE,
    INTENSITY_REF,
    LOG_EPS,
    MIN_THRESHOLD,
    SHOT_NOISE_INTEN_FACTOR,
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


def test_crossing_just_after_a_read_stays_in_its_own_interval() -> None:
    """A level left 1e-7 below the threshold crosses 0.05 us into the next interval: stamped t_prev + 1 us, not
    t_prev (which belongs to the read before; the discretizer's bins are (e_k, e_k+1] like the reads)."""
    sim = EventSimulator(1, 1)
    sim.reset(_const(0.0), 0)
    assert sim.step(_const(0.2999999), 50_000).size == 0
    ev = sim.step(_const(0.4), 100_000)
    assert ev["t"].tolist() == [50_001] and ev["p"].tolist() == [True]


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


@pytest.mark.parametrize("mode", ["carla", "v2e_note"])
def test_sub_steps_equal_one_step_on_a_linear_ramp(mode: str) -> None:
    for refractory in (0, 7_000):
        one, _ = _single_step(0.0, 2.0, 0, 80_000, refractory_us=refractory, refractory_mode=mode)
        sim = EventSimulator(1, 1, refractory_us=refractory, refractory_mode=mode)
        sim.reset(_const(0.0), 0)
        parts = [sim.step(_const(2.0 * k / 8), 10_000 * k) for k in range(1, 9)]
        np.testing.assert_array_equal(np.concatenate(parts), one)


def test_v2e_note_refractory_drops_crossings_and_resets_reference_at_release() -> None:
    # log 0 -> 3.0 over 100 ms: slope a = 3e-5 /us, C / |a| = 10 ms; R = 15 ms.
    # Events at 10 ms; blind to 25 ms, L_ref <- L(25 ms) = 0.75; next crossing 1.05 at 35 ms; then
    # 60 ms (ref 1.5), 85 ms (ref 2.25); release at 100 ms = t1 sets L_ref = L(100 ms) = 3.0.
    ev, sim = _single_step(0.0, 3.0, 0, 100_000, refractory_us=15_000, refractory_mode="v2e_note")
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


def test_v2e_note_refractory_release_carries_across_steps() -> None:
    # Slope 3e-5 /us, R = 15 ms. Step 1 (0 -> 20 ms): event at 10 ms, release at 25 ms (next step).
    # Step 2 (20 -> 40 ms): released at 25 ms with L_ref = 0.75, crossing 1.05 at 35 ms.
    sim = EventSimulator(1, 1, refractory_us=15_000, refractory_mode="v2e_note")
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
    # v2e's rate at log level 0 (I + eps = 1): inten01 = 1 / (I_ref + eps), R ((F - 1) inten01 + 1).
    factor = (SHOT_NOISE_INTEN_FACTOR - 1.0) / (INTENSITY_REF + LOG_EPS) + 1.0
    n, expected = outs[0].size, rate * h * w * 1.0 * factor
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


def test_carla_refractory_on_a_hand_computed_ramp() -> None:
    # log 0 -> 3.0 over 100 ms: slope a = 3e-5 /us, C = 0.3, so crossings every C / |a| = 10 ms at 10..100 ms.
    # CARLA: a crossing less than R after the last *emitted* event is dropped, the reference still moves.
    # R = 15 ms: emit 10, drop 20 (10 < 15), emit 30 (20 >= 15), drop 40, ... -> 10, 30, 50, 70, 90 ms.
    ev, sim = _single_step(0.0, 3.0, 0, 100_000, refractory_us=15_000)
    assert ev["t"].tolist() == [10_000, 30_000, 50_000, 70_000, 90_000] and ev["p"].all()
    assert sim.reference[0, 0] == pytest.approx(3.0)  # all 10 crossings moved it (v2e_note: reset at release)
    # R = 20 ms exactly two crossing periods: dt >= R is inclusive, the same events.
    ev, _ = _single_step(0.0, 3.0, 0, 100_000, refractory_us=20_000)
    assert ev["t"].tolist() == [10_000, 30_000, 50_000, 70_000, 90_000]
    # R = 20.001 ms: every third crossing, 10, 40, 70 and 100 ms (the crossing at t1 itself counts).
    ev, _ = _single_step(0.0, 3.0, 0, 100_000, refractory_us=20_001)
    assert ev["t"].tolist() == [10_000, 40_000, 70_000, 100_000]


def test_carla_refractory_carries_across_steps() -> None:
    # Slope 3e-5 /us (10 ms per crossing), R = 15 ms. Step 1 (0 -> 20 ms, log 0 -> 0.6): crossings 10, 20 ms;
    # emit 10, drop 20. Step 2 (-> 40 ms, 1.2): crossings 30 (20 ms after 10: emit), 40 (10 after 30: drop).
    # Step 3 holds 1.2: silent, reference 1.2. Step 4 (-> 70 ms, 1.5): crossing 1.5 at 70 ms, 40 after 30: emit.
    sim = EventSimulator(1, 1, refractory_us=15_000)
    sim.reset(_const(0.0), 0)
    assert sim.step(_const(0.6), 20_000)["t"].tolist() == [10_000]
    assert sim.reference[0, 0] == pytest.approx(0.6)
    assert sim.step(_const(1.2), 40_000)["t"].tolist() == [30_000]
    assert sim.step(_const(1.2), 60_000).size == 0
    assert sim.reference[0, 0] == pytest.approx(1.2)
    assert sim.step(_const(1.5), 70_000)["t"].tolist() == [70_000]


def _random_frames(seed: int = 0, n: int = 6) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [rng.normal(0.0, 1.0, size=(6, 7)) for _ in range(n)]


def _run(sim: EventSimulator, frames: list[np.ndarray], dt_us: int = 50_000) -> np.ndarray:
    sim.reset(frames[0], 0)
    return np.concatenate([sim.step(f, dt_us * k) for k, f in enumerate(frames[1:], 1)])


def _carla_loop(frames: list[np.ndarray], refractory_us: float, c: float = 0.3, dt_us: int = 50_000) -> np.ndarray:
    """CARLA's DVSCamera::Simulation written as its per-pixel, per-crossing loop (continuous times)."""
    ref, last, out = frames[0].copy(), {}, []
    for k in range(1, len(frames)):
        it_img, itdt_img = frames[k - 1], frames[k]
        for (y, x), it in np.ndenumerate(it_img):
            itdt = itdt_img[y, x]
            pol = 1.0 if itdt >= it else -1.0
            cross = ref[y, x]
            while True:
                cross += pol * c
                if not ((pol > 0 and it < cross <= itdt) or (pol < 0 and itdt <= cross < it)):
                    break
                t = dt_us * (k - 1) + (cross - it) * dt_us / (itdt - it)
                if (y, x) not in last or t - last[y, x] >= refractory_us:
                    out.append((x, y, round(t), pol > 0))
                    last[y, x] = t
                ref[y, x] = cross  # the reference moves to every crossing, emitted or dropped
    return np.array(out, dtype=EVENT_DTYPE)


@pytest.mark.parametrize("refractory_us", [4_000, 15_000, 60_000])
def test_carla_refractory_equals_carlas_per_crossing_loop(refractory_us: int) -> None:
    frames = _random_frames(seed=1, n=8)
    ours, loop = _run(EventSimulator(6, 7, refractory_us=refractory_us), frames), _carla_loop(frames, refractory_us)
    ours, loop = (e[np.lexsort((e["t"], e["x"], e["y"]))] for e in (ours, loop))
    np.testing.assert_array_equal(ours[["x", "y", "p"]], loop[["x", "y", "p"]])
    assert np.abs(ours["t"] - loop["t"]).max() <= 1  # float rounding of the crossing time


def test_carla_and_v2e_note_refractory_differ_on_a_random_input() -> None:
    # The randomised 6 x 7 pixel input, five frames, R = 4 ms: the two semantics differ; with R = 0
    # they coincide, and both drop events relative to it.
    frames = _random_frames()
    modes = ("carla", "v2e_note")
    counts = {m: _run(EventSimulator(6, 7, refractory_us=4_000, refractory_mode=m), frames).size for m in modes}
    free = {m: _run(EventSimulator(6, 7, refractory_mode=m), frames) for m in modes}
    np.testing.assert_array_equal(free["carla"], free["v2e_note"])
    assert counts == {"carla": 679, "v2e_note": 488} and free["carla"].size == 685  # v2e_note: as before presets


def test_ideal_preset_reproduces_the_pre_preset_simulator() -> None:
    cfg = load_dvs_config("ideal")
    frames = _random_frames()
    ideal = _run(EventSimulator.from_config(cfg, 6, 7), frames)
    np.testing.assert_array_equal(ideal, _run(EventSimulator(6, 7), frames))  # constructor defaults = ideal
    # Count, ON count and sum of t of the same input from the simulator before the presets (commit a0fe1e4).
    assert (ideal.size, int(ideal["p"].sum()), int(ideal["t"].sum() % 1_000_003)) == (685, 344, 80647)


def _lowpass_sim(**kw) -> EventSimulator:
    return EventSimulator(1, 1, cutoff_hz=3000.0, intensity_ref=40.0, **kw)


def test_photoreceptor_low_pass_equals_the_exact_first_order_solution() -> None:
    # I 0.01 -> 0.1 DVS units: inten01 = (0.1 + eps) / (40 + eps), f = 3 kHz inten01 = 7.57 Hz, tau = 21.0 ms.
    l0, l1 = np.log(0.01 + LOG_EPS), np.log(0.1 + LOG_EPS)
    inten = (0.1 + LOG_EPS) / (40.0 + LOG_EPS)
    tau_us = 1e6 / (2 * np.pi * 3000.0 * inten)
    assert tau_us == pytest.approx(21_011, abs=1)
    sim = _lowpass_sim()
    sim.reset(_const(l0), 0)
    sim.step(_const(l1), 10_000)  # the render model: L rises linearly over 10 ms
    x = 10_000 / tau_us
    p1 = l1 - (l1 - l0) * (1 - np.exp(-x)) / x  # P1 = L1 + (P0 - L0) e^-x - (L1 - L0)(1 - e^-x) / x, P0 = L0
    assert sim.photoreceptor[0, 0] == pytest.approx(p1, rel=1e-12)
    sim.step(_const(l1), 20_000)  # held: plain exponential approach
    assert sim.photoreceptor[0, 0] == pytest.approx(l1 + (p1 - l1) * np.exp(-x), rel=1e-12)
    bright = _lowpass_sim()
    bright.reset(_const(5.0), 0)
    assert bright.inten01(_const(5.0))[0, 0] == 1.0  # e^5 = 148 units > I_ref: clipped like DN 255
    off = EventSimulator(1, 1)
    off.reset(_const(l0), 0)
    off.step(_const(l1), 10_000)
    assert off.photoreceptor[0, 0] == l1  # cutoff 0: no filter


def test_low_pass_spreads_a_dim_step_and_passes_a_bright_one() -> None:
    # A step rendered at 1 ms (linear over the first 1 ms), then held, rendered every 1 ms for 100 ms.
    # Dim (I 0.01 -> 0.1 units, tau = 21.0 ms): P = L1 - dL exp(-(t - 0.5 ms) / tau), so the j-th of the
    # 7 ON events (7 C = 2.1 < dL = 2.217) lies at t_j = 0.5 ms - tau ln(1 - j C / dL): 3.6 .. 62.3 ms.
    for i0, i1, spread in ((0.01, 0.1, True), (10.0, 100.0, False)):
        l0, l1 = np.log(i0 + LOG_EPS), np.log(i1 + LOG_EPS)
        sim = _lowpass_sim()
        sim.reset(_const(l0), 0)
        ev = np.concatenate([sim.step(_const(l1), 1_000 * k) for k in range(1, 101)])
        assert ev.size == 7 and ev["p"].all()
        if spread:
            tau_us = 1e6 / (2 * np.pi * 3000.0 * (i1 + LOG_EPS) / (40.0 + LOG_EPS))
            j = np.arange(1, 8)
            expected = 500 - tau_us * np.log(1 - j * 0.3 / (l1 - l0))
            np.testing.assert_allclose(ev["t"], expected, atol=50)
            assert ev["t"][-1] > 60_000
        else:
            # Bright (inten01 = 1, tau = 53 us): all events inside the 1 ms ramp, each within one tau of
            # the unfiltered crossing time j C / dL ms.
            ideal = 1_000 * np.arange(1, 8) * 0.3 / (l1 - l0)
            assert np.all(ev["t"] <= 1_000)
            assert np.all((ev["t"] - ideal >= -1) & (ev["t"] - ideal <= 1e6 / (2 * np.pi * 3000.0) + 1))


@pytest.mark.parametrize("intensity", [0.0, 20.0 - LOG_EPS / 2, 200.0])
def test_shot_noise_rate_follows_v2e_intensity_formula(intensity: float) -> None:
    # Static uniform image: only shot noise (each shot event resets L_ref to P = L, so no signal follows).
    # v2e: rate = R ((F - 1) inten01 + 1), inten01 = min((I + eps) / (I_ref + eps), 1): ~R in the dark,
    # 0.625 R at inten01 = 0.5 and R / 4 at I >= I_ref.
    h, w, rate, seconds = 32, 32, 40.0, 1.0
    img = _const(np.log(intensity + LOG_EPS), h, w)
    sim = EventSimulator(h, w, shot_noise_rate_hz=rate, intensity_ref=INTENSITY_REF, seed=3)
    sim.reset(img, 0)
    ev = np.concatenate([sim.step(img, 50_000 * k) for k in range(1, 21)])
    inten01 = min((intensity + LOG_EPS) / (INTENSITY_REF + LOG_EPS), 1.0)
    expected = rate * h * w * seconds * ((SHOT_NOISE_INTEN_FACTOR - 1.0) * inten01 + 1.0)
    assert abs(ev.size - expected) < 4 * np.sqrt(expected)  # Poisson
    assert abs(ev["p"].sum() - expected / 2) < 4 * np.sqrt(expected / 4)  # half ON, half OFF
    np.testing.assert_array_equal(sim.reference, img)


def test_presets_load_and_ideal_holds_only_differing_keys() -> None:
    realistic, ideal = load_dvs_config(), load_dvs_config("ideal")
    assert to_dict(realistic) == to_dict(DVSConfig())  # dataclass defaults = the realistic preset file
    assert to_dict(load_dvs_config("realistic")) == to_dict(realistic)
    overlay = read_yaml(DVS_CONFIG.with_name("dvs_ideal.yaml"))["simulator"]
    base = to_dict(realistic)
    assert overlay and all(base[k] != v for k, v in overlay.items())
    assert ideal.sigma == 0 and ideal.refractory_us == 0 and ideal.cutoff_hz == 0
    assert ideal.shot_noise_rate_hz == 0 and ideal.leak_rate_hz == 0 and ideal.refractory_mode == "carla"
    sim = EventSimulator.from_config(ideal, 3, 4)
    assert sim.c_pos.shape == (3, 4) and np.all(sim.c_pos == 0.3) and sim.refractory_us == 0
    real = EventSimulator.from_config(realistic, 3, 4, seed=11)
    assert real.refractory_us == 500 and real.cutoff_hz == 3000.0 and np.std(real.c_pos) > 0
    with pytest.raises(ConfigError, match="unknown preset 'nope'.*ideal"):
        load_dvs_config("nope")
    with pytest.raises(ValueError, match="refractory_mode"):
        EventSimulator(2, 2, refractory_mode="esim")


@pytest.mark.parametrize("mode", ["carla", "v2e_note"])
def test_realistic_preset_is_seeded_sorted_and_inside_each_interval(mode: str) -> None:
    cfg = load_dvs_config()
    rng = np.random.default_rng(5)
    frames = [np.log(rng.uniform(0.0, 80.0, size=(10, 12)) + LOG_EPS) for _ in range(6)]  # dark .. > I_ref
    outs = []
    for seed in (2, 2, 3):
        sim = EventSimulator(10, 12, cfg.threshold_pos, cfg.threshold_neg, cfg.sigma, cfg.refractory_us, seed,
                             refractory_mode=mode, cutoff_hz=cfg.cutoff_hz, intensity_ref=cfg.intensity_ref,
                             shot_noise_rate_hz=cfg.shot_noise_rate_hz, leak_rate_hz=cfg.leak_rate_hz)
        sim.reset(frames[0], 0)
        parts = [sim.step(f, 20_000 * k) for k, f in enumerate(frames[1:], 1)]
        for k, ev in enumerate(parts, 1):
            assert np.all((ev["t"] > 20_000 * (k - 1)) & (ev["t"] <= 20_000 * k))
            np.testing.assert_array_equal(np.lexsort((ev["x"], ev["y"], ev["t"])), np.arange(ev.size))
        outs.append(np.concatenate(parts))
    np.testing.assert_array_equal(outs[0], outs[1])
    assert not np.array_equal(outs[0], outs[2]) and outs[0].size > 100
