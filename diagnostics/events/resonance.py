"""Step 3 — an in-band resonance: found as a narrow spectral peak, measured after B, inverted.

A lightly damped resonance near the timing band (a real housing, or the simulator's in-band
resonator) turns each step into a ringing burst. A candidate is a narrow peak of the record's (or,
under noise, the averaged passage's) spectrum; its pole pair is refined by AR(2) on the ringing after
B and inverted by the two-pole prediction-error filter — the blind inverse filtering of Endo & Randall
(MSSP 21 (2007) 906–919) reduced to the one mode that matters; causal with unit lead tap, it delays A
and B alike.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from scipy import fft as sfft
from scipy import signal

from diagnostics import _fft, _numeric
from diagnostics._checks import as_signal
from diagnostics.events.settings import EventSettings
from diagnostics.filters import butter_sos, sosfiltfilt

__all__ = ["invert_resonance", "resonance_from_template", "resonance_peak"]

#: A candidate peak must stand this many times above the median level of the timing band (a
#: resonance rings far above the fault comb, which the period-long Welch segments smooth away).
PEAK_TO_MEDIAN_MIN = 5.0
#: The band searched starts this fraction below the timing high-pass edge (a mode just under the
#: edge still rings into the timing band).
BAND_START_FACTOR = 0.8
#: Welch segments: a power of two no longer than one fault period, clipped to 2^6..2^9 samples.
NPERSEG_LOG2 = (6, 9)
#: AR(2) fit after B: it starts 3 samples after B (past the exit pulse's main lobe) over 48 samples.
AR_START_AFTER_B = 3
AR_FIT_SAMPLES = 48
#: The AR(2) band is ±40 % around the spectral estimate; the AR pole is kept when its radius is in
#: (0.5, 0.9995) (a ringing mode, not noise or a marginally stable fit) and its frequency within 25 %.
AR_BAND = (0.6, 1.4)
AR_RADIUS = (0.5, 0.9995)
AR_MAX_FREQUENCY_CHANGE = 0.25


@functools.lru_cache(maxsize=8)
def _psd_window(nperseg: int) -> np.ndarray:
    # the Hann window scaled to a density at fs = 1, exactly as scipy.signal.welch scales it
    sft = signal.ShortTimeFFT(signal.get_window("hann", nperseg), nperseg - nperseg // 2, 1.0,
                              fft_mode="onesided", mfft=nperseg, scale_to="psd", phase_shift=None)
    win = np.array(sft.win)
    win.setflags(write=False)
    return win


def welch_psd(x, nperseg: int):
    """``scipy.signal.welch(x, fs=1.0, nperseg=nperseg)`` computed on all segments at once.

    The same segments (half overlap, Hann window, mean removed, one-sided density, mean over
    segments) in the same floating-point order, so the result is identical bit for bit; scipy (>=
    1.15) transforms one segment at a time, which dominated this step on long records (8,000
    segments for 2^18 samples). Records that are not float64 go to scipy itself.
    """
    x = np.asarray(x)
    n = x.size
    if x.ndim != 1 or x.dtype != np.float64 or not 1 <= nperseg <= n:
        return signal.welch(x, fs=1.0, nperseg=nperseg)
    hop = nperseg - nperseg // 2
    segs = sliding_window_view(x, nperseg)[::hop][: (n - nperseg // 2) // hop]
    spec = _fft.rfft((segs - np.mean(segs, axis=-1, keepdims=True)) * _psd_window(nperseg), n=nperseg,
                     axis=-1)
    pxx = np.ascontiguousarray((spec.real**2 + spec.imag**2).T)  # (frequency, segment), as scipy's
    pxx[1:-1 if nperseg % 2 == 0 else None] *= 2
    pxx = pxx.mean(axis=-1) if pxx.shape[-1] > 1 else pxx[:, 0]
    return sfft.rfftfreq(nperseg, 1.0), pxx


def resonance_peak(x, settings: EventSettings, *, period_samples: float):
    """(centre ν, Q, peak-to-median ratio) of a resonance candidate inside the timing band, or None.

    The spectrum is smoothed over about one fault period (Welch segments no longer than the period), so
    the fault's harmonic comb does not pose as a sharp peak; a candidate must stand well above the
    band's median level. Whether it really is a resonance is decided by the pulse fit (see
    :func:`locate_events`).
    """
    nperseg = int(2 ** np.clip(np.floor(np.log2(period_samples)), *NPERSEG_LOG2))
    f, pxx = welch_psd(x, min(nperseg, x.size))
    h0, _ = settings.highpass_fractions
    l0, _ = settings.lowpass_fractions
    band = (f >= BAND_START_FACTOR * h0) & (f <= l0)
    if band.sum() < 4:
        return None
    k = int(np.flatnonzero(band)[np.argmax(pxx[band])])
    peak = pxx[k]
    if peak < PEAK_TO_MEDIAN_MIN * _numeric.median(pxx[band]):
        return None
    lo, hi = k, k
    while lo > 0 and pxx[lo] > peak / 2:
        lo -= 1
    while hi < pxx.size - 1 and pxx[hi] > peak / 2:
        hi += 1
    # interpolate the half-power crossings for a width finer than a bin
    def cross(i, j):
        return f[i] + (f[j] - f[i]) * (pxx[i] - peak / 2) / (pxx[i] - pxx[j]) if pxx[i] != pxx[j] else f[i]
    width = max(cross(hi, hi - 1) - cross(lo, lo + 1), 0.25 * (f[1] - f[0]))
    centre = f[k]
    if 0 < k < pxx.size - 1:
        y0, y1, y2 = np.log(pxx[k - 1:k + 2])
        den = y0 - 2 * y1 + y2
        if den < 0:
            centre = f[k] + 0.5 * (y0 - y2) / den * (f[1] - f[0])
    q = float(centre / width)
    ratio = float(peak / _numeric.median(pxx[band]))
    return (float(centre), q, ratio) if q >= settings.resonance_q_min else None


def invert_resonance(x, nu0: float, q: float):
    """Remove one resonance (centre ``nu0`` cycles/sample, quality ``q``) by its two-pole inverse.

    The resonance is modelled as the pole pair ``r·e^{±2πiν0}`` with ``r = exp(−πν0/q)``; the
    prediction-error filter ``1 − 2r·cos(2πν0)·z⁻¹ + r²·z⁻²`` cancels it (causal, unit lead tap: it
    delays every event alike by about one sample).
    """
    x = as_signal(x)
    r = math.exp(-math.pi * nu0 / max(q, 1.0))
    taps = np.array([1.0, -2.0 * r * math.cos(2.0 * math.pi * nu0), r * r])
    return signal.lfilter(taps, [1.0], x - x.mean())


def resonance_from_template(template_raw, t_b, nu0, q, n_fit=AR_FIT_SAMPLES):
    """Pole pair (ν0, Q) of the resonance ringing after B in the averaged passage (least-squares AR(2)
    of the band around the spectral estimate); the spectral estimate when that fails."""
    lo = int(t_b) + AR_START_AFTER_B
    seg_all = template_raw
    if lo + 16 > seg_all.size:
        return nu0, q
    band = (max(AR_BAND[0] * nu0, 0.01), min(AR_BAND[1] * nu0, 0.49))
    if band[0] >= band[1]:  # a resonance so low (ν0 < 0.01/AR_BAND[1]) that its fitting band is empty
        return nu0, q
    sos = butter_sos(2, (2 * band[0], 2 * band[1]), "bandpass")
    y = sosfiltfilt(sos, seg_all)[lo:lo + n_fit]
    a = np.column_stack([y[1:-1], y[:-2]])
    coef, *_ = np.linalg.lstsq(a, y[2:], rcond=None)
    roots = np.roots([1.0, -coef[0], -coef[1]])
    root = roots[np.argmax(roots.imag)]
    r, nu = float(abs(root)), float(abs(np.angle(root)) / (2 * np.pi))
    if not (AR_RADIUS[0] < r < AR_RADIUS[1] and abs(nu - nu0) < AR_MAX_FREQUENCY_CHANGE * nu0):
        return nu0, q
    return nu, float(-np.pi * nu / np.log(r))
