"""Minimum entropy deconvolution (MED).

Wiggins, Geoexploration 16 (1978) 21–35; in the bearing form of Endo & Randall, MSSP 21 (2007)
906–919, Eq. 1–6, and Sawalhi, Randall & Endo, MSSP 21 (2007) 2616–2633. An FIR filter ``f`` of
length ``L`` is sought that maximises the kurtosis (the "varimax norm") of ``y = f * x``. Setting
the derivative to zero gives the fixed-point iteration

    R f = b,   R_ij = Σ_n x[n−i] x[n−j]   (Toeplitz autocorrelation of x)
               b_i  = (Σ y²/Σ y⁴) · Σ_n y[n]³ x[n−i]

solved here with Levinson recursion (``scipy.linalg.solve_toeplitz``, O(L²)), never a dense inverse.

The inverse filter of a transfer path is only defined up to a delay: MED returns
``f ≈ δ[n − d] * h⁻¹`` for some ``d`` (its initial spike position and the path's phase decide
which), so its raw output is late by ``d`` samples. Before anything is timed the output is
advanced by the estimated ``d`` (the onset of the filter's main lobe, see :func:`med`).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
from scipy import linalg as sla
from scipy import signal as sps

from diagnostics._checks import as_signal
from spall_core.errors import ParameterError

__all__ = ["MEDResult", "med"]

log = logging.getLogger(__name__)


@dataclass(frozen=True, kw_only=True)
class MEDResult:
    """Result of :func:`med`.

    Attributes
    ----------
    output : ndarray, shape (n,)
        Deconvolved signal, advanced by ``delay_samples`` so that its impulses line up with the
        onsets of the input's events. Same unit as the input up to the filter's (unit-norm) gain.
    filter : ndarray, shape (filter_length,)
        The FIR inverse filter (unit Euclidean norm, sign chosen so the largest tap is positive).
    delay_samples : int
        Delay removed from the raw output ``f * x``.
    kurtosis_history : ndarray, shape (n_iterations + 1,)
        Kurtosis ``<y⁴>/<y²>²`` (3 for Gaussian) of the valid part of the output, starting with
        the initial filter.
    n_iterations : int
    converged : bool
        Relative kurtosis change fell below ``tol``.
    valid_samples : (int, int)
        ``[start, stop)`` of output samples computed from the full filter over real data (the
        ``filter_length`` samples at the ends are edge-affected).
    """

    output: np.ndarray
    filter: np.ndarray
    delay_samples: int
    kurtosis_history: np.ndarray
    n_iterations: int
    converged: bool
    valid_samples: tuple

    def to_dict(self) -> dict:
        return {
            "filter": self.filter.tolist(),
            "delay_samples": self.delay_samples,
            "kurtosis_history": self.kurtosis_history.tolist(),
            "n_iterations": self.n_iterations,
            "converged": self.converged,
            "valid_samples": list(self.valid_samples),
        }


def _kurt(y):
    y2 = y * y
    m2 = y2.mean()
    return float(np.dot(y2, y2) / y.size / m2**2) if m2 > 0 else 0.0


def _onset(f, *, rel: float = 0.5) -> int:
    """First tap whose magnitude reaches ``rel`` × the largest: the start of the inverse's main lobe.

    For a single resonance h⁻¹ = [1, −2r·cosθ, r²]: the peak can be the second tap (low θ),
    the onset is always the first.
    """
    a = np.abs(f)
    return int(np.flatnonzero(a >= rel * a.max())[0])


def med(
    x,
    *,
    filter_length: int = 32,
    n_iter: int = 30,
    tol: float = 1e-4,
    initial_delay: int | None = None,
    regularization: float = 1e-8,
) -> MEDResult:
    """Minimum entropy deconvolution with Levinson (Toeplitz) solves and delay compensation.

    Parameters
    ----------
    x : array_like, shape (n,), n >= 4·filter_length
        Signal (typically band-passed or pre-whitened).
    filter_length : int in [2, n/4]
        FIR length L. Must span the transfer path's memory that matters (a few resonance
        periods): 32 taps = 2.1 ms at 15,360 Hz.
    n_iter : int >= 1
        Maximum iterations.
    tol : float > 0
        Stop when ``|ΔK|/K < tol``.
    initial_delay : int in [0, filter_length), optional
        Position of the initial spike filter; default ``filter_length // 8`` (a causal inverse of
        a minimum-phase path needs taps *after* the spike; a few before absorb mixed phase).
    regularization : float >= 0
        Relative diagonal loading of R (``R_00·(1 + regularization)``) for nearly singular,
        noise-free band-limited input.

    Returns
    -------
    MEDResult

    Raises
    ------
    ParameterError
        A parameter is out of range (the message gives the limit).
    SignalError
        Invalid or constant signal.

    Notes
    -----
    The delay is the onset of the converged filter's main lobe (first tap with at least half
    the largest magnitude), so ``output[n] = (f * x)[n + delay]``. For an event that starts at
    sample ``n0`` in ``x`` (a burst ringing a resonance), the deconvolved impulse is at ``n0``.
    The output is invariant to the gain of ``x`` up to that gain, and to a DC offset (the mean
    is removed first).
    """
    x = as_signal(x, min_samples=8)
    n = x.size
    if isinstance(filter_length, bool) or not isinstance(filter_length, int | np.integer):
        raise ParameterError(f"filter_length={filter_length!r} must be an int")
    if not 2 <= filter_length <= n // 4:
        raise ParameterError(
            f"filter_length={filter_length} must be in [2, n/4={n // 4}] for a {n}-sample record"
        )
    L = int(filter_length)
    if isinstance(n_iter, bool) or not isinstance(n_iter, int | np.integer) or n_iter < 1:
        raise ParameterError(f"n_iter={n_iter!r} must be an int >= 1 (30 is typical)")
    if not (isinstance(tol, int | float) and math.isfinite(tol) and tol > 0):
        raise ParameterError(f"tol={tol!r} must be a positive number (1e-4 is typical)")
    if initial_delay is None:
        initial_delay = L // 8
    if (
        isinstance(initial_delay, bool)
        or not isinstance(initial_delay, int | np.integer)
        or not (0 <= initial_delay < L)
    ):
        raise ParameterError(f"initial_delay={initial_delay!r} must be an int in [0, filter_length={L})")
    if not (isinstance(regularization, int | float) and 0 <= regularization < 1):
        raise ParameterError(f"regularization={regularization!r} must be in [0, 1)")
    xc = x - x.mean()
    if not np.any(xc):
        from spall_core.errors import SignalError

        raise SignalError("x is constant; MED needs a varying signal")
    # R_ij = Σ x[n-i] x[n-j] over the valid range n = L-1 .. N-1 (Toeplitz in the usual approximation)
    r = sps.correlate(xc, xc, mode="full", method="fft")[n - 1 : n - 1 + L].copy()
    r[0] *= 1.0 + regularization
    f = np.zeros(L)
    f[int(initial_delay)] = 1.0
    valid = slice(L - 1, n)

    def output(filt):
        return sps.oaconvolve(xc, filt, mode="full")

    y = output(f)
    kurt = [_kurt(y[valid])]
    converged = False
    it = 0
    for it in range(1, int(n_iter) + 1):  # noqa: B007 - the count is reported
        yv = y[valid]
        y2 = yv * yv
        # b_i = Σ_n y[n]^3 x[n-i], n over the valid range: a 'valid' correlation of length L
        b = np.correlate(xc, y2 * yv, mode="valid")[::-1]
        b *= y2.sum() / np.dot(y2, y2)
        f = sla.solve_toeplitz(r, b)
        f /= np.linalg.norm(f)
        y = output(f)
        kurt.append(_kurt(y[valid]))
        if abs(kurt[-1] - kurt[-2]) < tol * kurt[-2]:
            converged = True
            break
    if f[np.argmax(np.abs(f))] < 0:
        f, y = -f, -y
    d = _onset(f)
    out = np.zeros(n)
    out[:] = y[d : d + n]
    log.debug("MED: %d iterations, kurtosis %.2f -> %.2f, delay %d samples", it, kurt[0], kurt[-1], d)
    return MEDResult(
        output=out,
        filter=f,
        delay_samples=d,
        kurtosis_history=np.asarray(kurt),
        n_iterations=it,
        converged=converged,
        valid_samples=(L - 1 - d, n - d),
    )
