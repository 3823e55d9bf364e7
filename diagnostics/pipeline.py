"""The diagnosis pipeline: it only sequences the stages and keeps every stage's output and settings.

validation → cepstrum pre-whitening → band selection (kurtogram + fault harmonics) → envelope / fault
identification → (outer race only) A/B events → width. Fault types other than an outer-race spall, or
none, are reported without a width.
"""

from __future__ import annotations

import dataclasses
import functools
import logging
import math
from dataclasses import asdict, dataclass, field

import numpy as np

from diagnostics._memory import release_memory
from diagnostics.denoise import RULES, wavelet_denoise
from diagnostics.detection import DetectionSettings, comb_columns, detect_fault
from diagnostics.events import EventSettings, locate_events
from diagnostics.events.impacts import FiniteBallMapping, ImpactSettings, locate_impacts
from diagnostics.faults import identify_fault
from diagnostics.kurtogram import band_spectra, select_band, ses_columns, shares_bank
from diagnostics.med import med
from diagnostics.prewhiten import cepstrum_prewhiten
from diagnostics.results import UNNAMED_COMB_VERDICT, Diagnosis, DiagnosisStages, Passage
from diagnostics.validation import clipping_near_events, validate_record
from diagnostics.verdicts import Reason, VerdictPolicy
from diagnostics.width import ENVELOPE_METHODS, estimate_width, estimate_width_from_impacts
from spall_core.bearing import angle_to_width, get_bearing
from spall_core.errors import ParameterError, SignalError

__all__ = ["DiagnosisConfig", "DiagnosisPipeline", "diagnose"]

logger = logging.getLogger(__name__)


#: The fault combs whose impacts excite the structure's resonances (the cage comb is a modulation).
_IMPACT_COMBS = ("outer_race", "inner_race", "ball")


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
    # the detection test passes an impact comb (outer race, inner race, ball), and its statistic (over
    # its 1 % threshold) is at least this many times the other impact combs' and 1: when the
    # identification named another type that the test also passes, the type is identified again in
    # a band chosen for that comb. The margin because the test is calibrated against healthy
    # bearings, not against the other fault types: a tiny outer-race spall on the realistic path
    # raises the inner-race or ball comb's statistic to 1.0–1.4× the outer race's (8 of its 180
    # spalls), while every mis-named paper-path spall measured had 3–7×. The cage comb takes no part:
    # FTF modulation accompanies the other faults on real rigs (its statistic is 2–13 on CWRU's and
    # HIT-SM's outer-race files).
    type_margin: float = 2.0
    # Optional conditioning of the record before the event stage. Both reshape the step pulse the
    # event fit models exactly, and measured at 0 dB (15 kHz resonator, L 1-5 mm, 12 records) each
    # took the resolved share from 11/12 to 0/12, so they are off by default; the event stage's own
    # two-pole inversion handles an in-band resonance. "med": minimum entropy deconvolution;
    # denoise: a wavelet threshold rule ("universal", "sure", "bayes").
    deconvolution: str | None = None
    denoise: str | None = None
    model_floor_samples: float = 0.1
    # every threshold of the width verdict (min_samples, min_evidence, ...): diagnostics.verdicts
    verdicts: VerdictPolicy = field(default_factory=VerdictPolicy)
    # the envelope event path for resonance-dominated records (real machines), tried when the step
    # template gives no width; and the finite-ball mapping of its interval to the defect's extent
    impacts: ImpactSettings = field(default_factory=ImpactSettings)
    finite_ball: FiniteBallMapping = field(default_factory=FiniteBallMapping)

    def __post_init__(self):
        # options are checked here, before any work
        if self.deconvolution not in (None, "med"):
            raise ParameterError(f"deconvolution={self.deconvolution!r}; choose None or 'med'")
        if not (isinstance(self.type_margin, int | float) and math.isfinite(self.type_margin)
                and self.type_margin >= 1):
            raise ParameterError(f"type_margin={self.type_margin!r} must be a number >= 1")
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
        self._settings = None  # (config, config.to_dict()): see _settings_dict

    def _settings_dict(self) -> dict:
        """``self.config.to_dict()``, a new copy for every result: the (frozen) configuration's dict is
        built once per configuration (``dataclasses.asdict`` walks every nested setting)."""
        if self._settings is None or self._settings[0] is not self.config:
            self._settings = (self.config, self.config.to_dict())
        return _plain_copy(self._settings[1])

    def run(self, x, fs, *, shaft_speed_hz, bearing, file=None, warn: bool = True,
            scale_known: bool = True) -> Diagnosis:
        """Diagnose one record.

        Parameters
        ----------
        x : (n,) array
            The record (acceleration, any units).
        fs : float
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
        vr = validate_record(x, fs, shaft_speed_hz=shaft_speed_hz, bearing=bearing, warn=warn,
                             scale_known=scale_known)
        stages["validation"] = vr
        fs = vr.fs_hz
        ff = vr.fault_frequencies_hz
        sig = vr.signal
        # a long record's transforms leave large FFT plans behind: released after each stage
        release = functools.partial(release_memory, sig.size)

        def identify(y, spectra=None, combs=ff):
            band = select_band(y, fs, fault_frequencies_hz=combs, n_harmonics=c.n_harmonics,
                               slip_tolerance=c.slip_tolerance, spectra=spectra)
            fid = identify_fault(y, fs, fault_frequencies_hz=combs, n_harmonics=c.n_harmonics,
                                 slip_tolerance=c.slip_tolerance, band_hz=band.band_hz,
                                 shaft_speed_hz=vr.shaft_speed_hz)
            release()
            return band, fid

        pw = cepstrum_prewhiten(sig) if c.prewhiten in (True, "auto") else sig
        release()
        stages["prewhitened"] = pw
        # band selection on the raw record and the detection test read the same filter bank: on a
        # record whose rows are small enough to hold, it is computed once for both
        raw_spectra = None
        share = c.detection is not None and shares_bank(
            sig.size, bank_columns := max(ses_columns(fs, sig.size, ff, n_harmonics=c.n_harmonics,
                                                      slip_tolerance=c.slip_tolerance),
                                          comb_columns(fs, sig.size, ff, settings=c.detection)))

        def raw_bands():
            nonlocal raw_spectra
            if share and raw_spectra is None:
                raw_spectra = band_spectra(sig, fs, n_cols=bank_columns)
            return raw_spectra

        band, fid = identify(pw, raw_bands() if pw is sig else None)
        if c.prewhiten == "auto" and fid.fault_type == "none":
            band_r, fid_r = identify(sig, raw_bands())
            if (fid_r.fault_type != "none" and fid_r.frequency_hz is not None
                    and abs(fid_r.frequency_hz / fid_r.expected_frequency_hz - 1) <= c.raw_match_tolerance):
                band, fid = band_r, fid_r
                stages["prewhitened"] = sig
        # the pre-whitened record lives on only as the record identified (a record's size: the event
        # stage's memory peak of a long record is no place for one more)
        del pw
        stages["band"] = band
        stages["fault"] = fid
        notes = list(vr.notes)
        warnings = list(vr.warnings)
        detection = {}
        unnamed = []  # combs the detection test passes that the identification did not name
        if c.detection is not None:
            det = detect_fault(sig, fs, fault_frequencies_hz=ff, settings=c.detection,
                               spectra=raw_spectra)
            raw_spectra = None  # held for the detection only
            release()
            stages["detection"] = det
            first = stages["prewhitened"]
            renamed = self._stronger_comb(det, fid, ff, identify, [first] if first is sig else [first, sig])
            if renamed is not None:
                band, fid, stages["prewhitened"], note = renamed
                stages["band"], stages["fault"] = band, fid
                notes.append(note)
            named = fid.fault_type if fid.fault_type != "none" else det.strongest
            detection = dict(fault_statistic=det.statistics[named], fault_p_value=det.p_values[named],
                             fault_threshold=1.0)
            # a comb the test passes but the identification did not name is said, not hidden
            unnamed = [k for k in det.detected if k != fid.fault_type]
            if fid.fault_type != "none" and not det.is_detected(fid.fault_type):
                notes.append(det.note(fid.fault_type))
                fid = dataclasses.replace(fid, fault_type="none", frequency_hz=None,
                                          expected_frequency_hz=None, slip=None, frequency_std_hz=None)
                stages["fault"] = fid
                if unnamed:
                    notes.append(_unnamed_comb_note(det, unnamed[0]))
            elif fid.fault_type == "none":
                notes.append(_unnamed_comb_note(det, unnamed[0]) if unnamed else det.note())
        common = dict(
            file=None if file is None else str(file), fs_hz=fs, n_samples=int(sig.size),
            shaft_speed_hz=vr.shaft_speed_hz, bearing=vr.bearing.to_dict(), fault_type=fid.fault_type,
            fault_frequency_hz=fid.frequency_hz, expected_frequency_hz=fid.expected_frequency_hz,
            band_hz=tuple(band.band_hz), settings=self._settings_dict(), **detection,
        )
        empty = dict(n_passages=0, t_ab_s=None, t_ab_ci_s=None, width_mm=None, width_ci_mm=None,
                     resolvable=False, min_resolvable_width_mm=None)
        if fid.fault_type != "outer_race":
            kind = fid.fault_type.replace("_", " ")
            if fid.fault_type == "none":
                code = "no_fault"
                verdict = UNNAMED_COMB_VERDICT if unnamed else "No width: no bearing fault found"
            else:
                code = "not_outer_race"
                verdict = f"No width: the fault found is {kind}, not an outer-race spall"
            return Diagnosis(**common, **empty, verdict=verdict, verdict_code=code, notes=tuple(notes),
                             warnings=tuple(warnings), stages=DiagnosisStages(**stages))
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
            notes.append(f"entry/exit steps could not be fitted: {exc}")
            ev = None
        release()
        w = None
        if ev is not None:
            stages["events"] = ev
            notes += list(ev.notes)
            w = estimate_width(ev, bearing=vr.bearing, fault_frequency_hz=ev.fault_frequency_hz,
                               model_floor_samples=c.model_floor_samples, policy=c.verdicts,
                               finite_ball=c.finite_ball,
                               unreliable=self._clipping(vr, np.r_[ev.t_entry_s, ev.t_exit_s], fs))
        if w is None or (w.width_m is None and not any(r.code == "clipping" for r in w.reasons)):
            # the step model gives no width: a transfer path may have turned the steps into ringing
            # bursts, whose timing the envelope path measures; it is chosen only when it sizes
            imp, iw = self._impact_width(sig, fs, fid.frequency_hz, vr, notes)
            release()
            if imp is not None:
                stages["impacts"] = imp
                if iw.width_m is not None or w is None:
                    w = iw
                elif self._steps_inside_one_event(w, imp, iw, vr.bearing):
                    # neither path sizes, and the envelope sees the events at least twice as far
                    # apart as the step template's steps: those steps lie inside one event (the
                    # ringing of the exit impact), so the envelope path's refusal is the one that
                    # describes the record, and the step template's goes into the notes
                    notes.remove(_path_note("envelope event path", iw.verdict))
                    notes.append(_path_note("step template", w.verdict))
                    w = iw
        if ev is not None and ev.secondary_events:
            # said once the path that carries the result is known: the envelope path's width comes
            # from a reading with its own checks
            by_envelope = w is not None and w.method in ENVELOPE_METHODS
            warnings.append("more than one step group per passage in the step template's reading: two "
                            "defects? " + ("the width is the envelope path's" if w.width_m is not None else
                                           "the verdict is the envelope path's") if by_envelope else
                            "more than one step group per passage: two defects? no width reported")
        if w is None:
            verdict = "No width: an outer-race fault, but its entry and exit events could not be found"
            if np.asarray(vr.clipped, bool).any():
                verdict += " (clipped record: A/B timing near clipped samples is unreliable)"
            return Diagnosis(**common, **empty, verdict=verdict, verdict_code="events_not_found",
                             notes=tuple(notes), warnings=tuple(warnings), stages=DiagnosisStages(**stages))
        stages["width"] = w
        if w.method in ENVELOPE_METHODS:
            imp = stages["impacts"]
            # passages carry located events only when an estimator found entry and exit: each entry
            # lies one T before its exit (the onset reading's and the echo's alike)
            passages = () if not math.isfinite(w.t_ab_s) else tuple(
                Passage(t_entry_s=float(a), t_exit_s=float(b), t_ab_s=float(b - a),
                        jump_entry=float("nan"), jump_exit=float("nan"), inlier=True)
                for a, b in zip(imp.t_exit_s - w.t_ab_s, imp.t_exit_s, strict=True))
        else:
            passages = tuple(
                Passage(t_entry_s=float(a), t_exit_s=float(b), t_ab_s=float(t), jump_entry=float(ja),
                        jump_exit=float(jb), inlier=bool(k))
                for a, b, t, ja, jb, k in zip(ev.t_entry_s, ev.t_exit_s, ev.t_ab_s, ev.jump_a, ev.jump_b,
                                              w.inliers, strict=True)
            )
        deg = math.degrees
        min_width = w.min_resolvable_width_m
        return Diagnosis(
            **common, n_passages=w.n_used, t_ab_s=w.t_ab_s, t_ab_ci_s=w.t_ab_ci_s,
            width_mm=None if w.width_m is None else w.width_m * 1e3,
            width_ci_mm=None if w.width_ci_m is None else (w.width_ci_m[0] * 1e3, w.width_ci_m[1] * 1e3),
            resolvable=w.resolvable,
            min_resolvable_width_mm=None if not math.isfinite(min_width) else min_width * 1e3,
            width_upper_bound_mm=None if w.width_bound_m is None else w.width_bound_m * 1e3,
            extent_deg=None if w.extent_rad is None else deg(w.extent_rad),
            extent_ci_deg=None if w.extent_ci_rad is None else (deg(w.extent_ci_rad[0]),
                                                                deg(w.extent_ci_rad[1])),
            event_method=w.method,
            passages=passages, verdict=w.verdict, verdict_code=w.verdict_code, reasons=w.reasons,
            notes=tuple(notes), warnings=tuple(warnings),
            stages=DiagnosisStages(**stages),
        )

    def _steps_inside_one_event(self, w, imp, iw, bearing) -> bool:
        """Whether the step template's refused reading (no bound) is shorter than half the interval
        at which the envelope path, which found the passage's events, reads them — an interval long
        enough for a ball to make two events (:meth:`FiniteBallMapping.separable_width_m`; a shorter
        envelope reading is one event's own rise, and the step template's refusal says more)."""
        g = get_bearing(bearing)
        return (w.width_bound_m is None and imp.detected and imp.t_ab_s is not None
                and math.isfinite(w.t_ab_s) and imp.t_ab_s >= 2.0 * w.t_ab_s
                and float(angle_to_width(iw.cage_speed_rad_s * imp.t_ab_s, g))
                >= self.config.finite_ball.separable_width_m(g.ball_diameter_m / 2))

    def _stronger_comb(self, det, fid, ff, identify, records):
        """(band, identification, record identified, note) when the detection test passes the type
        named and finds an impact comb decisively stronger (``config.type_margin``), identified again
        in a band chosen for that comb alone; else None.

        The test searches every band of the raw record; the identification's first band was chosen
        for all combs at once and can favour the wrong one. The comb is tried on each of ``records``
        in turn (the record identified first, then the raw one the test read: pre-whitening also
        flattens a periodic fault's own lines). Only a record reported faulty anyway changes its
        type, so the false-alarm and miss rates stay those of the test and the identification.
        """
        impacting = [k for k in det.detected if k in _IMPACT_COMBS]
        if not impacting or fid.fault_type not in det.detected or impacting[0] == fid.fault_type:
            return None
        best = impacting[0]
        rival = max([1.0] + [v for k, v in det.statistics.items() if k != best and k in _IMPACT_COMBS])
        if det.statistics[best] < self.config.type_margin * rival:
            return None
        for y in records:
            band, found = identify(y, combs={best: ff[best]})
            if found.fault_type == best:
                note = (f"{best.replace('_', ' ')} identified in a band chosen for its comb "
                        f"({band.band_hz[0]:.0f}–{band.band_hz[1]:.0f} Hz): the detection test finds it "
                        f"stronger ({det.statistics[best]:.2f}) than the {fid.fault_type.replace('_', ' ')} "
                        f"named first ({det.statistics[fid.fault_type]:.2f})")
                return band, found, y, note
        return None

    @staticmethod
    def _clipping(vr, times_s, fs) -> tuple:
        """The ``clipping`` reason when clipped samples lie next to the events, else ()."""
        reason = clipping_near_events(vr.clipped, times_s, fs)
        return () if reason is None else (
            Reason(code="clipping", value=float(np.mean(vr.clipped)), limit=None, detail=reason),)

    def _impact_width(self, sig, fs, fault_frequency_hz, vr, notes):
        """(events, width) of the envelope event path, or (None, None) when the record cannot carry it."""
        c = self.config
        try:
            imp = locate_impacts(sig, fs, fault_frequency_hz=fault_frequency_hz, settings=c.impacts)
        except SignalError as exc:
            notes.append(f"envelope event path not run: {exc}")
            return None, None
        w = estimate_width_from_impacts(
            imp, bearing=vr.bearing, fault_frequency_hz=fault_frequency_hz, mapping=c.finite_ball,
            unreliable=self._clipping(vr, np.r_[imp.t_entry_s, imp.t_exit_s], fs))
        if imp.exit_bands_hz:
            k, lo = len(imp.exit_bands_hz), imp.exit_from_hz
            lag_ms = (imp.t_ab_read_s - imp.t_ab_s) * 1e3
            band = f"{imp.band_hz[0] / 1e3:.1f}–{imp.band_hz[1] / 1e3:.1f} kHz"
            notes.append(f"exit impact timed in {k} faster band{'s' * (k > 1)} (from {lo / 1e3:.1f} kHz "
                         f"up): the {band} band's peak comes {lag_ms:.2f} ms later, a slower mode's "
                         f"swell after the strike")
        if w.width_m is None:
            notes.append(_path_note("envelope event path", w.verdict))
        if imp.echo is not None and not imp.echo.usable:
            notes.append(f"echo estimator: {imp.echo.reason}")
        elif imp.echo is not None and imp.echo.corroborated and imp.reason is not None:
            notes.append(f"entry-onset reading: {imp.reason}; the echo of {imp.echo.n_disjoint} disjoint "
                         f"bands reads the same interval, and the two together carry it")
        elif w.method == "impact_echo" and imp.reason is not None:
            notes.append(f"entry-onset reading: {imp.reason}; the echo carries the interval")
        if imp.echo is not None and imp.echo.usable and imp.echo.balanced_bands:
            e, limit_db = imp.echo, c.impacts.echo.max_pair_imbalance_db
            notes.append(f"echo estimator: the earlier of the two events {e.t_s * 1e3:.3g} ms apart is the "
                         f"strongest in some bands; both stand within {limit_db:g} dB of each other at the "
                         f"same instants in {e.balanced_bands} bands sharing no frequency (two events of "
                         f"the passage, not one event's ringing)")
        return imp, w


def _plain_copy(value):
    """A copy of nested dicts, lists and tuples (what ``dataclasses.asdict`` makes of settings)."""
    if isinstance(value, dict):
        return {k: _plain_copy(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return type(value)(_plain_copy(v) for v in value)
    return value


def _unnamed_comb_note(det, kind: str) -> str:
    """The note for a comb the detection test passes but the identification did not name."""
    c = det.combs[kind]
    name = kind.replace("_", " ")
    article = "an" if name[0] in "aeiou" else "a"
    return (f"the detection test does find {article} {name} comb at {c.frequency_hz:.1f} Hz "
            f"(p = {det.p_values[kind]:.2g}, statistic {det.statistics[kind]:.2f}) that the band "
            "analysis did not name: a bearing fault is likely, but its type is not settled")


def _path_note(path: str, verdict: str) -> str:
    """The note that carries one event path's refusal beside the verdict of the other."""
    return f"{path}: {verdict[0].lower()}{verdict[1:]}"


def diagnose(x, fs, *, shaft_speed_hz, bearing, config: DiagnosisConfig | None = None,
             scale_known: bool = True) -> Diagnosis:
    """Diagnose one record: fault type, fault frequency and (outer race) the spall width.

    See :meth:`DiagnosisPipeline.run` for the parameters.
    """
    return DiagnosisPipeline(config).run(x, fs, shaft_speed_hz=shaft_speed_hz, bearing=bearing,
                                         scale_known=scale_known)
