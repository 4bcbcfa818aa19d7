"""Event frames: bincount against a naive loop, windows against tonic.transforms.ToFrame, normalisation."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from idvs.sensors.dvs import EVENT_DTYPE
from idvs.sensors.event_frames import (
    EventFrameSpec,
    FrameKind,
    Normalization,
    count,
    event_frame,
    frame_stack,
    load_frame_spec,
    normalize_clip,
    normalize_max,
    polarity_histogram,
    polarity_sum,
    window_edges,
)

H, W = 7, 9


def _random_events(n: int, t_max: int, seed: int = 0, h: int = H, w: int = W) -> np.ndarray:
    rng = np.random.default_rng(seed)
    ev = np.empty(n, dtype=EVENT_DTYPE)
    ev["x"] = rng.integers(0, w, n)
    ev["y"] = rng.integers(0, h, n)
    ev["t"] = np.sort(rng.integers(0, t_max, n))
    ev["p"] = rng.random(n) < 0.5
    return ev


def _naive(events: np.ndarray, kind: FrameKind) -> np.ndarray:
    c = 2 if kind is FrameKind.POLARITY_HISTOGRAM else 1
    f = np.zeros((c, H, W), dtype=np.int64)
    for e in events:
        x, y, p = int(e["x"]), int(e["y"]), bool(e["p"])
        if kind is FrameKind.COUNT:
            f[0, y, x] += 1
        elif kind is FrameKind.POLARITY_SUM:
            f[0, y, x] += 1 if p else -1
        else:
            f[int(p), y, x] += 1
    return f


def test_bincount_frames_equal_naive_loop() -> None:
    ev = _random_events(300, 1000, seed=1)
    np.testing.assert_array_equal(count(ev, H, W), _naive(ev, FrameKind.COUNT))
    np.testing.assert_array_equal(polarity_sum(ev, H, W), _naive(ev, FrameKind.POLARITY_SUM))
    np.testing.assert_array_equal(polarity_histogram(ev, H, W), _naive(ev, FrameKind.POLARITY_HISTOGRAM))


def test_hand_computed_frame() -> None:
    ev = np.array([(1, 0, 5, True), (1, 0, 6, True), (1, 0, 7, False), (2, 1, 8, False)], dtype=EVENT_DTYPE)
    hist = polarity_histogram(ev, 2, 3)
    assert hist[:, 0, 1].tolist() == [1, 2]  # (OFF, ON) at (y=0, x=1)
    assert hist[:, 1, 2].tolist() == [1, 0]
    assert polarity_sum(ev, 2, 3)[0].tolist() == [[0, 1, 0], [0, 0, -1]]
    assert count(ev, 2, 3)[0].tolist() == [[0, 3, 0], [0, 0, 1]]


@pytest.mark.parametrize(
    "kwargs",
    [
        {},  # tonic's defaults: start at the first event, drop the incomplete tail
        {"include_incomplete": True},
        {"t_start": 0, "t_end": 10_000},
        {"t_start": 1_000, "t_end": 9_500, "include_incomplete": True},
    ],
)
@pytest.mark.parametrize("window", [1_000, 2_500, 3_000])
def test_frame_stack_equals_tonic_to_frame(kwargs: dict, window: int) -> None:
    transforms = pytest.importorskip("tonic.transforms")
    ev = _random_events(2_000, 10_000, seed=window)
    tonic_kw = {
        "start_time": kwargs.get("t_start"),
        "end_time": kwargs.get("t_end"),
        "include_incomplete": kwargs.get("include_incomplete", False),
    }
    ref = transforms.ToFrame(sensor_size=(W, H, 2), time_window=window, **tonic_kw)(ev.copy())
    spec = EventFrameSpec(FrameKind.POLARITY_HISTOGRAM, window, H, W)
    ours = frame_stack(ev, spec, normalized=False, **kwargs)
    assert ours.shape == ref.shape  # (T, 2, H, W)
    np.testing.assert_array_equal(ours, ref)
    cnt = frame_stack(ev, dataclasses.replace(spec, kind=FrameKind.COUNT), normalized=False, **kwargs)
    np.testing.assert_array_equal(cnt, ref.sum(axis=1, keepdims=True))
    psum = frame_stack(ev, dataclasses.replace(spec, kind="polarity_sum"), normalized=False, **kwargs)
    np.testing.assert_array_equal(psum[:, 0], ref[:, 1].astype(int) - ref[:, 0])


def test_control_step_windows_cover_every_event() -> None:
    ev = _random_events(500, 150_000, seed=3)
    spec = EventFrameSpec(FrameKind.COUNT, 50_000, H, W)
    frames = frame_stack(ev, spec, t_start=0, t_end=150_000, normalized=False)
    assert frames.shape == (3, 1, H, W) and frames.sum() == ev.size
    for i in range(3):
        inside = ev[(ev["t"] >= 50_000 * i) & (ev["t"] < 50_000 * (i + 1))]
        np.testing.assert_array_equal(frames[i], count(inside, H, W))


def test_n_windows_keeps_the_tail_unlike_tonic_n_time_bins() -> None:
    ev = _random_events(1_000, 10_007, seed=4)
    spec = EventFrameSpec(FrameKind.COUNT, 1, H, W)
    ours = frame_stack(ev, spec, n_windows=4, normalized=False)
    assert ours.shape == (4, 1, H, W) and ours.sum() == ev.size
    edges = window_edges(ev["t"], n_windows=4)
    assert edges[0] == ev["t"][0] and edges[-1] == ev["t"][-1] + 1
    transforms = pytest.importorskip("tonic.transforms")
    tonic_frames = transforms.ToFrame(sensor_size=(W, H, 2), n_time_bins=4)(ev.copy())
    assert tonic_frames.sum() < ev.size  # tonic drops the last event(s): the bug we do not copy


def test_inputs_not_mutated_and_empty_input_shape() -> None:
    ev = _random_events(100, 1_000, seed=5)
    before = ev.copy()
    spec = EventFrameSpec(FrameKind.POLARITY_SUM, 100, H, W, normalization=Normalization.MAX)
    frame_stack(ev, spec)
    event_frame(ev, spec)
    np.testing.assert_array_equal(ev, before)
    empty = np.empty(0, dtype=EVENT_DTYPE)
    hist = dataclasses.replace(spec, kind=FrameKind.POLARITY_HISTOGRAM)
    out = frame_stack(empty, hist, t_start=0, t_end=300)
    assert out.shape == (3, 2, H, W) and not out.any()


def test_normalisation() -> None:
    f = np.array([[[0, 2], [4, -8]]])  # (1, 2, 2)
    np.testing.assert_allclose(normalize_max(f), [[[0, 0.25], [0.5, -1.0]]])
    stack = np.stack([f, np.zeros_like(f)])  # (2, 1, 2, 2): per-frame max, empty frame stays 0
    out = normalize_max(stack)
    np.testing.assert_allclose(out[0], normalize_max(f))
    assert not out[1].any() and np.isfinite(out).all() and out.dtype == np.float32
    np.testing.assert_allclose(normalize_clip(f, 4.0), [[[0, 0.5], [1.0, -1.0]]])
    with pytest.raises(ValueError):
        normalize_clip(f, 0.0)
    ev = _random_events(400, 1_000, seed=6)
    c = event_frame(ev, EventFrameSpec("count", 1_000, H, W, normalization="max"))
    assert c.shape == (1, H, W) and c.max() == 1.0 and c.min() >= 0.0
    s = event_frame(ev, EventFrameSpec("polarity_sum", 1_000, H, W, normalization="max"))
    assert np.abs(s).max() == 1.0


def test_spec_is_typed_frozen_and_validated() -> None:
    spec = EventFrameSpec("polarity_histogram", 50_000, 96, 128)
    assert spec.kind is FrameKind.POLARITY_HISTOGRAM and spec.channels == 2
    assert EventFrameSpec(FrameKind.COUNT, 10, 2, 2).channels == 1
    with pytest.raises(dataclasses.FrozenInstanceError):
        spec.window_us = 1  # type: ignore[misc]
    for bad in ({"window_us": 0}, {"height": 0}, {"kind": "voxel"}, {"normalization": "l2"}):
        with pytest.raises(ValueError):
            dataclasses.replace(spec, **bad)
    cfg = load_frame_spec(96, 128)
    assert cfg.window_us == 50_000 and cfg.kind is FrameKind.POLARITY_HISTOGRAM and cfg.height == 96


def test_bad_events_raise() -> None:
    ev = _random_events(50, 1_000, seed=7)
    spec = EventFrameSpec(FrameKind.COUNT, 100, H, W)
    with pytest.raises(ValueError, match="sorted"):
        frame_stack(ev[::-1], spec)
    out = ev.copy()
    out["x"][0] = W
    with pytest.raises(ValueError, match="outside"):
        count(out, H, W)
    with pytest.raises(ValueError):
        window_edges(ev["t"])
