"""The timestamp discretizer against hand-computed bins: edges, window ends, uneven splits, batches, bad input."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from idvs.configio import ConfigError
from idvs_snn.discretizer import BinSpec, bin_edges, bin_index, discretize_batch


def ev(*rows: tuple[int, int, int, int]) -> torch.Tensor:
    return torch.tensor(rows, dtype=torch.int64).reshape(-1, 4)


def test_edges_and_bin_times_by_hand():
    spec = BinSpec(bins=4, window_us=100_000)
    assert bin_edges(200_000, spec).tolist() == [100_000, 125_000, 150_000, 175_000, 200_000]
    assert spec.bin_end_s().tolist() == pytest.approx([-0.075, -0.05, -0.025, 0.0])
    uneven = BinSpec(bins=3, window_us=10)  # floor(k 10 / 3): 0, 3, 6, 10 -> bins of 3, 3, 4 us
    assert bin_edges(50, uneven).tolist() == [40, 43, 46, 50]


def test_events_on_edges_and_window_ends():
    spec = BinSpec(bins=4, window_us=100_000)
    t = torch.tensor([100_000, 100_001, 125_000, 125_001, 150_000, 175_000, 175_001, 199_999, 200_000, 200_001])
    # e_0 itself and after t_f are outside; an edge e_k belongs to the bin that ENDS there (e_{k-1}, e_k]
    assert bin_index(t, torch.tensor(200_000), spec).tolist() == [-1, 0, 0, 1, 1, 2, 3, 3, 3, -1]
    events = ev(*[(0, 0, int(x), 1) for x in t])
    bins, dt = discretize_batch([events], torch.tensor([200_000]), 1, 1, spec)
    assert bins.shape == (4, 1, 2, 1, 1)
    assert bins[:, 0, 1, 0, 0].tolist() == [2, 2, 1, 3]  # 8 of the 10 inside (e_0, t_f], each once
    assert float(bins[:, 0, 0].sum()) == 0.0  # no OFF event
    assert dt.tolist() == pytest.approx([-0.075, -0.05, -0.025, 0.0])


def test_every_event_in_the_window_counted_once_uneven_bins():
    """Random events around a 3-bin window of 10 us (bins of 3, 3, 4 us) against a per-event reference."""
    rng = np.random.default_rng(0)
    spec = BinSpec(bins=3, window_us=10)
    n, h, w, tf = 2000, 4, 5, 1_000
    raw = np.stack([rng.integers(0, w, n), rng.integers(0, h, n), rng.integers(tf - 14, tf + 4, n),
                    rng.integers(0, 2, n)], 1)
    bins, _ = discretize_batch([torch.from_numpy(raw)], torch.tensor([tf]), h, w, spec)
    ref = np.zeros((3, 2, h, w))
    edges = [tf - 10, tf - 7, tf - 4, tf]
    for x, y, t, p in raw:
        for k in range(3):
            if edges[k] < t <= edges[k + 1]:
                ref[k, p, y, x] += 1
    np.testing.assert_array_equal(bins[:, 0].numpy(), ref)
    inside = int(((raw[:, 2] > tf - 10) & (raw[:, 2] <= tf)).sum())
    assert int(bins.sum()) == inside


def test_pixel_polarity_and_batch_placement():
    spec = BinSpec(bins=2, window_us=50_000)
    a = ev((3, 2, 10_000, 1), (0, 1, 49_000, 0))  # frame at 50 000: bins (0, 25 000], (25 000, 50 000]
    b = ev((1, 0, 120_000, 0))  # frame at 150 000: (100 000, 125 000] -> bin 0
    empty = ev()
    bins, _ = discretize_batch([a, empty, b], torch.tensor([50_000, 7_000_000, 150_000]), 3, 4, spec)
    assert bins.shape == (2, 3, 2, 3, 4)
    assert bins[0, 0, 1, 2, 3] == 1 and bins[1, 0, 0, 1, 0] == 1 and bins[0, 2, 0, 0, 1] == 1
    assert float(bins.sum()) == 3.0 and float(bins[:, 1].sum()) == 0.0


def test_all_empty_batch_gives_zeros():
    bins, dt = discretize_batch([ev(), ev()], torch.tensor([0, 0]), 2, 2, BinSpec(bins=3, window_us=30))
    assert bins.shape == (3, 2, 2, 2, 2) and float(bins.abs().sum()) == 0.0 and dt.shape == (3,)


def test_bad_input_fails_clearly():
    spec = BinSpec(bins=2, window_us=10)
    with pytest.raises(ConfigError, match="frame times"):
        discretize_batch([ev((0, 0, 5, 1))], torch.tensor([10, 20]), 2, 2, spec)
    with pytest.raises(ConfigError, match=r"\(N, 4\)"):
        discretize_batch([torch.zeros(3, 3, dtype=torch.int64)], torch.tensor([10]), 2, 2, spec)
    with pytest.raises(ValueError, match="outside"):
        discretize_batch([ev((2, 0, 5, 1))], torch.tensor([10]), 2, 2, spec)
    with pytest.raises(ConfigError, match="bins"):
        BinSpec(bins=0)
    with pytest.raises(ConfigError, match="window_us"):
        BinSpec(bins=4, window_us=3)
