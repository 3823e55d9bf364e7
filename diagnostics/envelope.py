"""Envelope analysis: analytic envelope and squared-envelope spectrum (SES).

The squared envelope of the resonance band carries the fault repetition frequency
(Randall & Antoni, MSSP 25 (2011) 485–520, Sec. 3.3–3.4; Ho & Randall, MSSP 14 (2000) 763–788).
"""

from __future__ import annotations

import numpy as np
import scipy.fft as sfft
from scipy import signal as sps

from diagnostics import _fft
from diagnostics._checks import as_signal, check_fs
from diagnostics.filters import bandpass
from spall_core.errors import ParameterError

__all__ = ["analytic_envelope", "analytic_signal", "squared_envelope", "squared_envelope_spectrum"]


def analytic_envelope(x, *, remove_mean: bool = True) -> np.ndarray:
    """Magnitude of the analytic signal, ``|x + j·H{x}|``.

    Parameters
    ----------
    x : array_like, shape (n,)
        Real signal (typically band-passed around a resonance).
    remove_mean : bool
        Subtract the mean first (default). A DC offset is not part of a modulated carrier and
        would otherwise add to the envelope.

    Returns
    -------
    ndarray, shape (n,), float64, same unit as ``x``
    """
    x = as_signal(x)
    if remove_mean:
        x = x - x.mean()
    return np.abs(analytic_signal(x))


def squared_envelope(x, *, remove_mean: bool = True) -> np.ndarray:
    """Squared analytic envelope ``|x + j·H{x}|²`` (unit of ``x`` squared)."""
    x = as_signal(x)
    if remove_mean:
        x = x - x.mean()
    z = analytic_signal(x)
    del x
    e2 = z.real**2
    e2 += z.imag**2  # the sum in place: one record-sized temporary fewer, the same numbers
    return e2


def analytic_signal(x):
    """``scipy.signal.hilbert(x, axis=-1)`` bit for bit for real float64 ``x`` (rows along the last
    axis): hilbert's forward transform of a real input is its real transform mirrored, and it zeroes
    the mirrored half, so the half is taken from ``rfft`` (half the forward transform, without the
    array-API layer). Other input goes to ``scipy.signal.hilbert``."""
    x = np.asarray(x)
    if x.dtype != np.float64 or x.ndim < 1 or x.shape[-1] < 1:
        return sps.hilbert(x, axis=-1)
    n = x.shape[-1]
    spec = np.zeros(x.shape, dtype=complex)
    spec[..., :n // 2 + 1] = _fft.rfft(x, axis=-1)
    # hilbert's h: 1 at 0 (and n/2 for even n), 2 below the Nyquist index, 0 above it (already)
    spec[..., 1:(n + 1) // 2] *= 2.0
    return _fft.ifft(spec, axis=-1, overwrite_x=True)


def squared_envelope_spectrum(x, fs, *, band_hz=None, n_fft: int | None = None, order: int = 4):
    """One-sided amplitude spectrum of the squared envelope.

    ``SES(f) = 2/N · |DFT{e² − mean(e²)}|`` with ``e = |x + j·H{x}|`` (Randall & Antoni 2011,
    Eq. 4). Scaled so that a sinusoidal component of the squared envelope of amplitude ``a``
    appears as a line of height ``a``: for the AM tone ``A·(1 + m·cos 2πfₘt)·cos 2πf_ct`` the
    line at ``fₘ`` has height ``2·m·A²`` (and ``m²A²/2`` at ``2fₘ``). The mean of the squared
    envelope is removed, so bin 0 is ~0.

    Parameters
    ----------
    x : array_like, shape (n,)
        Signal.
    fs : float > 0
        Sampling rate, Hz.
    band_hz : (float, float), optional
        Band-pass ``x`` first (zero-phase, :func:`diagnostics.filters.bandpass`); ``None`` uses
        ``x`` as given (after removing its mean).
    n_fft : int >= n, optional
        Zero-padded DFT length for a finer frequency grid (interpolation, not resolution);
        default ``n``.
    order : int
        Band-pass order when ``band_hz`` is given.

    Returns
    -------
    f_hz : ndarray, shape (n_fft // 2 + 1,)
        Frequencies, Hz.
    ses : ndarray, shape (n_fft // 2 + 1,)
        Amplitude, unit of ``x`` squared.

    Examples
    --------
    >>> import numpy as np
    >>> fs = 15360.0
    >>> t = np.arange(8192) / fs
    >>> x = (1 + 0.5 * np.cos(2 * np.pi * 75.0 * t)) * np.cos(2 * np.pi * 3000.0 * t)
    >>> f, ses = squared_envelope_spectrum(x, fs)
    >>> round(float(f[1 + np.argmax(ses[1:])]), 0)
    75.0
    """
    fs = check_fs(fs)
    x = as_signal(x)
    n = x.size
    if n_fft is None:
        n_fft = n
    elif isinstance(n_fft, bool) or not isinstance(n_fft, int | np.integer) or n_fft < n:
        raise ParameterError(f"n_fft={n_fft!r} must be an int >= the record length {n}")
    if band_hz is not None:
        x = bandpass(x, fs, band_hz=band_hz, order=order)
    e2 = squared_envelope(x)
    e2 -= e2.mean()
    ses = np.abs(_fft.rfft(e2, n=int(n_fft))) * (2.0 / n)
    return sfft.rfftfreq(int(n_fft), d=1.0 / fs), ses
