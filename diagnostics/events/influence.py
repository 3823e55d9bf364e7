"""Step 5 — per-passage influence: each passage's A and B, and the evidence of each step.

Each passage's A and B follow from the linear influence of its samples on the template fit (the
delta method: ``dθ = pinv(J)·(w − model)``). Evidence of each step is measured along the pulse from
the passages' scatter: the noise is band-limited like the pulse, so a pulse-shaped fit captures far
more of it than white noise of the same variance would.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from diagnostics import _numeric
from diagnostics.events.fit import TwoEventFit, _pair_columns
from spall_core.errors import ParameterError

__all__ = ["Influence", "passage_influence", "reject_outliers"]


@dataclass(frozen=True, kw_only=True, eq=False)
class Influence:
    """Per passage: A and B (template samples) and the step heights; the evidence of each step."""

    t_a: np.ndarray
    t_b: np.ndarray
    jump_a: np.ndarray
    jump_b: np.ndarray
    evidence_a: float
    evidence_b: float


def passage_influence(fit: TwoEventFit) -> Influence:
    """The delta-method reading of every passage of ``fit`` and the evidence of A and B."""
    w_lo, w_hi = fit.window
    nn = np.arange(w_lo, w_hi, dtype=float)
    pulse, t_a, t_b, amp_a, amp_b = fit.pulse, fit.t_a, fit.t_b, fit.amp_a, fit.amp_b
    design, slope_a, slope_b = _pair_columns(pulse, nn, t_a, t_b)
    jac = np.column_stack([design, -amp_a * slope_a, -amp_b * slope_b])
    model = design @ fit.coef
    seg = fit.windows[:, w_lo:w_hi]
    delta = (seg - model) @ np.linalg.pinv(jac).T
    n_pass = seg.shape[0]
    p_b = np.ascontiguousarray(design[:, 1])
    p_norm = float(np.sqrt(p_b @ p_b))
    proj = (seg - seg.mean(axis=0)) @ (p_b / p_norm)
    pulse_noise = float(np.std(proj, ddof=1) / math.sqrt(n_pass)) if n_pass > 1 else 0.0
    p_a = np.ascontiguousarray(design[:, 0])
    if pulse_noise > 0:
        evidence_a = float(abs(amp_a) * np.sqrt(p_a @ p_a) / pulse_noise)
        evidence_b = float(abs(amp_b) * p_norm / pulse_noise)
    else:
        evidence_a = evidence_b = math.inf
    return Influence(t_a=t_a + delta[:, 2], t_b=t_b + delta[:, 3], jump_a=amp_a + delta[:, 0],
                     jump_b=amp_b + delta[:, 1], evidence_a=evidence_a, evidence_b=evidence_b)


def reject_outliers(values, *, k: float = 3.5) -> np.ndarray:
    """Inlier mask: ``|v − median| <= k·1.4826·MAD`` (all inliers when the MAD is 0)."""
    v = np.asarray(values, dtype=float)
    if k <= 0:
        raise ParameterError(f"k={k!r} must be > 0")
    med = _numeric.median(v)
    mad = 1.4826 * _numeric.median(np.abs(v - med))
    if mad == 0:
        return np.ones(v.size, bool)
    return np.abs(v - med) <= k * mad
