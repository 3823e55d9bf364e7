"""Cepstrum pre-whitening (CPW).

Setting the whole real cepstrum to zero except at zero quefrency removes every discrete
component (shaft and gear harmonics, electrical lines) together with the smooth transfer-path
envelope, leaving a spectrum of unit magnitude with the signal's own phase (Sawalhi & Randall,
MSSP 25 (2011) 846–870, Sec. 2.2; Borghesani et al., MSSP 36 (2013) 370–384, Eq. 4):

    x_w = IFFT( X(f) / |X(f)| )

The phase is untouched, so the operation is zero-phase: impulses keep their times.
"""

from __future__ import annotations

import numpy as np

from diagnostics import _fft
from diagnostics._checks import as_signal
from spall_core.errors import ParameterError

__all__ = ["cepstrum_prewhiten"]


def cepstrum_prewhiten(x, *, rel_floor: float = 1e-12) -> np.ndarray:
    """Cepstrum pre-whitening: unit-magnitude spectrum, original phase.

    Equivalent to editing the real cepstrum ``c = IFFT(log|X|)`` to zero at all non-zero
    quefrencies (Borghesani et al. 2013, Eq. 4), computed directly as ``X/|X|`` (no log/exp
    round trip). The DC bin is set to zero (a DC offset carries no diagnostic information).

    Parameters
    ----------
    x : array_like, shape (n,), n >= 4
        Signal (any unit).
    rel_floor : float >= 0
        Bins with ``|X| <= rel_floor · max|X|`` (numerically empty, e.g. of an already
        band-limited signal) are set to zero instead of being amplified to unit magnitude.

    Returns
    -------
    ndarray, shape (n,), float64, dimensionless
        Scaled to unit RMS when no bin is floored (every non-DC bin then has magnitude
        ``sqrt(n)``, so by Parseval the mean square is ``(n − 1)/n ≈ 1``). The result does not
        depend on the gain of ``x`` (a negative gain flips its sign) nor on a DC offset, and
        commutes with circular time shifts.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(4096) / 15360.0
    >>> x = 10 * np.sin(2 * np.pi * 25 * t) + np.random.default_rng(0).standard_normal(4096)
    >>> y = cepstrum_prewhiten(x)
    >>> bool(abs(np.std(y) - 1) < 1e-3)
    True
    """
    if not (isinstance(rel_floor, int | float) and 0.0 <= rel_floor < 1.0):
        raise ParameterError(f"rel_floor={rel_floor!r} must be in [0, 1) (1e-12 is the default)")
    x = as_signal(x, min_samples=4)
    n = x.size
    peak = float(np.max(np.abs(x)))
    # the result does not depend on the gain: normalise so subnormal or huge samples cannot
    # overflow the complex division below
    spec = _fft.rfft(x / peak if peak > 0 else x)
    spec[0] = 0.0
    mag = np.abs(spec)
    keep = mag > rel_floor * mag.max() if mag.max() > 0 else np.zeros(mag.shape, dtype=bool)
    out = np.zeros_like(spec)
    np.divide(spec, mag, out=out, where=keep)
    return _fft.irfft(out * np.sqrt(n), n=n)
