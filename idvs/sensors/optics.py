"""What happens to the light between the scene and the sensor: veiling glare (flare) and motion blur.

Veiling glare / flare (``FlarePSF``). A lens (and the windscreen in front of it) scatters a fraction
``eta`` of the light reaching each pixel into a long-tailed halo, so a bright source in view (the sun
disk, lamps, oncoming headlights) raises the level of everything near it in the image and washes out its
contrast. The image-space point-spread function is::

    PSF(r) = (1 - eta) delta(r) + eta k(r),     k(r) = 1 / (Z (theta(r)^2 + theta_0^2)),  theta <= theta_max
    theta(r) = |r| / f  [rad]   (pixel offset r over the focal length in px: small-angle, shift-invariant)
    Z = sum_r 1 / (theta(r)^2 + theta_0^2)      so that sum_r k(r) = 1: the PSF conserves energy

Shape: the 1 / theta^2 glare-spread fall-off of the Stiles-Holladay disability-glare formula
(L_veil = 10 E_glare / theta^2, theta in deg), which CIE 135/1-6 (1999) and CIE 146:2002 keep as the
dominant term of the general disability-glare equation for 1 deg < theta < 30 deg; McCann & Rizzi, "Camera
and visual veiling glare in HDR images" (J. SID 15(9), 2007) measured camera glare spread functions of the
same long-tailed kind. Fraction: ISO 9358:1994 veiling glare index of photographic lenses, ~1-3 %
(``flare_fraction``). theta_0 = one pixel's angle keeps the core finite; theta_max bounds the support
(CIE's formula is stated up to 100 deg). ``mode: uniform`` keeps the old model (eta times the mean image
flux added to every pixel). Cost: one FFT convolution per camera on an image whose long side is at most
``flare_grid_px`` (area-downsampled, convolved, bilinear upsampled: the halo is smooth, the delta part
stays at full resolution).

Motion blur (``motion_blur``). The sensor integrates the image over the exposure time ``t_exp``. We use
the cheapest approximation that keeps a moving edge's blur width proportional to ``t_exp``: each pixel's
own image-space motion over the exposure (from its ray depth, the box's world velocity and the camera's
pose at the start of the exposure) is computed exactly, and the pixel's value is the mean of the *unblurred*
render sampled (bilinear) at ``n = min(ceil(|m|) + 1, max_taps)`` points along that motion (a gather along
the pixel's own motion vector). One render per frame; cost ~ sum of per-pixel motion lengths (nothing below 0.5 px).
Approximation: with a gather, a moving object's smear appears inside its own silhouette (its pixels
sample the background behind), not outside it; occlusion changes during the exposure are ignored.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import cv2
import numpy as np
from numba import njit

try:  # scipy's pocketfft: a real-input FFT with good sizes, single-threaded here
    from scipy import fft as _fft
except ImportError:  # pragma: no cover
    _fft = np.fft


@dataclass(frozen=True)
class FlareConfig:
    mode: Literal["psf", "uniform", "off"] = "psf"
    fraction: float = 0.02  # [-] eta: share of each pixel's flux scattered into the halo (ISO 9358 VGI ~1-3 %)
    theta_max_deg: float = 100.0  # [deg] support of the halo (CIE 146 / 135 formula's range)
    grid_px: int = 96  # [px] the halo is computed on an image whose long side is at most this

    def __post_init__(self) -> None:
        if not 0.0 <= self.fraction < 1.0:
            raise ValueError(f"flare fraction must be in [0, 1), got {self.fraction}")
        if self.theta_max_deg <= 0 or self.grid_px < 8:
            raise ValueError("flare theta_max_deg must be > 0 and grid_px >= 8")


def glare_kernel(shape: tuple[int, int], f_px: float, theta_max_deg: float) -> np.ndarray:
    """(2 H - 1, 2 W - 1) float64 halo kernel k(r) for an H x W image with focal length f_px, sum 1.

    theta(r) = |r| / f; theta_0 = 1 / f (one pixel); zero beyond theta_max."""
    h, w = shape
    yy, xx = np.mgrid[-(h - 1):h, -(w - 1):w]
    theta2 = (xx.astype(np.float64) ** 2 + yy.astype(np.float64) ** 2) / f_px**2
    k = 1.0 / (theta2 + 1.0 / f_px**2)
    k[theta2 > np.deg2rad(theta_max_deg) ** 2] = 0.0
    return k / k.sum()


class FlarePSF:
    """Veiling glare of one camera (fixed image size and focal length); ``apply`` works in place."""

    def __init__(self, height: int, width: int, f_px: float, cfg: FlareConfig) -> None:
        self.cfg = cfg
        self.height, self.width = height, width
        s = min(1.0, cfg.grid_px / max(height, width))
        self.gh, self.gw = max(2, round(height * s)), max(2, round(width * s))
        self._spec = None
        if cfg.mode == "psf" and cfg.fraction > 0:
            k = glare_kernel((self.gh, self.gw), f_px * self.gh / height, cfg.theta_max_deg)
            # circular convolution of period N >= 2 h - 1 per axis: the 'same' crop [h - 1, 2 h - 1) of the
            # (3 h - 2)-long linear result takes no wrapped-around term (n + N > 3 h - 3 and n - N < 0 there),
            # so the (2 h - 1)-long kernel needs no further padding (0.44x the FFT area of N = 3 h - 2)
            self._fshape = (_fast_len(k.shape[0]), _fast_len(k.shape[1]))
            self._spec = _fft.rfft2(k, self._fshape).astype(np.complex64)[:, :, None]  # (Fh, Fw / 2 + 1, 1)

    def apply(self, rad: np.ndarray) -> np.ndarray:
        """(H, W, 3) float32 radiance -> (1 - eta) L + eta (L * k), same array (modified in place)."""
        c = self.cfg
        if c.mode == "off" or c.fraction == 0:
            return rad
        if c.mode == "uniform":
            flat = rad.reshape(-1, 3)
            add_veil(flat, c.fraction)
            return rad
        small = cv2.resize(rad, (self.gw, self.gh), interpolation=cv2.INTER_AREA) if (
            (self.gh, self.gw) != rad.shape[:2]) else rad
        spec = _fft.rfft2(small, self._fshape, axes=(0, 1))  # float32 in -> complex64
        spec *= self._spec
        full = _fft.irfft2(spec, self._fshape, axes=(0, 1))
        halo = full[self.gh - 1:2 * self.gh - 1, self.gw - 1:2 * self.gw - 1]  # 'same' crop, float32
        if halo.shape[:2] != rad.shape[:2]:
            halo = cv2.resize(halo, (rad.shape[1], rad.shape[0]), interpolation=cv2.INTER_LINEAR)
        rad *= 1.0 - c.fraction
        rad += c.fraction * np.maximum(halo, 0.0)  # FFT round-off can dip a hair below 0 far from sources
        return rad


def _fast_len(n: int) -> int:
    return int(_fft.next_fast_len(n, real=True)) if hasattr(_fft, "next_fast_len") else int(n)


@njit(cache=True, nogil=True)
def add_veil(out, gain):  # pragma: no cover
    """Uniform veiling glare (``mode: uniform``): out (N, 3) += gain * mean over pixels of out (per channel)."""
    m0 = m1 = m2 = 0.0
    for i in range(out.shape[0]):
        m0 += out[i, 0]
        m1 += out[i, 1]
        m2 += out[i, 2]
    n = max(out.shape[0], 1)
    m0, m1, m2 = gain * m0 / n, gain * m1 / n, gain * m2 / n
    for i in range(out.shape[0]):
        out[i, 0] += m0
        out[i, 1] += m1
        out[i, 2] += m2


# ------------------------------------------------------------------------------------- motion blur
@njit(cache=True, nogil=True)
def motion_blur(rad, dirs, depth, box_id, box_vel, o1, o0, R0, f, cx, cy, t_exp, max_taps, out):  # pragma: no cover
    """Gather motion blur. rad (H, W, 3) unblurred radiance; dirs (HW, 3) world ray directions of the
    current camera (origin o1); depth (HW,) ray length to the hit (inf: sky); box_id (HW,) index into
    box_vel (B, 3) [m/s] (-1: ground / sky, static); the camera at the start of the exposure: origin o0,
    rotation R0 (columns forward, left, up). Writes out (H, W, 3); returns the mean motion [px].

    A pixel's point X = o1 + depth d was at X - v t_exp when the exposure began and projected there to
    (u0, v0) = (cx - f y_c / x_c, cy - f z_c / x_c) with X_c = R0^T (X - v t_exp - o0) (sky: X_c = R0^T d).
    The pixel averages n = ceil(|m|) + 1 bilinear samples on the segment from (u0, v0) to its own centre."""
    h, w = rad.shape[0], rad.shape[1]
    total = 0.0
    for i in range(h):
        for j in range(w):
            p = i * w + j
            u1, v1 = j + 0.5, i + 0.5
            t = depth[p]
            if np.isfinite(t):
                px = o1[0] + t * dirs[p, 0]
                py = o1[1] + t * dirs[p, 1]
                pz = o1[2] + t * dirs[p, 2]
                b = box_id[p]
                if b >= 0:
                    px -= box_vel[b, 0] * t_exp
                    py -= box_vel[b, 1] * t_exp
                    pz -= box_vel[b, 2] * t_exp
                px -= o0[0]
                py -= o0[1]
                pz -= o0[2]
            else:
                px, py, pz = dirs[p, 0], dirs[p, 1], dirs[p, 2]
            xc = R0[0, 0] * px + R0[1, 0] * py + R0[2, 0] * pz
            yc = R0[0, 1] * px + R0[1, 1] * py + R0[2, 1] * pz
            zc = R0[0, 2] * px + R0[1, 2] * py + R0[2, 2] * pz
            mu, mv = 0.0, 0.0
            if xc > 1e-3:
                mu = u1 - (cx - f * yc / xc)
                mv = v1 - (cy - f * zc / xc)
            m = np.sqrt(mu * mu + mv * mv)
            total += m
            if m < 0.5:
                for ch in range(3):
                    out[i, j, ch] = rad[i, j, ch]
                continue
            n = min(int(np.ceil(m)) + 1, max_taps)
            a0 = a1 = a2 = 0.0
            for k in range(n):
                s = k / (n - 1)
                # sample at the pixel-centre coordinates (u1 - s mu, v1 - s mv), bilinear, clamped
                x = min(max(u1 - s * mu - 0.5, 0.0), w - 1.0)
                y = min(max(v1 - s * mv - 0.5, 0.0), h - 1.0)
                x0, y0 = int(x), int(y)
                x1, y1 = min(x0 + 1, w - 1), min(y0 + 1, h - 1)
                fx, fy = x - x0, y - y0
                w00, w01, w10, w11 = (1 - fx) * (1 - fy), fx * (1 - fy), (1 - fx) * fy, fx * fy
                a0 += w00 * rad[y0, x0, 0] + w01 * rad[y0, x1, 0] + w10 * rad[y1, x0, 0] + w11 * rad[y1, x1, 0]
                a1 += w00 * rad[y0, x0, 1] + w01 * rad[y0, x1, 1] + w10 * rad[y1, x0, 1] + w11 * rad[y1, x1, 1]
                a2 += w00 * rad[y0, x0, 2] + w01 * rad[y0, x1, 2] + w10 * rad[y1, x0, 2] + w11 * rad[y1, x1, 2]
            out[i, j, 0] = a0 / n
            out[i, j, 1] = a1 / n
            out[i, j, 2] = a2 / n
    return total / max(h * w, 1)
