"""The step-template estimator: A and B as two band-limited steps fitted on the averaged passage.

One reading of the record (as recorded, or with an in-band resonance inverted) goes through the
steps in order — timing signal, passages, two-event fit (and its refining pass), per-passage
influence, bootstrap — and the results are gathered into an :class:`EventAnalysis`. The work is
in two parts, :func:`fit_reading` (what the choice between readings compares) and :func:`finish`
(what only the kept reading needs); :func:`analyse` is both. Another estimator of the events is one
more module with the same functions next to this one.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from diagnostics.events.activity import entry_activity
from diagnostics.events.analysis import EventAnalysis
from diagnostics.events.bootstrap import Bootstrap, inlier_fit, resample
from diagnostics.events.fit import TwoEventFit, fit_residual, fit_two_events, refine_fit
from diagnostics.events.influence import Influence, passage_influence
from diagnostics.events.passages import Passages, fold_align_average, other_pulse_groups, robust_period
from diagnostics.events.settings import EventSettings
from diagnostics.events.timing import padded_spectrum, timing_signal

__all__ = ["Reading", "analyse", "finish", "fit_reading"]

#: A fitted passage spacing further than this from the fault period is not trusted (2 %: the
#: identification's frequency tolerance; beyond it the alignment slipped a cycle somewhere).
PERIOD_AGREEMENT = 0.02
#: Records up to this many samples have their timing transform taken once for both timing bands.
SHARED_SPECTRUM_MAX_SAMPLES = 1 << 18
#: B's own ringing is no second defect: a guard of 1.6 ms after it (at least 25 samples, the value
#: at 15,360 Hz) where other pulse groups are not counted.
SECONDARY_GUARD_S, SECONDARY_GUARD_MIN_SAMPLES = 1.6e-3, 25.0


def analyse(source, fs, period, settings: EventSettings, resonance: dict | None, notes) -> EventAnalysis:
    """Events of one reading ``source`` (unit peak, zero mean) with fault period ``period`` samples."""
    return finish(fit_reading(source, fs, period, settings, resonance, notes))


@dataclass(frozen=True, kw_only=True, eq=False)
class Reading:
    """One reading fitted as far as the choice between readings looks (:func:`fit_reading`): the
    template fit, its residual and the fit on the inlier passages. :func:`finish` completes it
    (bootstrap, passage period, other pulse groups) — only for the reading that is kept."""

    fs: float
    period: float
    settings: EventSettings
    resonance: dict | None
    notes: tuple[str, ...]
    passages: Passages
    fit: TwoEventFit
    influence: Influence
    inlier: Bootstrap
    fit_residual: float
    #: the passages' samples in the fit window (``fit.windows[:, w_lo:w_hi]``; ``fit`` holds no windows)
    segments: np.ndarray

    @property
    def template_raw(self) -> np.ndarray:
        return self.passages.template_raw

    @property
    def template_t_b_samples(self) -> float:
        return self.inlier.t_b

    @property
    def template_t_ab_s(self) -> float:
        return (self.inlier.t_b - self.inlier.t_a) / self.fs


def fit_reading(source, fs, period, settings: EventSettings, resonance: dict | None, notes) -> Reading:
    """Steps 1–5 of :func:`analyse` and the inlier fit of step 6 (the part that can refuse the reading).

    Raises
    ------
    SignalError
        Too few passages, or no exit or entry pulse can be fitted.
    """
    # both timing bands filter the same transform: taken once, on a record short enough for it to
    # stay in memory through the alignment (a long record's would add to its memory peak)
    spectrum = padded_spectrum(source) if source.size <= SHARED_SPECTRUM_MAX_SAMPLES else None
    y = timing_signal(source, fs, settings=settings, spectrum=spectrum)
    passages = fold_align_average(source, y, period, settings)
    # the record's windows are read only for their average (template_raw): released before the
    # refining pass and the influence add their own passage matrices
    passages = dataclasses.replace(passages, raw_windows=_NO_WINDOWS)
    fit = refine_fit(source, fs, passages, fit_two_events(y, passages, period, settings), settings,
                     spectrum=spectrum)
    del spectrum
    influence = passage_influence(fit)
    inlier = inlier_fit(fit, influence, settings)
    # the reading keeps its passages' anchors and averages, not their windows, and of the fit's
    # windows only the fit window's samples, which the bootstrap resamples: two readings are alive
    # while one is chosen, and at 10^7 samples each passage matrix is a record's size (76 MiB)
    kept = dataclasses.replace(passages, windows=_NO_WINDOWS, raw_windows=_NO_WINDOWS)
    w_lo, w_hi = fit.window
    segments = np.ascontiguousarray(fit.windows[:, w_lo:w_hi])
    residual = fit_residual(fit)
    fit = dataclasses.replace(fit, windows=_NO_WINDOWS)
    return Reading(fs=fs, period=period, settings=settings, resonance=resonance,
                   notes=(*notes, *fit.notes, *inlier.notes), passages=kept, fit=fit,
                   influence=influence, inlier=inlier, fit_residual=residual, segments=segments)


_NO_WINDOWS = np.empty((0, 0))


def finish(reading: Reading) -> EventAnalysis:
    """The :class:`EventAnalysis` of a :class:`Reading`: its bootstrap, passage period and other pulse
    groups (the work only the kept reading needs)."""
    fs, period, settings = reading.fs, reading.period, reading.settings
    passages, fit, influence = reading.passages, reading.fit, reading.influence
    notes = list(reading.notes)
    boot = resample(fit, reading.inlier, settings, segments=reading.segments)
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
        fit_residual=reading.fit_residual, resonance=reading.resonance, secondary_events=secondary,
        entry_activity=entry_activity(passages.template_raw, boot.t_a, boot.t_b),
        notes=tuple(notes), settings=settings,
    )
