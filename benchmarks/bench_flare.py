"""The veiling-glare PSF (idvs.sensors.optics.FlarePSF) at the FFT period it uses (2 h - 1 per axis) against the
period it used before session 13 (3 h - 2), in one run: ms per apply and the largest difference.

    .venv/bin/python benchmarks/bench_flare.py [--sizes 72x96 96x128] [--repeats 5] [--n 100]

Both give the linear 'same' convolution with the kernel (tests/sensors/test_camera.py checks the current one
against scipy's fftconvolve); the shorter period only drops zero padding. Reports medians of `repeats` runs of
`n` applies each, alternating old / new.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from idvs.sensors.optics import FlareConfig, FlarePSF, _fast_len, _fft, glare_kernel


def old_period(psf: FlarePSF, f_px: float, height: int, cfg: FlareConfig) -> FlarePSF:
    """`psf` re-planned at the old period 3 h - 2 (the linear convolution's full length)."""
    k = glare_kernel((psf.gh, psf.gw), f_px * psf.gh / height, cfg.theta_max_deg)
    psf._fshape = (_fast_len(psf.gh + k.shape[0] - 1), _fast_len(psf.gw + k.shape[1] - 1))
    psf._spec = _fft.rfft2(k, psf._fshape).astype(np.complex64)[:, :, None]
    return psf


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", nargs="+", default=["72x96", "96x128"])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--n", type=int, default=100)
    a = ap.parse_args(argv)
    cfg = FlareConfig()
    rng = np.random.default_rng(0)
    for size in a.sizes:
        h, w = map(int, size.split("x"))
        f = w / 2 / np.tan(np.deg2rad(50.0))  # 100 deg FOV, the rigs' cameras
        rad = (rng.random((h, w, 3)) ** 8 * 100).astype(np.float32)
        new = FlarePSF(h, w, f, cfg)
        old = old_period(FlarePSF(h, w, f, cfg), f, h, cfg)
        diff = float(np.max(np.abs(old.apply(rad.copy()) - new.apply(rad.copy()))))
        ms: dict[str, list[float]] = {"old": [], "new": []}
        for _ in range(a.repeats):
            for name, p in (("old", old), ("new", new)):
                t = time.perf_counter()
                for _ in range(a.n):
                    p.apply(rad.copy())
                ms[name].append((time.perf_counter() - t) / a.n * 1000)
        mo, mn = statistics.median(ms["old"]), statistics.median(ms["new"])
        print(f"{h}x{w}: FFT {old._fshape} -> {new._fshape}; {mo:.2f} -> {mn:.2f} ms per apply "
              f"({mn / mo:.2f}x); max |difference| {diff:.2e} (values up to {float(rad.max()):.0f})")


if __name__ == "__main__":
    main()
