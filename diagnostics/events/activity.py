"""Is there an entry event where the two-step fit put A? The raw passage's activity there.

The two-pulse fit (:mod:`diagnostics.events.fit`) works on the *timing* signal, a zero-phase
band-pass of the record: its pulse has side lobes on both sides, so a single event (a spall
narrower than the record resolves, or a healthy bearing's varying-compliance kink) also shows
lobes a few samples *before* it, and the fit can put an "entry" on one of them or on a noise
ripple in the quiet stretch before the exit. A real entry is the ball unloading (Cui et al.,
JSV 364 (2016), point A): the contact force steps down, and the *raw* averaged passage — not
filtered, so without side lobes — responds there. This module measures that response as a
one-event/two-event contrast: under "one event (at B) only" the samples at A are background,
under "two events" they carry the entry's response.

``entry_activity = mean(x̄[A−1 : A+3]²) / mean(x̄[A−40 : A−4]²)`` on the raw averaged passage
``x̄``, the entry window stopping a sample before B so B's own response does not count. Measured
(``datasets/honesty.toml``, 630 records, and ``datasets/benchmark.toml``, 1,008 records; rig rate,
both resonances, SNR −5 dB to noise-free):

* on the 446 widths of 0.5–5 mm spalls the step template gave, the statistic's 1st percentile is
  20 and its minimum 2.1 — that record's width was 75 % off;
* on the 10 confident wrong widths of sub-resolution spalls (0.02–0.45 mm; the fit's A 5–37
  samples before B in the quiet) it was 0.95–7.2, and 143 for the one whose A sat on the merged
  events themselves (0.45 mm, 2.7 samples read as 5.05).

So a limit of 10 (:attr:`diagnostics.verdicts.VerdictPolicy.min_entry_activity`) sits between
the two populations. Alone it is not a detector of a second event: on sub-resolution records
whose fit put A at least 5 samples before B, 15 % (18 of 122) still pass it (A on a real feature
of the passage — a VC kink, ringing). It is one more necessary condition of a width, beside the
others of :func:`diagnostics.verdicts.judge`.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["BACKGROUND_WINDOW", "ENTRY_WINDOW", "entry_activity"]

#: Samples around A holding the entry's response (from A − 1 to A + 3; the timing's ±1 sample).
ENTRY_WINDOW = (1, 3)
#: Samples before A that are background: from A − 40 to A − 4 (clear of the entry's onset).
BACKGROUND_WINDOW = (40, 4)
#: The entry window ends this many samples before B.
EXIT_GUARD = 1


def entry_activity(template_raw, t_a, t_b) -> float:
    """Mean square of the raw averaged passage at the fitted entry over that of the stretch before it.

    Parameters
    ----------
    template_raw : (n,) array
        Raw (not band-passed) averaged passage, zero mean, any units.
    t_a, t_b : float
        Fitted entry and exit positions, samples of ``template_raw``.

    Returns
    -------
    float
        The ratio (scale-free: 1 ≈ no event at A). ``inf`` for activity over a silent background,
        ``nan`` when the windows do not fit in the passage (A within a few samples of its start).
    """
    x = np.asarray(template_raw, float)
    a, b = round(float(t_a)), round(float(t_b))
    lo, hi = a - ENTRY_WINDOW[0], min(a + ENTRY_WINDOW[1], b - EXIT_GUARD)
    bg_lo, bg_hi = max(0, a - BACKGROUND_WINDOW[0]), a - BACKGROUND_WINDOW[1]
    if lo < 0 or hi <= lo or bg_hi - bg_lo < 8 or hi > x.size:
        return math.nan
    entry = float(np.mean(x[lo:hi] ** 2))
    background = float(np.mean(x[bg_lo:bg_hi] ** 2))
    if background <= 0:
        return math.inf if entry > 0 else math.nan
    return entry / background
