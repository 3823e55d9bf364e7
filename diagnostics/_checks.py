"""Input gates shared by every diagnostics stage.

Each stage calls :func:`as_signal` on its signal and :func:`check_fs` on its rate once, at the
top, before any expensive work — so a bad input fails fast with a message that names the value,
the limit and the fix (the librosa ``valid_audio`` pattern).
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from spall_core.errors import ParameterError, SignalError

__all__ = ["as_signal", "check_fs"]


def as_signal(x, *, name: str = "x", min_samples: int = 1) -> np.ndarray:
    """Validate a 1-D real record and return it as a read-only float64 array.

    Parameters
    ----------
    x : array_like, shape (n,)
        Samples. Integers and booleans are converted to float64; complex, object and string
        data are refused.
    name : str
        Name used in error messages.
    min_samples : int >= 1
        Fewest samples the caller can work with.

    Returns
    -------
    ndarray, shape (n,), float64, read-only
        No copy is made when ``x`` already is a float64 array (the result is then a read-only
        *view* of the caller's data, so a stage cannot modify the caller's array by accident);
        otherwise a converted copy, also marked read-only. Stages must allocate their own
        outputs.

    Raises
    ------
    SignalError
        Not 1-D, fewer than ``min_samples`` samples, not real-valued, or containing NaN/Inf
        (the message gives the index of the first bad sample).
    """
    arr = np.asarray(x)
    if arr.dtype.kind not in "biuf":
        raise SignalError(
            f"{name} must hold real numbers, got dtype {arr.dtype} "
            "(convert complex data with .real or parse text columns to numbers first)"
        )
    if arr.ndim != 1:
        raise SignalError(
            f"{name} must be one-dimensional, got shape {arr.shape} "
            "(pick one channel, e.g. x[:, 0], or flatten with x.ravel())"
        )
    if arr.size < max(int(min_samples), 1):
        raise SignalError(
            f"{name} has {arr.size} samples; at least {max(int(min_samples), 1)} are needed"
        )
    arr = arr.astype(np.float64, copy=False)
    finite = np.isfinite(arr)
    if not finite.all():
        bad = int(np.flatnonzero(~finite)[0])
        n_bad = int(arr.size - np.count_nonzero(finite))
        raise SignalError(
            f"{name} contains {n_bad} non-finite sample(s) (NaN or Inf), the first at index {bad}; "
            "remove or interpolate them before analysis"
        )
    view = arr.view()
    view.flags.writeable = False
    return view


def check_fs(fs, *, name: str = "fs") -> float:
    """Validate a sampling rate in Hz and return it as a Python float.

    Parameters
    ----------
    fs : real number > 0
        Sampling rate, Hz. Required everywhere (no hidden default).
    name : str
        Name used in error messages.

    Raises
    ------
    ParameterError
        Not a real number, not finite or not positive.
    """
    if isinstance(fs, bool) or not isinstance(fs, numbers.Real):
        raise ParameterError(f"{name}={fs!r} must be a real number of hertz (e.g. 15360.0)")
    value = float(fs)
    if not math.isfinite(value) or value <= 0.0:
        raise ParameterError(f"{name}={fs!r} Hz must be positive and finite (e.g. 15360.0)")
    return value
