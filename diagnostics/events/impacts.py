"""Entry onset and exit impact of a real spall: the passage-averaged squared envelope.

On a real machine the ball's entry into an outer-race spall and its exit are not the clean steps of
the rig-rate model (Cui et al., JSV 364 (2016)): a transfer path of structural modes turns them into
bursts of ringing, and a passage reads as a weak entry event, then a strong exit impact (Sawalhi &
Randall, MSSP 25 (2011) 846–870; ``shared/spec/diagnosis.md``). What survives any linear transfer
path is *when* energy arrives. This estimator

1. follows the strongest event of every fault period (so slow slip is tracked) and aligns the
   passages on the whole passage (cross-correlation of each passage's squared envelope with the
   running average);
2. averages the squared envelope of candidate bands over the aligned passages (a period-synchronous
   average: the events add up, the background does not);
3. in each band, finds the quiet gap between passages, the **entry onset** (the foot of the first
   event group after the gap) and the **exit impact** (the abruptly rising peak of the passage);
4. combines the clearest bands (median) with a bootstrap over passages, the exit timed by the
   faster bands where they see it sooner (a slow mode's envelope peaks well after the strike,
   :func:`_exit_bands`).

A width is only given when the entry and the exit are *separable*: the entry forms its own event
group clearly above the background, the bands agree, and a band spectrally disjoint from the
clearest one confirms the interval (independent evidence, not one mode's ringing).

The same averaged passages also carry a second, independent estimate: the echo of the entry in the
exit's envelope (:mod:`diagnostics.events.echo`), which needs no onset threshold and does not depend
on the response's shape (``ImpactEvents.echo``).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field, fields

import numpy as np
from scipy import signal as sps
from scipy.special import ndtri

from diagnostics import _fft
from diagnostics._products import rows_matmul
from diagnostics.events.echo import EchoEvents, EchoSettings, locate_echo
from diagnostics.filters import butter_sos
from spall_core.errors import ParameterError, SignalError

__all__ = ["BandReading", "FiniteBallMapping", "ImpactEvents", "ImpactSettings", "candidate_bands",
           "locate_impacts"]

# The 20th percentile of an averaged passage's level is its background: the gap between passages
# holds well over 20 % of a period when the spall spans less than half the ball spacing.
_BACKGROUND_PERCENTILE = 20
_QUIET_PERCENTILE = 40        # the level below which the background's spread is measured
_MAX_ALIGN_ITERATIONS = 3     # alignment converges in 1-2 passes on every record tried


@dataclass(frozen=True, kw_only=True)
class ImpactSettings:
    """Settings of the envelope event path (values measured on HIT-SM MFS and simulated records).

    Parameters
    ----------
    min_band_hz : float > 0
        Lowest band edge, Hz: below about 1 kHz the shaft and structure carry deterministic vibration.
    min_band_fault_multiple : float > 0
        The band's lower edge is also at least this multiple of the fault frequency, so the envelope
        measures modulation of high-frequency content and not the fault comb's own lines.
    max_band_fraction : float in (0, 0.5)
        Highest band edge as a fraction of ``fs`` (below the anti-alias roll-off).
    smoothing_s : float > 0
        Length of the Hann smoothing of the averaged envelope, s (0.1 ms: below the ~0.5 ms rise of
        an entry group, above the envelope ripple of kHz ringing).
    onset_sigma, onset_min_db : float > 0
        The entry group clears the background by ``max(onset_sigma·σ, onset_min_db)`` dB, σ the
        robust spread of the background level.
    separation_alpha : float in (0, 0.5)
        False-positive probability, per band, of the two-event test (:func:`_event_groups`): the chance
        that the sampling spread of the passage average alone makes an entry group stand above the
        background and a valley between it and the exit, with the search over the passage's positions
        accounted for (Bonferroni over its independent cells).
    min_valley_db : float > 0
        A valley separates two event groups only when it also dips this far below the lower of them
        (3 dB: the half-power resolution criterion; a shallower dip is a ripple of one group's ringing,
        however well the average pins it down).
    min_dynamic_range_db : float > 0
        A band is read only when its averaged passage peaks this far above its background (20 dB:
        the OR files of HIT-SM MFS show 30–36 dB, noise-dominated records under 20).
    min_confirm_dynamic_range_db : float > 0
        A band below ``min_dynamic_range_db`` but this far above its background (10 dB) is read too,
        only to confirm the interval from a spectrally disjoint region: its reading must pass the
        two-event test and agree with the estimate, which a band of noise does by chance only.
    min_quiet_fraction : float in (0, 1)
        Share of the period that must be background (between passages).
    max_background_spread_db : float > 0
        The background before the entry must be flat: its 10–90 % level range at most this (10 dB:
        the HIT-SM gaps span 2–5 dB; a passage whose ringing decays into the next spans tens of dB).
    entry_fraction : float in (0.5, 1)
        Where the exit sits in the window of one period cut around it (0.7: room for entries up to
        0.6 of a period before it).
    n_bands : int >= 1
        Bands combined (the clearest by dynamic range).
    agree_tolerance : float > 0
        Relative tolerance within which two bands' intervals agree.
    n_bootstrap : int >= 20
        Bootstrap resamples of the passages for the interval.
    max_lag_fraction : float in (0, 0.2)
        Largest alignment shift of a passage, as a fraction of the period (cage slip 1–2 %).
    min_passages : int >= 5
        Fewest passages averaged.
    seed : int
        Seed of the bootstrap.
    echo : EchoSettings or None
        Settings of the echo estimator run on the same averaged passages (None: not run).
    """

    min_band_hz: float = 1000.0
    min_band_fault_multiple: float = 20.0
    max_band_fraction: float = 0.45
    smoothing_s: float = 1e-4
    onset_sigma: float = 6.0
    onset_min_db: float = 3.0
    separation_alpha: float = 0.01
    min_valley_db: float = 6.0
    min_dynamic_range_db: float = 20.0
    min_confirm_dynamic_range_db: float = 10.0
    min_quiet_fraction: float = 0.2
    max_background_spread_db: float = 10.0
    entry_fraction: float = 0.7
    n_bands: int = 3
    agree_tolerance: float = 0.15
    n_bootstrap: int = 100
    max_lag_fraction: float = 0.03
    min_passages: int = 20
    seed: int = 0
    echo: EchoSettings | None = field(default_factory=EchoSettings)

    def __post_init__(self):
        positive = ("min_band_hz", "min_band_fault_multiple", "smoothing_s", "onset_sigma", "onset_min_db",
                    "min_valley_db", "min_dynamic_range_db",
                    "min_confirm_dynamic_range_db", "agree_tolerance", "max_background_spread_db")
        for name in positive:
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ParameterError(f"ImpactSettings.{name}={v!r} must be a finite number > 0")
        for name, lo, hi in (("max_band_fraction", 0, 0.5), ("separation_alpha", 0, 0.5),
                             ("min_quiet_fraction", 0, 1), ("entry_fraction", 0.5, 1),
                             ("max_lag_fraction", 0, 0.2)):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and lo < v < hi):
                raise ParameterError(f"ImpactSettings.{name}={v!r} must lie in ({lo}, {hi})")
        for name, lo in (("n_bands", 1), ("n_bootstrap", 20), ("min_passages", 5)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < lo:
                raise ParameterError(f"ImpactSettings.{name}={v!r} must be an int >= {lo}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int):
            raise ParameterError(f"ImpactSettings.seed={self.seed!r} must be an int")
        if self.echo is not None and not isinstance(self.echo, EchoSettings):
            raise ParameterError(f"ImpactSettings.echo={self.echo!r} must be EchoSettings or None")

    def to_dict(self) -> dict:
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        d["echo"] = None if self.echo is None else self.echo.to_dict()
        return d


@dataclass(frozen=True, kw_only=True)
class BandReading:
    """Entry onset and exit impact read in one band's averaged passage (samples of the window)."""

    band_hz: tuple[float, float]
    dynamic_range_db: float
    onset: int | None
    exit: int | None
    n_groups: int = 0
    rise_s: float = 0.0
    entry_contrast_db: float = 0.0   # the entry group's top over the background, dB (0: not separated)
    entry_z: float = 0.0    # ... in standard errors of the difference (:func:`_level_se`)
    valley_db: float = 0.0  # depth of the valley between entry and exit below the lower of them, dB
    valley_z: float = 0.0   # ... in standard errors
    separation_z: float = 0.0  # the test's threshold in standard errors (:func:`_separation_z`)
    separated: bool = False    # entry and exit are two event groups (the two-event test passed)
    exit_rise: int = 0      # samples from the foot of the exit's rise to its peak
    start: int = 0          # the window re-read from here (start of the quiet gap)
    crossing: int = 0       # where the entry group clears the background (re-read frame)
    first_core: int = 0     # the entry group's first maximum (re-read frame)
    exit_pos: int = 0       # exit peak (re-read frame)
    onset_pos: int = 0      # entry foot (re-read frame)
    lag: int = 0            # the causal filter's delay of the exit peak, samples (:func:`_band_lag`)
    why: str = ""           # why nothing was read (empty when valid)

    @property
    def valid(self) -> bool:
        return self.onset is not None

    @property
    def interval(self) -> int:
        """Entry onset → exit impact, samples (the exit peak less the band filter's delay)."""
        return self.exit_pos - self.lag - self.onset_pos


@dataclass(frozen=True, kw_only=True)
class ImpactEvents:
    """Result of :func:`locate_impacts` (times in s).

    ``t_s``/``level`` are the averaged passage of the clearest band (0 at its exit impact);
    ``t_entry_s``/``t_exit_s`` the located events of every passage; ``separable`` whether a width may be
    given, with ``reason`` saying why not.
    """

    fs: float
    t_s: np.ndarray
    level: np.ndarray
    band_hz: tuple[float, float]
    t_ab_s: float | None
    t_ab_ci_s: tuple[float, float] | None
    t_entry_s: np.ndarray
    t_exit_s: np.ndarray
    n_passages: int
    readings: tuple[BandReading, ...]
    detected: bool
    separable: bool
    reason: str | None
    settings_min_dynamic_range_db: float = 20.0
    exit_rise_s: float = 0.0    # the exit's rise, foot to peak, s (median over the bands that carry T)
    #: the echo estimate of the entry → exit delay from the same passages (None: not run)
    echo: EchoEvents | None = None
    #: the faster bands that timed the exit impact (:func:`_exit_bands`), Hz; () when the lead band's
    #: own exit peak did
    exit_bands_hz: tuple = ()
    #: the entry → exit interval the bands read and agree on before the faster bands timed the exit, s
    t_ab_read_s: float | None = None

    @property
    def refusal_code(self) -> str | None:
        """``too_noisy`` when no band shows passage events above its background (the events are hidden),
        ``not_separable`` when events are there but entry and exit cannot be told apart, None when
        separable (codes of :mod:`diagnostics.verdicts`)."""
        if self.separable:
            return None
        hidden = all(r.dynamic_range_db < self.settings_min_dynamic_range_db for r in self.readings)
        return "too_noisy" if hidden else "not_separable"

    @property
    def exit_from_hz(self) -> float | None:
        """The lowest edge of the faster bands that timed the exit impact, Hz (None: the lead band did)."""
        return min((b[0] for b in self.exit_bands_hz), default=None)

    @property
    def averaged_passage(self) -> dict:
        """The averaged passage with the located events on its time axis (0 at the exit impact), for
        figures: ``{t_s, level, t_entry_s, t_exit_s, t_echo_entry_s, exit_from_hz}`` (``t_echo_entry_s``:
        one accepted echo delay before the exit, else None; ``exit_from_hz``: the lowest edge of the
        faster bands that timed the exit, else None — the drawn level is the lead band's, whose peak
        then comes after the exit)."""
        located = self.t_ab_s is not None
        echo = self.echo is not None and self.echo.usable
        return {"t_s": self.t_s, "level": self.level, "t_entry_s": -self.t_ab_s if located else None,
                "t_exit_s": 0.0 if located else None, "t_echo_entry_s": -self.echo.t_s if echo else None,
                "exit_from_hz": self.exit_from_hz if located else None}


def candidate_bands(fs, fault_frequency_hz, settings: ImpactSettings | None = None):
    """One-octave bands at half-octave steps and two-octave bands at octave steps, above the comb, Hz."""
    s = ImpactSettings() if settings is None else settings
    lo = max(s.min_band_hz, s.min_band_fault_multiple * fault_frequency_hz)
    hi = s.max_band_fraction * fs
    bands = []
    for width, step in ((2.0, math.sqrt(2.0)), (4.0, 2.0)):
        f = lo
        while f * width <= hi * (1 + 1e-9):
            bands.append((f, f * width))
            f *= step
    if not bands and hi > 1.5 * lo:
        bands.append((lo, hi))
    return bands


def _squared_envelope(x, fs, band):
    """Squared envelope of ``x`` in ``band`` through a *causal* band-pass.

    A zero-phase (forward-backward) filter would not shift the exit's peak, but its response reaches
    ahead of every event, and on the dB scale the entry's foot is read on, that precursor is long: for
    an impulse 30 dB over the background, 2.1 ms in 1–2 kHz, 1.05 ms in 2–4 kHz, 0.37 ms in 8–16 kHz —
    a bias of the interval that depends on the band and the dynamic range. The causal response starts
    at the event; its delay is deterministic and removed from the exit (:func:`_band_lag`).
    """
    sos = butter_sos(4, band, "bandpass", fs)
    return _analytic_power(sps.sosfilt(sos, x))


def _analytic_power(y):
    """``|y + j·H{y}|²`` of a real record ``y``: ``y²`` plus its Hilbert transform squared.

    The Hilbert transform (the analytic signal's imaginary part, ``−j·sign(f)`` in frequency, 0 at DC
    and Nyquist) comes from one real inverse transform of ``y``'s real spectrum, where
    ``scipy.signal.hilbert`` takes a complex inverse transform of the whole analytic spectrum: 2.6×
    less work on a 262,144-point record (the envelope path filters it in 11 bands), the numbers of
    ``abs(hilbert(y))**2`` to within 1e-15 of its peak.
    """
    n = y.size
    spec = _fft.rfft(y)
    spec *= -1j
    spec[0] = 0.0
    if n % 2 == 0:
        spec[-1] = 0.0
    h = _fft.irfft(spec, n, overwrite_x=True)
    return y * y + h * h


@functools.lru_cache(maxsize=256)
def _band_lag(fs, band, smoothing_s) -> int:
    """Samples from an impulse to the peak of its squared envelope in ``band``, smoothed as the level
    is (:func:`_level`): the delay the causal filter puts on the exit peak."""
    n = max(64, round(0.05 * fs))
    x = np.zeros(n)
    x[n // 8] = 1.0
    e = _smooth(_squared_envelope(x, fs, band), max(3, round(smoothing_s * fs)))
    return int(np.argmax(e)) - n // 8


def _smooth(e, n):
    if n <= 1:
        return e
    k = np.hanning(n + 2)[1:-1]
    return np.convolve(e, k / k.sum(), mode="same")


def _track(e, period, max_lag):
    """Strongest event of every period: from the record's strongest, each next (previous) one searched
    within ``max_lag`` of the last one ± one period, so slow slip and speed drift are followed."""
    i0 = int(np.argmax(e))
    idx = [i0]
    for direction in (1, -1):
        last = i0
        while True:
            c = last + direction * period
            lo, hi = int(c - max_lag), int(c + max_lag) + 1
            if lo < 0 or hi > e.size:
                break
            last = lo + int(np.argmax(e[lo:hi]))
            idx.append(last)
    return np.unique(np.asarray(idx))


def _windows(e, idx, pre, post):
    return np.stack([e[i - pre: i + post] for i in idx])


def _align(e, idx, pre, post, max_lag):
    """Shift each passage to best match the average of all (normalised cross-correlation)."""
    def inside(i):
        return i[(i - pre - max_lag >= 0) & (i + post + max_lag <= e.size)]

    idx = inside(idx)
    lags = np.arange(-max_lag, max_lag + 1)
    for _ in range(_MAX_ALIGN_ITERATIONS):
        tmpl = _windows(e, idx, pre, post).mean(axis=0)
        tmpl = tmpl - tmpl.mean()
        tmpl /= np.linalg.norm(tmpl) + 1e-300
        new = inside(idx + lags[np.argmax(_ncc(e, idx - pre - max_lag, tmpl, lags.size), axis=1)])
        if np.array_equal(new, idx):
            break
        idx = new
    return idx


#: Segment samples :func:`_ncc` holds at once: a long record's passages come in blocks (bounds the
#: segments' and their cumulative sums' copies; ~3 × 80 MB at 10^7 samples taken whole).
NCC_BLOCK = 1 << 20


def _ncc(e, starts, tmpl, n_lags):
    """Normalised cross-correlation of ``tmpl`` (zero mean, unit norm) with the windows
    ``e[s + j : s + j + len(tmpl)]``, ``j < n_lags``, of every start ``s``: (starts, n_lags).

    In closed form over many passages at once: the windows' dot products with the template are one
    product of the segments with the template's shifted copies, their means and norms come from
    cumulative sums (each segment less its own mean first, which the correlation ignores, so the sums
    stay well conditioned) — the numbers of the window-by-window centring, rounded differently.
    """
    size = tmpl.size
    span = size + n_lags - 1
    starts = np.asarray(starts)
    shifted = np.zeros((span, n_lags))  # column j: the template starting at sample j of the segment
    for j in range(n_lags):
        shifted[j:j + size, j] = tmpl
    out = np.empty((starts.size, n_lags))
    step = max(1, NCC_BLOCK // span)
    for a in range(0, starts.size, step):
        segs = e[starts[a:a + step, None] + np.arange(span)]
        segs -= segs.mean(axis=1, keepdims=True)
        c1 = np.zeros((segs.shape[0], span + 1))
        c2 = np.zeros((segs.shape[0], span + 1))
        np.cumsum(segs, axis=1, out=c1[:, 1:])
        np.cumsum(segs * segs, axis=1, out=c2[:, 1:])
        mean = (c1[:, size:] - c1[:, :n_lags]) / size
        sq = np.maximum(c2[:, size:] - c2[:, :n_lags] - size * mean * mean, 0.0)
        out[a:a + step] = (rows_matmul(segs, shifted) - mean * tmpl.sum()) / (np.sqrt(sq) + 1e-300)
    return out


def _level(avg, fs, s: ImpactSettings):
    """Averaged squared envelope, smoothed, in dB below its maximum."""
    lv = np.maximum(_smooth(avg, max(3, round(s.smoothing_s * fs))), 1e-300)
    return 10 * np.log10(lv / lv.max())


def _foot(level, crossing, core):
    """Foot of the entry's rising edge: the hinge of a flat-then-rising line fitted to the dB level.

    The level is flat at the background before the entry and rises roughly linearly in dB (energy
    growing exponentially) up to the entry group's peak. A threshold crossing lags the foot by the time
    the rise takes to clear the threshold; the hinge of a two-segment least-squares fit does not.
    """
    top = core + int(np.argmax(level[core: core + max(1, core - crossing) + 1]))
    lo = max(0, crossing - 2 * (top - crossing) - 4)
    seg = level[lo: top + 1]
    if seg.size < 6:
        return crossing
    t = np.arange(seg.size, dtype=float)
    best, best_k = np.inf, crossing - lo
    for k in _foot_candidates(seg, min(seg.size - 2, top - lo)):
        flat = seg[:k].mean()
        tt = t[k:] - t[k]
        slope = np.dot(tt, seg[k:] - flat) / max(np.dot(tt, tt), 1e-12)
        sse = float(np.sum((seg[:k] - flat) ** 2) + np.sum((seg[k:] - flat - slope * tt) ** 2))
        if sse < best:
            best, best_k = sse, k
    return lo + best_k


#: Hinges whose closed-form error is within this share of the segment's energy (times its length) of
#: the smallest are re-evaluated exactly; the closed form's rounding is ~1e-13 of it, so the exact
#: minimum is always among them and the chosen hinge is the one the full scan would choose.
_FOOT_MARGIN = 1e-7


def _foot_candidates(seg, k_end):
    """The hinges ``1 .. k_end-1`` that can hold the minimum of :func:`_foot`'s error, in order.

    The error of every hinge in closed form from cumulative sums (one pass instead of one per
    hinge), kept within a safe margin of its minimum; :func:`_foot` evaluates the survivors exactly.
    """
    ks = np.arange(1, max(k_end, 1))
    if ks.size <= 8:
        return ks
    n = seg.size
    i = np.arange(n, dtype=float)
    # the cumulative sums from 0 (np.r_'s numbers: its index parsing was a third of this function's
    # cost, ~300 calls per record in the bootstrap)
    c1, c2, ci = np.zeros(n + 1), np.zeros(n + 1), np.zeros(n + 1)
    np.cumsum(seg, out=c1[1:])
    np.cumsum(seg * seg, out=c2[1:])
    np.cumsum(i * seg, out=ci[1:])
    k = ks.astype(float)
    m = n - k
    flat = c1[ks] / k
    head = c2[ks] - c1[ks] * flat
    s1, s2, si = c1[n] - c1[ks], c2[n] - c2[ks], ci[n] - ci[ks]
    stt = (m - 1) * m * (2 * m - 1) / 6
    str_ = (si - k * s1) - flat * m * (m - 1) / 2
    srr = s2 - 2 * flat * s1 + m * flat * flat
    sse = head + srr - str_ * str_ / np.maximum(stt, 1e-12)
    if not np.isfinite(sse).all():
        return ks
    margin = _FOOT_MARGIN * n * (float(c2[n]) + 1.0)
    return ks[sse <= sse.min() + margin]


def _rise_start(level, peak):
    """(dB, samples) of the rise from the valley before ``peak`` (or 20 dB below it) up to the peak."""
    k = peak
    while k > 0 and level[k - 1] <= level[k] and level[peak] - level[k - 1] < 20.0:
        k -= 1
    return float(level[peak] - level[k]), peak - k


def _rise_rate(level, peak):
    """dB per sample from the valley before ``peak`` (or 20 dB below it) up to the peak."""
    db, n = _rise_start(level, peak)
    return db / max(n, 1)


def _level_se(w, fs, s: ImpactSettings):
    """Standard error of the averaged passage's dB level (:func:`_level`), per sample, dB.

    The average of N passages' smoothed squared envelopes has the spread of the passages around it
    over sqrt(N) (central limit over passages: noise, and the events' own variation from passage to
    passage); the delta method carries it to the dB scale: se_dB = (10/ln 10)·sd/(mean·sqrt(N)).
    Smoothing is linear, so smoothing each passage first gives the spread of the smoothed average.
    """
    n = max(3, round(s.smoothing_s * fs))
    k = np.hanning(n + 2)[1:-1]
    sm = _convolve_rows_same(w, k / k.sum())
    mean = np.maximum(sm.mean(axis=0), 1e-300)
    return (10 / math.log(10)) * sm.std(axis=0, ddof=1) / (mean * math.sqrt(w.shape[0]))


def _convolve_rows_same(w, kernel):
    """Each row of ``w`` convolved with a short ``kernel``, ``mode="same"`` (as
    ``scipy.signal.convolve``): a sum of shifted rows, a few times cheaper than an FFT convolution of
    the passage matrix for the few-sample smoothing kernel (the same sums, rounded differently)."""
    m = w.shape[1]
    centre = (kernel.size - 1) // 2
    out = np.zeros(w.shape)
    for j, c in enumerate(kernel):
        d = centre - j  # out[:, i] += c·w[:, i + d]
        lo, hi = max(0, -d), min(m, m - d)
        if hi > lo:
            out[:, lo:hi] += c * w[:, lo + d:hi + d]
    return out


def _separation_z(n, fs, band, s: ImpactSettings) -> float:
    """One-sided normal quantile of the two-event test at ``separation_alpha`` per band.

    The level of an averaged passage is correlated over ~max(1/B, smoothing) (the band's response
    time and the smoothing), so a passage of ``n`` samples holds m ≈ n / that many independent cells;
    the entry's peak and the valley are each searched over them: Bonferroni, α/2 for each of the
    two tests, over m cells.
    """
    cell = max(fs / (band[1] - band[0]), s.smoothing_s * fs, 1.0)
    m = max(n / cell, 1.0)
    return float(ndtri(1.0 - s.separation_alpha / (2.0 * m)))


def _event_groups(lev, se, floor, z, min_valley_db, settle):
    """Event groups of an averaged passage (dB level ``lev``, its standard error ``se``), in order.

    Local maxima above ``floor`` (already significant over the background) are merged from the left
    into groups; a new group starts where the level between the current group's top and the next
    maximum dips below the lower of the two by at least ``min_valley_db`` and by ``z`` standard errors
    of that difference (the valley is real, not the sampling spread of the average, and deeper than
    a ripple). Returns ``[(first_peak, top, valley_db, valley_z), ...]``, the first group's valley
    values 0.
    """
    # groups start once the level has settled at the background (``settle`` samples in a row at or
    # below ``floor``): before that, the window holds the decay of the previous passage
    settled = np.flatnonzero(np.convolve((lev <= floor).astype(float), np.ones(settle), "valid") >= settle)
    first_quiet = int(settled[0]) + settle - 1 if settled.size else 0
    peaks = sps.find_peaks(np.r_[lev, -np.inf])[0]
    peaks = peaks[(peaks > first_quiet) & (lev[peaks] > floor[peaks])]
    groups = []
    for p in peaks:
        p = int(p)
        if not groups:
            groups.append([p, p, 0.0, 0.0])
            continue
        top = groups[-1][1]
        v = top + int(np.argmin(lev[top: p + 1]))
        side = top if lev[top] <= lev[p] else p
        dip = float(lev[side] - lev[v])
        dz = dip / max(math.hypot(se[side], se[v]), 1e-12)
        if dip >= min_valley_db and dz >= z:
            groups.append([p, p, dip, dz])
        elif lev[p] > lev[top]:
            groups[-1][1] = p
    return [tuple(g) for g in groups]


def _exit_and_entry(lev, core, groups):
    """(index of the exit group, index of the entry group or None) among the event ``groups``.

    The exit impact is the group that rises most abruptly among those that reach the passage's core
    (half its dynamic range) and are at least as strong as the first group: the entry builds up over
    the ball's de-stressing and is the weaker event, beats of the ringing after the exit swell slowly,
    the impact does not. The entry is the first group. Without such a later group the passage holds
    one event (its most abrupt group is the exit) and no entry separate from it.
    """
    def rate(k):
        return _rise_rate(lev, groups[k][1])

    later = [k for k in range(1, len(groups))
             if lev[groups[k][1]] >= lev[groups[0][1]] and core[groups[k][1]]]
    if not later:
        return max(range(len(groups)), key=rate), None
    return max(later, key=rate), 0


def _read_band(avg, fs, band, s: ImpactSettings, se_db) -> BandReading:
    """Entry onset and exit impact in one band's averaged passage.

    ``se_db`` is the standard error of the passage's dB level (:func:`_level_se`). The entry is the
    first event group after the quiet gap and the exit the most abrupt later group at least as strong
    as the entry (the impact outweighs the de-stressing, and a ripple of the entry's own ringing is
    weaker than the entry); the reading is *separated* only when the entry group stands above the
    background and a valley parts it from the exit, both beyond the sampling spread of the average at
    ``separation_alpha`` (:func:`_event_groups`).
    """
    level = _level(avg, fs, s)
    n = level.size
    bg = float(np.percentile(level, _BACKGROUND_PERCENTILE))
    quiet_mask = level <= np.percentile(level, _QUIET_PERCENTILE)
    quiet = level[quiet_mask]
    sigma = 1.4826 * float(np.median(np.abs(quiet - np.median(quiet))))
    thr = bg + max(s.onset_sigma * sigma, s.onset_min_db)
    dyn = float(level.max() - bg)
    rise_s = 1.0 / (band[1] - band[0]) + s.smoothing_s
    def none(why):
        return BandReading(band_hz=tuple(band), dynamic_range_db=dyn, onset=None, exit=None, rise_s=rise_s,
                           why=why)

    if dyn < min(s.min_dynamic_range_db, s.min_confirm_dynamic_range_db):
        return none(f"no band shows passage events {s.min_dynamic_range_db:g} dB above the background")
    if (level <= thr).mean() < s.min_quiet_fraction:
        return none("the passages leave no quiet gap between them")
    # event cores lie above half the dynamic range (dB); the longest run without one is the gap
    # between passages, so the passage is re-read from the start of that gap
    core = level > bg + 0.5 * dyn
    runs = np.flatnonzero(np.diff(np.r_[0, (~core).astype(int), 0]) != 0).reshape(-1, 2)
    start = int(runs[int(np.argmax(runs[:, 1] - runs[:, 0])), 0])
    lev = np.roll(level, -start)
    se = np.roll(np.asarray(se_db, float), -start)
    core = np.roll(core, -start)
    first_core = int(np.argmax(core))
    # the entry is found as a departure from a flat background; where the ringing of one passage
    # still decays through the gap before the next (a noise-free record, a very lightly damped mode)
    # there is no such background and the departure would be the filter's skirt or the decay's end
    gap_level = lev[: max(first_core // 2, 2)]
    if np.percentile(gap_level, 90) - np.percentile(gap_level, 10) > s.max_background_spread_db:
        return none("the ringing of each passage decays into the next: no flat background to rise from")
    z = _separation_z(n, fs, band, s)
    se_bg = float(np.median(se[np.roll(quiet_mask, -start)]))
    # a group's maxima clear the onset threshold and the background by z standard errors
    floor = np.maximum(thr, bg + z * np.hypot(se, se_bg))
    gap = max(2, round(2 * s.smoothing_s * fs))
    groups = _event_groups(lev, se, floor, z, s.min_valley_db, gap)
    # groups before the first that reaches the passage's core (half its dynamic range) are the
    # background's own structure (the tail of the previous passage, other sources), not the ball's
    # entry: the entry is an event of the passage, as the exit is
    k0 = next((i for i, g in enumerate(groups) if core[g[1]]), len(groups))
    groups = groups[k0:] or [(first_core, first_core, 0.0, 0.0)]
    k_exit, k_entry = _exit_and_entry(lev, core, groups)
    separated = k_entry is not None
    entry_top = groups[k_entry if separated else k_exit][1]
    exit_pos = groups[k_exit][1]
    # entry: walk back from the entry group's top while the level stays significantly above the
    # background (dips shorter than two smoothing lengths do not end the group), then take the foot
    # of the rise that leads to its first core sample (a weak bump merged into the group before its
    # rise is not the entry)
    crossing = k = entry_top
    while k > 0:
        k -= 1
        if lev[k] > thr:
            crossing = k
        elif crossing - k > gap:
            break
    entry_first = crossing + int(np.argmax(core[crossing: entry_top + 1]))
    onset_pos = _foot(lev, crossing, entry_first)
    if exit_pos <= onset_pos:
        return none("the entry onset is not before the exit")
    contrast = float(lev[entry_top] - bg) if separated else 0.0
    # the valley that parts entry and exit: the weakest boundary between them
    between = groups[k_entry + 1: k_exit + 1] if separated else []
    valley_db = min((g[2] for g in between), default=0.0)
    valley_z = min((g[3] for g in between), default=0.0)
    return BandReading(band_hz=tuple(band), dynamic_range_db=dyn, onset=(onset_pos + start) % n,
                       exit=(exit_pos + start) % n, n_groups=len(groups), rise_s=rise_s,
                       entry_contrast_db=contrast,
                       exit_rise=_rise_start(lev, exit_pos)[1],
                       entry_z=float((lev[entry_top] - bg) / max(math.hypot(se[entry_top], se_bg), 1e-12)),
                       valley_db=valley_db, valley_z=valley_z, separation_z=z, separated=separated,
                       start=start, crossing=crossing, first_core=entry_first,
                       exit_pos=exit_pos, onset_pos=onset_pos,
                       lag=_band_lag(float(fs), tuple(float(b) for b in band), s.smoothing_s))


def _disjoint(b1, b2) -> bool:
    return b1[0] >= b2[1] or b1[1] <= b2[0]


def _confirmed_bands(readings, bands, strong, order, s: ImpactSettings) -> list:
    """The bands that carry the estimate when spectrally independent bands confirm an interval.

    Every strong band whose reading passed the two-event test proposes its interval; any band's
    reading may support it (where entry and exit merge into one group, its foot and peak still
    mark them); an interval is confirmed when two strong bands (``min_dynamic_range_db``) read it
    and two spectrally disjoint bands do (within ``agree_tolerance``; a disjoint one may be
    weaker). Of the confirmed intervals the longest is the entry-to-exit one: the ball's
    de-stressing at the entry precedes every strike of the exit, and high bands that miss the slow
    de-stressing read the interval between two strikes of the exit instead. Returns the strong bands (at most
    ``n_bands``, clearest first) that read it, or [] when no interval is confirmed.
    """
    read = [k for k, r in enumerate(readings) if r.valid and r.interval > 0]
    best = None
    for k in read:
        if not (strong[k] and readings[k].separated):
            continue
        v = readings[k].interval
        members = [j for j in read if abs(readings[j].interval / v - 1) <= s.agree_tolerance]
        if (sum(strong[j] for j in members) >= 2
                and any(_disjoint(bands[i], bands[j]) for i in members for j in members if i < j)
                and (best is None or v > best[0])):
            best = (v, members)
    return [] if best is None else [k for k in order if k in best[1] and strong[k]][: s.n_bands]


def _earlier_entry(readings, strong, t_ab, s: ImpactSettings) -> bool:
    """Whether a strong two-event band, supported by a second band, reads a longer interval than
    ``t_ab`` (samples) beyond ``agree_tolerance``.

    The entry (the ball's de-stressing) precedes every strike of the exit: high bands that miss it
    read two strikes, and spectrally disjoint ones confirm that shorter pair; two bands that see
    the events further apart make the pairing ambiguous.
    """
    tol = s.agree_tolerance
    for k, r in enumerate(readings):
        if strong[k] and r.separated and r.interval > t_ab * (1 + tol):
            if any(j != k and q.valid and abs(q.interval / r.interval - 1) <= tol
                   for j, q in enumerate(readings)):
                return True
    return False


def _exit_is_a_swell(readings, bands, chosen, lead, t_ab, n, fs, s: ImpactSettings) -> bool:
    """Whether a faster band — its lower edge above every carrying band's — has its strongest event
    at the entry and not at the exit (``t_ab`` in samples, ``n`` the window).

    The exit impact is the passage's broadband, abrupt event: the higher bands, whose response is
    shorter, see it sharpest. A lightly damped low mode instead swells for about a millisecond after
    one event, and its late peak reads as an "exit" after an "entry" that is the event itself — which
    the faster bands then show as their strongest event (a sub-resolution spall's single event, read
    as a ~1 mm spall). Only bands that clear ``min_confirm_dynamic_range_db`` speak; each one's
    timing resolution is its rise time.
    """
    exit_at = lead.exit - lead.lag
    entry_at = exit_at - t_ab
    for _, r in _faster_readings(readings, bands, chosen, s):
        tol = max(2.0, r.rise_s * fs)
        at = r.exit - r.lag
        if _circular_gap(at, entry_at, n) <= tol < _circular_gap(at, exit_at, n):
            return True
    return False


def _faster_readings(readings, bands, chosen, s: ImpactSettings, *, edge_rtol: float = 0.0):
    """(index, reading) of the valid bands faster than every carrying band (lower edge above theirs,
    beyond ``edge_rtol`` relative) whose events clear ``min_confirm_dynamic_range_db``."""
    low = max(bands[k][0] for k in chosen) * (1 + edge_rtol)
    return [(k, r) for k, r in enumerate(readings)
            if r.valid and r.dynamic_range_db >= s.min_confirm_dynamic_range_db and r.band_hz[0] > low]


def _circular_gap(a, b, n) -> float:
    """|a − b| on a circle of ``n`` samples (positions in one period's window)."""
    return abs((a - b + n / 2) % n - n / 2)


def _reread(avg, fs, r: BandReading, s: ImpactSettings) -> tuple[int, int]:
    """(entry onset, exit impact) of ``r`` re-read in a resampled average, samples of the common
    window (the exit less the band's delay): the exit peak near its position, the foot from the same
    crossing. The bootstrap thus measures the timing's precision, while which group is the entry and
    which the exit is decided once, on all passages."""
    lev = np.roll(_level(avg, fs, s), -r.start)
    w = max(2, int(r.rise_s * fs))
    lo, hi = max(r.exit_pos - w, r.onset_pos + 1), min(r.exit_pos + w + 1, lev.size)
    return (r.start + _foot(lev, r.crossing, r.first_core),
            r.start + lo + int(np.argmax(lev[lo:hi])) - r.lag)


def _exit_bands(readings, bands, chosen, lead, n, s: ImpactSettings) -> dict[int, int]:
    """The faster bands that time the exit impact the lead band reads: {index: the lead's entry onset
    → that band's exit, samples} ({} for none).

    The exit impact is a strike, broadband and abrupt; after the causal filter's delay
    (:func:`_band_lag`) every band sees it at the same instant, but a band's averaged envelope peaks
    only once its modes have taken up the energy. A lightly damped low mode keeps swelling for up to a
    millisecond after the strike and the re-loading that follows it (simulated passages: the 1–4 kHz
    bands peak 0.5–2 ms after the hardest strike, the 8–20 kHz bands 0.1–0.4 ms), so the exit is
    timed by the bands that respond fastest. A faster band (:func:`_faster_readings`: its strongest
    event clear of the background) times it when that event lies in the later half of the lead's
    entry → exit interval and not after its exit: an event there is the exit seen sooner, not the
    entry (the faster bands often miss the ball's slow de-stressing), and ringing only ever delays a
    peak.
    """
    out = {}
    # a band whose lower edge is a carrying band's, computed another way, is no faster
    for k, r in _faster_readings(readings, bands, chosen, s, edge_rtol=1e-9):
        t = (r.exit - r.lag - lead.onset) % n
        if 0.5 * lead.interval < t <= lead.interval:
            out[k] = t
    return out


def locate_impacts(x, fs, *, fault_frequency_hz, settings: ImpactSettings | None = None) -> ImpactEvents:
    """Entry onset → exit impact interval of an outer-race spall from the passage-averaged envelope.

    Parameters
    ----------
    x : (n,) array
        The record (any units).
    fs : float
        Sampling rate, Hz.
    fault_frequency_hz : float
        Measured ball-pass frequency of the outer race, Hz (the period of the passages).
    settings : ImpactSettings, optional

    Returns
    -------
    ImpactEvents

    Raises
    ------
    SignalError
        When no band lies above the fault comb below the Nyquist rate, or too few passages fit.
    """
    s = ImpactSettings() if settings is None else settings
    x = np.asarray(x, float)
    period = fs / fault_frequency_hz
    bands = candidate_bands(fs, fault_frequency_hz, s)
    if not bands:
        raise SignalError(f"no band of at least one octave between {s.min_band_hz:g} Hz (or "
                          f"{s.min_band_fault_multiple:g}× the fault frequency) and "
                          f"{s.max_band_fraction:g}·fs")
    max_lag = max(2, round(s.max_lag_fraction * period))
    pre = round(s.entry_fraction * period)
    post = int(period) - pre
    e_track = _squared_envelope(x, fs, (bands[0][0], s.max_band_fraction * fs))
    idx = _track(_smooth(e_track, max(3, round(2 * s.smoothing_s * fs))), period, 2 * max_lag)
    idx = _align(e_track, idx, pre, post, max_lag)
    if idx.size < s.min_passages:
        raise SignalError(f"{idx.size} passages fit in the record; the envelope path needs {s.min_passages}")
    wins = [_windows(_squared_envelope(x, fs, b), idx, pre, post) for b in bands]
    readings = [_read_band(w.mean(axis=0), fs, b, s, _level_se(w, fs, s))
                for w, b in zip(wins, bands, strict=True)]
    order = sorted(range(len(bands)), key=lambda k: -readings[k].dynamic_range_db)
    # the estimate comes from bands whose events stand clearly out; weaker bands only confirm
    strong = [r.valid and r.dynamic_range_db >= s.min_dynamic_range_db for r in readings]
    chosen = (_confirmed_bands(readings, bands, strong, order, s)
              or [k for k in order if strong[k]][: s.n_bands])
    n = pre + post
    per_band = np.array([readings[k].interval for k in chosen]) / fs
    t_ab = float(np.median(per_band)) if chosen else None
    # the band whose interval is the estimate (the median) leads: its exit marks the passages and its
    # average is the one drawn (the clearest band may have read one group's own rise as the interval)
    lead_k = chosen[int(np.argmin(np.abs(per_band - t_ab)))] if chosen else order[0]
    lead = readings[lead_k] if chosen else None
    lvl = wins[lead_k].mean(axis=0)
    echo = None if s.echo is None else locate_echo(
        wins, fs, bands, period, s.echo, smooth=max(1, round(s.smoothing_s * fs)),
        lags=[_band_lag(float(fs), tuple(float(f) for f in b), s.smoothing_s) for b in bands])
    swell = lead is not None and _exit_is_a_swell(readings, bands, chosen, lead, t_ab * fs, n, fs, s)
    # the interval the bands agree on (checked below) runs to the lead band's exit peak; the faster
    # bands time that exit sooner, and then their median exit less the lead's onset is the estimate
    fast = {} if lead is None else _exit_bands(readings, bands, chosen, lead, n, s)
    t_read = t_ab
    if fast:
        t_ab = float(np.median(list(fast.values()))) / fs
    exit_at = (lead.onset + t_ab * fs if fast else lead.exit - lead.lag) if lead else pre
    if echo is not None and echo.corroborable and t_ab is not None and not swell \
            and abs(t_ab / echo.t_s - 1) <= s.echo.corroboration_tolerance:
        echo = dataclasses.replace(echo, corroborated=True, reason=None)
    common = dict(settings_min_dynamic_range_db=s.min_dynamic_range_db, fs=float(fs),
                  t_s=(np.arange(n) - exit_at) / fs,
                  level=lvl / lvl.max() if lvl.max() > 0 else lvl,
                  band_hz=tuple(bands[lead_k]), n_passages=int(idx.size),
                  readings=tuple(readings), echo=echo)
    if lead is None:
        whys = [r.why or f"no band shows passage events {s.min_dynamic_range_db:g} dB above the background"
                for r in readings]
        return ImpactEvents(t_ab_s=None, t_ab_ci_s=None, t_entry_s=np.array([]), t_exit_s=idx / fs,
                            detected=False, separable=False,
                            reason=max(whys, key=whys.count),
                            **common)
    rng = np.random.default_rng(s.seed)
    # every resample's average at once: passage counts times the windows (as the echo's bootstrap)
    counts = np.stack([np.bincount(rng.integers(0, idx.size, idx.size), minlength=idx.size)
                       for _ in range(s.n_bootstrap)]) / idx.size
    means = {k: rows_matmul(counts, wins[k]) for k in ([*fast, lead_k] if fast else chosen)}

    def resampled(b):  # the interval in resample b, read as on all passages
        if not fast:
            return np.median([exit_ - onset for onset, exit_ in
                              (_reread(means[k][b], fs, readings[k], s) for k in chosen)])
        onset = _reread(means[lead_k][b], fs, lead, s)[0]
        return np.median([(_reread(means[k][b], fs, readings[k], s)[1] - onset) % n for k in fast])

    boots = np.array([resampled(b) for b in range(s.n_bootstrap)]) / fs
    lo, hi = np.percentile(boots, [2.5, 97.5])
    lo, hi = min(lo, t_ab), max(hi, t_ab)

    def close(v):
        return t_read > 0 and abs(v / t_read - 1) <= s.agree_tolerance

    # the entry is an event of its own (the two-event test) in most bands that read the interval;
    # where entry and exit merge into one group in some bands, others must still part them
    clear_entry = [r.separated for r in readings if r.valid and close(r.interval / fs)]
    # independent evidence: two spectrally disjoint bands read the interval (one mode's ringing, or
    # a beat of it, shows in the bands that hold that mode only)
    agreeing = [b for r, b in zip(readings, bands, strict=True) if r.valid and close(r.interval / fs)]
    confirmed = any(b1[0] >= b2[1] or b1[1] <= b2[0]
                    for i, b1 in enumerate(agreeing) for b2 in agreeing[i + 1:])
    reason = None
    if swell:
        reason = ("a faster band's strongest event sits at the entry: the later group is a slow band's "
                  "ringing swelling after one event, not an exit impact")
    elif sum(clear_entry) * 2 <= len(clear_entry):
        reason = "the entry does not stand out as an event group of its own"
    elif sum(close(v) for v in per_band) < 2:
        reason = "the bands disagree on the interval"
    elif not confirmed:
        reason = "no spectrally independent band confirms the interval"
    elif _earlier_entry(readings, strong, t_read * fs, s):
        reason = "the bands disagree on the interval: two bands read an earlier entry"
    t_exit = (idx + (exit_at - pre)) / fs
    return ImpactEvents(t_ab_s=t_ab, t_ab_ci_s=(float(lo), float(hi)), t_entry_s=t_exit - t_ab,
                        t_exit_s=t_exit, detected=True, separable=reason is None, reason=reason,
                        exit_bands_hz=tuple(tuple(bands[k]) for k in fast), t_ab_read_s=t_read,
                        exit_rise_s=float(np.median([readings[k].exit_rise for k in chosen])) / fs, **common)


@dataclass(frozen=True, kw_only=True)
class FiniteBallMapping:
    """Entry-onset → exit-impact interval to the defect's angular extent, for a ball of finite size.

    Geometry of a ball of radius r over the edges of an outer-race spall (Sawalhi & Randall, MSSP 25
    (2011) 846–870; Moazen-Ahmadi & Howard, JSV 385 (2016)). Let x be the ball centre's position along
    the raceway from the leading edge, v = ω_c·D/2 its speed, δ0 the elastic approach of the loaded ball
    and a ≈ sqrt(r·δ0) the Hertz half-width of its contact in the rolling direction.

    * The **entry onset** is the start of de-stressing: the leading edge of the contact patch reaches
      the edge of the spall at x = −a.
    * Inside the spall the ball drops by h (its unloading throws it outwards, centrifugal force and
      gravity keep it going, the spall's floor stops it). The trailing edge meets a ball that has
      dropped h at x = L − sqrt(2·r·h) (the first **exit impact**); the ball is fully re-stressed at
      x ≈ L. A ball that barely leaves the load path (h ≈ δ0) re-contacts at L − s, s = sqrt(2·r·δ0);
      one that reached the floor of a spall of depth d strikes at L − sqrt(2·r·d). ``simulator.realistic``
      measures these instants in the 5-DOF model; on the HIT-SM rig the exit peak comes ≈ 10 % of T
      before the trailing edge.
    * The measured exit peak x_exit lies between the first strike and the full re-stress,
      L − sqrt(2·r·h) ≤ x_exit ≤ L, and T runs from the onset at x = −a, so v·T = x_exit + a and
      L − v·T = L − x_exit − a ∈ [−a, sqrt(2·r·h) − a].

    Hence Δφ = ω_c·T + c/R with c ∈ [−a, sqrt(2·r·h_max) − a] and R = D/2: the estimate takes the middle
    of that range and its half-range enters the interval as a systematic term, added in quadrature to
    the statistical one. Neither δ0 nor the drop is known on a machine: ``approach_max_m`` bounds the
    first and ``drop_max_m`` the second (at least the approach: a ball that unloads drops that far).

    The **echo delay** (:mod:`diagnostics.events.echo`) runs between the two events' effective instants
    instead. The entry's is its steepest de-stressing: the approach over the edge falls as
    δ0 − x²/(2r), the Hertz force K·δ^1.5 falls fastest at x = sqrt(r·δ0), and the ball is free at
    x = sqrt(2·r·δ0); so the entry instant lies in [−a, sqrt(2·r·δ0)] and the exit's, as above, in
    [L − sqrt(2·r·h), L]: L − v·τ ∈ [−a, sqrt(2·r·h_max) + sqrt(2·r·δ_max)] (``reference="echo"``).

    Parameters
    ----------
    approach_max_m : float > 0
        Largest elastic approach of the most loaded ball, m (10 µm: a ball bearing of 6205–6307 size at
        a few kN; 1–5 µm at light loads).
    drop_max_m : float > 0
        Largest drop of the ball inside the spall when the trailing edge meets it, m: the defect's depth
        or less (100 µm by default: sqrt(2·r·h) = 0.89 mm for the 6205's ball). A deeper spall whose ball
        reaches its floor before the trailing edge reads short by up to sqrt(2·r·depth).
    """

    approach_max_m: float = 10e-6
    drop_max_m: float = 100e-6

    def __post_init__(self):
        for name, top in (("approach_max_m", 1e-3), ("drop_max_m", 2e-3)):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and 0 < v < top):
                raise ParameterError(f"{name}={v!r} must lie in (0, {top:g}) m")

    def offsets_m(self, ball_radius_m, reference: str = "onset"):
        """(lowest, highest) L − v·T, m: (−a, sqrt(2·r·h_max) − a) from the entry onset
        (``reference="onset"``), (−a, sqrt(2·r·h_max) + sqrt(2·r·δ_max)) for the echo delay (``"echo"``)."""
        a = math.sqrt(ball_radius_m * self.approach_max_m)
        drop = max(self.drop_max_m, self.approach_max_m)
        strike = math.sqrt(2.0 * ball_radius_m * drop)
        if reference == "onset":
            return -a, strike - a
        if reference == "echo":
            return -a, strike + math.sqrt(2.0 * ball_radius_m * self.approach_max_m)
        raise ParameterError(f"reference={reference!r} must be 'onset' or 'echo'")

    def separable_width_m(self, ball_radius_m):
        """Shortest spall whose entry and exit a ball of this radius makes as two events, m.

        The ball de-stresses over the first ``s = sqrt(2·r·δ_max)`` of the spall (until the edge's
        drop x²/(2r) exceeds its approach δ0) and re-stresses over the last ``s``: below ``2·s`` the
        two ramps overlap and no entry and exit steps exist to time (0.56 mm for the 6205's ball,
        0.75 mm for the 6307's at δ_max = 10 µm). A step reading shorter than that is not a spall's
        entry and exit.
        """
        return 2.0 * math.sqrt(2.0 * ball_radius_m * self.approach_max_m)

    def extent_rad(self, t_s, t_ci_s, *, cage_speed_rad_s, ball_radius_m, raceway_diameter_m,
                   reference: str = "onset", exit_rise_s=0.0):
        """Angular extent Δφ and its interval, rad, from T and its (statistical) interval, s
        (``reference``: what T runs between, see :meth:`offsets_m`).

        ``exit_rise_s`` (the exit group's rise from its foot to its peak, s) widens the interval's
        lower side: where the exit is a sequence of strikes (the ball rebounds off the trailing edge),
        their ringing builds up and the peak can come after the full re-stress, by at most that
        rise, since the rise's foot is the first strike and that precedes the re-stress.
        """
        lo_c, hi_c = self.offsets_m(ball_radius_m, reference)
        radius = raceway_diameter_m / 2
        mid, half = 0.5 * (lo_c + hi_c) / radius, 0.5 * (hi_c - lo_c) / radius
        phi = cage_speed_rad_s * t_s + mid
        below = cage_speed_rad_s * (t_s - t_ci_s[0])
        above = cage_speed_rad_s * (t_ci_s[1] - t_s)
        late = cage_speed_rad_s * max(exit_rise_s, 0.0)
        return phi, (max(phi - math.hypot(below, half + late), 0.0), phi + math.hypot(above, half))
