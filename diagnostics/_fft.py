"""``scipy.fft``'s ``rfft``, ``irfft``, ``fft`` and ``ifft`` without its Python dispatch layer.

A call of ``scipy.fft.rfft`` goes through the uarray backend switch, argument normalisation and
dtype checks before it reaches pocketfft: about 14 µs per call on this machine, against ~1 µs for
pocketfft itself on a short row. The diagnosis of one 8192-point record makes ~120 transforms,
most of them short, so that layer was ~3 % of its time. These functions call scipy's own
pocketfft binding (``scipy.fft._pocketfft.pypocketfft``) with the arguments ``scipy.fft`` passes it
for the same call (same transform, same normalisation, same shape handling), so the numbers are
those of ``scipy.fft`` bit for bit. Anything else — another dtype, an unaligned or byte-swapped
array, a scipy without that module — goes to ``scipy.fft`` itself. Transforms run on one thread
(``scipy.fft``'s default; a ``scipy.fft.set_workers`` context and a non-default
``scipy.fft.set_backend`` are not consulted here).
"""

from __future__ import annotations

import numpy as np
import scipy.fft as sfft

try:  # scipy's pocketfft binding, the transform behind scipy.fft's default backend
    from scipy.fft._pocketfft import pypocketfft as _pp
except ImportError:  # pragma: no cover - a scipy without it: scipy.fft itself
    _pp = None

__all__ = ["fft", "ifft", "irfft", "rfft"]

_F8, _C16 = np.dtype(np.float64), np.dtype(np.complex128)


def _direct(x, dtype) -> bool:
    """Whether ``x`` is an array scipy.fft would hand to pocketfft as it is (no conversion or copy)."""
    return (_pp is not None and isinstance(x, np.ndarray) and x.dtype == dtype and x.ndim >= 1
            and x.flags.aligned)


def _fit(x, n, axis):
    """``x`` cut or zero-padded to ``n`` samples along ``axis`` (scipy.fft's ``_fix_shape_1d``):
    (array, whether it is a new array)."""
    size = x.shape[axis]
    index = [slice(None)] * x.ndim
    index[axis] = slice(0, min(n, size))
    index = tuple(index)
    if size >= n:
        return x[index], False
    shape = list(x.shape)
    shape[axis] = n
    z = np.zeros(shape, x.dtype)
    z[index] = x[index]
    return z, True


def rfft(x, n=None, axis=-1, overwrite_x=False):
    """``scipy.fft.rfft(x, n, axis)`` (``overwrite_x`` is accepted and, as by scipy.fft, not used)."""
    if not _direct(x, _F8) or (n is not None and n < 1) or (n is None and x.shape[axis] < 1):
        return sfft.rfft(x, n=n, axis=axis)
    if n is not None:
        x, _ = _fit(x, n, axis)
    return _pp.r2c(x, (axis,), True, 0, None, 1)


def irfft(x, n=None, axis=-1, overwrite_x=False):
    """``scipy.fft.irfft(x, n, axis)`` of a complex ``x`` (``overwrite_x`` is accepted and, as by
    scipy.fft, not used)."""
    if not _direct(x, _C16) or (n is not None and n < 1) or (n is None and x.shape[axis] < 2):
        return sfft.irfft(x, n=n, axis=axis)
    if n is None:
        n = (x.shape[axis] - 1) * 2
    else:
        x, _ = _fit(x, n // 2 + 1, axis)
    return _pp.c2r(x, (axis,), n, False, 2, None, 1)


def _c2c(forward, x, n, axis, overwrite_x):
    if not _direct(x, _C16) or (n is not None and n < 1) or (n is None and x.shape[axis] < 1):
        return (sfft.fft if forward else sfft.ifft)(x, n=n, axis=axis, overwrite_x=overwrite_x)
    if n is not None:
        x, copied = _fit(x, n, axis)
        overwrite_x = overwrite_x or copied
    return _pp.c2c(x, (axis,), forward, 0 if forward else 2, x if overwrite_x else None, 1)


def fft(x, n=None, axis=-1, overwrite_x=False):
    """``scipy.fft.fft(x, n, axis, overwrite_x=overwrite_x)`` of a complex ``x``."""
    return _c2c(True, x, n, axis, overwrite_x)


def ifft(x, n=None, axis=-1, overwrite_x=False):
    """``scipy.fft.ifft(x, n, axis, overwrite_x=overwrite_x)`` of a complex ``x``."""
    return _c2c(False, x, n, axis, overwrite_x)
