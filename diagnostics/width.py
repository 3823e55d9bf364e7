"""From per-passage A→B intervals to a spall width with a 95 % interval and a resolvability verdict.

Width (Cui et al., JSV 364 (2016), Eq. 11 and 13): ``L = D·sin(ωc·T_AB/2)`` with ``D = Dp + Db`` and the
cage speed ``ωc = 2π·BPFO/nb`` taken from the *measured* fault frequency, which removes speed error and
cage slip from the width (:func:`spall_core.bearing.cage_speed_from_bpfo`).

Combination: the event stage has already dropped outlying passages (robust MAD rule) and re-fitted the
template on the rest; T_AB is that fit, and its interval is the percentile interval of the re-fitted
bootstrap templates (Efron & Tibshirani 1993, ch. 13), widened in quadrature by a model-error floor
calibrated on noise-free simulations.

Verdicts: a width with its interval only when every check passes (a confident wrong width is the worst
output); "below resolution: L < X mm" when the exit is clear and T_AB is only a few samples; "below
resolution: entry and exit not separable" (no bound) when the evidence does not separate them; "no
width" when the model does not hold (a second defect, clipping next to the events, the events
depending on a resonance inversion, residual the two-step model cannot explain).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from diagnostics.events import reject_outliers
from spall_core.bearing import angle_to_width, cage_speed_from_bpfo, get_bearing

__all__ = ["WidthEstimate", "estimate_width", "reject_outliers"]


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
    width_bound_m: float | None = None

    def to_dict(self) -> dict:
        d = asdict(self)
        d["inliers"] = self.inliers.tolist()
        d["t_ab_ci_s"] = list(self.t_ab_ci_s)
        d["width_ci_m"] = None if self.width_ci_m is None else list(self.width_ci_m)
        d["reasons"] = list(self.reasons)
        return d


def estimate_width(
    events,
    *,
    bearing,
    fault_frequency_hz: float,
    level: float = 0.95,
    min_samples: float = 2.0,
    model_floor_samples: float = 0.1,
    model_floor_relative: float = 0.002,
    min_evidence: tuple[float, float] = (2.0, 6.0),
    max_relative_interval: float = 0.3,
    unreliable: tuple[str, ...] = (),
) -> WidthEstimate:
    """Combine the passages of an :class:`~diagnostics.events.EventAnalysis` into a width.

    Parameters
    ----------
    events : EventAnalysis
    bearing : str or BearingGeometry
    fault_frequency_hz : float
        Measured BPFO, Hz (the regression of passage times in ``events`` is the most precise value).
    level : float
        Confidence level of the interval.
    min_samples : float
        Resolution floor of T_AB in samples (spec: ~2 samples).
    model_floor_samples, model_floor_relative : float
        Model error (1σ) added in quadrature to the bootstrap interval: ``hypot(floor_samples,
        relative·T)``. Calibrated on noise-free simulations, where the passages agree exactly and the
        bootstrap alone would give a zero-width interval (largest error seen: 0.12 samples at 0.5 mm,
        0.4 % above 1 mm).
    min_evidence : (float, float)
        Smallest evidence (pulse amplitude over the noise along the pulse, see
        :class:`~diagnostics.events.EventAnalysis`) of the entry and of the exit step for a width. The
        entry is also located by the broadband onset of the passage, so it needs less than the exit;
        calibrated on simulations at 0 and −5 dB, where below these values the events were wrong.
    max_relative_interval : float
        Widest interval, relative to T_AB, for a width.
    unreliable : tuple of str
        Reasons from outside the event fit why its timing cannot be trusted (e.g. clipping next to the
        events). Any of them withholds the width *and* any bound on it.
    """
    g = get_bearing(bearing)
    fs = events.fs_hz
    wc = float(cage_speed_from_bpfo(fault_frequency_hz, g))
    keep = np.asarray(events.inliers, bool)
    t_ab = float(events.template_t_ab_s)
    # percentile interval of the re-fitted bootstrap templates, re-centred on the estimate
    boot = np.asarray(events.t_ab_bootstrap_s, float)
    a = 0.5 * (1 - level)
    q_lo, q_hi = np.quantile(boot, [a, 1 - a]) if boot.size >= 20 else (t_ab, t_ab)
    lo, hi = t_ab - (np.median(boot) - q_lo), t_ab + (q_hi - np.median(boot))
    z = float(_normal_quantile(0.5 + level / 2))
    floor = z * math.hypot(model_floor_samples, model_floor_relative * t_ab * fs) / fs
    ci = (t_ab - math.hypot(t_ab - lo, floor), t_ab + math.hypot(hi - t_ab, floor))

    def width(t):
        return float(angle_to_width(wc * min(max(t, 0.0), math.pi / wc), g))

    raw_width = width(t_ab)
    min_width = width(min_samples / fs)
    t_samples = t_ab * fs
    # reasons of two kinds: the record does not separate A from B (a resolution verdict is honest),
    # or the model does not hold / the timing is compromised (no statement about the width at all)
    separation, inadequate = [], list(unreliable)
    if t_samples < min_samples:
        separation.append(f"T_AB = {t_samples:.2f} samples is below the {min_samples:g}-sample floor")
    if ci[0] * fs < 1.0:
        separation.append(f"the interval reaches {ci[0] * fs:.2f} samples: A and B are not separated")
    if events.evidence_a < min_evidence[0] or events.evidence_b < min_evidence[1]:
        separation.append(
            f"weak steps (evidence {events.evidence_a:.1f} at A, {events.evidence_b:.1f} at B; "
            f"need {min_evidence[0]:g} and {min_evidence[1]:g})"
        )
    if abs(events.onset_offset_samples) > 1.5:
        separation.append(
            f"the fitted entry lies {events.onset_offset_samples:+.1f} samples from the broadband "
            "onset of the passage"
        )
    if abs(events.template_jump_b) < 0.8 * abs(events.template_jump_a):
        separation.append("the exit step is not larger than the entry step")
    if events.resonance is not None:
        # the inverse filter leaves a short ringing residue: events closer than 1.5 periods of the
        # inverted resonance overlap in it
        period = fs / events.resonance["frequency_hz"]
        if t_samples < 1.5 * period:
            separation.append(f"T_AB = {t_samples:.1f} samples is within 1.5 periods of the inverted "
                              f"{events.resonance['frequency_hz']:.0f} Hz resonance")
    if (ci[1] - ci[0]) > max_relative_interval * max(t_ab, 1e-300):
        separation.append(f"the interval is wider than {100 * max_relative_interval:.0f} % of the estimate")
    if keep.mean() < 0.6:
        inadequate.append(f"only {100 * keep.mean():.0f} % of the passages agree")
    cand = events.resonance_candidate
    # the two readings (resonance inverted or not) disagree, and the chosen one does not explain the
    # passage clearly better (by 5 % of its energy): the events depend on a guess
    unclear = (events.alternative_fit_residual is None
               or events.alternative_fit_residual - events.fit_residual < 0.05)
    if (cand is not None and events.alternative_t_ab_s is not None and cand["q"] >= 7 and cand["ratio"] >= 8
            and abs(events.alternative_t_ab_s - t_ab) * fs > max(0.5, 0.03 * t_samples) and unclear):
        inadequate.append(f"the events depend on inverting the resonance at {cand['frequency_hz']:.0f} Hz "
                          f"(T_AB {t_samples:.2f} vs {events.alternative_t_ab_s * fs:.2f} samples)")
    if events.fit_residual > 0.03:
        inadequate.append(f"the two-step model leaves {100 * events.fit_residual:.0f} % of the passage "
                          "unexplained")
    if events.secondary_events:
        inadequate.append("other strong steps in each passage (a second defect?)")
    reasons = separation + inadequate
    resolvable = not reasons
    bound = None
    w, wci = None, None
    if resolvable:
        w, wci = raw_width, (width(ci[0]), width(ci[1]))
        verdict = f"width {w * 1e3:.3f} mm (95 % interval {wci[0] * 1e3:.3f}–{wci[1] * 1e3:.3f} mm)"
    elif inadequate:
        verdict = "no width: " + "; ".join(reasons)
    elif t_samples < 2 * min_samples and events.evidence_b >= min_evidence[1]:
        # a clear exit and an interval of at most a few samples: the spall is narrower than this
        bound = max(min_width, width(ci[1]))
        verdict = f"below resolution: L < {bound * 1e3:.2f} mm (" + "; ".join(reasons) + ")"
    else:
        verdict = (
            "below resolution: entry and exit not separable (" + "; ".join(reasons) + "); the "
            f"smallest width this record could resolve is {min_width * 1e3:.2f} mm"
        )
    return WidthEstimate(
        t_ab_s=t_ab,
        t_ab_ci_s=(float(ci[0]), float(ci[1])),
        t_ab_samples=t_samples,
        width_m=w,
        width_ci_m=wci,
        raw_width_m=raw_width,
        resolvable=resolvable,
        min_resolvable_width_m=min_width,
        cage_speed_rad_s=wc,
        n_used=int(keep.sum()),
        n_rejected=int((~keep).sum()),
        inliers=keep,
        verdict=verdict,
        reasons=tuple(reasons),
        width_bound_m=bound,
    )


def _normal_quantile(p: float) -> float:
    from scipy.special import ndtri

    return float(ndtri(p))
