"""The diagnosis pipeline: it only sequences the stages and keeps every stage's output and settings.

validation → cepstrum pre-whitening → band selection (kurtogram + fault harmonics) → envelope / fault
identification → (outer race only) A/B events → width. Fault types other than an outer-race spall, or
none, are reported without a width.
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import asdict, dataclass, field

import numpy as np

from diagnostics.denoise import RULES, wavelet_denoise
from diagnostics.detection import DetectionSettings, detect_fault
from diagnostics.events import EventSettings, locate_events
from diagnostics.faults import identify_fault
from diagnostics.kurtogram import select_band
from diagnostics.med import med
from diagnostics.prewhiten import cepstrum_prewhiten
from diagnostics.results import Diagnosis, Passage
from diagnostics.validation import clipping_near_events, validate_record
from diagnostics.width import estimate_width
from spall.errors import ParameterError, SignalError

__all__ = ["DiagnosisConfig", "DiagnosisPipeline", "diagnose"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True, kw_only=True)
class DiagnosisConfig:
    """Settings of every stage (defaults: the values the benchmarks use)."""

    n_harmonics: int = 3
    slip_tolerance: float = 0.02
    # "auto": identify on the cepstrum-pre-whitened record (removes shaft/line harmonics that mimic a
    # fault comb on real rigs, e.g. the CWRU healthy file); when that finds nothing, on the raw record,
    # accepted only if its line is within ``raw_match_tolerance`` of the expected frequency — on clean
    # records whose events are the only discrete content (the simulator), pre-whitening removes the
    # fault's own comb. True/False force one path.
    prewhiten: bool | str = "auto"
    raw_match_tolerance: float = 0.005
    events: EventSettings = field(default_factory=EventSettings)
    # the calibrated detection test (diagnostics.detection): a type is reported only when its comb
    # passes at this per-record false-alarm probability; None switches the test off
    detection: DetectionSettings | None = field(default_factory=DetectionSettings)
    # Optional conditioning of the record before the event stage. Both reshape the step pulse the
    # event fit models exactly, and measured at 0 dB (15 kHz resonator, L 1-5 mm, 12 records) each
    # took the resolved share from 11/12 to 0/12, so they are off by default; the event stage's own
    # two-pole inversion handles an in-band resonance. "med": minimum entropy deconvolution;
    # denoise: a wavelet threshold rule ("universal", "sure", "bayes").
    deconvolution: str | None = None
    denoise: str | None = None
    min_samples: float = 2.0
    min_evidence: tuple[float, float] = (2.0, 6.0)
    model_floor_samples: float = 0.1

    def __post_init__(self):
        # options are checked here, before any work
        if self.deconvolution not in (None, "med"):
            raise ParameterError(f"deconvolution={self.deconvolution!r}; choose None or 'med'")
        if self.denoise is not None and self.denoise not in RULES:
            valid = ", ".join(sorted(RULES))
            raise ParameterError(f"denoise={self.denoise!r}; choose None or one of {valid}")

    def to_dict(self) -> dict:
        return asdict(self)


class DiagnosisPipeline:
    """Sequence the stages on one record; :meth:`run` returns a :class:`Diagnosis`.

    The constructor only stores the configuration (and a reusable timing kernel).
    """

    def __init__(self, config: DiagnosisConfig | None = None):
        self.config = DiagnosisConfig() if config is None else config

    def run(self, x, fs_hz, *, shaft_speed_hz, bearing, file=None, warn: bool = True,
            scale_known: bool = True) -> Diagnosis:
        """Diagnose one record.

        Parameters
        ----------
        x : (n,) array
            The record (acceleration, any units).
        fs_hz : float
            Sampling rate, Hz.
        shaft_speed_hz : float
            Shaft speed, Hz.
        bearing : str, BearingGeometry or path
        file : str, optional
            Name carried into the result.
        warn : bool
            Issue warnings (clipping, ...) as well as recording them.
        scale_known : bool
            False for integer converter counts without a scale (timing still works; said in the notes).
        """
        c = self.config
        stages: dict = {}
        vr = validate_record(x, fs_hz, shaft_speed_hz=shaft_speed_hz, bearing=bearing, warn=warn,
                             scale_known=scale_known)
        stages["validation"] = vr
        fs = vr.fs_hz
        ff = vr.fault_frequencies_hz
        sig = vr.signal
        def identify(y):
            band = select_band(y, fs, fault_frequencies_hz=ff, n_harmonics=c.n_harmonics,
                               slip_tolerance=c.slip_tolerance)
            fid = identify_fault(y, fs, fault_frequencies_hz=ff, n_harmonics=c.n_harmonics,
                                 slip_tolerance=c.slip_tolerance, band_hz=band.band_hz,
                                 shaft_speed_hz=vr.shaft_speed_hz)
            return band, fid

        pw = cepstrum_prewhiten(sig) if c.prewhiten in (True, "auto") else sig
        stages["prewhitened"] = pw
        band, fid = identify(pw)
        if c.prewhiten == "auto" and fid.fault_type == "none":
            band_r, fid_r = identify(sig)
            if (fid_r.fault_type != "none" and fid_r.frequency_hz is not None
                    and abs(fid_r.frequency_hz / fid_r.expected_frequency_hz - 1) <= c.raw_match_tolerance):
                band, fid = band_r, fid_r
                stages["prewhitened"] = sig
        stages["band"] = band
        stages["fault"] = fid
        notes = list(vr.notes)
        warnings = list(vr.warnings)
        detection = {}
        if c.detection is not None:
            det = detect_fault(sig, fs, fault_frequencies_hz=ff, settings=c.detection)
            stages["detection"] = det
            named = fid.fault_type if fid.fault_type != "none" else det.strongest
            detection = dict(fault_statistic=det.statistics[named], fault_p_value=det.p_values[named],
                             fault_threshold=1.0)
            if fid.fault_type != "none" and not det.is_detected(fid.fault_type):
                notes.append(det.note(fid.fault_type))
                fid = dataclasses.replace(fid, fault_type="none", frequency_hz=None,
                                          expected_frequency_hz=None, slip=None, frequency_std_hz=None)
                stages["fault"] = fid
            elif fid.fault_type == "none":
                notes.append(det.note())
        common = dict(
            file=None if file is None else str(file), fs_hz=fs, n_samples=int(sig.size),
            shaft_speed_hz=vr.shaft_speed_hz, bearing=vr.bearing.to_dict(), fault_type=fid.fault_type,
            fault_frequency_hz=fid.frequency_hz, expected_frequency_hz=fid.expected_frequency_hz,
            band_hz=tuple(band.band_hz), settings=c.to_dict(), **detection,
        )
        empty = dict(n_passages=0, t_ab_s=None, t_ab_ci_s=None, width_mm=None, width_ci_mm=None,
                     resolvable=False, min_resolvable_width_mm=None)
        if fid.fault_type != "outer_race":
            verdict = ("no bearing fault found" if fid.fault_type == "none"
                       else f"{fid.fault_type.replace('_', ' ')} fault: no outer-race width")
            return Diagnosis(**common, **empty, verdict=verdict, notes=tuple(notes),
                             warnings=tuple(warnings), stages=stages)
        timing_input = sig
        if c.denoise is not None:
            timing_input = wavelet_denoise(timing_input, rule=c.denoise)
            stages["denoised"] = timing_input
        if c.deconvolution == "med":
            stages["med"] = med(timing_input)
            timing_input = stages["med"].output
        try:
            ev = locate_events(timing_input, fs, fault_frequency_hz=fid.frequency_hz, settings=c.events)
        except SignalError as exc:
            notes.append(f"entry/exit events could not be fitted: {exc}")
            verdict = "outer-race fault; entry/exit not resolved"
            if np.asarray(vr.clipped, bool).any():
                verdict += " (clipped record: A/B timing near clipped samples is unreliable)"
            return Diagnosis(**common, **empty, verdict=verdict,
                             notes=tuple(notes), warnings=tuple(warnings), stages=stages)
        stages["events"] = ev
        notes += list(ev.notes)
        reason = clipping_near_events(vr.clipped, np.r_[ev.t_entry_s, ev.t_exit_s], fs)
        unreliable = [] if reason is None else [reason]
        w = estimate_width(ev, bearing=vr.bearing, fault_frequency_hz=ev.fault_frequency_hz,
                           min_samples=c.min_samples, model_floor_samples=c.model_floor_samples,
                           min_evidence=c.min_evidence, unreliable=tuple(unreliable))
        stages["width"] = w
        if ev.secondary_events:
            warnings.append("more than one step group per passage: two defects? no width reported")
        passages = tuple(
            Passage(t_entry_s=float(a), t_exit_s=float(b), t_ab_s=float(t), jump_entry=float(ja),
                    jump_exit=float(jb), inlier=bool(k))
            for a, b, t, ja, jb, k in zip(ev.t_entry_s, ev.t_exit_s, ev.t_ab_s, ev.jump_a, ev.jump_b,
                                          w.inliers, strict=True)
        )
        return Diagnosis(
            **common, n_passages=w.n_used, t_ab_s=w.t_ab_s, t_ab_ci_s=w.t_ab_ci_s,
            width_mm=None if w.width_m is None else w.width_m * 1e3,
            width_ci_mm=None if w.width_ci_m is None else (w.width_ci_m[0] * 1e3, w.width_ci_m[1] * 1e3),
            resolvable=w.resolvable, min_resolvable_width_mm=w.min_resolvable_width_m * 1e3,
            width_upper_bound_mm=None if w.width_bound_m is None else w.width_bound_m * 1e3,
            passages=passages, verdict=w.verdict, notes=tuple(notes), warnings=tuple(warnings),
            stages=stages,
        )


def diagnose(x, fs_hz, *, shaft_speed_hz, bearing, config: DiagnosisConfig | None = None,
             scale_known: bool = True) -> Diagnosis:
    """Diagnose one record: fault type, fault frequency and (outer race) the spall width.

    See :meth:`DiagnosisPipeline.run` for the parameters.
    """
    return DiagnosisPipeline(config).run(x, fs_hz, shaft_speed_hz=shaft_speed_hz, bearing=bearing,
                                         scale_known=scale_known)
