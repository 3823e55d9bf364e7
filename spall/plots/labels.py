"""Words and SI-prefixed numbers for figures, tables and summaries (one place, so they agree).

Values are SI inside the code; these functions only choose how a person reads them: a time of
9.44e-5 s is written ``94.41 µs``, a band (0, 7680) Hz ``0–7.68 kHz``, the code ``outer_race``
``outer race``.
"""

from __future__ import annotations

import math

__all__ = ["band_label", "fault_label", "si_frequency", "si_time"]

_FAULT_WORDS = {
    "outer_race": "outer race",
    "inner_race": "inner race",
    "ball": "ball (rolling element)",
    "cage": "cage",
    "none": "no fault",
}


def fault_label(code) -> str:
    """``outer_race`` → ``outer race``; None → ``—``; unknown codes lose their underscores."""
    if code is None:
        return "—"
    return _FAULT_WORDS.get(str(code), str(code).replace("_", " "))


def _finite(x) -> bool:
    try:
        return x is not None and math.isfinite(float(x))
    except (TypeError, ValueError):
        return False


def si_time(t_s, *, digits: int = 4) -> str:
    """A time in seconds with an SI prefix (s, ms, µs, ns) and ``digits`` significant digits.

    >>> si_time(9.440849e-5)
    '94.41 µs'
    >>> si_time(0.0013254)
    '1.325 ms'
    """
    if not _finite(t_s):
        return "—"
    t = float(t_s)
    a = abs(t)
    for scale, unit in ((1.0, "s"), (1e-3, "ms"), (1e-6, "µs"), (1e-9, "ns")):
        if a >= scale or unit == "ns":
            v = t / scale
            break
    if v == 0:
        return f"0 {unit}"
    decimals = max(digits - 1 - math.floor(math.log10(abs(v))), 0)
    return f"{v:.{decimals}f} {unit}"


def si_frequency(f_hz, *, digits: int = 3) -> str:
    """A frequency in Hz with an SI prefix (Hz, kHz, MHz) and ``digits`` significant digits."""
    if not _finite(f_hz):
        return "—"
    f = float(f_hz)
    for scale, unit in ((1e6, "MHz"), (1e3, "kHz"), (1.0, "Hz")):
        if abs(f) >= scale or unit == "Hz":
            v = f / scale
            break
    if v == 0:
        return "0 Hz"
    return f"{v:.{digits}g} {unit}"


def band_label(band_hz) -> str:
    """``(0, 7680)`` → ``0–7.68 kHz``; ``(150, 900)`` → ``150–900 Hz``; None → ``whole record``."""
    if band_hz is None:
        return "whole record"
    lo, hi = (float(b) for b in band_hz)
    if hi >= 1e3:
        return f"{lo / 1e3:.3g}–{hi / 1e3:.3g} kHz" if lo else f"0–{hi / 1e3:.3g} kHz"
    return f"{lo:.3g}–{hi:.3g} Hz"
