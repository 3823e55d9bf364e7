"""Small numerical helpers with ``numpy``'s numbers and less of its per-call overhead."""

from __future__ import annotations

import numpy as np

__all__ = ["line_fit", "median"]

_F8 = np.dtype(np.float64)

try:  # the generalized ufunc behind np.linalg.lstsq (see line_fit)
    from numpy.linalg._umath_linalg import lstsq as _UMATH_LSTSQ
except ImportError:  # pragma: no cover - a numpy without it: np.polyfit itself
    _UMATH_LSTSQ = None


def median(a):
    """``np.median(a)`` of a 1-D float64 array, the same steps (partition at the middle order
    statistics and the last, the mean of the middle one or two, NaN when the array holds one),
    without ``np.median``'s generic-axis machinery: ~40 µs per call on this machine against ~5, and
    ~18 calls per 8192-point record (outlier rules, the passage period, the fold floors). Any other
    input goes to ``np.median``.
    """
    a = np.asarray(a)
    if a.ndim != 1 or a.dtype != _F8 or a.size == 0:
        return np.median(a)
    size = a.size
    half = size // 2
    odd = size % 2 == 1
    part = np.partition(a, [half, -1] if odd else [half - 1, half, -1])
    lo, hi = (half, half + 1) if odd else (half - 1, half + 1)
    # ndarray.mean of the one or two middle values: their sum over their count
    mid = np.add.reduce(part[lo:hi]) / (hi - lo)
    last = part[-1]
    return last if np.isnan(last) else mid


def line_fit(x, y):
    """``np.polyfit(x, y, 1)`` (slope, intercept) of 1-D arrays: the same Vandermonde columns, column
    scaling and least-squares solve (LAPACK's, with polyfit's ``rcond``), without the wrappers
    (~85 µs per call against ~25). A rank-deficient or failed solve, and a numpy without the solver's
    ufunc, go to ``np.polyfit`` itself (its warning, its error)."""
    x = np.asarray(x, dtype=float) + 0.0
    y = np.asarray(y, dtype=float) + 0.0
    if _UMATH_LSTSQ is None or x.ndim != 1 or y.shape != x.shape or x.size == 0:
        return np.polyfit(x, y, 1)
    lhs = np.empty((x.size, 2))
    lhs[:, 0] = x  # np.vander(x, 2): x, then ones
    lhs[:, 1] = 1.0
    scale = np.sqrt((lhs * lhs).sum(axis=0))
    lhs /= scale
    with np.errstate(all="ignore"):
        c, _, rank, _ = _UMATH_LSTSQ(lhs, y[:, None], x.size * np.finfo(float).eps, signature="ddd->ddid")
    c = c[:, 0]
    if rank != 2 or not np.isfinite(c).all():
        return np.polyfit(x, y, 1)
    return c / scale
