"""The verdict policy: every reason a width is withheld, its code, its threshold and its sentence.

One declarative table (:class:`VerdictPolicy`) holds every threshold the width stage judges by;
:func:`judge` turns the measured quantities into :class:`Reason` objects (``code``, ``value``,
``limit``) and :func:`verdict` into one verdict: its code and a sentence that leads with what the
user needs — the width, or in plain words why there is none — and gives the technical reason after.

Reasons come in two kinds. *Separation* reasons say the record does not separate A from B; an honest
resolution statement ("below resolution: L < X mm" or "not separable") is still possible. *Model*
reasons say the two-step model does not hold or the timing is compromised; then nothing is said
about the width at all.

Verdict codes: ``width``, ``below_resolution`` (an upper bound), ``not_separable`` (no bound),
``no_width`` (a model reason), and, from the pipeline, ``no_fault``, ``not_outer_race``,
``events_not_found``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from spall_core.errors import ParameterError
from spall_core.jsonsafe import json_safe

__all__ = ["MODEL_CODES", "SEPARATION_CODES", "VERDICT_CODES", "Reason", "VerdictPolicy", "because", "judge",
           "verdict"]

#: Reasons that leave a resolution statement possible (the record does not separate A and B).
SEPARATION_CODES = ("below_resolution", "not_separable", "too_noisy", "entry_off_onset", "exit_not_larger",
                    "entry_too_weak", "no_entry_event", "ball_resolution",
                    "resonance_overlap", "too_uncertain")
#: Reasons that withhold any statement about the width (the model does not hold).
MODEL_CODES = ("clipping", "passages_disagree", "resonance_dependence", "model_misfit", "second_defect",
               "estimators_disagree")
VERDICT_CODES = ("width", "below_resolution", "not_separable", "no_width", "no_fault", "not_outer_race",
                 "events_not_found")


@dataclass(frozen=True, kw_only=True)
class Reason:
    """Why a width is withheld: a code, the measured value and the limit it broke (units in ``detail``)."""

    code: str
    value: float | None
    limit: float | None
    detail: str

    def __post_init__(self):
        if self.code not in SEPARATION_CODES + MODEL_CODES:
            known = SEPARATION_CODES + MODEL_CODES
            raise ParameterError(f"unknown reason code {self.code!r}; one of {known}")

    @property
    def separation(self) -> bool:
        return self.code in SEPARATION_CODES

    def to_dict(self) -> dict:
        """``{code, value, limit}`` (strict JSON: see :func:`spall_core.jsonsafe.json_safe`)."""
        return json_safe({"code": self.code, "value": None if self.value is None else float(self.value),
                          "limit": None if self.limit is None else float(self.limit)})


@dataclass(frozen=True, kw_only=True)
class VerdictPolicy:
    """Every threshold of the width verdict, in one place.

    Parameters
    ----------
    min_samples : float
        ``below_resolution``: resolution floor of T_AB, samples. The spec's ~2 samples is the floor of
        a *timing* of two known events; deciding that there are two events needs more: the timing
        pulse has side lobes ~4 samples out, and for spalls whose entry and exit lie within a few
        samples the two-pulse fit reads the merged pulse as two events further apart: spalls of
        0.05–0.2 mm (T ≤ 1.4 samples) read as 4.0–4.7 samples (a cluster of confident widths in
        ``datasets/honesty.toml`` under a 4-sample floor), 0.45 mm (2.7 samples) as 5.05, 0.5 mm
        (4.5 samples) as 5.2 (both confident wrong widths under a 5-sample floor). 6 samples is above
        all of them; the 1 mm spalls at 1800 rpm (6.0 samples) read 6.2 and keep their widths.
    min_separation_samples : float
        ``not_separable``: the lower end of T_AB's interval must stay above this many samples.
    min_evidence : (float, float)
        ``too_noisy``: smallest evidence (pulse amplitude over the noise along the pulse) of the entry
        and of the exit step. The entry is also located by the broadband onset of the passage, so it
        needs less; calibrated on simulations at 0 and −5 dB, where below these values the events were
        wrong.
    max_onset_offset_samples : float
        ``entry_off_onset``: the fitted entry may lie at most this far from the broadband onset (the
        fine entry grid spans ±1.5 samples around it: at its edge the fit has left the onset).
    max_exit_to_entry : float
        ``entry_too_weak``: the exit step may be at most this many times the entry step. Physically
        2.5–3 (the re-loading ball also takes back the load the others carried); measured on
        ``datasets/benchmark.toml`` widths of 1–5 mm: 1.4–5.8 (the most at 1 mm, 1800 rpm). A much
        weaker "entry" is a feature of the passage that is not the ball unloading (a
        varying-compliance kink, a side lobe of a merged sub-resolution pair): honesty-set false
        widths had ratios up to 170.
    min_entry_activity : float
        ``no_entry_event``: the raw averaged passage at the fitted entry must carry at least this
        many times the mean square of the stretch before it
        (:func:`diagnostics.events.activity.entry_activity`: ≈ 1 when nothing happens at A). The
        timing signal's pulse has side lobes, so a single event — a sub-resolution spall, a
        varying-compliance kink — offers the fit an "entry" a few samples before it where the raw
        passage is quiet. Measured: 1st percentile 20 on the 446 widths of 0.5–5 mm spalls in
        ``datasets/benchmark.toml``; 0.95–7.2 on 9 of the 10 confident wrong widths of
        ``datasets/honesty.toml`` (0.02–0.3 mm). A record failing it gets no "below resolution"
        bound either: it shows one event, and where its entry lies is not known.
    entry_activity_min_samples : float
        ``no_entry_event`` is judged only from this T_AB up (samples): the entry window (A − 1 to
        A + 3) must lie before B.
    min_exit_to_entry : float
        ``exit_not_larger``: the exit step must be at least this share of the entry step (physically
        2.5–3 times larger; 0.8 leaves room for noise).
    resonance_guard_periods : float
        ``resonance_overlap``: events closer than this many periods of an inverted resonance overlap
        in the short ringing residue the inverse filter leaves.
    max_relative_interval : float
        ``too_uncertain``: widest 95 % interval, relative to T_AB, for a width.
    min_inlier_share : float
        ``passages_disagree``: share of passages whose T_AB agrees with the others.
    dependence_q_min, dependence_ratio_min : float
        ``resonance_dependence``: only a clear resonance candidate (quality factor, peak over the band
        median) makes the two readings a real alternative.
    dependence_shift_samples, dependence_shift_relative : float
        ... and only a change of T_AB larger than ``max(samples, relative·T_AB)`` between them.
    dependence_clear_margin : float
        ... unless the chosen reading explains the passage clearly better (by this share of its energy).
    max_fit_residual : float
        ``model_misfit``: share of the passage the two-step model may leave unexplained beyond noise.
    bound_max_factor : float
        A resolution bound ``L < X`` is stated only when T_AB is below ``bound_max_factor·min_samples``
        and the exit is clear; otherwise "not separable" without a bound. 1: "below resolution" only
        below the floor itself (a 1 mm spall refused for another reason is not "below resolution").
    bound_floor_factor : float
        The bound X is at least the width of ``bound_floor_factor·min_samples``: near the floor a
        spall still reads as one event now and then (``datasets/benchmark.toml``: spalls of 6.0,
        7.2 and 7.8 samples were bounded by the 6-sample width in 8, 1 and 1 of 36 records; none from
        9 samples), so a bound at the floor itself missed them; 1.5 (9 samples) holds them.
    bound_min_exit_evidence : float
        A bound needs an exit this clear (evidence): a spall's entry step is at least a quarter of its
        exit step (exit/entry ratios 1.4–5.8 measured, see ``max_exit_to_entry``), so an exit of 8
        means a separate entry would have cleared its own threshold (``min_evidence[0]`` = 2); below
        it the spall may be large and hidden (a 3.5 mm spall at −5 dB, exit evidence 7.8, had been
        told "L < 0.83 mm").
    """

    min_samples: float = 6.0
    min_separation_samples: float = 1.0
    min_evidence: tuple[float, float] = (2.0, 6.0)
    max_onset_offset_samples: float = 1.5
    min_exit_to_entry: float = 0.8
    max_exit_to_entry: float = 6.0
    min_entry_activity: float = 10.0
    entry_activity_min_samples: float = 3.0
    resonance_guard_periods: float = 1.5
    max_relative_interval: float = 0.3
    min_inlier_share: float = 0.6
    dependence_q_min: float = 7.0
    dependence_ratio_min: float = 8.0
    dependence_shift_samples: float = 0.5
    dependence_shift_relative: float = 0.03
    dependence_clear_margin: float = 0.05
    max_fit_residual: float = 0.03
    bound_max_factor: float = 1.0
    bound_floor_factor: float = 1.5
    bound_min_exit_evidence: float = 8.0

    def __post_init__(self):
        try:
            ev_a, ev_b = self.min_evidence
        except (TypeError, ValueError):
            raise ParameterError(f"min_evidence={self.min_evidence!r} must be a pair (entry, exit)") from None
        values = {k: v for k, v in asdict(self).items() if k != "min_evidence"}
        values.update({"min_evidence[0]": ev_a, "min_evidence[1]": ev_b})
        for name, v in values.items():
            if isinstance(v, bool) or not isinstance(v, int | float) or not (math.isfinite(v) and v >= 0):
                raise ParameterError(f"VerdictPolicy {name}={v!r} must be a finite number >= 0")
        if self.min_samples <= 0:
            raise ParameterError(f"VerdictPolicy min_samples={self.min_samples!r} must be > 0 (samples)")

    def to_dict(self) -> dict:
        return asdict(self)


def judge(events, *, t_ab_s, ci_s, policy: VerdictPolicy, unreliable=()) -> list[Reason]:
    """Every reason a width of ``events`` (an :class:`~diagnostics.events.EventAnalysis`) is withheld.

    ``t_ab_s`` and ``ci_s`` are the combined T_AB and its interval; ``unreliable`` are reasons from
    outside the event fit (clipping next to the events). Separation reasons first, then model ones.
    """
    p = policy
    fs = events.fs_hz
    t_samples = t_ab_s * fs
    sep, model = [], list(unreliable)
    if t_samples < p.min_samples:
        sep.append(Reason(code="below_resolution", value=t_samples, limit=p.min_samples,
                          detail=f"T_AB = {t_samples:.2f} samples is below the "
                                 f"{p.min_samples:g}-sample floor"))
    if ci_s[0] * fs < p.min_separation_samples:
        sep.append(Reason(code="not_separable", value=ci_s[0] * fs, limit=p.min_separation_samples,
                          detail=f"the interval reaches {ci_s[0] * fs:.2f} samples: "
                                 "A and B are not separated"))
    ev_a, ev_b = events.evidence_a, events.evidence_b
    if ev_a < p.min_evidence[0] or ev_b < p.min_evidence[1]:
        # the value is the weaker step's share of its limit (1 = just enough)
        share = min(ev_a / p.min_evidence[0] if p.min_evidence[0] else math.inf,
                    ev_b / p.min_evidence[1] if p.min_evidence[1] else math.inf)
        sep.append(Reason(code="too_noisy", value=share, limit=1.0,
                          detail=f"weak steps: evidence {ev_a:.1f} at A, {ev_b:.1f} at B; "
                                 f"need {p.min_evidence[0]:g} and {p.min_evidence[1]:g}"))
    offset = events.onset_offset_samples
    if abs(offset) > p.max_onset_offset_samples:
        sep.append(Reason(code="entry_off_onset", value=offset, limit=p.max_onset_offset_samples,
                          detail=f"the fitted entry lies {offset:+.1f} samples from the broadband onset "
                                 "of the passage"))
    ja, jb = abs(events.template_jump_a), abs(events.template_jump_b)
    if jb > p.max_exit_to_entry * ja:
        sep.append(Reason(code="entry_too_weak", value=jb / ja, limit=p.max_exit_to_entry,
                          detail=f"exit/entry step ratio {jb / ja:.1f}, at most {p.max_exit_to_entry:g}"))
    act = events.entry_activity
    # the entry window needs room before B (closer, A and B are one pulse and the rule says nothing)
    if t_samples >= p.entry_activity_min_samples and not act >= p.min_entry_activity:  # nan fails too
        sep.append(Reason(code="no_entry_event", value=act, limit=p.min_entry_activity,
                          detail=f"the raw passage at the fitted entry carries {act:.1f}× the mean square "
                                 f"of the stretch before it; need {p.min_entry_activity:g}×"))
    if jb < p.min_exit_to_entry * ja:
        sep.append(Reason(code="exit_not_larger", value=jb / ja, limit=p.min_exit_to_entry,
                          detail=f"exit/entry step ratio {jb / ja:.2f}, need {p.min_exit_to_entry:g}"))
    if events.resonance is not None:
        f_res = events.resonance["frequency_hz"]
        guard = p.resonance_guard_periods * (fs / f_res)
        if t_samples < guard:
            sep.append(Reason(code="resonance_overlap", value=t_samples, limit=guard,
                              detail=f"T_AB = {t_samples:.1f} samples is within "
                                     f"{p.resonance_guard_periods:g} "
                                     f"periods of the inverted {f_res:.0f} Hz resonance"))
    rel = (ci_s[1] - ci_s[0]) / max(t_ab_s, 1e-300)
    if (ci_s[1] - ci_s[0]) > p.max_relative_interval * max(t_ab_s, 1e-300):
        # a non-positive T_AB has no relative interval to speak of: say the span in samples
        detail = (f"the interval is {100 * rel:.0f} % of the estimate, limit "
                  f"{100 * p.max_relative_interval:.0f} %" if t_ab_s > 0 else
                  f"the interval spans {(ci_s[1] - ci_s[0]) * fs:.1f} samples around a T_AB that is "
                  "not positive")
        sep.append(Reason(code="too_uncertain", value=rel, limit=p.max_relative_interval, detail=detail))
    share = float(events.inliers.mean())
    if share < p.min_inlier_share:
        model.append(Reason(code="passages_disagree", value=share, limit=p.min_inlier_share,
                            detail=f"only {100 * share:.0f} % of the passages agree"))
    cand, alt = events.resonance_candidate, events.alternative_t_ab_s
    unclear = (events.alternative_fit_residual is None
               or events.alternative_fit_residual - events.fit_residual < p.dependence_clear_margin)
    if (cand is not None and alt is not None and cand["q"] >= p.dependence_q_min
            and cand["ratio"] >= p.dependence_ratio_min and unclear):
        shift = abs(alt - t_ab_s) * fs
        limit = max(p.dependence_shift_samples, p.dependence_shift_relative * t_samples)
        if shift > limit:
            model.append(Reason(code="resonance_dependence", value=shift, limit=limit,
                                detail=f"T_AB {t_samples:.2f} vs {alt * fs:.2f} samples with and without "
                                       f"inverting the resonance at {cand['frequency_hz']:.0f} Hz"))
    if events.fit_residual > p.max_fit_residual:
        model.append(Reason(code="model_misfit", value=events.fit_residual, limit=p.max_fit_residual,
                            detail=f"{100 * events.fit_residual:.0f} % of the passage unexplained"))
    if events.secondary_events:
        model.append(Reason(code="second_defect", value=float(events.secondary_events), limit=0.0,
                            detail=f"{events.secondary_events} other strong step group(s) in each passage"))
    return sep + model


#: Plain words first, for each reason (the technical detail follows in parentheses).
PLAIN = {
    "below_resolution": "entry and exit are closer than this record can resolve",
    "not_separable": "entry and exit cannot be told apart",
    "too_noisy": "the entry and exit steps are too weak against the noise",
    "entry_off_onset": "the fitted entry is not where the passage's activity begins",
    "exit_not_larger": "the exit step is not larger than the entry step, as it should be",
    "entry_too_weak": "the entry step is far weaker than the ball's unloading can be",
    "no_entry_event": "nothing happens where the entry was fitted: the passage shows one event, not two",
    "ball_resolution": "entry and exit lie closer than a ball of this size can separate them",
    "resonance_overlap": "entry and exit overlap in the ringing of a resonance",
    "too_uncertain": "the width would be too uncertain",
    "clipping": "the record is clipped next to the events",
    "passages_disagree": "the passages disagree with each other",
    "resonance_dependence": "the result depends on whether a resonance is removed first",
    "model_misfit": "the entry and exit events do not match the expected shape",
    "second_defect": "each passage holds other strong steps (a second defect?)",
    "estimators_disagree": "the entry-onset and echo readings of the interval disagree",
}


def because(reasons) -> str:
    """The reasons in plain words, each followed by its technical detail."""
    return "; ".join(f"{PLAIN[r.code]} ({r.detail})" for r in reasons)


def verdict(reasons, *, t_samples, evidence_b, width_m, width_ci_m, min_width_m, bound_m,
            policy: VerdictPolicy) -> tuple[str, str, float | None]:
    """(verdict code, sentence, upper bound in m or None) of a width estimate with these reasons.

    ``bound_m`` is the bound a resolution statement would give; it is returned only for
    ``below_resolution``.
    """
    if not reasons:
        return ("width", f"width {width_m * 1e3:.3f} mm (95 % interval {width_ci_m[0] * 1e3:.3f}–"
                         f"{width_ci_m[1] * 1e3:.3f} mm)", None)
    if any(not r.separation for r in reasons):
        return "no_width", "No width: " + because(reasons), None
    if (t_samples < policy.bound_max_factor * policy.min_samples
            and evidence_b >= policy.bound_min_exit_evidence
            and not any(r.code == "no_entry_event" for r in reasons)):
        # a clear exit and an interval of at most a few samples: the spall is narrower than this
        return ("below_resolution", f"below resolution: the spall is narrower than {bound_m * 1e3:.2f} mm "
                                    f"(L < {bound_m * 1e3:.2f} mm; " + because(reasons) + ")", bound_m)
    return ("not_separable", "No width: entry and exit are not separable in this record ("
            + because(reasons) + f"); the smallest width it could resolve is {min_width_m * 1e3:.2f} mm",
            None)
