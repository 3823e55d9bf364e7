"""Time the DSP stages on one 8192-point record at 15,360 Hz (in process, after warm-up).

Usage: .venv/bin/python bench/bench_kurtogram.py [--repeats 50]
Prints the median and 90th percentile of each stage, in milliseconds.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from diagnostics.denoise import wavelet_denoise
from diagnostics.envelope import squared_envelope_spectrum
from diagnostics.faults import identify_fault
from diagnostics.filters import bandpass
from diagnostics.kurtogram import fast_kurtogram, select_band
from diagnostics.med import med
from diagnostics.prewhiten import cepstrum_prewhiten
from spall_core.bearing import get_bearing

FS, N = 15360.0, 8192


def _record(seed: int = 0) -> np.ndarray:
    """Bursts ringing 3.5 kHz at 0.99·BPFO of the 6307 at 1500 rpm, −10 dB white noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(N) / FS
    x = np.zeros(N)
    for t0 in np.arange(0.003, N / FS - 1e-3, 1 / (0.99 * 75.652)):
        tau = t - t0
        x += np.where(tau >= 0, np.exp(-1100 * tau) * np.sin(2 * np.pi * 3500 * tau), 0.0)
    return x + np.sqrt(np.mean(x**2) * 10.0) * rng.standard_normal(N)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=50)
    args = ap.parse_args(argv)
    x = _record()
    ff = get_bearing("6307").fault_frequencies_hz(25.0)
    band = (2880.0, 3840.0)
    stages = {
        "cepstrum_prewhiten": lambda: cepstrum_prewhiten(x),
        "fast_kurtogram": lambda: fast_kurtogram(x, FS),
        "select_band": lambda: select_band(x, FS, fault_frequencies_hz=ff),
        "bandpass": lambda: bandpass(x, FS, band_hz=band),
        "med(L=32)": lambda: med(x),
        "wavelet_denoise(sure)": lambda: wavelet_denoise(x, rule="sure"),
        "squared_envelope_spectrum": lambda: squared_envelope_spectrum(x, FS, band_hz=band),
        "identify_fault": lambda: identify_fault(
            x, FS, fault_frequencies_hz=ff, band_hz=band, shaft_speed_hz=25.0
        ),
    }
    for name, fn in stages.items():
        fn()  # warm-up (imports, FFT plans, caches)
        ts = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            fn()
            ts.append(time.perf_counter() - t0)
        ts = np.array(ts) * 1e3
        print(f"{name:28s} median {np.median(ts):7.2f} ms   p90 {np.percentile(ts, 90):7.2f} ms")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
