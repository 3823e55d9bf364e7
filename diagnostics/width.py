"""From per-passage A→B intervals to a spall width with a 95 % interval and a resolvability verdict.

Width (Cui et al., JSV 364 (2016), Eq. 11 and 13): ``L = D·sin(ωc·T_AB/2)`` with ``D = Dp + Db`` and the
cage speed ``ωc = 2π·BPFO/nb`` taken from the *measured* fault frequency, which removes speed error and
cage slip from the width (:func:`spall_core.bearing.cage_speed_from_bpfo`).

Combination: the event stage has already dropped outlying passages (robust MAD rule) and re-fitted the
template on the rest; T_AB is that fit, and its interval is the percentile interval of the re-fitted
bootstrap templates (Efron & Tibshirani 1993, ch. 13), widened in quadrature by a model-error floor
calibrated on noise-free simulations.

Verdicts (:mod:`diagnostics.verdicts`, every threshold in :class:`~diagnostics.verdicts.VerdictPolicy`):
a width with its interval only when every check passes (a confident wrong width is the worst output);
``below_resolution`` ("L < X mm") when the exit is clear and T_AB is only a few samples;
``not_separable`` (no bound) when the evidence does not separate A and B; ``no_width`` when the model
does not hold (a second defect, clipping next to the events, the events depending on a resonance
inversion, residual the two-step model cannot explain).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from diagnostics import _numeric
from diagnostics.events import reject_outliers
from diagnostics.events.impacts import FiniteBallMapping
from diagnostics.verdicts import Reason, VerdictPolicy, because, judge, verdict
from spall_core.bearing import angle_to_width, cage_speed_from_bpfo, get_bearing

__all__ = ["ENVELOPE_METHODS", "WidthEstimate", "estimate_width", "estimate_width_from_impacts",
           "reject_outliers"]

#: ``WidthEstimate.method`` of the envelope event path: the entry-onset reading or the echo carried T.
ENVELOPE_METHODS = ("impact_envelope", "impact_echo")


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
    verdict_code: str = ""
    reasons: tuple[Reason, ...] = field(default=())
    width_bound_m: float | None = None
    extent_rad: float | None = None
    extent_ci_rad: tuple[float, float] | None = None
    method: str = "step_template"

    def to_dict(self) -> dict:
        d = asdict(self)
        d["inliers"] = self.inliers.tolist()
        d["t_ab_ci_s"] = list(self.t_ab_ci_s)
        d["width_ci_m"] = None if self.width_ci_m is None else list(self.width_ci_m)
        d["reasons"] = [r.to_dict() for r in self.reasons]
        d["extent_ci_rad"] = None if self.extent_ci_rad is None else list(self.extent_ci_rad)
        return d


def estimate_width(
    events,
    *,
    bearing,
    fault_frequency_hz: float,
    level: float = 0.95,
    model_floor_samples: float = 0.1,
    model_floor_relative: float = 0.002,
    policy: VerdictPolicy | None = None,
    unreliable: tuple[Reason, ...] = (),
    finite_ball: FiniteBallMapping | None = None,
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
    model_floor_samples, model_floor_relative : float
        Model error (1σ) added in quadrature to the bootstrap interval: ``hypot(floor_samples,
        relative·T)``. Calibrated on noise-free simulations, where the passages agree exactly and the
        bootstrap alone would give a zero-width interval (largest error seen: 0.12 samples at 0.5 mm,
        0.4 % above 1 mm).
    policy : VerdictPolicy, optional
        Every threshold of the verdict (:mod:`diagnostics.verdicts`); default :class:`VerdictPolicy()`.
    unreliable : tuple of Reason
        Reasons from outside the event fit why its timing cannot be trusted (code ``clipping``: clipping
        next to the events). Any of them withholds the width *and* any bound on it.
    finite_ball : FiniteBallMapping, optional
        When given, a reading narrower than the ball can separate
        (:meth:`~diagnostics.events.impacts.FiniteBallMapping.separable_width_m`) gets no width and no
        bound (``ball_resolution``): on a real machine two steps that close are not the spall's entry
        and exit (measured: every step-template width of 690 records of the realistic simulation was
        such a reading, 0.12–0.16 mm for spalls of 0.35–0.99 mm); and the smallest resolvable width, so
        any "below resolution" bound, is at least that width (on the realistic simulation's
        sub-resolution spalls, bounds from the sample floor alone held the truth in 7 of 12).
    """
    policy = VerdictPolicy() if policy is None else policy
    g = get_bearing(bearing)
    fs = events.fs_hz
    wc = float(cage_speed_from_bpfo(fault_frequency_hz, g))
    keep = np.asarray(events.inliers, bool)
    t_ab = float(events.template_t_ab_s)
    # percentile interval of the re-fitted bootstrap templates, re-centred on the estimate
    boot = np.asarray(events.t_ab_bootstrap_s, float)
    a = 0.5 * (1 - level)
    q_lo, q_hi = np.quantile(boot, [a, 1 - a]) if boot.size >= 20 else (t_ab, t_ab)
    mid = _numeric.median(boot)
    lo, hi = t_ab - (mid - q_lo), t_ab + (q_hi - mid)
    z = float(_normal_quantile(0.5 + level / 2))
    floor = z * math.hypot(model_floor_samples, model_floor_relative * t_ab * fs) / fs
    ci = (t_ab - math.hypot(t_ab - lo, floor), t_ab + math.hypot(hi - t_ab, floor))

    def width(t):
        return float(angle_to_width(wc * min(max(t, 0.0), math.pi / wc), g))

    raw_width = width(t_ab)
    # what this record resolves: the sample floor, and no less than what the ball separates (a
    # "below resolution" bound beneath that would not hold on a real machine)
    floor_m = 0.0 if finite_ball is None else finite_ball.separable_width_m(g.ball_diameter_m / 2)
    min_width = max(width(policy.min_samples / fs), floor_m)
    t_samples = t_ab * fs
    reasons = judge(events, t_ab_s=t_ab, ci_s=ci, policy=policy, unreliable=unreliable)
    if finite_ball is not None and t_samples >= policy.min_samples:
        if raw_width < floor_m:
            reasons.append(Reason(code="ball_resolution", value=raw_width, limit=floor_m, detail=(
                f"the steps read {raw_width * 1e3:.2f} mm apart; a {g.ball_diameter_m * 1e3:.2f} mm ball "
                f"de-stresses and re-stresses over {floor_m * 500:.2f} mm at each edge, so entry and exit "
                f"steps exist only beyond {floor_m * 1e3:.2f} mm")))
    resolvable = not reasons
    w, wci = (raw_width, (width(ci[0]), width(ci[1]))) if resolvable else (None, None)
    bound = max(min_width, width(policy.bound_floor_factor * policy.min_samples / fs), width(ci[1]))
    code, sentence, bound = verdict(reasons, t_samples=t_samples, evidence_b=events.evidence_b, width_m=w,
                                    width_ci_m=wci, min_width_m=min_width, bound_m=bound, policy=policy)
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
        verdict=sentence,
        verdict_code=code,
        reasons=tuple(reasons),
        width_bound_m=bound,
        # Δφ = ωc·T_AB (Cui et al. 2016, Eq. 13), only beside a width
        extent_rad=wc * t_ab if resolvable else None,
        extent_ci_rad=(wc * ci[0], wc * ci[1]) if resolvable else None,
    )


def estimate_width_from_impacts(impacts, *, bearing, fault_frequency_hz: float, mapping=None,
                                unreliable: tuple[Reason, ...] = ()) -> WidthEstimate:
    """Width from the envelope event path (:func:`diagnostics.events.impacts.locate_impacts`).

    Two estimators read the same averaged passages: the **onset** reading (entry onset → exit impact,
    ``impacts.t_ab_s``) and the **echo** (the delay of the entry's echo in the envelope,
    ``impacts.echo``). Each interval becomes an angular extent through the finite-ball mapping
    (:class:`~diagnostics.events.impacts.FiniteBallMapping`: Δφ = ωc·T + c/R, c in the range of the
    reference the interval runs from; the onset reading's lower side also allows the exit group's
    rise), then ``L = D·sin(Δφ/2)``.

    * Both accepted: their extent intervals must overlap (else ``estimators_disagree``, no width);
      the narrower one carries the estimate and the other confirms it.
    * One accepted: it carries the estimate (``method`` ``impact_envelope`` for the onset reading,
      ``impact_echo`` for the echo).
    * Neither: the verdict is ``not_separable`` (events found, entry not separable) or ``too_noisy``
      (no events above the background), with no bound: an entry hidden in the exit's rise does not
      bound the width.

    A width longer than the ball is refused (``model_misfit``: the mapping's model), and clipping next
    to the events (``unreliable``) withholds any width.
    """
    mapping = FiniteBallMapping() if mapping is None else mapping
    g = get_bearing(bearing)
    fs = impacts.fs
    wc = float(cage_speed_from_bpfo(fault_frequency_hz, g))
    n = impacts.t_exit_s.size
    geometry = dict(cage_speed_rad_s=wc, ball_radius_m=g.ball_diameter_m / 2,
                    raceway_diameter_m=g.outer_race_diameter_m)
    nan2 = (float("nan"), float("nan"))
    onset = None  # (T, T interval, extent, extent interval)
    if impacts.t_ab_s is not None:
        ext, ext_ci = mapping.extent_rad(impacts.t_ab_s, impacts.t_ab_ci_s, exit_rise_s=impacts.exit_rise_s,
                                         **geometry)
        onset = (impacts.t_ab_s, impacts.t_ab_ci_s, ext, ext_ci)
    echo_ev = getattr(impacts, "echo", None)
    # a delay that only two disjoint bands support stands in for a refused onset reading where that
    # reading, refused or not, reads the same interval (``EchoEvents.corroborated``): a beat that two
    # bands share does not also make the onset reading's interval. Beside a separable onset reading
    # only a delay accepted on its own is a second, independent check.
    corroborated = echo_ev is not None and echo_ev.corroborated and not impacts.separable
    echo = None
    if echo_ev is not None and (echo_ev.accepted or corroborated):
        ext, ext_ci = mapping.extent_rad(echo_ev.t_s, echo_ev.t_ci_s, reference="echo", **geometry)
        echo = (echo_ev.t_s, echo_ev.t_ci_s, ext, ext_ci)
    reasons = list(unreliable)
    carried, method, how = onset, "impact_envelope", "from the entry onset to the exit impact"
    if corroborated:
        # the narrower of the two agreeing intervals carries the estimate
        carried, method = min((onset, "impact_envelope"), (echo, "impact_echo"),
                              key=lambda c: c[0][3][1] - c[0][3][0])
        how = "from the echo delay and the entry onset, which agree"
    elif impacts.separable and echo is not None:
        (_, _, _, (lo1, hi1)), (_, _, _, (lo2, hi2)) = onset, echo
        if lo1 > hi2 or lo2 > hi1:
            reasons.append(Reason(
                code="estimators_disagree", value=math.degrees(echo[2] - onset[2]), limit=None,
                detail=(f"the entry onset reads {math.degrees(onset[2]):.2f}° "
                        f"({math.degrees(lo1):.2f}–{math.degrees(hi1):.2f}°), the echo "
                        f"{math.degrees(echo[2]):.2f}° ({math.degrees(lo2):.2f}–{math.degrees(hi2):.2f}°)")))
        elif hi2 - lo2 < hi1 - lo1:
            carried, method = echo, "impact_echo"
            how = "from the echo delay of entry and exit; the onset agrees"
        else:
            how += "; the echo agrees"
    elif echo is not None:
        carried, method, how = echo, "impact_echo", "from the echo delay of entry and exit"
    elif impacts.refusal_code is not None:
        reasons.insert(0, Reason(code=impacts.refusal_code, value=None, limit=None, detail=impacts.reason))
    t_ab, ci, extent, extent_ci = carried if carried is not None else (float("nan"), nan2, None, None)
    raw = float(angle_to_width(extent, g)) if extent is not None else float("nan")
    if not reasons and raw > g.ball_diameter_m:
        # the finite-ball mapping holds for a spall shorter than the ball (the ball bridges a longer
        # one and rolls on its floor): two events this far apart are of another origin (the balls'
        # entry into and exit from the load zone, two defects)
        reasons.append(Reason(code="model_misfit", value=raw, limit=g.ball_diameter_m,
                              detail=f"the entry-to-exit interval spans {raw * 1e3:.2f} mm, more than the "
                                     f"ball's diameter {g.ball_diameter_m * 1e3:.2f} mm: outside the "
                                     f"finite-ball model"))
    resolvable = not reasons
    w = raw if resolvable else None
    wci = ((float(angle_to_width(extent_ci[0], g)), float(angle_to_width(extent_ci[1], g)))
           if resolvable else None)
    if resolvable:
        code = "width"
        sentence = (f"width {w * 1e3:.3f} mm (95 % interval {wci[0] * 1e3:.3f}–{wci[1] * 1e3:.3f} mm; "
                    f"extent {math.degrees(extent):.2f}°, {how})")
    elif any(not r.separation for r in reasons):
        code, sentence = "no_width", "No width: " + because(reasons)
    else:
        code = reasons[0].code
        sentence = "No width: " + because(reasons)
    return WidthEstimate(
        t_ab_s=t_ab, t_ab_ci_s=(float(ci[0]), float(ci[1])), t_ab_samples=t_ab * fs, width_m=w,
        width_ci_m=wci, raw_width_m=raw, resolvable=resolvable, min_resolvable_width_m=float("nan"),
        cage_speed_rad_s=wc, n_used=n, n_rejected=0, inliers=np.ones(n, bool), verdict=sentence,
        verdict_code=code, reasons=tuple(reasons), width_bound_m=None,
        # the extent only beside a width, as for the step template
        extent_rad=extent if resolvable else None,
        extent_ci_rad=(float(extent_ci[0]), float(extent_ci[1])) if resolvable else None,
        method=method,
    )


def _normal_quantile(p: float) -> float:
    from scipy.special import ndtri

    return float(ndtri(p))
