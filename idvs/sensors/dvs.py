"""DVS event simulator: the per-pixel change-detector model of CARLA's ``sensor.camera.dvs``, ESIM and v2e.

Input is a camera's *log* intensity before any clipping, ``L = log(I + eps)`` with ``I`` in DVS units
(``idvs.sensors.camera.log_luminance``; :func:`log_radiance`); output is a structured array of events with
tonic's dtype ``(x, y, t, p)``, ``t`` in integer microseconds, sorted by time. Two presets
(``configs/sensors/dvs.yaml``): ``realistic`` (default) and ``ideal`` (CARLA's blueprint defaults: no
noise, no low-pass, no refractory period; the constructor's defaults are the same).

Change detector, per pixel (x, y), between the previous render at ``t0`` and the current one at ``t1``.
``P`` is the photoreceptor output (``P = L`` without the low-pass below), linear between renders::

    P(t)   = P0 + a (t - t0),            a = (P1 - P0) / (t1 - t0)
    ON  at t_j  where  P(t_j) = L_ref + j C+    (a > 0),  j = 1..k        # one crossing per level
    OFF at t_j  where  P(t_j) = L_ref - j C-    (a < 0)
    L_ref <- L_ref +- k C                                                  # moves by k thresholds, not to P1
    C+- = threshold+- (1 + sigma N(0, 1)),  clipped to >= MIN_THRESHOLD    # fixed per pixel (mismatch)

so the j-th crossing lies at ``t_j = t_1 + (j - 1) C / |a|`` and a pixel crosses only one polarity per
render interval. ``L_ref`` stays within one threshold of the last render, so ``k = floor(+-(P1 - L_ref) / C)``.

Refractory period ``R`` (``refractory_us``), two semantics (``refractory_mode``); equal for ``R = 0``:

* ``carla`` (default; CARLA ``DVSCamera::Simulation``, from ESIM's ``EventSimulator``): every crossing
  moves the reference as above (``ref_values[i] = curr_cross`` for each crossing), but a crossing less than
  ``R`` after the pixel's last *emitted* event is dropped (``if (dt >= refractory_period_ns) emit``). With
  crossings spaced ``p = C / |a|`` the emitted ones are ``j0, j0 + m, j0 + 2 m, ...``, ``m = max(1,
  ceil(R / p))``, ``j0`` the first crossing at or after ``t_e + R`` (``t_e`` may lie in an earlier step).
* ``v2e_note``: after an event at ``t_e`` the pixel is blind until ``t_e + R`` and its reference is then
  reset to the level there, ``L_ref <- P(t_e + R)``: the behaviour v2e's own note calls correct (the
  David Howe / Brian McReynolds to-do note in ``v2ecore/emulator.py``; v2e's code advances the reference
  only by emitted events). Events are then periodic, ``t_{j+1} = t_j + R + C / |a|``, the first at
  ``t_start + (L_ref +- C - P(t_start)) / a`` (``t_start`` = ``t0`` or the release of a pixel blind at
  ``t0``; a release after ``t1`` is carried to the next ``step``).

Photoreceptor low-pass (v2e ``low_pass_filter``, ``v2ecore/emulator_utils.py``; off for ``cutoff_hz = 0``)::

    dP/dt = (L(t) - P) / tau_p,   tau_p = 1 / (2 pi cutoff_hz inten01),   inten01 = min(e^L1 / (I_ref + eps), 1)

v2e takes one forward-Euler step per frame, ``P <- (1 - e) P + e L1`` with ``e = min(inten01 dt / tau, 1)``,
``tau = 1 / (2 pi cutoff_hz)`` (first order: its second stage is a copy of the first), and ``inten01`` of
the new frame. Our renders are 50 ms apart, far longer than ``tau_p`` in daylight (v2e warns above
``e = 0.3``), so the same ODE is solved exactly for the linear input between renders, ``inten01`` of the new
render held over the interval (``x = dt / tau_p``; for a held input and small ``x`` it is v2e's update)::

    P1 = L1 + (P0 - L0) e^-x - (L1 - L0) (1 - e^-x) / x

The change detector then interpolates ``P`` linearly between renders (approximation: ``P`` is exponential
inside an interval; ``dvs_substeps`` reduce the error). ``inten01`` maps our linear intensity onto v2e's:
v2e's ``rescale_intensity_frame`` is ``(DN + 20) / 275`` for 8-bit video, i.e. ``(DN + f) / (DN_white + f)``
with ``f = 20``, the same floor as its ``lin_log`` conversion. Here ``DN -> I``, ``DN_white -> I_ref``
(``intensity_ref``) and ``f -> eps``, the floor of our log conversion: ``inten01 = (I + eps) / (I_ref + eps)
= e^L / (I_ref + eps)``, clipped to 1 like ``DN <= 255``. Unlike v2e's 8-bit floor (``tau`` at most
275 / 20 ~ 14x that of white, its "limit max time constant to ~1/10 of white") this lets the bandwidth fall
with intensity down to the dark current, as the photocurrent-proportional photoreceptor bandwidth does
(Lichtsteiner et al. 2008, DVS128: 3 kHz at 1 klux): in the dark ``tau_p`` reaches seconds.

Noise (off unless configured):

* leak (v2e ``subtract_leak_current``): the reference drifts down at ``r_leak C+`` per second, ``r_leak =
  leak_rate_hz 10**(cov N(0,1))`` per pixel (v2e ``noise_rate_array``), so a static pixel fires ON events
  at ``~r_leak`` Hz; exact, by adding the drift to the signal (``a -> a + r_leak C+``). v2e's per-frame
  ``leak_jitter_fraction`` is not modelled.
* shot noise (v2e ``generate_shot_noise``; ``SHOT_NOISE_INTEN_FACTOR``), per pixel and polarity::

      r_on = (R_shot / 2) ((F - 1) inten01 + 1) C+_nom / C+,   r_off likewise with C-,   F = 0.25

  i.e. ``R_shot`` in the dark and ``R_shot / 4`` at ``inten01 = 1`` (``inten01`` of the unfiltered new
  render, as v2e; v2e's comments disagree on the sign, "models the slight increase of shot noise with
  intensity", and leave it as an open note, but its code lowers the rate with intensity, as here).
  Poisson counts over ``(t0, t1]`` with uniform timestamps (v2e: at most one Bernoulli event per pixel
  and frame, stamped at the frame's end). As in current v2e a pixel that fires a shot event has its
  reference reset to its photoreceptor level, ``L_ref <- P1`` (``base_log_frame[shot_xy] =
  lp_log_frame[shot_xy]``; the 2020 version moved it by one threshold instead), here at ``t1``, so signal
  crossings later in the same interval do not see the reset; shot events bypass the refractory period and
  do not restart it.

Timestamps are computed in float64 microseconds and rounded to the nearest integer microsecond,
clipped to ``[t0, t1]``; spacings can therefore differ from the continuous ones by up to 1 us.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from idvs.configio import CONFIG_DIR, load_preset

# tonic's event dtype (tonic.io.events_struct, also DSEC's): x, y [px]; t [us]; p True = ON.
EVENT_DTYPE = np.dtype([("x", np.int16), ("y", np.int16), ("t", np.int64), ("p", bool)])

MIN_THRESHOLD = 0.01  # [log] ESIM MINIMUM_CONTRAST_THRESHOLD and v2e's clamp(min=0.01)
LOG_EPS = 1e-3  # CARLA sensor.camera.dvs `log_eps` default: L = log(I + eps)
COUNT_EPS = 1e-9  # a level reached to within this fraction of a threshold counts as crossed (fp slack)
SHOT_NOISE_INTEN_FACTOR = 0.25  # [-] shot-noise rate at inten01 = 1 / rate in the dark (v2e emulator.py)
INTENSITY_REF = 40.0  # [DVS units] inten01 = 1: white under 1 klux, 1000 / pi cd/m^2 (configs/sensors/dvs.yaml)
REFRACTORY_MODES = ("carla", "v2e_note")
DVS_CONFIG = CONFIG_DIR / "sensors" / "dvs.yaml"
_US_PER_S = 1e6


def log_radiance(radiance: np.ndarray, eps: float = LOG_EPS) -> np.ndarray:
    """``L = log(I + eps)``: CARLA's ``use_log`` conversion of linear radiance to the simulator's input."""
    return np.log(np.asarray(radiance, dtype=np.float64) + eps)


@dataclass(frozen=True)
class DVSConfig:
    """DVS parameters; defaults are the ``realistic`` preset (``configs/sensors/dvs.yaml``, sources there)."""

    threshold_pos: float = 0.3  # [log] ON contrast threshold C+
    threshold_neg: float = 0.3  # [log] OFF contrast threshold C-
    sigma: float = 0.1  # [-] relative per-pixel threshold mismatch
    refractory_us: int = 500  # [us]
    refractory_mode: Literal["carla", "v2e_note"] = "carla"
    cutoff_hz: float = 3000.0  # [Hz] photoreceptor 3 dB cutoff at inten01 = 1; 0: no low-pass
    intensity_ref: float = INTENSITY_REF  # [DVS units] linear intensity that maps to inten01 = 1
    shot_noise_rate_hz: float = 5.0  # [Hz per pixel] ON + OFF shot noise in the dark
    leak_rate_hz: float = 0.1  # [Hz per pixel]
    leak_rate_cov_decades: float = 0.1  # [decades] log-normal spread of the per-pixel leak rate
    log_eps: float = LOG_EPS  # [-] L = log(I + eps)
    seed: int = 0


def load_dvs_config(preset: str | Path = "realistic") -> DVSConfig:
    """Preset ``realistic`` (``dvs.yaml``), ``ideal`` (``dvs_ideal.yaml`` over it) or a full YAML path."""
    return load_preset(DVSConfig, DVS_CONFIG, preset, section="simulator")


class EventSimulator:
    """Stateful per-pixel DVS model; ``reset`` once, then ``step`` at every render (any t increments).

    State (all (H, W)): ``_ref`` reference level, ``_prev`` last log image, ``_lp`` photoreceptor output
    at that time (``_prev`` itself without low-pass), ``_release`` time [us, float] at which the pixel's
    refractory period ends, thresholds ``c_pos`` / ``c_neg``. Keyword defaults: the ``ideal`` preset.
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
        refractory_mode: str = "carla",
        cutoff_hz: float = 0.0,
        intensity_ref: float = INTENSITY_REF,
        shot_noise_rate_hz: float = 0.0,
        leak_rate_hz: float = 0.0,
        leak_rate_cov_decades: float = 0.1,
        log_eps: float = LOG_EPS,
    ) -> None:
        if height <= 0 or width <= 0 or height > np.iinfo(np.int16).max or width > np.iinfo(np.int16).max:
            raise ValueError(f"sensor size must be in 1..32767, got height={height}, width={width}")
        if threshold_pos <= 0 or threshold_neg <= 0:
            raise ValueError(f"thresholds must be > 0, got {threshold_pos}, {threshold_neg}")
        if min(sigma, refractory_us, shot_noise_rate_hz, leak_rate_hz, cutoff_hz) < 0:
            raise ValueError("sigma, refractory_us, cutoff_hz, shot_noise_rate_hz and leak_rate_hz must be >= 0")
        if intensity_ref <= 0 or log_eps <= 0:
            raise ValueError(f"intensity_ref and log_eps must be > 0, got {intensity_ref}, {log_eps}")
        if refractory_mode not in REFRACTORY_MODES:
            raise ValueError(f"refractory_mode must be one of {REFRACTORY_MODES}, got {refractory_mode!r}")
        self.height, self.width = int(height), int(width)
        self.refractory_us = int(refractory_us)
        self.refractory_mode = refractory_mode
        self.cutoff_hz = float(cutoff_hz)
        self.shot_noise_rate_hz = float(shot_noise_rate_hz)
        self.leak_rate_hz = float(leak_rate_hz)
        self._log_iref = float(np.log(intensity_ref + log_eps))  # inten01 = exp(min(L - this, 0))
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
        # Shot noise in the dark per polarity, (2 HW,) ON then OFF [Hz]: R/2 C_nom / C (v2e *_thres_pre_prob).
        half = 0.5 * self.shot_noise_rate_hz
        dark_hz = np.concatenate(
            [(half * threshold_pos / self.c_pos).reshape(-1), (half * threshold_neg / self.c_neg).reshape(-1)]
        )
        self._shot_bound_hz = float(dark_hz.max())
        self._shot_dark_hz = dark_hz if sigma > 0 else None  # None: the same for every pixel
        self._noise_rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(1)[0])
        self._ref: np.ndarray | None = None
        self._prev: np.ndarray | None = None
        self._lp: np.ndarray | None = None
        self._release: np.ndarray | None = None
        self._t: int | None = None

    @classmethod
    def from_config(cls, cfg: DVSConfig, height: int, width: int, seed: int | None = None) -> EventSimulator:
        """A simulator with ``cfg``'s parameters; ``seed`` overrides ``cfg.seed`` (one per sensor)."""
        return cls(
            height,
            width,
            cfg.threshold_pos,
            cfg.threshold_neg,
            cfg.sigma,
            cfg.refractory_us,
            cfg.seed if seed is None else seed,
            refractory_mode=cfg.refractory_mode,
            cutoff_hz=cfg.cutoff_hz,
            intensity_ref=cfg.intensity_ref,
            shot_noise_rate_hz=cfg.shot_noise_rate_hz,
            leak_rate_hz=cfg.leak_rate_hz,
            leak_rate_cov_decades=cfg.leak_rate_cov_decades,
            log_eps=cfg.log_eps,
        )

    @property
    def reference(self) -> np.ndarray:
        """(H, W) float64 copy of ``L_ref`` at the last step's time. With ``refractory_mode = v2e_note`` a
        pixel still blind after that time has a stale value; it is reset at the release."""
        if self._ref is None:
            raise ValueError("EventSimulator: reset() has not been called")
        return self._ref.copy()

    @property
    def photoreceptor(self) -> np.ndarray:
        """(H, W) float64 copy of the low-passed log level ``P`` at the last step's time."""
        if self._lp is None:
            raise ValueError("EventSimulator: reset() has not been called")
        return self._lp.copy()

    @property
    def t_us(self) -> int | None:
        return self._t

    def inten01(self, log_image: np.ndarray) -> np.ndarray:
        """v2e's normalised intensity ``min((I + eps) / (I_ref + eps), 1)`` of a log image (any shape).

        Floored at e^-700 so that it stays > 0 (a log image below ~-690 is far under any dark current)."""
        return np.exp(np.clip(log_image - self._log_iref, -700.0, 0.0))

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
        """Set ``P = L`` and ``L_ref = L`` (minus a random fraction of C+ per pixel when leak is on, so that
        leak events are not synchronous — v2e's original initialisation) and clear the refractory state."""
        img = self._check_image(log_image)
        self._prev = self._lp = img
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
        if self._ref is None or self._prev is None or self._lp is None or self._release is None or self._t is None:
            raise ValueError("EventSimulator.step() called before reset()")
        l1 = self._check_image(log_image)
        t0, t1 = self._t, int(t_us)
        if t1 <= t0:
            raise ValueError(f"t_us must increase: got {t1} after {t0}")
        dt = float(t1 - t0)
        shot = self.shot_noise_rate_hz > 0
        inten = self.inten01(l1) if self.cutoff_hz > 0 else None  # (H, W) of the new render
        p1 = l1 if inten is None else self._lowpass(l1, inten, dt)  # (H, W) P at t1
        ref = self._ref  # (H, W)
        leak_on = self.leak_rate_hz > 0
        drift = self._leak_per_us * dt if leak_on else None  # (H, W) reference fall over the interval
        m1 = p1 + drift if leak_on else p1  # signal end point relative to a fixed reference
        ref_f, p0_f, m1_f = ref.reshape(-1), self._lp.reshape(-1), m1.reshape(-1)

        # Candidates: pixels whose end level crossed a threshold; v2e_note: only free ones, plus releases.
        d1 = m1_f - ref_f
        crossed = (d1 >= self._on_lo) | (d1 <= self._off_hi)
        if self.refractory_us > 0 and self.refractory_mode == "v2e_note":
            rel_f = self._release.reshape(-1)
            blind = rel_f > t0
            idx = np.flatnonzero((crossed & ~blind) | (blind & (rel_f <= t1)))
        else:
            idx = np.flatnonzero(crossed)

        t_rel, pix, pol = self._crossings(idx, p0_f, m1_f, ref_f, dt, t0)  # (N,) each
        if leak_on:
            ref -= drift
        if shot:
            t_n, pix_n, pol_n = self._shot_noise(l1, inten, t0, t1)
            ref_f[pix_n] = p1.reshape(-1)[pix_n]  # v2e: a shot event resets the reference to P
            t_rel, pix, pol = (
                np.concatenate([t_rel, t_n]),
                np.concatenate([pix, pix_n]),
                np.concatenate([pol, pol_n]),
            )
        self._prev, self._lp, self._t = l1, p1, t1
        return self._pack(t_rel, pix, pol, t0, pixel_major=not shot)

    def _lowpass(self, l1: np.ndarray, inten: np.ndarray, dt: float) -> np.ndarray:
        """(H, W) ``P1`` of the first-order photoreceptor for the linear input ``L0 -> L1`` over ``dt``."""
        x = (2.0 * np.pi * self.cutoff_hz * dt / _US_PER_S) * inten  # dt / tau_p > 0
        # e^-x - 1, with x capped at 50 (e^-50 = 2e-22) where only 1 / x matters: exp's underflow is slow.
        em = np.expm1(-np.minimum(x, 50.0))
        l0 = self._prev
        out = (self._lp - l0) * (em + 1.0)
        out += (l1 - l0) * (em / x)
        out += l1
        return out

    def _crossings(
        self,
        idx: np.ndarray,  # (M,) flat indices of candidate pixels
        l0: np.ndarray,  # (HW,) photoreceptor level at t0
        m1: np.ndarray,  # (HW,) photoreceptor level (+ leak drift) at t1
        ref: np.ndarray,  # (HW,) reference at t0; updated in place
        dt: float,  # [us] t1 - t0
        t0: int,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Signal events of the candidate pixels as (t - t0 [us, int64], flat pixel, polarity), in
        pixel-major order; updates the reference (and refractory release times) of those pixels."""
        empty = (np.empty(0, np.int64), np.empty(0, np.int64), np.empty(0, bool))
        if idx.size == 0:
            return empty
        R = float(self.refractory_us)
        v2e_note = R > 0 and self.refractory_mode == "v2e_note"
        s0 = l0[idx]  # (M,)
        a = (m1[idx] - s0) / dt  # (M,) [log / us]
        on = a > 0
        c = np.where(on, self.c_pos.reshape(-1)[idx], self.c_neg.reshape(-1)[idx])  # (M,)
        sgn = np.where(on, 1.0, -1.0)
        ref0 = ref[idx]
        rel_abs = self._release.reshape(-1)
        first, stride = 0.0, 1.0  # emitted crossings j = first + i stride (carla: a subset)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv_rate = c / np.abs(a)  # [us] time to cross one threshold
            if v2e_note:
                rel = rel_abs[idx] - t0  # release time relative to t0 (-inf: free)
                was_blind = rel > 0
                t_start = np.where(was_blind, rel, 0.0)
                # A pixel released at t_start restarts from P(t_start): first crossing is C / |a| later.
                lev_start = s0 + a * t_start
                tau1 = np.where(was_blind, t_start + inv_rate, (ref0 + sgn * c - s0) / a)
            else:
                tau1 = (ref0 + sgn * c - s0) / a
            tau1 = np.maximum(tau1, 0.0)
            period = R + inv_rate if v2e_note else inv_rate  # [us] between successive crossings
            n = np.floor((dt - tau1) / period + COUNT_EPS) + 1.0
        n = np.where((a != 0) & np.isfinite(n) & (tau1 <= dt * (1.0 + COUNT_EPS)), n, 0.0)
        n = np.maximum(n, 0.0)  # (M,) crossings per candidate pixel

        if v2e_note:
            # Reference: reset to P(t_last + R) when released inside the interval, else carried (blind).
            with np.errstate(invalid="ignore"):  # inf period with n = 0 gives nan, masked below
                tau_last = tau1 + (n - 1) * period
            rel_new = np.where(n > 0, tau_last + R, np.where(was_blind, t_start, -np.inf))
            inside = rel_new <= dt
            new_ref = np.where(n > 0, s0 + a * np.minimum(rel_new, dt), lev_start)
            new_ref = np.where(was_blind | (n > 0), new_ref, ref0)
            ref[idx] = np.where(inside | (n == 0), new_ref, ref0)
            rel_abs[idx] = np.where(n > 0, t0 + rel_new, rel_abs[idx])
        else:
            ref[idx] = ref0 + sgn * c * n  # L_ref moves by k thresholds (carla: dropped crossings too)
            if R > 0:  # carla: emit j0, j0 + m, ... (j0: first crossing >= release, m = ceil(R / p))
                with np.errstate(invalid="ignore"):  # n = 0 rows (inf period, -inf release) give nan
                    j0 = np.ceil((rel_abs[idx] - t0 - tau1) / period - COUNT_EPS)
                    m = np.ceil(R / period - COUNT_EPS)
                first = np.where(j0 > 0, j0, 0.0)  # nan -> 0
                stride = np.where(m > 1, m, 1.0)
                n = np.where(n > first, np.floor((n - 1.0 - first) / stride) + 1.0, 0.0)  # emitted
                last = tau1 + (first + (n - 1.0) * stride) * period
                rel_abs[idx] = np.where(n > 0, t0 + last + R, rel_abs[idx])
        n = n.astype(np.int64)

        total = int(n.sum())
        if total == 0:
            return empty
        rep = np.repeat(np.arange(idx.size), n)  # (N,) candidate of each event
        j = np.arange(total) - np.repeat(np.cumsum(n) - n, n)  # (N,) 0-based emitted index
        if not np.isscalar(first):
            j = first[rep] + j * stride[rep]
        t_rel = np.rint(tau1[rep] + j * period[rep])
        # (t0, t1]: a crossing within 0.5 us of t0 rounds to t0, which is the previous read's; stamp it t0 + 1 us
        t_rel = np.clip(t_rel, 1.0, dt).astype(np.int64)
        return t_rel, idx[rep].astype(np.int64), on[rep]

    def _shot_noise(
        self, l1: np.ndarray, inten: np.ndarray | None, t0: int, t1: int
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Poisson shot noise at v2e's per-pixel, per-polarity rates ``r`` by thinning: candidates of a
        uniform Poisson process at the bound ``r_max >= r`` over all (pixel, polarity), each kept with
        probability ``r / r_max`` (exact for Poisson); ``t in (t0, t1]`` uniform. ``inten``: (H, W) or None
        (computed at the candidates only)."""
        rng, hw, dt = self._noise_rng, self.height * self.width, t1 - t0
        # r_max: the largest dark rate times the intensity factor of the darkest pixel (factor falls with I).
        bound = self._shot_bound_hz * self._shot_factor(self.inten01(np.min(l1)))
        count = int(rng.poisson(bound * 2 * hw * dt / _US_PER_S))
        k = rng.integers(0, 2 * hw, size=count, dtype=np.int64)  # (count,) ON pixels, then OFF pixels
        pix = np.where(k < hw, k, k - hw)
        i01 = inten.reshape(-1)[pix] if inten is not None else self.inten01(l1.reshape(-1)[pix])
        dark = self._shot_dark_hz[k] if self._shot_dark_hz is not None else self._shot_bound_hz
        keep = rng.random(count) * bound < dark * self._shot_factor(i01)
        k, pix = k[keep], pix[keep]
        t_rel = rng.integers(1, dt + 1, size=k.size, dtype=np.int64)
        return t_rel, pix, k < hw

    @staticmethod
    def _shot_factor(inten01: np.ndarray) -> np.ndarray:
        """v2e's intensity factor of the shot-noise rate: ``(F - 1) inten01 + 1``, 1 dark .. F at inten01 = 1."""
        return (SHOT_NOISE_INTEN_FACTOR - 1.0) * inten01 + 1.0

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
