"""Sensor faults for the ablation: a black or frozen RGB camera, a DVS noise burst, a LiDAR dropout.

A fault hits one sensor id of the rig while ``onset_s <= t < onset_s + duration_s``, ``t`` being the sim
time [s] of the ``SensorSuite.read()`` that delivers the reading; outside that window, and on every other
sensor, readings pass unchanged. ``FaultInjector.apply(input_data, t)`` maps the sensor dict
``{id: (frame, reading)}`` (layout: ``idvs.sensors.rig``) to a new one and never writes into a reading
(cameras with one pose share one image array):

* ``rgb_black``: ``zeros_like(image)``, same shape and dtype (a dead camera or cable).
* ``rgb_frozen``: the last image delivered before the onset (a hung driver re-sending its buffer); a fault
  active from the very first read holds that first image. The frame number stays the current one.
* ``dvs_noise``: ``Poisson(rate_hz H W dt)`` extra events in the read's window ``(t_prev, t]``, ``dt = t -
  t_prev`` since the previous read (none on the first read, like the DVS itself), uniform over pixels and
  integer-us times, ON / OFF with probability 1/2, merged with the real events and sorted by (t, y, x),
  ``EVENT_DTYPE``.
* ``lidar_dropout``: ``round(fraction N)`` of the N points removed (a uniformly random subset; the kept rows
  keep their order).

Faults are listed under ``faults:`` in a rig YAML (``RigConfig.faults``) or given as ``--fault
kind:sensor:onset_s:duration_s[:param]`` to ``idvs eval`` / ``idvs collect`` (``parse_fault``), where
param is ``rate_hz`` for ``dvs_noise`` and ``fraction`` for ``lidar_dropout``. Several faults apply in list
order. Each fault draws from its own generator (``SeedSequence(seed).spawn``): same seed, same readings.
"""

from __future__ import annotations

import math
import typing
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from idvs.configio import ConfigError
from idvs.sensors.dvs import EVENT_DTYPE
from idvs.sensors.spec import DVS, LIDAR, RGB, SensorSpec

FaultKind = Literal["rgb_black", "rgb_frozen", "dvs_noise", "lidar_dropout"]
FAULT_KINDS: tuple[str, ...] = typing.get_args(FaultKind)
SENSOR_TYPE = {"rgb_black": RGB, "rgb_frozen": RGB, "dvs_noise": DVS, "lidar_dropout": LIDAR}  # kind -> type hit
PARAM = {"rgb_black": None, "rgb_frozen": None, "dvs_noise": "rate_hz", "lidar_dropout": "fraction"}  # CLI param
CLI_SYNTAX = "kind:sensor:onset_s:duration_s[:param]"

NOISE_RATE_HZ = 50.0  # [Hz per pixel] default burst: 10x v2e's 'noisy' preset shot-noise rate of 5 Hz (ours)
DROPOUT_FRACTION = 1.0  # [-] default: every LiDAR point lost (ours)
_US_PER_S = 1e6


def _fmt(x: float) -> str:
    short = f"{x:g}"
    return short if float(short) == x else repr(x)


@dataclass(frozen=True)
class FaultSpec:
    """One fault: which sensor, when, and its kind's parameter (the one of the other kind stays None)."""

    kind: FaultKind
    sensor: str  # the SensorSpec.id it hits, e.g. "rgb", "dvs_left", "lidar"
    onset_s: float  # [s] sim time it starts, >= 0
    duration_s: float  # [s] > 0: active while onset_s <= t < onset_s + duration_s
    rate_hz: float | None = None  # [Hz per pixel] dvs_noise only, > 0 (default NOISE_RATE_HZ)
    fraction: float | None = None  # [-] of the LiDAR points dropped, (0, 1], lidar_dropout only (default 1.0)

    def __post_init__(self) -> None:
        if self.kind not in FAULT_KINDS:
            raise ConfigError(f"kind: unknown fault kind {self.kind!r}; kinds: {list(FAULT_KINDS)}")
        if not isinstance(self.sensor, str) or not self.sensor:
            raise ConfigError(f"sensor: expected a sensor id, got {self.sensor!r}")
        param = PARAM[self.kind]
        for name in ("rate_hz", "fraction"):
            if name != param and getattr(self, name) is not None:
                users = [k for k, p in PARAM.items() if p == name]
                raise ConfigError(f"{name}: only for {users}, not for {self.kind}")
        if self.kind == "dvs_noise" and self.rate_hz is None:
            object.__setattr__(self, "rate_hz", NOISE_RATE_HZ)
        if self.kind == "lidar_dropout" and self.fraction is None:
            object.__setattr__(self, "fraction", DROPOUT_FRACTION)
        self._number("onset_s", lambda v: v >= 0, ">= 0")
        self._number("duration_s", lambda v: v > 0, "> 0")
        if param == "rate_hz":
            self._number("rate_hz", lambda v: v > 0, "> 0")
        if param == "fraction":
            self._number("fraction", lambda v: 0 < v <= 1, "in (0, 1]")

    def _number(self, name: str, ok: Callable[[float], bool], what: str) -> None:
        v = getattr(self, name)
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise ConfigError(f"{name}: expected a finite number, got {v!r}")
        if not ok(v):
            raise ConfigError(f"{name}: must be {what}, got {v}")
        object.__setattr__(self, name, float(v))

    def active(self, t: float) -> bool:
        """Whether the fault acts on the read at sim time `t` [s]."""
        return self.onset_s <= t < self.onset_s + self.duration_s

    def to_cli(self) -> str:
        """The ``--fault`` string that parses back to this spec."""
        param = PARAM[self.kind]
        tail = f":{_fmt(getattr(self, param))}" if param else ""
        return f"{self.kind}:{self.sensor}:{_fmt(self.onset_s)}:{_fmt(self.duration_s)}{tail}"


def parse_fault(text: str) -> FaultSpec:
    """``kind:sensor:onset_s:duration_s[:param]`` -> FaultSpec; a ConfigError names the bad part."""
    where = f"--fault {text!r}"
    parts = text.split(":")
    if len(parts) not in (4, 5):
        raise ConfigError(f"{where}: expected {CLI_SYNTAX}, got {len(parts)} field(s)")
    kind, sensor, *nums = parts
    if kind not in FAULT_KINDS:
        raise ConfigError(f"{where}: unknown fault kind {kind!r}; kinds: {list(FAULT_KINDS)}")
    param = PARAM[kind]
    if len(nums) == 3 and param is None:
        raise ConfigError(f"{where}: {kind} takes no parameter ({CLI_SYNTAX})")
    values: dict[str, float] = {}
    for name, s in zip(["onset_s", "duration_s", param], nums, strict=False):
        try:
            values[name] = float(s)
        except ValueError:
            raise ConfigError(f"{where}: {name}: expected a number, got {s!r}") from None
    try:
        return FaultSpec(kind, sensor, **values)  # type: ignore[arg-type]
    except ConfigError as e:
        raise ConfigError(f"{where}: {e}") from None


def check_faults(faults: Sequence[FaultSpec], specs: Sequence[SensorSpec], who: str = "rig") -> None:
    """Every fault names a sensor of `specs` of the type its kind hits; else a ConfigError listing the sensors."""
    by_id = {s.id: s for s in specs}
    for i, f in enumerate(faults):
        s = by_id.get(f.sensor)
        if s is None:
            raise ConfigError(f"faults[{i}] {f.to_cli()}: {who} has no sensor '{f.sensor}'; "
                              f"its sensors: {list(by_id)}")
        if s.type != SENSOR_TYPE[f.kind]:
            raise ConfigError(f"faults[{i}] {f.to_cli()}: {f.kind} needs a {SENSOR_TYPE[f.kind]}, "
                              f"'{f.sensor}' of {who} is a {s.type}")


class FaultInjector:
    """Applies `faults` to the sensor dict of each read (see the module docstring); stateful, one per suite."""

    def __init__(self, faults: Sequence[FaultSpec], specs: Sequence[SensorSpec], seed: int = 0,
                 who: str = "rig") -> None:
        check_faults(faults, specs, who)
        self.faults = tuple(faults)
        self._hw = {s.id: (s.height, s.width) for s in specs}
        self._rngs = [np.random.default_rng(ss) for ss in np.random.SeedSequence(seed).spawn(len(self.faults))]
        self._held: dict[int, np.ndarray] = {}  # rgb_frozen: fault index -> last image before its onset
        self._prev_t_us: int | None = None  # time of the previous read [us]

    def apply(self, data: dict[str, tuple[int, Any]], t: float) -> dict[str, tuple[int, Any]]:
        """`data` read at sim time `t` [s] -> the same layout with the active faults applied."""
        if not self.faults:
            return data
        t_us = int(round(t * _US_PER_S))
        out = dict(data)
        for i, f in enumerate(self.faults):
            frame, reading = out[f.sensor]
            if f.active(t):
                out[f.sensor] = (frame, self._inject(i, f, reading, t_us))
            elif f.kind == "rgb_frozen" and t < f.onset_s:
                self._held[i] = reading.copy()
            else:
                self._held.pop(i, None)
        self._prev_t_us = t_us
        return out

    def _inject(self, i: int, f: FaultSpec, reading: np.ndarray, t_us: int) -> np.ndarray:
        if f.kind == "rgb_black":
            return np.zeros_like(reading)
        if f.kind == "rgb_frozen":
            return self._held.setdefault(i, reading.copy())
        if f.kind == "dvs_noise":
            return self._noise(f, reading, t_us, self._rngs[i])
        return self._dropout(f, reading, self._rngs[i])

    def _noise(self, f: FaultSpec, events: np.ndarray, t_us: int, rng: np.random.Generator) -> np.ndarray:
        t0 = self._prev_t_us
        if t0 is None or t_us <= t0:
            return events
        h, w = self._hw[f.sensor]
        n = int(rng.poisson(f.rate_hz * h * w * (t_us - t0) / _US_PER_S))
        noise = np.empty(n, EVENT_DTYPE)
        noise["x"] = rng.integers(0, w, n)
        noise["y"] = rng.integers(0, h, n)
        noise["t"] = rng.integers(t0 + 1, t_us + 1, n)  # (t0, t1] [us]
        noise["p"] = rng.random(n) < 0.5
        ev = np.concatenate([events, noise])
        return ev[np.lexsort((ev["x"], ev["y"], ev["t"]))]

    @staticmethod
    def _dropout(f: FaultSpec, points: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        n = len(points)  # points: (N, 4) float32 x, y, z, intensity
        keep = n - int(round(f.fraction * n))
        return points[np.sort(rng.choice(n, keep, replace=False))]
