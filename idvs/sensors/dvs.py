"""DVS event simulator: the per-pixel change-detector model of CARLA's ``sensor.camera.dvs``, ESIM and v2e.

Input is a camera's *log* radiance before any clipping (see :func:`log_radiance`); output is a structured
array of events with tonic's dtype ``(x, y, t, p)``, ``t`` in integer microseconds, sorted by time.

The model, per pixel (x, y), between the previous render ``L0`` at ``t0`` and the current ``L1`` at ``t1``::

    L(t)   = L0 + a (t - t0),            a = (L1 - L0) / (t1 - t0)         # linear in log intensity
    ON  at t_j  where  L(t_j) = L_ref + j C+    (a > 0),  j = 1..k        # one event per crossed level
    OFF at t_j  where  L(t_j) = L_ref - j C-    (a < 0)
    L_ref <- L_ref +- k C                                                  # moves by k thresholds, not to L1
    C+- = threshold+- (1 + sigma N(0, 1)),  clipped to >= MIN_THRESHOLD    # fixed per pixel (mismatch)

so with ``R = 0`` the j-th event lies at ``t_j = t_1 + (j - 1) C / |a|`` after the first crossing ``t_1``,
and a pixel emits only one polarity per render interval. Because ``L_ref`` always stays within one
threshold of the last render (``-C- < L0 - L_ref < C+``), ``k = floor(+-(L1 - L_ref) / C)`` exactly.

Refractory period ``R`` (``refractory_us``). After an event at ``t_e`` the pixel is blind until
``t_e + R``; crossings inside that window are dropped. At the end of the window the reference is
reset to the log level there, ``L_ref <- L(t_e + R)`` (not to a multiple of C). This is the behaviour
v2e's own note calls correct ("the reference level ... should reset to the value at the end of the
refractory period", the David Howe / Brian McReynolds to-do note in ``v2ecore/emulator.py``) and what the
leaky ESIM variants implement; v2e's code itself advances the reference only by emitted events.
Within one render interval this makes the events periodic::

    t_1 = t_start + (L_ref +- C - L(t_start)) / a,   t_{j+1} = t_j + R + C / |a|

where ``t_start`` is ``t0`` or, for a pixel still blind at ``t0``, its release time. With ``R = 0``
both descriptions coincide. A release that falls after ``t1`` is carried to the next ``step``.

Noise (off unless configured, as v2e describes it):

* leak: the reference drifts down at ``r_leak C+`` per second, ``r_leak = leak_rate_hz 10**(cov N(0,1))``
  per pixel, so a static pixel fires spontaneous ON events at ``~r_leak`` Hz. Implemented exactly by
  adding the drift to the signal inside the interval (``a -> a + r_leak C+``).
* shot noise: Poisson events at ``shot_noise_rate_hz`` per pixel (half ON, half OFF), uniform
  timestamps in ``(t0, t1]``. Simplification: they neither reset the reference nor obey the
  refractory period (v2e shifts the reference by one threshold for each shot event).

Timestamps are computed in float64 microseconds and rounded to the nearest integer microsecond,
clipped to ``[t0, t1]``; spacings can therefore differ from the continuous ones by up to 1 us.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from idvs.configio import CONFIG_DIR, load

# tonic's event dtype (tonic.io.events_struct, also DSEC's): x, y [px]; t [us]; p True = ON.
EVENT_DTYPE = np.dtype([("x", np.int16), ("y", np.int16), ("t", np.int64), ("p", bool)])

MIN_THRESHOLD = 0.01  # [log] ESIM MINIMUM_CONTRAST_THRESHOLD and v2e's clamp(min=0.01)
LOG_EPS = 1e-3  # CARLA sensor.camera.dvs `log_eps` default: L = log(I + eps)
COUNT_EPS = 1e-9  # a level reached to within this fraction of a threshold counts as crossed (fp slack)
_US_PER_S = 1e6


def log_radiance(radiance: np.ndarray, eps: float = LOG_EPS) -> np.ndarray:
    """``L = log(I + eps)``: CARLA's ``use_log`` conversion of linear radiance to the simulator's input."""
    return np.log(np.asarray(radiance, dtype=np.float64) + eps)


@dataclass(frozen=True)
class DVSConfig:
    """DVS parameters (defaults in ``configs/sensors/dvs.yaml``; sources are named there)."""

    threshold_pos: float = 0.3  # [log] ON contrast threshold C+
    threshold_neg: float = 0.3  # [log] OFF contrast threshold C-
    sigma: float = 0.0  # [-] relative per-pixel threshold mismatch
    refractory_us: int = 0  # [us]
    shot_noise_rate_hz: float = 0.0  # [Hz per pixel]
    leak_rate_hz: float = 0.0  # [Hz per pixel]
    leak_rate_cov_decades: float = 0.1  # [decades] log-normal spread of the per-pixel leak rate
    log_eps: float = LOG_EPS  # [-] L = log(I + eps)
    seed: int = 0


def load_dvs_config(path: str | Path | None = None) -> DVSConfig:
    return load(DVSConfig, path or CONFIG_DIR / "sensors" / "dvs.yaml", section="simulator")


class EventSimulator:
    """Stateful per-pixel DVS model; ``reset`` once, then ``step`` at every render (any t increments).

    State (all (H, W)): ``_ref`` reference level, ``_prev`` last log image, ``_release`` time [us,
    float] until which the pixel is blind (refractory), thresholds ``c_pos`` / ``c_neg``.
    """

    def __init__(
        self,
        height: int,
        width: int,
        threshold_pos: float = 0.3,
        threshold_neg: float = 0.3,
        sigma: float = 0.0,
        refractory_us: int = 0,
        seed: int = 0,
        *,
        shot_noise_rate_hz: float = 0.0,
        leak_rate_hz: float = 0.0,
        leak_rate_cov_decades: float = 0.1,
    ) -> None:
        if height <= 0 or width <= 0 or height > np.iinfo(np.int16).max or width > np.iinfo(np.int16).max:
            raise ValueError(f"sensor size must be in 1..32767, got height={height}, width={width}")
        if threshold_pos <= 0 or threshold_neg <= 0:
            raise ValueError(f"thresholds must be > 0, got {threshold_pos}, {threshold_neg}")
        if sigma < 0 or refractory_us < 0 or shot_noise_rate_hz < 0 or leak_rate_hz < 0:
            raise ValueError("sigma, refractory_us, shot_noise_rate_hz and leak_rate_hz must be >= 0")
        self.height, self.width = int(height), int(width)
        self.refractory_us = int(refractory_us)
        self.shot_noise_rate_hz = float(shot_noise_rate_hz)
        self.leak_rate_hz = float(leak_rate_hz)
        rng = np.random.default_rng(seed)
        shape = (self.height, self.width)
        # C = threshold (1 + sigma N(0,1)), drawn once (fixed-pattern mismatch); ON first, then OFF.
        self.c_pos = np.maximum(threshold_pos * (1.0 + sigma * rng.standard_normal(shape)), MIN_THRESHOLD)
        self.c_neg = np.maximum(threshold_neg * (1.0 + sigma * rng.standard_normal(shape)), MIN_THRESHOLD)
        self.c_pos.setflags(write=False)
        self.c_neg.setflags(write=False)
        # Candidate test d >= C (1 - eps) or d <= -C (1 - eps), thresholds precomputed (flat, (HW,)).
        self._on_lo = (self.c_pos * (1.0 - COUNT_EPS)).reshape(-1)
        self._off_hi = (-self.c_neg * (1.0 - COUNT_EPS)).reshape(-1)
        # Leak: reference falls at r_leak C+ per second; r_leak log-normal per pixel (v2e noise_rate_array).
        leak_hz = leak_rate_hz * 10.0 ** (leak_rate_cov_decades * rng.standard_normal(shape))
        self._leak_per_us = leak_hz * self.c_pos / _US_PER_S  # (H, W) [log / us]
        self._noise_rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(1)[0])
        self._ref: np.ndarray | None = None
        self._prev: np.ndarray | None = None
        self._release: np.ndarray | None = None
        self._t: int | None = None

    @classmethod
    def from_config(cls, cfg: DVSConfig, height: int, width: int) -> EventSimulator:
        return cls(
            height,
            width,
            cfg.threshold_pos,
            cfg.threshold_neg,
            cfg.sigma,
            cfg.refractory_us,
            cfg.seed,
            shot_noise_rate_hz=cfg.shot_noise_rate_hz,
            leak_rate_hz=cfg.leak_rate_hz,
            leak_rate_cov_decades=cfg.leak_rate_cov_decades,
        )

    @property
    def reference(self) -> np.ndarray:
        """(H, W) float64 copy of ``L_ref`` at the last step's time. For a pixel still blind
        (refractory release after that time) the value is stale; it is reset at the release."""
        if self._ref is None:
            raise ValueError("EventSimulator: reset() has not been called")
        return self._ref.copy()

    @property
    def t_us(self) -> int | None:
        return self._t

    def _check_image(self, log_image: np.ndarray) -> np.ndarray:
        img = np.asarray(log_image)
        if img.shape != (self.height, self.width):
            raise ValueError(f"log_image has shape {img.shape}, expected {(self.height, self.width)}")
        if not np.issubdtype(img.dtype, np.floating):
            raise ValueError(f"log_image must be a float array (log radiance), got dtype {img.dtype}")
        # Any NaN / inf makes the float64 sum non-finite (log levels are far from overflowing it).
        if not np.isfinite(np.sum(img, dtype=np.float64)):
            raise ValueError("log_image contains non-finite values (NaN or inf)")
        return img.astype(np.float64)  # always a fresh copy: state never aliases the caller's array

    def reset(self, log_image: np.ndarray, t_us: int) -> None:
        """Set ``L_ref = L`` (minus a random fraction of C+ per pixel when leak is on, so that leak events
        are not synchronous — v2e's original initialisation) and clear the refractory state."""
        img = self._check_image(log_image)
        self._prev = img
        if self.leak_rate_hz > 0:
            self._ref = img - self._noise_rng.random(img.shape) * self.c_pos
        else:
            self._ref = img.copy()
        self._release = np.full(img.shape, -np.inf)
        self._t = int(t_us)

    def step(self, log_image: np.ndarray, t_us: int) -> np.ndarray:
        """Events for the interval ``(t_prev, t_us]`` given the render ``log_image`` at ``t_us``.

        Returns a (N,) structured array of dtype ``EVENT_DTYPE`` sorted by (t, y, x).
        """
        if self._ref is None or self._prev is None or self._release is None or self._t is None:
            raise ValueError("EventSimulator.step() called before reset()")
        l1 = self._check_image(log_image)
        t0, t1 = self._t, int(t_us)
        if t1 <= t0:
            raise ValueError(f"t_us must increase: got {t1} after {t0}")
        dt = float(t1 - t0)
        ref, l0 = self._ref, self._prev  # (H, W) each
        leak_on = self.leak_rate_hz > 0
        drift = self._leak_per_us * dt if leak_on else None  # (H, W) reference fall over the interval
        m1 = l1 + drift if leak_on else l1  # signal end point relative to a fixed reference
        ref_f, l0_f, m1_f = ref.reshape(-1), l0.reshape(-1), m1.reshape(-1)
        cp, cn = self.c_pos.reshape(-1), self.c_neg.reshape(-1)

        # Candidates: free pixels whose end level crossed a threshold, plus pixels released inside (t0, t1].
        d1 = m1_f - ref_f
        crossed = (d1 >= self._on_lo) | (d1 <= self._off_hi)
        refractory = self.refractory_us > 0
        if refractory:
            rel_f = self._release.reshape(-1)
            blind = rel_f > t0
            released = blind & (rel_f <= t1)
            idx = np.flatnonzero((crossed & ~blind) | released)
        else:
            idx = np.flatnonzero(crossed)

        t_rel, pix, pol = self._crossings(idx, l0_f, m1_f, ref_f, cp, cn, dt, t0)  # (N,) each

        if self.shot_noise_rate_hz > 0:
            t_n, pix_n, pol_n = self._shot_noise(t0, t1)
            t_rel, pix, pol = (
                np.concatenate([t_rel, t_n]),
                np.concatenate([pix, pix_n]),
                np.concatenate([pol, pol_n]),
            )

        if leak_on:
            self._ref -= drift
        self._prev = l1
        self._t = t1
        return self._pack(t_rel, pix, pol, t0, pixel_major=self.shot_noise_rate_hz == 0)

    def _crossings(
        self,
        idx: np.ndarray,  # (M,) flat indices of candidate pixels
        l0: np.ndarray,  # (HW,) log level at t0
        m1: np.ndarray,  # (HW,) log level (+ leak drift) at t1
        ref: np.ndarray,  # (HW,) reference at t0; updated in place
        cp: np.ndarray,  # (HW,) ON thresholds
        cn: np.ndarray,  # (HW,) OFF thresholds
        dt: float,  # [us] t1 - t0
        t0: int,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Signal events of the candidate pixels as (t - t0 [us, int64], flat pixel, polarity), in
        pixel-major order; updates the reference (and refractory release times) of those pixels."""
        empty = (np.empty(0, np.int64), np.empty(0, np.int64), np.empty(0, bool))
        if idx.size == 0:
            return empty
        R = float(self.refractory_us)
        s0 = l0[idx]  # (M,)
        a = (m1[idx] - s0) / dt  # (M,) [log / us]
        on = a > 0
        c = np.where(on, cp[idx], cn[idx])  # (M,)
        sgn = np.where(on, 1.0, -1.0)
        ref0 = ref[idx]
        with np.errstate(divide="ignore", invalid="ignore"):
            inv_rate = c / np.abs(a)  # [us] time to cross one threshold
            if R > 0:
                rel = self._release.reshape(-1)[idx] - t0  # release time relative to t0 (-inf: free)
                was_blind = rel > 0
                t_start = np.where(was_blind, rel, 0.0)
                # A pixel released at t_start restarts from L(t_start): first crossing is C / |a| later.
                lev_start = s0 + a * t_start
                tau1 = np.where(was_blind, t_start + inv_rate, (ref0 + sgn * c - s0) / a)
            else:
                tau1 = (ref0 + sgn * c - s0) / a
            tau1 = np.maximum(tau1, 0.0)
            period = R + inv_rate  # [us] between successive events
            n = np.floor((dt - tau1) / period + COUNT_EPS) + 1.0
        n = np.where((a != 0) & np.isfinite(n) & (tau1 <= dt * (1.0 + COUNT_EPS)), n, 0.0)
        n = np.maximum(n, 0.0).astype(np.int64)  # (M,) events per candidate pixel

        if R > 0:
            # Reference: reset to L(t_last + R) when released inside the interval, else carried (blind).
            with np.errstate(invalid="ignore"):  # inf period with n = 0 gives nan, masked below
                tau_last = tau1 + (n - 1) * period
            rel_new = np.where(n > 0, tau_last + R, np.where(was_blind, t_start, -np.inf))
            inside = rel_new <= dt
            new_ref = np.where(n > 0, s0 + a * np.minimum(rel_new, dt), lev_start)
            new_ref = np.where(was_blind | (n > 0), new_ref, ref0)
            ref[idx] = np.where(inside | (n == 0), new_ref, ref0)
            rel_abs = self._release.reshape(-1)
            rel_abs[idx] = np.where(n > 0, t0 + rel_new, rel_abs[idx])
        else:
            ref[idx] = ref0 + sgn * c * n  # L_ref moves by k thresholds

        total = int(n.sum())
        if total == 0:
            return empty
        rep = np.repeat(np.arange(idx.size), n)  # (N,) candidate of each event
        j = np.arange(total) - np.repeat(np.cumsum(n) - n, n)  # (N,) 0-based crossing index
        t_rel = np.rint(tau1[rep] + j * period[rep])
        t_rel = np.clip(t_rel, 0.0, dt).astype(np.int64)
        return t_rel, idx[rep].astype(np.int64), on[rep]

    def _shot_noise(self, t0: int, t1: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Poisson shot noise: ``N ~ Poisson(rate HW dt)``; pixel, polarity, ``t in (t0, t1]`` uniform."""
        rng, hw, dt = self._noise_rng, self.height * self.width, t1 - t0
        count = int(rng.poisson(self.shot_noise_rate_hz * hw * dt / _US_PER_S))
        t_rel = rng.integers(1, dt + 1, size=count, dtype=np.int64)
        pix = rng.integers(0, hw, size=count, dtype=np.int64)
        pol = rng.random(count) < 0.5
        return t_rel, pix, pol

    def _pack(
        self, t_rel: np.ndarray, pix: np.ndarray, pol: np.ndarray, t0: int, pixel_major: bool
    ) -> np.ndarray:
        """Sort by (t, y, x, p) and fill EVENT_DTYPE.

        Signal events arrive pixel-major (ascending ``y W + x``), so a stable sort on t alone breaks
        ties by (y, x); for t_rel < 2**16 numpy's stable sort of uint16 is a radix sort. Otherwise (shot
        noise mixed in, or longer intervals) sort the unique key ``((t_rel HW) + y W + x) 2 + p``.
        """
        hw = self.height * self.width
        if pixel_major and t_rel.size and int(t_rel.max()) < 2**16:
            order = np.argsort(t_rel.astype(np.uint16), kind="stable")
        else:
            order = np.argsort((t_rel * hw + pix) * 2 + pol)
        y, x = np.divmod(pix[order], self.width)
        out = np.empty(order.size, dtype=EVENT_DTYPE)
        out["x"] = x
        out["y"] = y
        out["t"] = t_rel[order] + t0
        out["p"] = pol[order]
        return out
