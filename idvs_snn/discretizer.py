"""Timestamp discretizer (§5 Future Architecture): the raw events of one DVS before a control step -> T time
bins on the sensor clock, the last bin ending at the frame's timestamp.

For a frame at t_f [us] and a window of W [us] split into T bins, the fixed edges are

    e_k = t_f - W + floor(k W / T),   k = 0 .. T          (e_T = t_f)

and bin k holds the events with e_k < t <= e_{k+1}: half-open on the left, like the sensor's own read
(``idvs.sensors.dvs``: a step's events lie in (t_prev, t]). So an event exactly on an edge e_k (0 < k < T)
goes to bin k - 1, an event at t_f to the last bin, one at e_0 = t_f - W belongs to the window before and is
outside this one, as is everything after t_f. Inside (e_0, t_f] no event is dropped and none is counted twice.

    bins, dt = discretize_batch(events, t_frame_us, height, width, spec)
        events      list of B tensors (N_b, 4) int64 (x, y, t [us], p) -- ``Sample.events[view]``
        t_frame_us  (B,) int64 the frames' times (``Sample.time_us``)
        bins        (T, B, 2, H, W) float32 event counts, channel = polarity (OFF, ON: tonic's order)
        dt          (T,) float32 [s] each bin's end relative to the frame: -(W - floor((k + 1) W / T)) / 1e6,
                    the last bin 0 (the time encoding of idvs_snn.aft)

One ``bincount`` for the whole batch, no Python loop over events.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from idvs.configio import require

POLARITIES = 2  # (OFF, ON), channel = p


@dataclass(frozen=True)
class BinSpec:
    """T bins over a window of `window_us` ending at the frame (``configs/model/snn_aft_*.yaml``, ``bins:``)."""

    bins: int = 4  # T
    window_us: int = 100_000  # W [us]; at most the stored event window (configs/data/collect.yaml: 2 steps)

    def __post_init__(self) -> None:
        require(isinstance(self.bins, int) and self.bins >= 1, f"discretizer: bins must be an integer >= 1, got "
                f"{self.bins!r}")
        require(isinstance(self.window_us, int) and self.window_us >= self.bins,
                f"discretizer: window_us must be an integer >= bins ({self.bins}), got {self.window_us!r}")

    def relative_edges(self) -> torch.Tensor:
        """(T + 1,) int64 edges relative to the window start: floor(k W / T), k = 0 .. T."""
        k = torch.arange(self.bins + 1, dtype=torch.int64)
        return (k * self.window_us) // self.bins

    def bin_end_s(self) -> torch.Tensor:
        """(T,) float32 [s] each bin's end relative to the frame (<= 0, the last bin 0)."""
        return (self.relative_edges()[1:] - self.window_us).to(torch.float32) / 1e6


def bin_edges(t_frame_us: int, spec: BinSpec) -> torch.Tensor:
    """(T + 1,) int64 absolute edges e_k of a frame at `t_frame_us` (module docstring)."""
    return int(t_frame_us) - spec.window_us + spec.relative_edges()


def bin_index(t: torch.Tensor, t_frame_us: torch.Tensor, spec: BinSpec) -> torch.Tensor:
    """(N,) int64 bin of each event time `t` [us] for frames at `t_frame_us` (N,) (broadcast); -1 = outside
    (e_0, t_f]."""
    rel = t - (t_frame_us - spec.window_us)  # in (0, W] inside the window
    k = torch.searchsorted(spec.relative_edges().to(t.device), rel, right=False) - 1  # e_k < t <= e_{k+1}
    return torch.where((rel > 0) & (rel <= spec.window_us), k, torch.full_like(k, -1))


def discretize_batch(events: list[torch.Tensor], t_frame_us: torch.Tensor, height: int, width: int,
                     spec: BinSpec) -> tuple[torch.Tensor, torch.Tensor]:
    """B frames' events -> ((T, B, 2, H, W) float32 counts, (T,) bin ends [s]); see the module docstring."""
    b = len(events)
    t_frame_us = torch.as_tensor(t_frame_us, dtype=torch.int64).reshape(-1)
    require(t_frame_us.numel() == b, f"discretizer: {t_frame_us.numel()} frame times for {b} event arrays")
    for ev in events:
        require(ev.ndim == 2 and ev.shape[1] == 4, f"discretizer: events must be (N, 4) x, y, t, p, got "
                f"{tuple(ev.shape)}")
    dev = events[0].device if b else torch.device("cpu")
    n_cells = spec.bins * b * POLARITIES * height * width
    if b == 0 or sum(int(ev.shape[0]) for ev in events) == 0:
        return torch.zeros(spec.bins, b, POLARITIES, height, width, device=dev), spec.bin_end_s().to(dev)
    ev = torch.cat(events).to(torch.int64)
    sample = torch.repeat_interleave(torch.arange(b, device=dev), torch.tensor([len(e) for e in events], device=dev))
    x, y, t, p = ev.unbind(1)
    if bool(((x < 0) | (x >= width) | (y < 0) | (y >= height) | (p < 0) | (p > 1)).any()):
        raise ValueError(f"discretizer: events outside a {width} x {height} sensor or with polarity not in {{0, 1}}")
    k = bin_index(t, t_frame_us.to(dev)[sample], spec)
    keep = k >= 0
    flat = (((k * b + sample) * POLARITIES + p) * height + y) * width + x  # (T, B, 2, H, W) row-major
    counts = torch.bincount(flat[keep], minlength=n_cells)
    return counts.to(torch.float32).reshape(spec.bins, b, POLARITIES, height, width), spec.bin_end_s().to(dev)
