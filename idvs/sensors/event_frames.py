"""Event frames: the frame-based baseline's representation of a window of DVS events (``np.bincount``).

Events are structured arrays with tonic's dtype (``idvs.sensors.dvs.EVENT_DTYPE``: x, y, t [us], p).
Per window and pixel (y, x), with ``N_on`` / ``N_off`` the ON / OFF events in the window::

    count              F[0]    = N_on + N_off                       (1, H, W)
    polarity_sum       F[0]    = N_on - N_off                       (1, H, W)
    polarity_histogram F[0, 1] = (N_off, N_on)                      (2, H, W)  tonic's channel order:
                                                                     channel = int(p), False (OFF) first

Normalisations (the paper feeds "normalized count or polarity sum" frames to the DVS backbone)::

    normalize_max(F)      = F / max|F|            per frame, over all channels -> count in [0, 1],
                                                   polarity sum in [-1, 1]; an empty frame stays 0
    normalize_clip(F, m)  = clip(F, -m, m) / m    fixed scale, independent of the scene's event rate

Windows (``frame_stack``) follow ``tonic.transforms.ToFrame(sensor_size=(W, H, 2), time_window=w)``
exactly, so that the result equals tonic's on the same events: window i covers the half-open
``[t_start + i w, t_start + (i + 1) w)``, ``t_start`` defaults to the first event's t, ``t_end`` to
the last event's t, and the number of windows is ``floor((t_end - t_start) / w)`` (``ceil`` with
``include_incomplete``), at least 1. Note that tonic's default therefore drops the incomplete tail
(and, with ``t_end`` = last event, the last event itself): pass the control-step boundaries as
``t_start`` / ``t_end`` (``t_end`` exclusive) to cover a known interval exactly.

tonic bugs deliberately NOT copied (tonic 1.7.0):
  * ``ToFrame(n_time_bins=n)`` uses ``(t[-1] - t[0]) // n`` as the window, so the tail after
    ``n * window`` (always including the last event) is dropped. ``frame_stack(n_windows=n)`` splits
    ``[t_start, t_end)`` into n windows whose edges ``t_start + floor(i (t_end - t_start) / n)`` cover
    every event.
  * ``ToVoxelGrid`` writes ``pols[pols == 0] = -1`` into a bool polarity array, which stays True, so
    every event counts +1 (and it mutates the caller's events). Polarity here is always read as
    ``2 p - 1`` on a fresh integer array.
  * ``ToFrame`` with a 1-polarity sensor overwrites the caller's ``events["p"]`` with 0, and on empty
    input returns a (1, P, W, H) array (W and H swapped). Nothing here mutates its input, and empty
    input gives zeros of the usual (T, C, H, W) shape.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path

import numpy as np

from idvs.configio import CONFIG_DIR, ConfigError, from_dict, read_yaml


class FrameKind(StrEnum):
    COUNT = "count"  # 1 channel: events per pixel
    POLARITY_SUM = "polarity_sum"  # 1 channel: ON minus OFF
    POLARITY_HISTOGRAM = "polarity_histogram"  # 2 channels: (OFF, ON) counts, tonic's order


CHANNELS = {FrameKind.COUNT: 1, FrameKind.POLARITY_SUM: 1, FrameKind.POLARITY_HISTOGRAM: 2}


class Normalization(StrEnum):
    NONE = "none"
    MAX = "max"  # F / max|F| per frame
    CLIP = "clip"  # clip(F, -m, m) / m


@dataclass(frozen=True)
class EventFrameSpec:
    """What event frames a consumer wants; ``channels`` is derived, never passed."""

    kind: FrameKind = FrameKind.POLARITY_HISTOGRAM
    window_us: int = 50_000  # [us] one 20 Hz control step (SPEC §2)
    height: int = 0  # [px] must match the DVS sensor
    width: int = 0  # [px]
    normalization: Normalization = Normalization.NONE
    clip_max: float = 4.0  # [events] scale m of Normalization.CLIP

    def __post_init__(self) -> None:
        object.__setattr__(self, "kind", FrameKind(self.kind))
        object.__setattr__(self, "normalization", Normalization(self.normalization))
        if self.window_us <= 0:
            raise ValueError(f"window_us must be > 0, got {self.window_us}")
        if self.height <= 0 or self.width <= 0:
            raise ValueError(f"height and width must be > 0, got {self.height}x{self.width}")
        if self.clip_max <= 0:
            raise ValueError(f"clip_max must be > 0, got {self.clip_max}")

    @property
    def channels(self) -> int:
        return CHANNELS[self.kind]


def load_frame_spec(height: int, width: int, path: str | Path | None = None) -> EventFrameSpec:
    """The ``frames`` section of ``configs/sensors/dvs.yaml`` for a height x width sensor."""
    path = Path(path or CONFIG_DIR / "sensors" / "dvs.yaml")
    data = read_yaml(path)
    if not isinstance(data, dict) or not isinstance(data.get("frames"), dict):
        raise ConfigError(f"{path}: missing section 'frames'")
    return from_dict(EventFrameSpec, {**data["frames"], "height": height, "width": width}, f"{path}:frames")


def _flat_index(events: np.ndarray, height: int, width: int) -> np.ndarray:
    """(N,) int64 ``y W + x``; raises ValueError on events outside the sensor."""
    x = events["x"].astype(np.int64)
    y = events["y"].astype(np.int64)
    if x.size and (x.min() < 0 or y.min() < 0 or x.max() >= width or y.max() >= height):
        raise ValueError(f"events outside the {height}x{width} sensor")
    return y * width + x


def count(events: np.ndarray, height: int, width: int) -> np.ndarray:
    """(1, H, W) int32: ``N_on + N_off`` per pixel."""
    hw = height * width
    return (
        np.bincount(_flat_index(events, height, width), minlength=hw)
        .astype(np.int32)
        .reshape(1, height, width)
    )


def polarity_sum(events: np.ndarray, height: int, width: int) -> np.ndarray:
    """(1, H, W) int32: ``N_on - N_off`` per pixel."""
    hw = height * width
    w = 2 * events["p"].astype(np.int64) - 1  # fresh array: +1 ON, -1 OFF
    f = np.bincount(_flat_index(events, height, width), weights=w, minlength=hw)
    return np.rint(f).astype(np.int32).reshape(1, height, width)


def polarity_histogram(events: np.ndarray, height: int, width: int) -> np.ndarray:
    """(2, H, W) int32: channel 0 = OFF counts, channel 1 = ON counts (tonic's ``ToFrame`` order)."""
    hw = height * width
    key = events["p"].astype(np.int64) * hw + _flat_index(events, height, width)
    return np.bincount(key, minlength=2 * hw).astype(np.int32).reshape(2, height, width)


def event_picture(events: np.ndarray, height: int, width: int, gain: float = 80.0) -> np.ndarray:
    """(H, W, 3) uint8 picture of one window's events for people: ON counts red, OFF counts blue, each count x
    `gain` (clipped at 255); black where nothing happened."""
    off, on = polarity_histogram(events, height, width).astype(np.float32)
    img = np.stack([on, np.zeros_like(on), off], axis=-1) * gain
    return np.clip(img, 0, 255).astype(np.uint8)


_FRAME_FNS = {
    FrameKind.COUNT: count,
    FrameKind.POLARITY_SUM: polarity_sum,
    FrameKind.POLARITY_HISTOGRAM: polarity_histogram,
}


def normalize_max(frames: np.ndarray) -> np.ndarray:
    """``F / max|F|`` per frame (over C, H, W) as float32; all-zero frames stay zero.

    Accepts (C, H, W) or (T, C, H, W).
    """
    f = np.asarray(frames, dtype=np.float32)
    axes = tuple(range(f.ndim - 3, f.ndim))
    m = np.abs(f).max(axis=axes, keepdims=True)
    return np.divide(f, m, out=np.zeros_like(f), where=m > 0)


def normalize_clip(frames: np.ndarray, clip_max: float) -> np.ndarray:
    """``clip(F, -m, m) / m`` as float32: a fixed scale, so frames keep the scene's relative activity."""
    if clip_max <= 0:
        raise ValueError(f"clip_max must be > 0, got {clip_max}")
    f = np.asarray(frames, dtype=np.float32)
    return np.clip(f, -clip_max, clip_max) / np.float32(clip_max)


def normalize(frames: np.ndarray, spec: EventFrameSpec) -> np.ndarray:
    if spec.normalization is Normalization.MAX:
        return normalize_max(frames)
    if spec.normalization is Normalization.CLIP:
        return normalize_clip(frames, spec.clip_max)
    return np.asarray(frames, dtype=np.float32)


def event_frame(events: np.ndarray, spec: EventFrameSpec) -> np.ndarray:
    """(C, H, W) float32 frame of all ``events`` (one window), normalised as ``spec`` says."""
    return normalize(_FRAME_FNS[spec.kind](events, spec.height, spec.width), spec)


def window_edges(
    t: np.ndarray,
    window_us: int | None = None,
    t_start: int | None = None,
    t_end: int | None = None,
    include_incomplete: bool = False,
    n_windows: int | None = None,
) -> np.ndarray:
    """(T + 1,) int64 window edges; window i is ``[edges[i], edges[i + 1])``.

    With ``window_us`` (tonic's ``time_window`` rule)::

        n = floor((t_end - t_start) / w)   (ceil if include_incomplete),  n >= 1,  edges = t_start + i w

    With ``n_windows`` instead: ``edges = t_start + floor(i (t_end - t_start) / n)``, i = 0..n, and
    ``t_end`` defaulting to the last event + 1, so every event is covered.
    """
    if (window_us is None) == (n_windows is None):
        raise ValueError("give exactly one of window_us and n_windows")
    if t_start is None:
        if t.size == 0:
            raise ValueError("t_start is required for an empty event array")
        t_start = int(t[0])
    if n_windows is not None:
        if n_windows <= 0:
            raise ValueError(f"n_windows must be > 0, got {n_windows}")
        if t_end is None:
            t_end = int(t[-1]) + 1 if t.size else t_start + n_windows
        if t_end <= t_start:
            raise ValueError(f"t_end ({t_end}) must be > t_start ({t_start})")
        return t_start + (np.arange(n_windows + 1, dtype=np.int64) * (t_end - t_start)) // n_windows
    if window_us <= 0:
        raise ValueError(f"window_us must be > 0, got {window_us}")
    if t_end is None:
        t_end = int(t[-1]) if t.size else t_start + window_us
    duration = t_end - t_start
    n = -(-duration // window_us) if include_incomplete else duration // window_us
    n = max(int(n), 1)
    return t_start + np.arange(n + 1, dtype=np.int64) * window_us


def frame_stack(
    events: np.ndarray,
    spec: EventFrameSpec,
    t_start: int | None = None,
    t_end: int | None = None,
    include_incomplete: bool = False,
    n_windows: int | None = None,
    normalized: bool = True,
) -> np.ndarray:
    """(T, C, H, W) frames of consecutive windows of time-sorted ``events``.

    Raw counts (``normalized=False``, int32) equal ``tonic.transforms.ToFrame(sensor_size=(W, H, 2),
    time_window=spec.window_us, start_time=t_start, end_time=t_end, include_incomplete=...)`` for
    ``polarity_histogram`` (its sum over channels for ``count``). With ``n_windows`` the windows split
    ``[t_start, t_end)`` evenly instead (see :func:`window_edges`). One bincount for all windows.
    """
    t = events["t"]
    if t.size > 1 and np.any(np.diff(t) < 0):
        raise ValueError("events must be sorted by t")
    window = None if n_windows else spec.window_us
    edges = window_edges(t, window, t_start, t_end, include_incomplete, n_windows)
    n_win, hw, c = edges.size - 1, spec.height * spec.width, spec.channels
    lo, hi = np.searchsorted(t, edges[[0, -1]], side="left")  # events inside [edges[0], edges[-1])
    ev = events[lo:hi]
    win = np.searchsorted(edges, ev["t"], side="right") - 1  # (N,) window of each event
    pix = _flat_index(ev, spec.height, spec.width)
    p = ev["p"].astype(np.int64)
    if spec.kind is FrameKind.POLARITY_HISTOGRAM:
        key = (win * 2 + p) * hw + pix
        raw = np.bincount(key, minlength=n_win * 2 * hw)
    elif spec.kind is FrameKind.COUNT:
        raw = np.bincount(win * hw + pix, minlength=n_win * hw)
    else:
        raw = np.rint(np.bincount(win * hw + pix, weights=2 * p - 1, minlength=n_win * hw))
    frames = raw.astype(np.int32).reshape(n_win, c, spec.height, spec.width)
    return normalize(frames, spec) if normalized else frames
