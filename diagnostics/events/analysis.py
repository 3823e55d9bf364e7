"""What the event stage returns: :class:`EventAnalysis`."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from diagnostics.events.settings import EventSettings

__all__ = ["EventAnalysis", "rescale"]


@dataclass(frozen=True, kw_only=True)
class EventAnalysis:
    """What the event stage found (times in seconds from the first sample unless noted).

    Attributes
    ----------
    t_entry_s, t_exit_s, t_ab_s : ndarray
        Per passage: A, B and B − A (linear influence of the passage on the template fit).
    jump_a, jump_b : ndarray
        Per passage pulse amplitudes at A and B (step heights in record units).
    passage_index : ndarray of int
        Fault-period number of each passage.
    anchors_samples : ndarray
        Aligned position of each passage (template sample ``pre`` sits there).
    template_t_a_samples, template_t_b_samples : float
        Fitted A and B in template samples; ``template_t_ab_s`` their difference in seconds.
    t_ab_bootstrap_s : ndarray
        T_AB of templates re-averaged from passages drawn with replacement (inliers only) and re-fitted
        (Gauss–Newton from the template solution): the sampling distribution of ``template_t_ab_s``.
    inliers : ndarray of bool
        Passages whose T_AB agrees with the others (robust MAD rule).
    template_jump_a, template_jump_b : float
        Step heights fitted on the template.
    evidence_a, evidence_b : float
        Pulse amplitudes over the template's noise along the pulse (measured from the scatter of the
        passages, so band-limited noise is not mistaken for white).
    onset_share : float
        Share of the local variance of the averaged (broadband) passage that a downward step explains at
        the coarse entry: the broadband evidence that the passage starts there.
    onset_offset_samples : float
        Fitted A minus the coarse broadband onset.
    period_s, fault_frequency_hz : float
        Fault period from the regression of the passage positions on their index, and its inverse.
    template, template_raw : ndarray
        Averaged aligned passage of the timing signal and of the (mean-removed) record.
    timing : ndarray
        The record's timing signal (what the pulses were fitted on).
    noise_rms : float
        Per-sample noise of the timing template (passage scatter / √N).
    fit_residual : float
        Share of the template's energy in the fit window that the two-pulse model leaves unexplained,
        beyond the template's own noise (≈ 0 when the model holds).
    resonance : dict or None
        The inverted in-band resonance (``frequency_hz``, ``q``), if any.
    secondary_events : int
        Other strong pulse groups in the passage (a second defect?).
    entry_activity : float
        Mean square of the raw averaged passage at A over that of the stretch before A
        (:func:`diagnostics.events.activity.entry_activity`): ≈ 1 when nothing happens at A.
    alternative_t_ab_s, alternative_fit_residual : float or None
        T_AB and fit residual of the other reading (resonance inverted or not), when a resonance
        candidate was tried.
    resonance_candidate : dict or None
        The spectral peak that was tried as an in-band resonance (``frequency_hz``, ``q``, ``ratio``).
    """

    t_entry_s: np.ndarray
    t_exit_s: np.ndarray
    t_ab_s: np.ndarray
    jump_a: np.ndarray
    jump_b: np.ndarray
    passage_index: np.ndarray
    anchors_samples: np.ndarray
    template_t_a_samples: float
    template_t_b_samples: float
    template_t_ab_s: float
    t_ab_bootstrap_s: np.ndarray
    inliers: np.ndarray
    template_jump_a: float
    template_jump_b: float
    evidence_a: float
    evidence_b: float
    onset_share: float
    onset_offset_samples: float
    period_s: float
    fault_frequency_hz: float
    fs_hz: float
    template: np.ndarray
    template_raw: np.ndarray
    timing: np.ndarray
    noise_rms: float
    fit_residual: float
    resonance: dict | None
    secondary_events: int
    entry_activity: float
    notes: tuple[str, ...] = field(default=())
    settings: EventSettings = field(default_factory=EventSettings)
    alternative_t_ab_s: float | None = None
    alternative_fit_residual: float | None = None
    resonance_candidate: dict | None = None

    @property
    def n_passages(self) -> int:
        return int(self.t_ab_s.size)

    def summary(self) -> dict:
        """Scalars for JSON (per-passage arrays as lists)."""
        return {
            "n_passages": self.n_passages,
            "template_t_ab_s": self.template_t_ab_s,
            "template_jump_a": self.template_jump_a,
            "template_jump_b": self.template_jump_b,
            "evidence_a": self.evidence_a,
            "evidence_b": self.evidence_b,
            "period_s": self.period_s,
            "fault_frequency_hz": self.fault_frequency_hz,
            "noise_rms": self.noise_rms,
            "resonance": self.resonance,
            "secondary_events": self.secondary_events,
            "entry_activity": self.entry_activity,
            "t_ab_s": self.t_ab_s.tolist(),
            "notes": list(self.notes),
            "settings": self.settings.to_dict(),
        }


def rescale(ev, scale):
    """Back to record units: the amplitude-bearing fields of an :class:`EventAnalysis`."""
    return dataclasses.replace(
        ev, jump_a=ev.jump_a * scale, jump_b=ev.jump_b * scale, template_jump_a=ev.template_jump_a * scale,
        template_jump_b=ev.template_jump_b * scale, template=ev.template * scale,
        template_raw=ev.template_raw * scale, timing=ev.timing * scale, noise_rms=ev.noise_rms * scale,
    )
