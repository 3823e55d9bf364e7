"""The rig's acquisition chain: anti-alias filter, decimation to the output rate, additive noise.

The model is integrated at ``K × fs`` (``K`` = oversample). The converter's anti-alias filter is a
linear-phase Kaiser FIR whose delay is compensated exactly (the taps are centred on each output
sample), so the filtered record is zero-phase: entry (A) and exit (B) keep their times.

Design (at the internal rate): pass band up to 0.4·fs, stop band from 0.5·fs (the output
Nyquist) with 80 dB attenuation, i.e. the −6 dB point at 0.45·fs. Everything that could alias into
the record is attenuated by ≥ 80 dB. At the rig's 15,360 Hz the Nyquist is 7,680 Hz, so **the
paper's 15 kHz resonator lies above it**: its ringing is removed and the record is essentially the
band-limited outer-race acceleration (a small down-step at A, a larger up-step at B, the
1.2–1.9 kHz shaft–contact oscillation between them and the ~160 Hz pedestal mode). Put the
resonance in band (``resonance_hz=3500``) to get the ringing bursts real rigs show. Decimating by
picking every K-th sample instead would alias 15 kHz to 360 Hz — this module never does that.

A steep FIR rings (Gibbs) for ±1–2 output samples around each step; that is the price of a
zero-phase chain without aliasing and is what a real delta-sigma converter does too.
"""

from __future__ import annotations

import functools
import logging
import math

import numpy as np
from scipy import signal as sps

from spall_core.errors import ParameterError

__all__ = ["PASS_EDGE", "STOP_ATTENUATION_DB", "STOP_EDGE", "add_noise", "antialias_taps", "decimate"]

logger = logging.getLogger(__name__)

#: Pass-band edge and stop-band edge as fractions of the output rate fs.
PASS_EDGE = 0.40
STOP_EDGE = 0.50
#: Stop-band attenuation, dB.
STOP_ATTENUATION_DB = 80.0


@functools.lru_cache(maxsize=32)
def _taps(oversample: int) -> np.ndarray:
    # In units of the internal Nyquist the design only depends on K (fs cancels).
    width = (STOP_EDGE - PASS_EDGE) / (0.5 * oversample)
    numtaps, beta = sps.kaiserord(STOP_ATTENUATION_DB, width)
    half = math.ceil((numtaps - 1) / 2 / oversample)  # half-length in output samples
    n = 2 * half * oversample + 1  # centred on an internal sample that is an output sample
    cutoff = 0.5 * (PASS_EDGE + STOP_EDGE) / (0.5 * oversample)
    taps = sps.firwin(n, cutoff, window=("kaiser", beta))
    taps /= taps.sum()  # unit DC gain
    taps.setflags(write=False)
    return taps


def antialias_taps(oversample: int) -> tuple[np.ndarray, int]:
    """Anti-alias FIR for decimation by ``oversample``.

    Returns
    -------
    taps : ndarray, read-only, length ``2·half·oversample + 1``
        Linear-phase (symmetric) low-pass taps at the internal rate, unit DC gain.
    half : int
        Half-length in output samples: each output sample needs ``half`` output periods of
        internal signal on either side.
    """
    k = int(oversample)
    if k < 2:
        raise ParameterError(f"oversample={oversample!r}: decimation needs oversample >= 2")
    taps = _taps(k)
    return taps, (taps.size - 1) // (2 * k)


def decimate(x, oversample: int, *, n_out: int) -> np.ndarray:
    """Zero-phase anti-alias filtering and decimation by ``oversample``.

    Parameters
    ----------
    x : (n_in,) array
        Internal-rate signal; output sample ``n`` is centred on ``x[(n + half)·K]`` where ``half`` is
        from :func:`antialias_taps`, so ``x`` must hold ``(n_out − 1 + 2·half)·K + 1`` samples
        (``half`` output periods of margin on each side).
    oversample : int >= 2
        Decimation factor K.
    n_out : int
        Number of output samples.

    Returns
    -------
    (n_out,) float64
    """
    taps, half = antialias_taps(oversample)
    k = int(oversample)
    x = np.asarray(x, dtype=np.float64)
    need = (n_out - 1 + 2 * half) * k + 1
    if x.size < need:
        raise ParameterError(f"decimate: {x.size} input samples, need {need} for {n_out} outputs")
    # y_full[m] = sum_i taps[i] x[m K - i], centred on x[m K - half K]; output n is m = n + 2 half
    y = sps.upfirdn(taps, x[:need], up=1, down=k)
    return np.ascontiguousarray(y[2 * half : 2 * half + n_out])


def add_noise(clean, *, snr_db: float, rng) -> tuple[np.ndarray, float]:
    """Add white Gaussian noise at ``SNR = 10·log10(mean(clean²)/σ²)`` over the whole record.

    Returns
    -------
    noisy : ndarray
    sigma : float
        The noise standard deviation used, same units as ``clean``.
    """
    clean = np.asarray(clean, dtype=np.float64)
    power = float(np.mean(clean**2))
    sigma = math.sqrt(power / 10.0 ** (snr_db / 10.0))
    return clean + sigma * rng.standard_normal(clean.size), sigma
