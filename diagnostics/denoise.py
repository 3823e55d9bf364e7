"""Wavelet denoising with the classical threshold rules, shift-invariant.

Rules (Donoho & Johnstone, Biometrika 81 (1994) 425–455; JASA 90 (1995) 1200–1224;
Chang, Yu & Vetterli, IEEE TIP 9 (2000) 1532–1546):

* ``universal`` (VisuShrink): ``λ = σ·sqrt(2 ln n)``.
* ``sure`` (SureShrink, hybrid): per level, the threshold minimising Stein's unbiased risk
  estimate for soft thresholding, replaced by the universal threshold when the level is sparse
  (``(Σ w²/σ² − m)/m ≤ log2(m)^{3/2}/sqrt(m)``).
* ``bayes`` (BayesShrink): per level ``λ = σ²/σ_x`` with ``σ_x = sqrt(max(var(w) − σ², 0))``
  (all coefficients removed when ``σ_x = 0``).

Noise σ is the MAD of the finest detail coefficients / 0.6745. Thresholding in the ordinary
(decimated) DWT depends on where the signal falls on the dyadic grid, which moves edges; here the
stationary (undecimated) transform ``pywt.swt`` is used — equivalent to averaging over all cycle
spins (Coifman & Donoho 1995) — so the result commutes with time shifts and an edge keeps its time.
"""

from __future__ import annotations

import logging
import math

import numpy as np
import pywt

from diagnostics._checks import as_signal
from spall_core.errors import ParameterError

__all__ = ["RULES", "THRESHOLD_MODES", "noise_sigma", "wavelet_denoise"]

log = logging.getLogger(__name__)

_MAD_TO_SIGMA = 0.6744897501960817  # Φ⁻¹(3/4)


def noise_sigma(finest_detail) -> float:
    """Robust noise σ = median(|w|)/0.6745 of the finest detail coefficients (Donoho & Johnstone 1994)."""
    return float(np.median(np.abs(finest_detail)) / _MAD_TO_SIGMA)


def _universal(w, sigma, n):
    return sigma * math.sqrt(2.0 * math.log(n))


def _sure_min(w, sigma):
    """SURE-minimising soft threshold (Donoho & Johnstone 1995, Eq. 12), vectorised over candidates."""
    a = np.sort((w / sigma) ** 2)
    m = a.size
    k = np.arange(m)
    risk = m - 2.0 * (k + 1) + np.cumsum(a) + (m - k - 1) * a
    return sigma * math.sqrt(a[int(np.argmin(risk))])


def _sure(w, sigma, n):
    m = w.size
    lam_u = sigma * math.sqrt(2.0 * math.log(m))
    eta = (np.sum((w / sigma) ** 2) - m) / m
    if eta <= math.log2(m) ** 1.5 / math.sqrt(m):  # sparse level: SURE is unreliable, use universal
        return lam_u
    return min(_sure_min(w, sigma), lam_u)


def _bayes(w, sigma, n):
    sx2 = max(float(np.mean(w * w)) - sigma * sigma, 0.0)
    if sx2 == 0.0:
        return float(np.max(np.abs(w)))
    return sigma * sigma / math.sqrt(sx2)


#: threshold rules: name -> function(coefficients of one level, sigma, n_samples) -> λ
RULES = {"bayes": _bayes, "sure": _sure, "universal": _universal}
#: thresholding modes (pywt.threshold)
THRESHOLD_MODES = {"hard": "hard", "soft": "soft"}


def _pick(table: dict, key, what: str):
    try:
        return table[key]
    except (KeyError, TypeError):
        raise ParameterError(
            f"{what}={key!r} is not valid; choose one of {', '.join(sorted(table))}"
        ) from None


def wavelet_denoise(x, *, wavelet: str = "sym8", rule: str = "universal", mode: str = "soft", level=None):
    """Shift-invariant wavelet-threshold denoising (stationary wavelet transform).

    Parameters
    ----------
    x : array_like, shape (n,), n >= 16
    wavelet : str
        Any discrete PyWavelets wavelet (``pywt.wavelist(kind="discrete")``), e.g. "sym8", "db4".
    rule : {"universal", "sure", "bayes"}
        Threshold rule (module docstring).
    mode : {"soft", "hard"}
        Thresholding non-linearity.
    level : int, optional
        Decomposition depth, in [1, dwt_max_level]. Default ``min(dwt_max_level(n), 5)``: the
        finest five octaves (for 15,360 Hz, 240–7680 Hz) are thresholded, coarser content is
        kept as is.

    Returns
    -------
    ndarray, shape (n,), float64
        Same unit as ``x``. Commutes with time shifts (away from the edges), with gain
        (``denoise(g·x) = g·denoise(x)``) and with DC offsets (the approximation is not thresholded).

    Raises
    ------
    ParameterError
        Unknown wavelet/rule/mode (the message lists the valid keys) or bad level.

    Notes
    -----
    The record is extended symmetrically to a multiple of ``2^level`` plus a margin of half the
    longest filter support at the coarsest level, transformed (``pywt.swt``, ``norm=False``: the
    equivalent filters have unit norm, so white noise of variance σ² gives detail variance σ² at
    every level and one σ serves all levels), thresholded level by level, inverted and cropped.
    """
    rule_fn = _pick(RULES, rule, "rule")
    thr_mode = _pick(THRESHOLD_MODES, mode, "mode")
    try:
        wav = pywt.Wavelet(wavelet)
    except (ValueError, TypeError):
        raise ParameterError(
            f"wavelet={wavelet!r} is not a discrete PyWavelets wavelet (e.g. 'sym8', 'db4'; "
            "see pywt.wavelist(kind='discrete'))"
        ) from None
    x = as_signal(x, min_samples=16)
    n = x.size
    max_level = pywt.dwt_max_level(n, wav.dec_len)
    if max_level < 1:
        raise ParameterError(
            f"x has {n} samples, too few for wavelet {wavelet!r} (filter length {wav.dec_len})"
        )
    if level is None:
        level = min(max_level, 5)
    if isinstance(level, bool) or not isinstance(level, int | np.integer) or not 1 <= level <= max_level:
        raise ParameterError(
            f"level={level!r} must be an int in [1, {max_level}] for {n} samples and {wavelet!r}"
        )
    level = int(level)
    block = 2**level
    margin = min(n - 1, (wav.dec_len - 1) * 2 ** (level - 1))
    total = -(-(n + 2 * margin) // block) * block
    left = margin
    right = total - n - left
    xp = (
        np.pad(x, (left, right), mode="symmetric")
        if right <= n - 1
        else np.pad(x, (left, right), mode="reflect")
    )
    coeffs = pywt.swt(xp, wav, level=level, trim_approx=True, norm=False)
    # coeffs = [cA_level, cD_level, ..., cD_1]
    core = slice(left, left + n)
    sigma = noise_sigma(coeffs[-1][core])
    if sigma == 0.0:
        log.debug("noise sigma is 0 (noise-free or quantised input); nothing to threshold")
        return np.array(x, dtype=np.float64)
    out = [coeffs[0]]
    for d in coeffs[1:]:
        lam = rule_fn(d[core], sigma, n)
        out.append(pywt.threshold(d, lam, mode=thr_mode))
    y = pywt.iswt(out, wav, norm=False)
    return np.ascontiguousarray(y[core], dtype=np.float64)
