"""From per-passage A→B intervals to a spall width with a 95 % interval and a resolvability verdict.

Width (Cui et al., JSV 364 (2016), Eq. 11 and 13): ``L = D·sin(ωc·T_AB/2)`` with ``D = Dp + Db`` and the
cage speed ``ωc = 2π·BPFO/nb`` taken from the *measured* fault frequency, which removes speed error and
cage slip from the width (:func:`simulator.bearing.cage_speed_from_bpfo`).

Combination: passages whose T_AB is a robust outlier (more than ``k`` scaled MADs from the median) are
dropped; the combined T_AB is the template fit corrected by the mean linear influence of the dropped
passages (what re-fitting the template without them gives to first order); its interval is a percentile
bootstrap over passages (Efron & Tibshirani 1993, ch. 13), widened in quadrature by a model-error floor.
A confident wrong width is the worst output, so the verdict is "resolvable" only when every check passes.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from simulator.bearing import angle_to_width, cage_speed_from_bpfo, get_bearing
from spall.errors import ParameterError

__all__ = ["WidthEstimate", "bootstrap_mean_ci", "estimate_width", "reject_outliers"]


def reject_outliers(values, *, k: float = 3.5) -> np.ndarray:
    """Inlier mask: ``|v − median| <= k·1.4826·MAD`` (all inliers when the MAD is 0)."""
    v = np.asarray(values, dtype=float)
    if k <= 0:
        raise ParameterError(f"k={k!r} must be > 0")
    med = np.median(v)
    mad = 1.4826 * np.median(np.abs(v - med))
    if mad == 0:
        return np.ones(v.size, bool)
    return np.abs(v - med) <= k * mad


def bootstrap_mean_ci(values, *, n_boot: int = 2000, level: float = 0.95, rng=None) -> tuple[float, float]:
    """Percentile bootstrap interval of the mean of ``values`` (resampling the values)."""
    v = np.asarray(values, dtype=float)
    if v.size < 2:
        raise ParameterError(f"bootstrap needs >= 2 values, got {v.size}")
    if not 0 < level < 1:
        raise ParameterError(f"level={level!r} must be in (0, 1)")
    gen = np.random.default_rng(rng)
    idx = gen.integers(0, v.size, size=(int(n_boot), v.size))
    means = v[idx].mean(axis=1)
    a = 0.5 * (1 - level)
    lo, hi = np.quantile(means, [a, 1 - a])
    return float(lo), float(hi)


@dataclass(frozen=True, kw_only=True)
class WidthEstimate:
    """Combined A→B interval, width and verdict (SI units; ``*_samples`` at the record's rate)."""

    t_ab_s: float
    t_ab_ci_s: tuple[float, float]
    t_ab_samples: float
    width_m: float | None
    width_ci_m: tuple[float, float] | None
    raw_width_m: float
    resolvable: bool
    min_resolvable_width_m: float
    cage_speed_rad_s: float
    n_used: int
    n_rejected: int
    inliers: np.ndarray
    verdict: str
    reasons: tuple[str, ...] = field(default=())

    def to_dict(self) -> dict:
        d = asdict(self)
        d["inliers"] = self.inliers.tolist()
        d["t_ab_ci_s"] = list(self.t_ab_ci_s)
        d["width_ci_m"] = None if self.width_ci_m is None else list(self.width_ci_m)
        d["reasons"] = list(self.reasons)
        return d


def estimate_width(events, *, bearing, fault_frequency_hz: float, n_bootstrap: int = 2000, seed=0,
                   level: float = 0.95, min_samples: float = 2.0, model_floor_samples: float = 0.1,
                   outlier_k: float = 3.5) -> WidthEstimate:
    """Combine the passages of an :class:`~diagnostics.events.EventAnalysis` into a width.

    Parameters
    ----------
    events : EventAnalysis
    bearing : str or BearingGeometry
    fault_frequency_hz : float
        Measured BPFO (the regression of passage times in ``events`` is the most precise value).
    n_bootstrap : int
        Bootstrap resamples over passages.
    seed : int, SeedSequence or Generator
    min_samples : float
        Resolution floor of T_AB in samples (spec: ~2 samples).
    model_floor_samples : float
        Model-error allowance (1σ, samples) added in quadrature to the bootstrap interval.
    """
    g = get_bearing(bearing)
    fs = events.fs_hz
    wc = float(cage_speed_from_bpfo(fault_frequency_hz, g))
    t_i = np.asarray(events.t_ab_s, dtype=float)
    keep = reject_outliers(t_i, k=outlier_k)
    if keep.sum() < 3:
        keep = np.ones(t_i.size, bool)
    # the template is the mean of all passages; remove the dropped ones to first order
    t_ab = float(events.template_t_ab_s + (t_i[keep].mean() - t_i.mean()))
    lo, hi = bootstrap_mean_ci(t_i[keep] - t_i[keep].mean() + t_ab, n_boot=n_bootstrap, level=level, rng=seed)
    z = 1.959963984540054
    floor = z * model_floor_samples / fs
    hw_lo = math.hypot(t_ab - lo, floor)
    hw_hi = math.hypot(hi - t_ab, floor)
    ci = (t_ab - hw_lo, t_ab + hw_hi)

    def width(t):
        return float(angle_to_width(wc * max(t, 0.0), g))

    raw_width = width(t_ab)
    min_width = width(min_samples / fs)
    reasons = []
    fit = events.fit
    pol = fit.polarity
    t_samples = t_ab * fs
    if t_samples < min_samples:
        reasons.append(f"T_AB = {t_samples:.2f} samples is below the {min_samples:g}-sample floor")
    if ci[0] * fs < 0.75 * min_samples:
        reasons.append(f"the interval reaches {ci[0] * fs:.2f} samples: A and B are not separated")
    if not pol * fit.jump_a < 0:
        reasons.append("the entry step is not downward")
    if not pol * fit.jump_b > 0:
        reasons.append("the exit step is not upward")
    if abs(fit.jump_b) <= abs(fit.jump_a):
        reasons.append("the exit step is not larger than the entry step")
    sign_share = float(np.mean((pol * events.jump_a[keep] < 0) & (pol * events.jump_b[keep] > 0)))
    if sign_share < 0.8:
        reasons.append(f"only {100 * sign_share:.0f} % of the passages show a down-step then an up-step")
    if min(fit.evidence_a, fit.evidence_b) < 16:
        reasons.append(f"weak steps (t² {fit.evidence_a:.1f} at A, {fit.evidence_b:.1f} at B, need 16)")
    if (ci[1] - ci[0]) > 0.5 * max(t_ab, 1e-300):
        reasons.append("the interval is wider than half the estimate")
    if events.secondary_events:
        reasons.append("other strong steps in each passage (a second defect?)")
    resolvable = not reasons
    if resolvable:
        w, wci = raw_width, (width(ci[0]), width(ci[1]))
        verdict = f"width {w * 1e3:.3f} mm (95 % interval {wci[0] * 1e3:.3f}–{wci[1] * 1e3:.3f} mm)"
    else:
        w, wci = None, None
        bound = max(min_width, width(ci[1])) if t_samples < 2 * min_samples else None
        if bound is not None:
            verdict = f"below resolution: L < {bound * 1e3:.2f} mm (" + "; ".join(reasons) + ")"
        else:
            verdict = "no width: A and B are not separable with confidence (" + "; ".join(reasons) + ")"
    return WidthEstimate(
        t_ab_s=t_ab, t_ab_ci_s=(float(ci[0]), float(ci[1])), t_ab_samples=t_samples, width_m=w,
        width_ci_m=wci, raw_width_m=raw_width, resolvable=resolvable, min_resolvable_width_m=min_width,
        cage_speed_rad_s=wc, n_used=int(keep.sum()), n_rejected=int((~keep).sum()), inliers=keep,
        verdict=verdict, reasons=tuple(reasons),
    )
