"""Settings of the A/B event stage, validated field by field at construction."""

from __future__ import annotations

import math
import numbers
from dataclasses import asdict, dataclass

from spall_core.errors import ParameterError

__all__ = ["INVERT_RESONANCE", "EventSettings"]

#: Choices of :attr:`EventSettings.invert_resonance`.
INVERT_RESONANCE = ("always", "auto", "never")


def _number(name, value, *, lo=None, hi=None, lo_open=True, hi_open=True, hint=""):
    """``value`` as float, or a ParameterError naming the field, its value and the allowed range."""
    bad = isinstance(value, bool) or not isinstance(value, numbers.Real)
    v = math.nan if bad else float(value)
    ok = math.isfinite(v)
    if ok and lo is not None:
        ok = v > lo if lo_open else v >= lo
    if ok and hi is not None:
        ok = v < hi if hi_open else v <= hi
    if not ok:
        left = ("(" if lo_open else "[") + ("-inf" if lo is None else f"{lo:g}")
        right = ("inf" if hi is None else f"{hi:g}") + (")" if hi_open else "]")
        rng = f"{left}, {right}"
        raise ParameterError(f"EventSettings {name}={value!r} must be a finite number in {rng}{hint}")
    return v


def _pair(name, value):
    """A (lo, hi) pair of numbers with 0 < lo < hi <= 0.5 (fractions of fs)."""
    try:
        lo, hi = value
    except (TypeError, ValueError):
        raise ParameterError(
            f"EventSettings {name}={value!r} must be a pair (lo, hi) of fractions of fs") from None
    lo = _number(f"{name}[0]", lo, lo=0.0, hi=0.5, hi_open=False)
    hi = _number(f"{name}[1]", hi, lo=0.0, hi=0.5, hi_open=False)
    if not lo < hi:
        raise ParameterError(
            f"EventSettings {name}={value!r}: lo must be below hi (fractions of fs, 0 < lo < hi <= 0.5)")
    return lo, hi


@dataclass(frozen=True, kw_only=True)
class EventSettings:
    """Settings of the A/B event stage (fractions are of the sampling rate fs).

    Every field is checked when the settings are made, so a bad value is reported under its own name
    before any work is done.

    Parameters
    ----------
    highpass_fractions : (float, float)
        Raised-cosine high-pass of the timing filter: zero below ``lo·fs``, one above ``hi·fs``.
        It must lie above the step-excited modes (shaft–contact ≈ 1.2–1.9 kHz and its harmonic; the
        default 0.24–0.29·fs is 3.7–4.5 kHz at 15,360 Hz).
    lowpass_fractions : (float, float)
        Raised-cosine low-pass: one below ``lo·fs``, zero above ``hi·fs``. The record's own anti-alias
        filter must be flat below ``lo·fs``. Its lower edge must lie above the upper edge of both
        high-passes (``highpass_fractions`` and ``refine_highpass_fractions``).
    max_angle_fraction : float in (0, 1)
        Longest A→B interval searched, as a fraction of the fault period (a spall cannot span more than
        the ball spacing; 0.5 covers the 6307 up to its ball diameter).
    fit_margin_samples : float >= 2
        Fit window beyond A and B, samples (12: the timing pulse decays within about 10 samples).
    refine_highpass_fractions : (float, float) or None
        High-pass of a second, refining pass (further above the modes, so less of the ringing A
        excites leaks under B — the trap at L ≈ 1 mm); used when the first pass finds T_AB of at least
        ``refine_min_samples`` (shorter intervals keep the wider first band, whose shorter pulse
        separates close events better). None: one pass.
    refine_min_samples : float >= 0
        Shortest first-pass T_AB (samples) for which the refining pass is run.
    passage_jitter : float in [0, 0.5)
        Largest passage-to-passage timing jitter (cage slip), as a fraction of the fault period: how
        far from its predicted time a passage's exit pulse is looked for. Not the relative tolerance
        on the fault *frequency* (``DiagnosisConfig.slip_tolerance``).
    invert_resonance : {"auto", "never", "always"}
        Whether to invert an in-band resonance before timing.
    outlier_k : float > 0
        Passages whose T_AB lies further than ``k`` scaled MADs from the median are dropped.
    n_bootstrap : int >= 2
        Bootstrap resamples of the passages (each re-fitted).
    seed : int >= 0
        Seed of the bootstrap.
    resonance_q_min : float > 0
        Quality factor above which a spectral peak in the timing band counts as a resonance.
    """

    highpass_fractions: tuple[float, float] = (0.24, 0.29)
    lowpass_fractions: tuple[float, float] = (0.38, 0.45)
    max_angle_fraction: float = 0.5
    fit_margin_samples: float = 12.0
    refine_highpass_fractions: tuple[float, float] | None = (0.29, 0.33)
    refine_min_samples: float = 5.0
    passage_jitter: float = 0.03
    invert_resonance: str = "auto"
    outlier_k: float = 3.5
    n_bootstrap: int = 200
    seed: int = 0
    resonance_q_min: float = 3.0

    def __post_init__(self):
        _, h1 = _pair("highpass_fractions", self.highpass_fractions)
        l0, _ = _pair("lowpass_fractions", self.lowpass_fractions)
        if not h1 < l0:
            raise ParameterError(
                "timing band must satisfy 0 < highpass lo < hi < lowpass lo < hi <= 0.5 (fractions of fs); "
                f"got highpass_fractions={self.highpass_fractions}, "
                f"lowpass_fractions={self.lowpass_fractions}"
            )
        if self.refine_highpass_fractions is not None:
            _, r1 = _pair("refine_highpass_fractions", self.refine_highpass_fractions)
            if not r1 < l0:
                raise ParameterError(
                    f"EventSettings lowpass_fractions={self.lowpass_fractions}: its lower edge must lie "
                    f"above the upper edge {r1:g} of "
                    f"refine_highpass_fractions={self.refine_highpass_fractions} "
                    f"(the refining band would be empty); raise lowpass_fractions[0] above {r1:g}, lower "
                    "refine_highpass_fractions, or set refine_highpass_fractions=None")
        _number("max_angle_fraction", self.max_angle_fraction, lo=0.0, hi=1.0)
        _number("fit_margin_samples", self.fit_margin_samples, lo=2.0, hi=None, lo_open=False,
                hint=" (samples; the fit needs the pulse's main lobes on both sides of A and B)")
        _number("refine_min_samples", self.refine_min_samples, lo=0.0, lo_open=False)
        _number("passage_jitter", self.passage_jitter, lo=0.0, hi=0.5, lo_open=False,
                hint=" (fraction of the fault period; 0.01–0.03 for cage slip)")
        if self.invert_resonance not in INVERT_RESONANCE:
            raise ParameterError(
                f"invert_resonance={self.invert_resonance!r}; choose one of 'always', 'auto', 'never'"
            )
        _number("outlier_k", self.outlier_k, lo=0.0)
        for name, least in (("n_bootstrap", 2), ("seed", 0)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < least:
                raise ParameterError(f"EventSettings {name}={value!r} must be an integer >= {least}")
        _number("resonance_q_min", self.resonance_q_min, lo=0.0)

    def to_dict(self) -> dict:
        return asdict(self)
