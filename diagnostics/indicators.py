"""Standard condition indicators of a vibration record (the features of the learned baseline).

Time-domain statistics, band energies and envelope-spectrum amplitudes at the fault harmonics —
the indicators of Randall & Antoni (MSSP 25 (2011) 485–520) that data-driven models take as inputs.
The envelope is :func:`diagnostics.envelope.analytic_envelope`, the one the diagnosis uses.
"""

from __future__ import annotations

import numpy as np
from scipy import stats

from diagnostics._checks import check_fs
from diagnostics.envelope import analytic_envelope

__all__ = ["FEATURES", "N_HARMONICS", "condition_indicators"]

#: Envelope-spectrum harmonics of the fault frequency used as features.
N_HARMONICS = 5
#: condition indicators of the learned baseline, in column order
FEATURES = (
    "rms",
    "kurtosis",
    "skewness",
    "crest_factor",
    "impulse_factor",
    "shape_factor",
    "peak_to_peak",
    *(f"band_energy_{i}" for i in range(4)),
    "envelope_kurtosis",
    *(f"env_bpfo_h{h}" for h in range(1, N_HARMONICS + 1)),
    *(f"env_bpfo_h{h}_ratio" for h in range(1, N_HARMONICS + 1)),
    "shaft_speed_hz",
)

def condition_indicators(
    x, fs: float, *, bpfo_hz: float, shaft_speed_hz: float, slip_tolerance=0.02
) -> dict:
    """Standard condition indicators of a vibration record.

    Parameters
    ----------
    x : (n,) array
        The record (any units).
    fs : float > 0
        Sampling rate, Hz.
    bpfo_hz : float > 0
        Expected outer-race fault frequency (from the shaft speed and the bearing).
    shaft_speed_hz : float > 0
        Passed through as a feature (an operating condition known to the analyst).
    slip_tolerance : float
        Relative search window around each harmonic in the envelope spectrum.

    Returns
    -------
    dict with the keys of :data:`FEATURES` (float)

    Notes
    -----
    Time-domain statistics (RMS, kurtosis, skewness, crest = peak/RMS, impulse = peak/mean|x|,
    shape = RMS/mean|x|, peak-to-peak), energies in four equal bands up to Nyquist (share of the
    total), and the Hilbert envelope of the signal: its kurtosis and the amplitudes of its spectrum
    at h·BPFO (h = 1..5, largest bin within ±slip), absolute and relative to the median spectrum
    level — the indicators of Randall & Antoni (MSSP 25, 2011) used as inputs by data-driven models.
    """
    fs = check_fs(fs)
    x = np.asarray(x, dtype=np.float64)
    x = x - x.mean()
    absx = np.abs(x)
    rms = float(np.sqrt(np.mean(x**2)))
    mean_abs = float(absx.mean())
    peak = float(absx.max())
    tiny = np.finfo(float).tiny
    out = {
        "rms": rms,
        "kurtosis": float(stats.kurtosis(x, fisher=False)),
        "skewness": float(stats.skew(x)),
        "crest_factor": peak / max(rms, tiny),
        "impulse_factor": peak / max(mean_abs, tiny),
        "shape_factor": rms / max(mean_abs, tiny),
        "peak_to_peak": float(x.max() - x.min()),
    }
    spec = np.abs(np.fft.rfft(x)) ** 2
    total = max(float(spec.sum()), tiny)
    for i, part in enumerate(np.array_split(spec, 4)):
        out[f"band_energy_{i}"] = float(part.sum()) / total
    env = analytic_envelope(x, remove_mean=False)  # x is already centred
    out["envelope_kurtosis"] = float(stats.kurtosis(env, fisher=False))
    env = env - env.mean()
    n = env.size
    espec = np.abs(np.fft.rfft(env * np.hanning(n))) / n
    f = np.fft.rfftfreq(n, 1.0 / fs)
    level = max(float(np.median(espec[1:])), tiny)
    for h in range(1, N_HARMONICS + 1):
        fh = h * bpfo_hz
        sel = (f >= fh * (1 - slip_tolerance) - f[1]) & (f <= fh * (1 + slip_tolerance) + f[1])
        amp = float(espec[sel].max()) if fh < fs / 2 and sel.any() else 0.0
        out[f"env_bpfo_h{h}"] = amp
        out[f"env_bpfo_h{h}_ratio"] = amp / level
    out["shaft_speed_hz"] = float(shaft_speed_hz)
    return out
