"""Result records of a diagnosis: frozen dataclasses with ``to_dict()`` for JSON (issue 3 keys)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Diagnosis", "Passage"]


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


@dataclass(frozen=True, kw_only=True)
class Diagnosis:
    """What ``spall diagnose`` reports for one record.

    ``width_mm`` is None unless the fault is an outer-race spall whose entry and exit are resolved;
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
    # fault detection (diagnostics.detection): statistic of the reported type (of the strongest
    # candidate when none is reported), its false-alarm p-value, and the threshold it must exceed
    fault_statistic: float | None = None
    fault_p_value: float | None = None
    fault_threshold: float | None = None
    verdict: str = ""
    notes: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()
    settings: dict = field(default_factory=dict)
    stages: dict = field(default_factory=dict, repr=False, compare=False)

    def to_dict(self) -> dict:
        """JSON-ready mapping: the keys of issue 3 plus ``verdict``, ``notes``, ``warnings``, ``settings``."""
        return {
            "file": self.file,
            "fs_hz": float(self.fs_hz),
            "n_samples": int(self.n_samples),
            "shaft_speed_hz": float(self.shaft_speed_hz),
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
            "fault_statistic": _f(self.fault_statistic),
            "fault_p_value": _f(self.fault_p_value),
            "fault_threshold": _f(self.fault_threshold),
            "passages": [{"t_entry_s": p.t_entry_s, "t_exit_s": p.t_exit_s} for p in self.passages],
            "verdict": self.verdict,
            "notes": list(self.notes),
            "warnings": list(self.warnings),
            "settings": _jsonable(self.settings),
        }

    def summary(self) -> str:
        """Short human summary (a few lines)."""
        lines = [
            f"{self.file or '<signal>'}: {self.n_samples} samples at {self.fs_hz:g} Hz, "
            f"shaft {self.shaft_speed_hz:.3f} Hz, bearing {self.bearing.get('name', '?')}"
        ]
        if self.fault_type == "none":
            lines.append("  no bearing fault found")
        else:
            ff = "" if self.fault_frequency_hz is None else f" at {self.fault_frequency_hz:.3f} Hz"
            ex = (
                ""
                if self.expected_frequency_hz is None
                else f" (expected {self.expected_frequency_hz:.3f} Hz)"
            )
            lines.append(f"  fault: {self.fault_type.replace('_', ' ')}{ff}{ex}")
        if self.band_hz is not None:
            lines.append(f"  band: {self.band_hz[0]:.0f}–{self.band_hz[1]:.0f} Hz")
        if self.fault_type == "outer_race" and self.t_ab_s is not None:
            lo, hi = self.t_ab_ci_s
            caveat = "" if self.resolvable else " — the fit's value, not a measurement (see below)"
            lines.append(
                f"  passages: {self.n_passages}; T_AB {self.t_ab_s * 1e6:.1f} µs "
                f"(95 % {lo * 1e6:.1f}–{hi * 1e6:.1f} µs){caveat}"
            )
        if self.verdict:
            lines.append(f"  {self.verdict}")
        lines += [f"  warning: {w}" for w in self.warnings]
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, complex):
        return [obj.real, obj.imag]
    return obj
