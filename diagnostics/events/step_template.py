"""The step-template estimator: A and B as two band-limited steps fitted on the averaged passage.

One reading of the record (as recorded, or with an in-band resonance inverted) goes through the
steps in order — timing signal, passages, two-event fit (and its refining pass), per-passage
influence, bootstrap — and the results are gathered into an :class:`EventAnalysis`. Another
estimator of the events is one more module with the same signature next to this one.
"""

from __future__ import annotations

import numpy as np

from diagnostics.events.activity import entry_activity
from diagnostics.events.analysis import EventAnalysis
from diagnostics.events.bootstrap import bootstrap_t_ab
from diagnostics.events.fit import fit_residual, fit_two_events, refine_fit
from diagnostics.events.influence import passage_influence
from diagnostics.events.passages import fold_align_average, other_pulse_groups, robust_period
from diagnostics.events.settings import EventSettings
from diagnostics.events.timing import timing_signal

__all__ = ["analyse"]

#: A fitted passage spacing further than this from the fault period is not trusted (2 %: the
#: identification's frequency tolerance; beyond it the alignment slipped a cycle somewhere).
PERIOD_AGREEMENT = 0.02
#: B's own ringing is no second defect: a guard of 1.6 ms after it (at least 25 samples, the value
#: at 15,360 Hz) where other pulse groups are not counted.
SECONDARY_GUARD_S, SECONDARY_GUARD_MIN_SAMPLES = 1.6e-3, 25.0


def analyse(source, fs, period, settings: EventSettings, resonance: dict | None, notes) -> EventAnalysis:
    """Events of one reading ``source`` (unit peak, zero mean) with fault period ``period`` samples."""
    notes = list(notes)
    y = timing_signal(source, fs, settings=settings)
    passages = fold_align_average(source, y, period, settings)
    fit = refine_fit(source, fs, passages, fit_two_events(y, passages, period, settings), settings)
    notes += fit.notes
    influence = passage_influence(fit)
    boot = bootstrap_t_ab(fit, influence, settings)
    notes += boot.notes
    anchors, pre = passages.anchors, passages.pre
    start = anchors - pre
    k_index = np.rint((anchors - anchors[0]) / period).astype(int)
    period_fit = robust_period(k_index, anchors, period)
    if abs(period_fit / period - 1) > PERIOD_AGREEMENT:
        notes.append(f"passage spacing {period_fit:.2f} samples differs from the fault period {period:.2f}")
        period_fit = period
    guard = max(SECONDARY_GUARD_MIN_SAMPLES, SECONDARY_GUARD_S * fs)
    secondary = other_pulse_groups(fit.y, anchors[0] - pre, period, boot.t_a, boot.t_b, after_b=guard)
    if secondary:
        notes.append(f"{secondary} other strong pulse group(s) in every fault period (a second defect?)")
    return EventAnalysis(
        t_entry_s=(start + influence.t_a) / fs, t_exit_s=(start + influence.t_b) / fs,
        t_ab_s=(influence.t_b - influence.t_a) / fs, jump_a=influence.jump_a, jump_b=influence.jump_b,
        passage_index=k_index, anchors_samples=anchors, template_t_a_samples=boot.t_a,
        template_t_b_samples=boot.t_b, template_t_ab_s=(boot.t_b - boot.t_a) / fs,
        t_ab_bootstrap_s=boot.t_ab / fs, inliers=boot.inliers, template_jump_a=fit.amp_a,
        template_jump_b=fit.amp_b, evidence_a=influence.evidence_a, evidence_b=influence.evidence_b,
        onset_share=fit.onset_share, onset_offset_samples=float(boot.t_a - fit.t_onset),
        period_s=period_fit / fs, fault_frequency_hz=fs / period_fit, fs_hz=fs, template=fit.template,
        template_raw=passages.template_raw, timing=fit.y, noise_rms=fit.noise_rms,
        fit_residual=fit_residual(fit), resonance=resonance, secondary_events=secondary,
        entry_activity=entry_activity(passages.template_raw, boot.t_a, boot.t_b),
        notes=tuple(notes), settings=settings,
    )
