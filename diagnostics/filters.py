"""Zero-phase band-pass filtering.

Every filter on the path to A/B timing must be zero-phase: a causal filter's group delay varies
across the band and would bias entry (A) and exit (B) differently (spec: "Zero phase for timing").
"""

from __future__ import annotations

import functools
import logging
import math

import numpy as np
from scipy import signal as sps

from diagnostics._checks import as_signal, check_fs
from spall_core.errors import ParameterError

__all__ = ["bandpass", "butter_sos", "check_band", "sosfiltfilt"]

log = logging.getLogger(__name__)


@functools.lru_cache(maxsize=64)
def _butter_sos_cached(order, wn, btype, fs):
    sos = sps.butter(order, wn, btype=btype, fs=fs, output="sos")
    sos.setflags(write=False)
    return sos


def butter_sos(order: int, wn, btype: str, fs: float | None = None) -> np.ndarray:
    """``scipy.signal.butter(order, wn, btype, fs=fs, output="sos")``, designed once per process.

    The same few designs recur on every record (the alignment band, the activity high-pass, the
    band of the record's rate). A copy of the cached design is returned (scipy's filters want a
    writable array).
    """
    wn = tuple(float(w) for w in wn) if np.ndim(wn) else float(wn)
    return _butter_sos_cached(int(order), wn, btype, None if fs is None else float(fs)).copy()


try:  # scipy's own padding and slicing helpers of sosfiltfilt (see sosfiltfilt below)
    from scipy.signal._arraytools import axis_reverse, axis_slice
    from scipy.signal._signaltools import _validate_pad
except ImportError:  # pragma: no cover - a scipy without them: scipy.signal.sosfiltfilt itself
    _validate_pad = None
try:  # the compiled kernel behind scipy.signal.sosfilt (see _sosfilt_1d)
    from scipy.signal._sosfilt import _sosfilt
except ImportError:  # pragma: no cover - a scipy without it: scipy.signal.sosfilt itself
    _sosfilt = None


@functools.lru_cache(maxsize=64)
def _sos_zi(sos_bytes: bytes, n_sections: int) -> np.ndarray:
    zi = sps.sosfilt_zi(np.frombuffer(sos_bytes, dtype=np.float64).reshape(n_sections, 6))
    zi.setflags(write=False)
    return zi


def sosfiltfilt(sos, x, *, axis: int = -1, padlen: int | None = None) -> np.ndarray:
    """``scipy.signal.sosfiltfilt(sos, x, axis=axis, padlen=padlen)`` (odd extension), the same
    steps in the same order, with the initial conditions ``sosfilt_zi(sos)`` computed once per design.

    ``sosfilt_zi`` solves a small linear system per section on every call: for the few designs that
    recur on every record it was a fair share of the zero-phase filters' cost on short records.
    """
    sos = np.asarray(sos)
    x = np.asarray(x)
    if (_validate_pad is None or sos.dtype != np.float64 or sos.ndim != 2 or sos.shape[1] != 6
            or x.ndim == 0 or x.dtype != np.float64):
        return sps.sosfiltfilt(sos, x, axis=axis, padlen=padlen)
    n_sections = sos.shape[0]
    ntaps = 2 * n_sections + 1
    ntaps -= min((sos[:, 2] == 0).sum(), (sos[:, 5] == 0).sum())
    edge, ext = _validate_pad("odd", padlen, x, axis, ntaps=ntaps)
    zi_shape = [1] * x.ndim
    zi_shape[axis] = 2
    zi = _sos_zi(np.ascontiguousarray(sos).tobytes(), n_sections).reshape([n_sections, *zi_shape])
    x_0 = axis_slice(ext, stop=1, axis=axis)
    if x.ndim == 1 and _sosfilt is not None:  # a record: scipy.signal.sosfilt's kernel on its own
        y = _sosfilt_1d(sos, ext, zi * x_0)
        y = _sosfilt_1d(sos, y[::-1], zi * y[-1:])[::-1]
    else:
        y, _ = sps.sosfilt(sos, ext, axis=axis, zi=zi * x_0)
        y_0 = axis_slice(y, start=-1, axis=axis)
        y, _ = sps.sosfilt(sos, axis_reverse(y, axis=axis), axis=axis, zi=zi * y_0)
        y = axis_reverse(y, axis=axis)
    if edge > 0:
        y = axis_slice(y, start=edge, stop=-edge, axis=axis)
    return np.asarray(y)


def _sosfilt_1d(sos, x, zi):
    """``scipy.signal.sosfilt(sos, x, zi=zi)[0]`` for float64 ``sos`` (sections, 6), a 1-D float64 ``x``
    and ``zi`` (sections, 2): the steps sosfilt takes for such input (a C-ordered copy of ``x`` and of
    ``zi``, filtered in place by its compiled kernel), without its array-API and shape handling
    (~25 µs per call; a zero-phase filter makes two, ~8 filters per 8192-point record)."""
    y = np.array(x, dtype=np.float64, order="C").reshape(1, -1)
    state = np.array(zi, dtype=np.float64, order="C").reshape(1, sos.shape[0], 2)
    _sosfilt(np.ascontiguousarray(sos), y, state)
    return y[0]


def check_band(band_hz, fs: float, *, name: str = "band_hz") -> tuple[float, float]:
    """Validate a pass band ``(lo, hi)`` in Hz against ``0 <= lo < hi <= fs/2``.

    The edges are allowed because kurtogram bands touch them: ``lo = 0`` means low-pass,
    ``hi = fs/2`` high-pass, both together no filtering.

    Returns
    -------
    (float, float)

    Raises
    ------
    ParameterError
        Not a pair of finite numbers, or outside ``0 < lo < hi < fs/2`` (the message gives
        ``fs`` and ``fs/2``).
    """
    try:
        lo, hi = (float(v) for v in band_hz)
    except (TypeError, ValueError):
        raise ParameterError(f"{name}={band_hz!r} must be a pair (lo, hi) of frequencies in Hz") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 <= lo < hi <= 0.5 * fs):
        raise ParameterError(
            f"{name}=({lo:g}, {hi:g}) Hz must satisfy 0 <= lo < hi <= fs/2 "
            f"(fs={fs:g} -> fs/2={0.5 * fs:g} Hz)"
        )
    return lo, hi


def bandpass(x, fs, *, band_hz, order: int = 4) -> np.ndarray:
    """Zero-phase Butterworth band-pass (forward-backward second-order sections).

    The magnitude response is that of a Butterworth filter of ``order`` applied twice
    (``|H|²``: −6 dB at the band edges) and the phase is exactly zero, so events keep their time.
    Edges are handled by odd extension (``scipy.signal.sosfiltfilt`` default); the pad is
    shortened automatically for short records.

    Parameters
    ----------
    x : array_like, shape (n,)
        Signal (any unit).
    fs : float > 0
        Sampling rate, Hz.
    band_hz : (float, float)
        Pass band ``(lo, hi)`` in Hz, ``0 <= lo < hi <= fs/2``; ``lo = 0`` gives a zero-phase
        low-pass, ``hi = fs/2`` a high-pass, ``(0, fs/2)`` a copy of ``x`` (so a kurtogram band
        can be passed as it is).
    order : int in [1, 12]
        Butterworth order of each pass (the band-pass has ``2·order`` poles).

    Returns
    -------
    ndarray, shape (n,), float64
        New array, same unit as ``x``.

    Raises
    ------
    SignalError
        Invalid signal (see :func:`diagnostics._checks.as_signal`).
    ParameterError
        Invalid ``fs``, ``band_hz`` or ``order``.

    Examples
    --------
    >>> import numpy as np
    >>> fs = 15360.0
    >>> t = np.arange(8192) / fs
    >>> x = np.sin(2 * np.pi * 3000 * t) + np.sin(2 * np.pi * 200 * t)
    >>> y = bandpass(x, fs, band_hz=(2000.0, 4000.0))
    >>> bool(abs(np.std(y[1000:-1000]) - np.sqrt(0.5)) < 0.01)
    True
    """
    fs = check_fs(fs)
    if isinstance(order, bool) or not isinstance(order, int | np.integer) or not 1 <= order <= 12:
        raise ParameterError(f"order={order!r} must be an int in [1, 12] (4 is typical)")
    lo, hi = check_band(band_hz, fs)
    x = as_signal(x)
    if lo == 0.0 and hi == 0.5 * fs:
        return np.array(x, dtype=np.float64)
    if lo == 0.0:
        sos = butter_sos(order, hi, "lowpass", fs)
    elif hi == 0.5 * fs:
        sos = butter_sos(order, lo, "highpass", fs)
    else:
        sos = butter_sos(order, (lo, hi), "bandpass", fs)
    # sosfiltfilt's default pad is 3*(2*n_sections+1) samples; it must be shorter than the record.
    padlen = min(3 * (2 * sos.shape[0] + 1), x.size - 1)
    log.debug("band-pass %.1f-%.1f Hz, order %d, zero phase", lo, hi, order)
    return np.ascontiguousarray(sosfiltfilt(sos, x, padlen=padlen), dtype=np.float64)
