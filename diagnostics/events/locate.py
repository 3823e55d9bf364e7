"""The event stage's entry point: :func:`locate_events` — the readings of a record and the choice.

A record is read as recorded and, when an in-band resonance is suspected (or asked for), with the
resonance inverted; both readings go through the estimator and the one the two-pulse model explains
better is kept, the other reported with it.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from diagnostics._checks import as_signal, check_fs
from diagnostics.events import step_template
from diagnostics.events.analysis import EventAnalysis, rescale
from diagnostics.events.resonance import invert_resonance, resonance_from_template, resonance_peak
from diagnostics.events.settings import EventSettings
from spall_core.errors import ParameterError, SignalError

__all__ = ["locate_events"]

#: Fewest samples a record needs before any analysis (the timing filter and a period fold).
MIN_SAMPLES = 16
#: Highest fault frequency as a fraction of fs: a passage needs a few samples on each side of B.
MAX_FAULT_FRACTION = 0.25
#: Segment length (samples) of the resonance search in the averaged passage: the template is one
#: period long and holds no fault comb, so short segments resolve its ringing best.
TEMPLATE_PERIOD_SAMPLES = 64


def locate_events(x, fs, *, fault_frequency_hz: float,
                  settings: EventSettings | None = None) -> EventAnalysis:
    """Find A and B in every passage of an outer-race fault and fit them to sub-sample precision.

    Parameters
    ----------
    x : (n,) array
        The record (any units; mean and slow drift do not matter).
    fs : float
        Sampling rate, Hz.
    fault_frequency_hz : float
        Measured outer-race fault frequency (BPFO), Hz; sets the passage period.
    settings : EventSettings, optional

    Returns
    -------
    EventAnalysis

    Raises
    ------
    SignalError
        Fewer than 3 complete passages, or no exit pulse can be fitted (whichever reading was asked
        for: with ``invert_resonance="always"`` too).
    """
    settings = EventSettings() if settings is None else settings
    x = as_signal(x, min_samples=MIN_SAMPLES)
    fs = check_fs(fs)
    if not (math.isfinite(fault_frequency_hz) and 0 < fault_frequency_hz < fs * MAX_FAULT_FRACTION):
        raise ParameterError(f"fault_frequency_hz={fault_frequency_hz!r} must be in (0, fs/4 = {fs / 4:g})")
    period = fs / fault_frequency_hz
    # work at unit peak (every statistic here is scale-free; subnormal or huge records stay finite)
    scale = float(np.max(np.abs(x - x.mean())))
    if not scale > 0:
        raise SignalError("the record is constant: no entry/exit events")
    raw = (x - x.mean()) / scale
    return rescale(_readings(raw, fs, period, settings), scale)


def _readings(raw, fs, period, settings):
    """The reading kept for a unit-peak record: as recorded and/or with its resonance inverted.

    ``raw`` is the stage's own copy of the record: a resonance's inversion is written over it.

    Each reading is fitted (``fit_reading``) and only the one kept is finished (``finish``: its
    bootstrap, period and other pulse groups, which the other one's comparison does not read).
    """
    estimate, finish = step_template.fit_reading, step_template.finish
    plain, error = None, None
    try:
        plain = estimate(raw, fs, period, settings, None, [])
    except SignalError as exc:
        error = exc
    if settings.invert_resonance != "never":
        peak = resonance_peak(raw, settings, period_samples=period)
        if peak is None and plain is not None:
            # under noise the resonance hides in the record's spectrum but not in the averaged
            # passage, whose noise is N times lower
            peak = resonance_peak(plain.template_raw, settings, period_samples=TEMPLATE_PERIOD_SAMPLES)
        if peak is not None:
            kept, extra = _with_inversion(raw, fs, period, settings, plain, peak, estimate)
            plain = None  # the reading not kept is released before the kept one is finished
            return dataclasses.replace(finish(kept), **extra)
    if plain is None:  # no reading at all: the plain one's reason (bug: was an AttributeError)
        raise error
    return finish(plain)


def _with_inversion(raw, fs, period, settings, plain, peak, estimate):
    """(the reading kept, the fields it carries of the other) when a resonance candidate is tried."""
    nu0, q, peak_ratio = peak
    if plain is not None:
        # the averaged passage rings with the resonance after B: its pole pair is measured there far
        # more precisely than from the spectrum's half-power width
        nu0, q = resonance_from_template(plain.template_raw, plain.template_t_b_samples, nu0, q)
    note = f"in-band resonance at {nu0 * fs:.0f} Hz (Q ≈ {q:.0f}) inverted before timing"
    # the inverted record is written over the stage's own unit-peak copy, which nothing reads
    # again (the plain reading and the peak search are done with it): one record's size less
    # while the inverted reading is fitted
    raw[...] = invert_resonance(raw, nu0, q)
    try:
        inverted = estimate(raw, fs, period, settings, {"frequency_hz": nu0 * fs, "q": q}, [note])
    except SignalError:
        if plain is None:
            raise
        return plain, {}
    if plain is None or settings.invert_resonance == "always":
        return inverted, {}
    # with and without inverting the resonance: keep the reading the pulse model explains best, and
    # remember the other one (when they disagree the events depend on the inversion)
    best, other = sorted((plain, inverted), key=lambda r: r.fit_residual)
    return best, dict(alternative_t_ab_s=other.template_t_ab_s, alternative_fit_residual=other.fit_residual,
                      resonance_candidate={"frequency_hz": nu0 * fs, "q": q, "ratio": peak_ratio})
