"""Result records of a diagnosis: frozen dataclasses with ``to_dict()`` for JSON (issue 3 keys)."""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from spall_core.jsonsafe import json_safe

__all__ = ["UNNAMED_COMB_VERDICT", "Diagnosis", "DiagnosisStages", "Passage"]

#: The verdict where the detection test passes a fault comb that the band analysis did not name (the
#: notes name it): no type is reported, but "no fault" would say more than the test does.
UNNAMED_COMB_VERDICT = ("No width: no bearing fault type confirmed (the detection test finds a comb the "
                        "band analysis did not name; see the notes)")


def _f(v):
    return None if v is None else float(v)


@dataclass(frozen=True, kw_only=True)
class Passage:
    """One ball passage over the spall (times in s from the first sample)."""

    t_entry_s: float
    t_exit_s: float
    t_ab_s: float
    jump_entry: float
    jump_exit: float
    inlier: bool

    def to_dict(self) -> dict:
        return {
            "t_entry_s": self.t_entry_s,
            "t_exit_s": self.t_exit_s,
            "t_ab_s": self.t_ab_s,
            "jump_entry": self.jump_entry,
            "jump_exit": self.jump_exit,
            "inlier": self.inlier,
        }


@dataclass(frozen=True, kw_only=True, eq=False)
class DiagnosisStages:
    """Every stage's output of one diagnosis (None: the stage did not run).

    Attributes
    ----------
    validation : ValidationResult
        The checked record, its fault frequencies and clipping mask (:mod:`diagnostics.validation`).
    prewhitened : ndarray
        The signal fault identification was run on (cepstrum pre-whitened, or the record itself).
    band : BandSelection
        The band chosen, with the kurtogram (:func:`diagnostics.kurtogram.select_band`).
    fault : FaultIdentification
        The fault type and frequency, with the squared-envelope spectrum analysed (``ses``).
    detection : FaultDetection
        The calibrated detection test of every fault comb (:mod:`diagnostics.detection`).
    denoised : ndarray
        The wavelet-denoised record (``DiagnosisConfig.denoise``).
    med : MEDResult
        The minimum-entropy deconvolution (``DiagnosisConfig.deconvolution="med"``).
    events : EventAnalysis
        A and B of every passage from the step template (outer race only).
    impacts : ImpactEvents
        The envelope event path (entry onset → exit impact on the passage-averaged squared envelope,
        :mod:`diagnostics.events.impacts`), run when the step template gives no width.
    width : WidthEstimate
        The combined T_AB, the width and the verdict (``method`` says which event path carried it).
    """

    validation: object | None = None
    prewhitened: np.ndarray | None = None
    band: object | None = None
    fault: object | None = None
    detection: object | None = None
    denoised: np.ndarray | None = None
    med: object | None = None
    events: object | None = None
    impacts: object | None = None
    width: object | None = None

    def ran(self) -> tuple[str, ...]:
        """Names of the stages that ran, in order."""
        return tuple(f.name for f in fields(self) if getattr(self, f.name) is not None)


@dataclass(frozen=True, kw_only=True)
class Diagnosis:
    """What ``spall diagnose`` reports for one record.

    ``width_mm`` is None unless the fault is an outer-race spall whose entry and exit are resolved;
    ``verdict_code`` and ``reasons`` (:class:`~diagnostics.verdicts.Reason`: code, value, limit) say why
    in codes (:mod:`diagnostics.verdicts`), ``verdict`` in words;
    ``stages`` keeps every stage's output object (for plots and reports, not serialised).
    """

    file: str | None
    fs_hz: float
    n_samples: int
    shaft_speed_hz: float
    bearing: dict
    fault_type: str
    fault_frequency_hz: float | None
    expected_frequency_hz: float | None
    band_hz: tuple[float, float] | None
    n_passages: int
    t_ab_s: float | None
    t_ab_ci_s: tuple[float, float] | None
    width_mm: float | None
    width_ci_mm: tuple[float, float] | None
    resolvable: bool
    min_resolvable_width_mm: float | None
    passages: tuple[Passage, ...] = ()
    width_upper_bound_mm: float | None = None
    #: the defect's angular extent Δφ about the bearing axis, degrees, and its 95 % interval
    extent_deg: float | None = None
    extent_ci_deg: tuple[float, float] | None = None
    #: which estimator carried T_AB: "step_template" (rig-rate steps), "impact_envelope" (entry onset →
    #: exit impact in the averaged envelope) or "impact_echo" (the entry's echo in that envelope)
    event_method: str | None = None
    #: where ``shaft_speed_hz`` came from, in words ("given (--rpm)", "X200RPM = 1723 rpm ...")
    shaft_speed_source: str | None = None
    # fault detection (diagnostics.detection): statistic of the reported type (of the strongest
    # candidate when none is reported), its false-alarm p-value, and the threshold it must exceed
    fault_statistic: float | None = None
    fault_p_value: float | None = None
    fault_threshold: float | None = None
    verdict: str = ""
    verdict_code: str = ""
    reasons: tuple = ()
    notes: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()
    settings: dict = field(default_factory=dict)
    stages: DiagnosisStages = field(default_factory=DiagnosisStages, repr=False, compare=False)

    def to_dict(self) -> dict:
        """JSON-ready mapping: the keys of issue 3 plus ``verdict``, ``verdict_code``, ``reasons``, ``notes``,
        ``warnings``, ``settings`` (strict JSON: NaN → null, ±inf → "inf"/"-inf")."""
        return json_safe({
            "file": self.file,
            "fs_hz": float(self.fs_hz),
            "n_samples": int(self.n_samples),
            "shaft_speed_hz": float(self.shaft_speed_hz),
            "shaft_speed_source": self.shaft_speed_source,
            "bearing": self.bearing,
            "fault_type": self.fault_type,
            "fault_frequency_hz": _f(self.fault_frequency_hz),
            "expected_frequency_hz": _f(self.expected_frequency_hz),
            "band_hz": None if self.band_hz is None else [float(b) for b in self.band_hz],
            "n_passages": int(self.n_passages),
            "t_ab_s": _f(self.t_ab_s),
            "t_ab_ci_s": None if self.t_ab_ci_s is None else [float(b) for b in self.t_ab_ci_s],
            "width_mm": _f(self.width_mm),
            "width_ci_mm": None
            if self.width_ci_mm is None
            else [float(b) for b in self.width_ci_mm],
            "resolvable": bool(self.resolvable),
            "min_resolvable_width_mm": _f(self.min_resolvable_width_mm),
            "width_upper_bound_mm": _f(self.width_upper_bound_mm),
            "extent_deg": _f(self.extent_deg),
            "extent_ci_deg": None if self.extent_ci_deg is None else [float(b) for b in self.extent_ci_deg],
            "event_method": self.event_method,
            "fault_statistic": _f(self.fault_statistic),
            "fault_p_value": _f(self.fault_p_value),
            "fault_threshold": _f(self.fault_threshold),
            "passages": [{"t_entry_s": p.t_entry_s, "t_exit_s": p.t_exit_s} for p in self.passages],
            "verdict": self.verdict,
            "verdict_code": self.verdict_code,
            "reasons": [r.to_dict() for r in self.reasons],
            "notes": list(self.notes),
            "warnings": list(self.warnings),
            "settings": self.settings,
        })

    def headline(self) -> str:
        """The answer in one line: the width, or in plain words why there is none."""
        kind = self.fault_type.replace("_", " ")
        if self.fault_type == "none":
            if self.verdict == UNNAMED_COMB_VERDICT:
                return "no bearing fault type confirmed — a fault comb is significant (see the notes)"
            return "no bearing fault found"
        if self.fault_type != "outer_race":
            return f"{kind} fault found — no spall width (sizing is for outer-race spalls only)"
        if self.width_mm is not None:
            ci = ""
            if self.width_ci_mm is not None:
                ci = f" (95 % interval {self.width_ci_mm[0]:.3g}–{self.width_ci_mm[1]:.3g} mm)"
            ext = "" if self.extent_deg is None else f", extent {self.extent_deg:.3g}°"
            return f"outer-race spall, width L = {self.width_mm:.3g} mm{ci}{ext}"
        if self.width_upper_bound_mm is not None:
            return (f"outer-race spall smaller than the record can resolve: L < "
                    f"{self.width_upper_bound_mm:.3g} mm")
        return "outer-race fault found — no width (see why below)"

    def summary(self) -> str:
        """Human summary: the answer first, then how it was obtained, then the technical reasons."""
        name = self.file or "<signal>"
        rpm = 60.0 * self.shaft_speed_hz
        src = f", {self.shaft_speed_source}" if self.shaft_speed_source else ""
        lines = [
            f"{name}: {self.headline()}",
            f"  speed: {rpm:.0f} rpm ({self.shaft_speed_hz:.3f} Hz){src}",
            f"  record: {self.n_samples} samples at {self.fs_hz:g} Hz ({self.n_samples / self.fs_hz:.2f} s), "
            f"bearing {self.bearing.get('name', '?')}",
        ]
        if self.fault_type != "none":
            ff = "" if self.fault_frequency_hz is None else f" at {self.fault_frequency_hz:.3f} Hz"
            ex = (
                ""
                if self.expected_frequency_hz is None
                else f" (expected {self.expected_frequency_hz:.3f} Hz from the speed and the bearing)"
            )
            lines.append(f"  fault: {self.fault_type.replace('_', ' ')}{ff}{ex}")
        if self.band_hz is not None:
            lo, hi = (float(b) for b in self.band_hz)
            txt = f"{lo / 1e3:.3g}–{hi / 1e3:.3g} kHz" if hi >= 1e3 else f"{lo:.0f}–{hi:.0f} Hz"
            lines.append(
                f"  band: {txt} — the frequency range the analysis listened to: the one where the "
                "fault's repeated impacts stand out most above the rest of the machine's vibration; "
                "the record was filtered to it before the fault frequency and the entry/exit events "
                "were measured"
            )
        if self.fault_type == "outer_race" and self.t_ab_s is not None:
            lo, hi = self.t_ab_ci_s
            caveat = "" if self.resolvable else " — the fit's value, not a measurement (see below)"
            how = {"impact_envelope": ", entry onset to exit impact in the passage-averaged envelope",
                   "impact_echo": ", the delay of the entry's echo in the passage-averaged envelope",
                   "step_template": ", entry and exit steps"}.get(self.event_method or "", "")
            lines.append(
                f"  passages: {self.n_passages}; entry-to-exit time T_AB {self.t_ab_s * 1e6:.1f} µs "
                f"(95 % {lo * 1e6:.1f}–{hi * 1e6:.1f} µs{how}){caveat}"
            )
        if self.verdict and self.width_mm is None:
            lines.append(f"  why: {self.verdict}")
        elif self.verdict and not self.verdict.startswith("width"):  # the headline already says the width
            lines.append(f"  detail: {self.verdict}")
        lines += [f"  warning: {w}" for w in self.warnings]
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)
