"""Echo estimator of the entry → exit delay: the cepstrum of the passage-averaged squared envelope.

A passage of a ball through an outer-race spall holds two events, the entry and the exit, that drive
the same structure. In one band the averaged squared envelope is then close to
``y(t) = g(t) * (a·δ(t) + b·δ(t − τ))``, with ``g`` the band's response to an event, so

    log|Y(f)| = log|G(f)| + log|b| + log|1 + (a/b)·e^{i2πfτ}|,

whose last term is a ripple of "quefrency" τ on the smooth ``log|G|`` (Bogert, Healy & Tukey 1963;
Randall, *Vibration-based Condition Monitoring*, Wiley 2011, Sec. 3.6: the cepstrum detects echoes).
The smooth part is taken off with a low-order polynomial and the cosine transform of the rest peaks
at τ. Nothing here depends on the response's shape or on where an onset threshold sits, so the
estimate survives transfer paths that hide the entry's foot; a weak entry (``a ≪ b``) still makes a
ripple of depth ``a/b``.

The confounder is the **beat**: two modes in one band make the exit's own decay beat, a ripple at the
beat period ``1/|f1 − f2|`` that belongs to that band's modes. An echo delay is the same in every
band, so a delay is accepted only where bands that share no frequency agree on it
(:func:`echo_consensus`); and because the entry comes *before* the exit, the averaged envelope must
carry energy one delay before each band's exit peak (:func:`entry_contrast_db`) — a beat, which rings
after the exit, has none there.

The entry is not always the weaker event: on HIT-SM MFS's 5° spalls the ball's entry strikes the
structure as hard as its exit, and in the faster bands the *earlier* event is the passage's highest
point, so nothing stands one delay before it. The delay is then an echo of two events of the passage
when both are there, of comparable strength, at the same two instants in bands that share no
frequency (:func:`balanced_pair_bands`). An echo of *one* event is not: a beat of two modes lives in
the band that holds them, and the exit's own rebound or ringing after the strike is far weaker than
the strike in the fast bands, where ringing decays soonest (simulated sub-resolution spalls: the later
"event" 11–20 dB below the strike above 5 kHz, within 6 dB only in the 1–5 kHz bands).

The delay runs from the entry's effective instant (the steepest de-stressing) to the exit's (the
strike on the trailing edge); :meth:`diagnostics.events.FiniteBallMapping.offsets_m` with
``reference="echo"`` states what that means for the width.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from diagnostics._products import rows_matmul
from spall_core.errors import ParameterError

__all__ = ["EchoEvents", "EchoSettings", "band_cepstrum_z", "echo_consensus", "entry_contrast_db",
           "locate_echo"]


@dataclass(frozen=True, kw_only=True)
class EchoSettings:
    """Settings of the echo estimator.

    Parameters
    ----------
    background_percentile : float in (0, 50)
        The averaged envelope's background (this percentile) is taken off before the cepstrum, so the
        gap between passages does not enter the spectrum as a rectangular window.
    poly_order : int in [1, 8]
        Order of the polynomial in frequency that removes the smooth ``log|G(f)|``.
    min_band_periods : float > 0
        Shortest delay, in periods of the band's width (``1/(f_hi − f_lo)``): below it the ripple
        is the band edge's own.
    min_delay_fraction, max_delay_fraction : float in (0, 1)
        Delays searched, as fractions of the passage period.
    z_min : float > 0
        A band supports a delay when its cepstrum there stands this many robust standard deviations
        above its median over the searched delays.
    tolerance : float in (0, 0.5)
        Relative tolerance of two bands' delays.
    min_disjoint_bands : int >= 2
        Bands sharing no frequency that must support the delay for it to stand on its own.
    min_corroborated_bands : int >= 2
        Fewer disjoint bands (at least this many) support a delay that the entry-onset reading, a
        second estimator of the same interval, must confirm (:attr:`EchoEvents.corroborable`): a beat
        that two bands share by chance does not also make the onset reading's two event groups.
    min_entry_contrast_db : float > 0
        The averaged envelope one delay before the exit must clear the background by this much in the
        supporting bands (the entry is a real event before the exit, not a beat after it).
    max_pair_imbalance_db : float > 0
        ... or, where the earlier event is a band's strongest, both events must stand within this
        many dB of each other, at the same two instants, in ``min_disjoint_bands`` bands sharing no
        frequency (:func:`balanced_pair_bands`; 6 dB: HIT-SM MFS OR5's two events lie within 0.8–4.5 dB
        of each other in every band from 1.4 to 22 kHz, a simulated strike's later ringing lies 11–20
        dB below it above 5 kHz).
    n_bootstrap : int >= 20
        Passage resamples for the delay's interval.
    seed : int
    """

    background_percentile: float = 20.0
    poly_order: int = 3
    min_band_periods: float = 3.0
    min_delay_fraction: float = 0.004
    max_delay_fraction: float = 0.6
    z_min: float = 4.0
    tolerance: float = 0.05
    min_disjoint_bands: int = 3
    min_corroborated_bands: int = 2
    corroboration_tolerance: float = 0.15
    min_entry_contrast_db: float = 6.0
    max_pair_imbalance_db: float = 6.0
    n_bootstrap: int = 100
    seed: int = 0

    def __post_init__(self):
        checks = (("background_percentile", 0, 50), ("min_delay_fraction", 0, 1),
                  ("max_delay_fraction", 0, 1), ("tolerance", 0, 0.5), ("corroboration_tolerance", 0, 0.5))
        for name, lo, hi in checks:
            v = getattr(self, name)
            if not (isinstance(v, int | float) and lo < v < hi):
                raise ParameterError(f"EchoSettings.{name}={v!r} must lie in ({lo}, {hi})")
        if self.min_delay_fraction >= self.max_delay_fraction:
            raise ParameterError(f"EchoSettings.min_delay_fraction={self.min_delay_fraction!r} must be below "
                                 f"max_delay_fraction={self.max_delay_fraction!r}")
        for name in ("min_band_periods", "z_min", "min_entry_contrast_db", "max_pair_imbalance_db"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ParameterError(f"EchoSettings.{name}={v!r} must be a finite number > 0")
        for name, lo, hi in (("poly_order", 1, 8), ("min_disjoint_bands", 2, 20),
                             ("min_corroborated_bands", 2, 20), ("n_bootstrap", 20, 10**5)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
                raise ParameterError(f"EchoSettings.{name}={v!r} must be an int in [{lo}, {hi}]")
        if self.min_corroborated_bands > self.min_disjoint_bands:
            raise ParameterError(f"EchoSettings.min_corroborated_bands={self.min_corroborated_bands!r} "
                                 f"must not exceed min_disjoint_bands={self.min_disjoint_bands!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int):
            raise ParameterError(f"EchoSettings.seed={self.seed!r} must be an int")

    def to_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}


@dataclass(frozen=True, kw_only=True)
class EchoEvents:
    """Result of :func:`locate_echo`.

    Attributes
    ----------
    t_s : float or None
        The entry → exit delay, s (None: no delay that disjoint bands agree on).
    t_ci_s : (float, float) or None
        Its 95 % bootstrap interval over the passages, s (only for an accepted or corroborable delay).
    n_disjoint : int
        Bands sharing no frequency that support it.
    bands_hz : tuple of (float, float)
        The supporting bands.
    entry_contrast_db : float
        Median over the supporting bands of the level one delay before the exit over the background.
    accepted : bool
        The delay passed every test (disjoint support, the entry before the exit).
    reason : str or None
        Why it was not accepted.
    corroborable : bool
        Not accepted only because fewer disjoint bands (``min_corroborated_bands`` or more, but below
        ``min_disjoint_bands``) support it.
    corroborated : bool
        Corroborable, and the entry-onset reading of the same passages agrees with it within
        ``corroboration_tolerance`` (set by :func:`diagnostics.events.impacts.locate_impacts`): it
        may carry a width (:func:`diagnostics.width.estimate_width_from_impacts`).
    balanced_bands : int
        Disjoint supporting bands that show both events within ``max_pair_imbalance_db`` of each other
        at the same instants (:func:`balanced_pair_bands`); counted only where nothing stands one
        delay before the exit (0 otherwise).
    """

    t_s: float | None
    t_ci_s: tuple | None
    n_disjoint: int
    bands_hz: tuple
    entry_contrast_db: float
    accepted: bool
    reason: str | None
    corroborable: bool = False
    corroborated: bool = False
    balanced_bands: int = 0

    @property
    def usable(self) -> bool:
        """The delay may carry a width: accepted on its own, or corroborated by the onset reading."""
        return self.accepted or self.corroborated


def band_cepstrum_z(avg, fs, band, period, s: EchoSettings | None = None):
    """Robust z-score of the echo cepstrum of one band's averaged passage at every delay (samples).

    Parameters
    ----------
    avg : (n,) or (m, n) array
        Passage-averaged squared envelope of the band (one period around the exit); rows are
        evaluated independently (the bootstrap's resampled averages at once).
    fs : float
        Sampling rate, Hz.
    band : (float, float)
        The band, Hz: its width bounds the envelope's bandwidth, so only ``f < f_hi − f_lo`` is used.
    period : float
        Passage period, samples.

    Returns
    -------
    array of the shape of ``avg``
        ``(c(q) − median) / (1.4826·MAD)`` over the searched delays, NaN outside them (and on rows
        without events).
    """
    s = EchoSettings() if s is None else s
    avg = np.asarray(avg, float)
    rows = np.atleast_2d(avg)
    n = rows.shape[-1]
    y = np.maximum(rows - np.percentile(rows, s.background_percentile, axis=-1, keepdims=True), 0.0)
    z = np.full(rows.shape, np.nan)
    width = band[1] - band[0]
    lo = max(int(s.min_band_periods * fs / width), int(s.min_delay_fraction * period), 1)
    hi = min(int(s.max_delay_fraction * period), n)
    size = 4 * n  # zero-padding: the ripple of a delay near the window length is still resolved
    f = np.fft.rfftfreq(size, 1.0 / fs)
    keep = f < width
    live = y.any(axis=-1)
    if hi - lo < 8 or keep.sum() <= s.poly_order + 2 or not live.any():
        return z.reshape(avg.shape)
    mag = np.abs(np.fft.rfft(y[live], size, axis=-1)[:, keep])
    mag += 1e-12 * mag.max(axis=-1, keepdims=True)
    log_mag = np.log(mag)
    # the smooth log|G| of each row: one least-squares polynomial in the scaled frequency (well
    # conditioned), the same design for every row
    design = np.vander(f[keep] / width, s.poly_order + 1, increasing=True)
    ripple = np.zeros((log_mag.shape[0], f.size))
    ripple[:, keep] = log_mag - (log_mag @ np.linalg.pinv(design).T) @ design.T
    c = np.fft.irfft(ripple, size, axis=-1)[:, lo:hi]
    med = np.median(c, axis=-1, keepdims=True)
    mad = 1.4826 * np.median(np.abs(c - med), axis=-1, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        zz = np.where(mad > 0, (c - med) / mad, np.nan)
    block = z[live]
    block[:, lo:hi] = zz
    z[live] = block
    return z.reshape(avg.shape)


def _chain(bands) -> list[int]:
    """Indices of the most bands of ``bands`` that pairwise share no frequency (greedy by upper edge:
    optimal for intervals)."""
    chosen, end = [], -math.inf
    for k in sorted(range(len(bands)), key=lambda k: bands[k][1]):
        if bands[k][0] >= end * (1 - 1e-9):
            chosen.append(k)
            end = bands[k][1]
    return chosen


def _disjoint_chain(bands) -> int:
    """How many bands of ``bands`` at most pairwise share no frequency."""
    return len(_chain(bands))


def echo_consensus(bands, zs, s: EchoSettings | None = None):
    """The delay that most bands sharing no frequency support.

    Parameters
    ----------
    bands : sequence of (float, float)
    zs : sequence of (n,) arrays
        :func:`band_cepstrum_z` of each band.

    Returns
    -------
    (delay, n_disjoint, supporting) : (int or None, int, tuple of int)
        The delay in samples (the peak of the summed positive z over the bands), how many disjoint
        bands support it and the indices of all supporting bands; ``(None, 0, ())`` without one.
    """
    s = EchoSettings() if s is None else s
    if not zs:
        return None, 0, ()
    total = np.sum([np.maximum(np.nan_to_num(z, nan=0.0), 0.0) for z in zs], axis=0)
    if not total.any():
        return None, 0, ()
    best = (None, 0, ())
    best_key = (-1, -math.inf)
    # the strongest few peaks of the summed score: a beat can out-score the echo in one band, not in all
    for q in np.argsort(total)[::-1][:12]:
        w = max(2, int(s.tolerance * q))
        sup = tuple(k for k, z in enumerate(zs)
                    if np.nanmax(np.r_[z[max(0, q - w): q + w + 1], -np.inf]) >= s.z_min)
        key = (_disjoint_chain([bands[k] for k in sup]), float(total[q]))
        if key > best_key:
            best_key, best = key, (int(q), key[0], sup)
    return best


def entry_contrast_db(avg, delay, s: EchoSettings | None = None, *, smooth: int = 1) -> float:
    """Level of the averaged envelope one ``delay`` before its exit peak, over its background, dB.

    The exit is the averaged passage's highest point; the level is the mean over ``±smooth``
    samples around ``exit − delay``; the background is the ``background_percentile`` of the passage.
    """
    s = EchoSettings() if s is None else s
    avg = np.asarray(avg, float)
    bg = float(np.percentile(avg, s.background_percentile))
    return _mean_db(avg, int(np.argmax(avg)) - int(delay), smooth, bg)


def _mean_db(avg, at, smooth, bg) -> float:
    """Mean of ``avg`` over ``at ± smooth`` over ``bg``, dB (−inf outside the window)."""
    if at - smooth < 0 or at + smooth >= avg.size:
        return -math.inf
    return 10.0 * math.log10(max(float(np.mean(avg[at - smooth: at + smooth + 1])), 1e-300) / max(bg, 1e-300))


def balanced_pair_bands(avgs, fs, bands, support, delay, s: EchoSettings | None = None, *, lags=None,
                        smooth: int = 1) -> int:
    """How many bands sharing no frequency show two events ``delay`` apart, of comparable strength and
    at the same two instants.

    In each supporting band the strongest point of the averaged envelope is one event and the
    stronger of the points one ``delay`` before and after it the other; the band counts when that
    other clears the background by ``min_entry_contrast_db`` and lies within
    ``max_pair_imbalance_db`` of the strongest. The counted bands must agree on where the earlier
    event is (its position less the band's causal delay ``lags[k]``, samples): within
    ``tolerance·delay`` plus the band's response time ``1/(f_hi − f_lo)`` and the smoothing of the
    median over the counted bands — the same two events seen through every band, not each band's
    own beat.

    Parameters
    ----------
    avgs : sequence of (n,) arrays
        Each band's averaged squared envelope.
    fs : float
        Sampling rate, Hz.
    bands : sequence of (float, float)
        The bands, Hz.
    support : sequence of int
        The bands that support the delay (:func:`echo_consensus`).
    delay : int
        The delay, samples.
    lags : sequence of float, optional
        Each band's causal filter delay, samples (default 0).

    Returns
    -------
    int
        The largest number of pairwise disjoint counted bands; 0 when any counted band places the
        earlier event elsewhere.
    """
    s = EchoSettings() if s is None else s
    lags = np.zeros(len(bands)) if lags is None else np.asarray(lags, float)
    delay = int(delay)
    counted = []  # (band, the earlier event less the band's delay, its timing tolerance), samples
    for k in support:
        a = np.asarray(avgs[k], float)
        top = int(np.argmax(a))
        bg = float(np.percentile(a, s.background_percentile))
        peak = _mean_db(a, top, smooth, bg)
        other, first = max((_mean_db(a, top - delay, smooth, bg), top - delay),
                           (_mean_db(a, top + delay, smooth, bg), top))
        if other >= s.min_entry_contrast_db and peak - other <= s.max_pair_imbalance_db:
            rise = fs / (bands[k][1] - bands[k][0]) + smooth
            counted.append((k, first - lags[k], max(2.0, s.tolerance * delay) + rise))
    if not counted:
        return 0
    at = float(np.median([p for _, p, _ in counted]))
    if any(abs(p - at) > tol for _, p, tol in counted):
        return 0
    return _disjoint_chain([bands[k] for k, _, _ in counted])


def locate_echo(windows, fs, bands, period, s: EchoSettings | None = None, *, smooth: int = 1,
                lags=None) -> EchoEvents:
    """Entry → exit delay from the echo in the passages' squared envelopes of several bands.

    Parameters
    ----------
    windows : sequence of (n_passages, n) arrays
        Each band's squared envelope cut around every passage's exit (aligned), as the envelope path
        cuts them (:func:`diagnostics.events.impacts.locate_impacts`).
    fs : float
        Sampling rate, Hz.
    bands : sequence of (float, float)
        The bands, Hz.
    period : float
        Passage period, samples.
    smooth : int
        Half-width, samples, of the level read one delay before the exit.
    lags : sequence of float, optional
        Each band's causal filter delay, samples (:func:`balanced_pair_bands`; default 0).

    Returns
    -------
    EchoEvents
    """
    s = EchoSettings() if s is None else s
    avgs = [np.asarray(w, float).mean(axis=0) for w in windows]
    zs = [band_cepstrum_z(a, fs, b, period, s) for a, b in zip(avgs, bands, strict=True)]
    delay, n_disjoint, sup = echo_consensus(bands, zs, s)
    if delay is None:
        return EchoEvents(t_s=None, t_ci_s=None, n_disjoint=0, bands_hz=(), entry_contrast_db=-math.inf,
                          accepted=False, reason="no echo in the passages' envelopes")
    contrast = (float(np.median([entry_contrast_db(avgs[k], delay, s, smooth=smooth) for k in sup]))
                if sup else -math.inf)
    # where the earlier event is the strongest in some bands, nothing stands one delay before their
    # peak: two events of comparable strength at the same instants in disjoint bands are the passage's
    balanced = (balanced_pair_bands(avgs, fs, bands, sup, delay, s, lags=lags, smooth=smooth)
                if contrast < s.min_entry_contrast_db else 0)
    entry_seen = contrast >= s.min_entry_contrast_db or balanced >= s.min_disjoint_bands
    reason = None
    if not entry_seen and n_disjoint >= s.min_corroborated_bands:
        reason = (f"nothing comes {delay / fs * 1e3:.3g} ms before the exit (the level there is "
                  f"{contrast:.1f} dB over the background; need {s.min_entry_contrast_db:g} dB): the echo is "
                  "a beat of the exit's ringing, not an entry")
    elif n_disjoint < s.min_disjoint_bands:
        reason = (f"the echo at {delay / fs * 1e3:.3g} ms is carried by {n_disjoint} band(s) sharing no "
                  f"frequency; {s.min_disjoint_bands} needed (a beat of one band's modes is not an echo)")
    corroborable = reason is not None and entry_seen and (
        s.min_corroborated_bands <= n_disjoint < s.min_disjoint_bands)
    if corroborable:
        reason += ", or the entry-onset reading's agreement"
    if reason is not None and not corroborable:  # no interval for a delay that cannot carry a width
        return EchoEvents(t_s=delay / fs, t_ci_s=None, n_disjoint=n_disjoint,
                          bands_hz=tuple(tuple(bands[k]) for k in sup), entry_contrast_db=contrast,
                          accepted=False, reason=reason, balanced_bands=balanced)
    # the delay's precision: re-read near the consensus delay in passage resamples of the disjoint bands
    rng = np.random.default_rng(s.seed)
    n_pass = windows[0].shape[0]
    w = max(2, int(s.tolerance * delay))
    # every resample's average at once: passage counts times the windows
    counts = np.stack([np.bincount(rng.integers(0, n_pass, n_pass), minlength=n_pass)
                       for _ in range(s.n_bootstrap)]) / n_pass
    first = max(0, delay - w)
    total = 0.0
    for k in (sup[i] for i in _chain([bands[k] for k in sup])):  # the independent bands carry it
        z = band_cepstrum_z(rows_matmul(counts, np.asarray(windows[k], float)), fs, bands[k], period, s)
        total = total + np.maximum(np.nan_to_num(z[:, first: delay + w + 1], nan=0.0), 0.0)
    boots = first + np.argmax(total, axis=-1)
    lo, hi = np.percentile(boots, [2.5, 97.5])
    lo, hi = min(lo, delay), max(hi, delay)
    return EchoEvents(t_s=delay / fs, t_ci_s=(float(lo) / fs, float(hi) / fs), n_disjoint=n_disjoint,
                      bands_hz=tuple(tuple(bands[k]) for k in sup), entry_contrast_db=contrast,
                      accepted=reason is None, reason=reason, corroborable=corroborable,
                      balanced_bands=balanced)
