"""Ball entry (A) and exit (B) events of an outer-race spall, with sub-sample timing.

Physics (Cui et al., JSV 364 (2016) 67–76, §3 and Figs. 4–6; Sawalhi & Randall, MSSP 22 (2008)
1924–1951): when a ball rolls into the spall it unloads and the outer-race acceleration steps **down**
(A); when it rolls out it re-loads and the acceleration steps **up** (B), 2.5–3 times larger. Each step
excites the shaft–contact mode (1.2–1.9 kHz at the paper's rig), the pedestal mode (~160 Hz) and, on a
real machine, structural resonances. Cui's point C (the first maximum after A) is not an event and is
never used; no threshold decides a time.

Method
------
1. **Timing signal.** A step is the only part of the record whose spectrum reaches the top of the band
   with a ``1/f`` slope; the ringing it excites is narrow-band and lower. The record is therefore
   filtered, zero-phase in the FFT domain, by ``H(f) = HP(f)·LP(f)``: a raised-cosine high-pass that
   removes the modes (default 0.24–0.29·fs, 3.7–4.5 kHz at 15,360 Hz) and a raised-cosine low-pass
   (0.38–0.45·fs) that stands for the acquisition's anti-alias filter (any converter flat to 0.38·fs
   gives the same result). A step of height J at time t0 then becomes the pulse ``J·p(t − t0)`` with
   ``p`` known exactly (:class:`StepPulse`): odd about t0, so the fit is free of filter delay.
2. **Passages.** The timing signal's energy is folded at the measured fault period; each passage's
   exit pulse is located near its predicted time (tolerating slip), and passages are aligned to
   sub-sample precision by cross-correlating the band-passed record, envelope first, then waveform,
   with the running average. Slip moves a passage as a whole and leaves its A→B interval exact, so the
   average keeps sharp pulses while noise drops by √N.
3. **Template fit.** On the averaged passage, B is the strongest pulse. A is anchored at the broadband
   onset of the passage (a variance change point, then the earliest downward step of comparable height
   that explains most of the local variance) and fitted in the timing signal within ±1.5 samples of it;
   both onsets are then fitted jointly by variable projection (Gauss–Newton; ``y(n) = a·p(n − tA) +
   b·p(n − tB)``, amplitudes linear, onsets continuous). When T_AB is long enough a second pass in a
   narrower band further above the modes refines them (the trap at L ≈ 1 mm).
4. **Per passage and interval.** Each passage's A and B follow from the linear influence of its
   samples on the template fit (the delta method); T_AB's sampling distribution comes from templates
   re-averaged from passages drawn with replacement and re-fitted. Evidence of each step is measured
   along the pulse from the passages' scatter (the noise is band-limited like the pulse).
5. **In-band resonance.** A lightly damped resonance near the timing band (a real housing, or the
   simulator's ``--resonance-hz 3500``) turns each step into a ringing burst. A candidate is a narrow
   peak of the record's (or, under noise, the averaged passage's) spectrum; its pole pair is refined by
   AR(2) on the ringing after B and inverted by the two-pole prediction-error filter — the blind inverse
   filtering of Endo & Randall (MSSP 21 (2007) 906–919) reduced to the one mode that matters; causal
   with unit lead tap, it delays A and B alike. Both readings, inverted and not, are fitted; the one the
   two-pulse model explains better is kept and the other is reported with it.
"""

from __future__ import annotations

import dataclasses
import functools
import logging
import math
from dataclasses import asdict, dataclass, field

import numpy as np
from scipy import fft as sfft
from scipy import signal

from diagnostics._checks import as_signal, check_fs
from spall_core.errors import ParameterError, SignalError

__all__ = [
    "EventAnalysis",
    "EventSettings",
    "StepPulse",
    "find_passages",
    "invert_resonance",
    "locate_events",
    "step_pulse",
    "timing_filter_response",
    "timing_signal",
]

logger = logging.getLogger(__name__)


@dataclass(frozen=True, kw_only=True)
class EventSettings:
    """Settings of the A/B event stage (fractions are of the sampling rate fs).

    Parameters
    ----------
    highpass_fractions : (float, float)
        Raised-cosine high-pass of the timing filter: zero below ``lo·fs``, one above ``hi·fs``.
        It must lie above the step-excited modes (shaft–contact ≈ 1.2–1.9 kHz and its harmonic).
    lowpass_fractions : (float, float)
        Raised-cosine low-pass: one below ``lo·fs``, zero above ``hi·fs``. The record's own anti-alias
        filter must be flat below ``lo·fs``.
    max_angle_fraction : float in (0, 1)
        Longest A→B interval searched, as a fraction of the fault period (a spall cannot span more than
        the ball spacing; 0.5 covers the 6307 up to its ball diameter).
    fit_margin_samples : float
        Fit window beyond A and B.
    refine_highpass_fractions : (float, float) or None
        High-pass of a second, refining pass (further above the modes, so less of the ringing A
        excites leaks under B — the trap at L ≈ 1 mm); used when the first pass finds T_AB of at least
        ``refine_min_samples`` (shorter intervals keep the wider first band, whose shorter pulse
        separates close events better). None: one pass.
    slip_tolerance : float
        Largest passage-to-passage timing jitter, as a fraction of the period.
    outlier_k : float
        Passages whose T_AB lies further than ``k`` scaled MADs from the median are dropped.
    n_bootstrap : int
        Bootstrap resamples of the passages (each re-fitted).
    seed : int
        Seed of the bootstrap.
    invert_resonance : {"auto", "never", "always"}
        Whether to invert an in-band resonance before timing.
    resonance_q_min : float
        Quality factor above which a spectral peak in the timing band counts as a resonance.
    """

    highpass_fractions: tuple[float, float] = (0.24, 0.29)
    lowpass_fractions: tuple[float, float] = (0.38, 0.45)
    max_angle_fraction: float = 0.5
    fit_margin_samples: float = 12.0
    refine_highpass_fractions: tuple[float, float] | None = (0.29, 0.33)
    refine_min_samples: float = 5.0
    slip_tolerance: float = 0.03
    invert_resonance: str = "auto"
    outlier_k: float = 3.5
    n_bootstrap: int = 200
    seed: int = 0
    resonance_q_min: float = 3.0

    def __post_init__(self):
        (h0, h1), (l0, l1) = self.highpass_fractions, self.lowpass_fractions
        if not 0 < h0 < h1 < l0 < l1 <= 0.5:
            raise ParameterError(
                f"timing band must satisfy 0 < highpass lo < hi < lowpass lo < hi <= 0.5 (fractions of fs); "
                f"got highpass={self.highpass_fractions}, lowpass={self.lowpass_fractions}"
            )
        if not 0 < self.max_angle_fraction < 1:
            raise ParameterError(f"max_angle_fraction={self.max_angle_fraction!r} must be in (0, 1)")
        if self.invert_resonance not in ("auto", "never", "always"):
            raise ParameterError(
                f"invert_resonance={self.invert_resonance!r}; choose one of 'always', 'auto', 'never'"
            )

    def to_dict(self) -> dict:
        return asdict(self)


# ---------------------------------------------------------------------------------------------------
# the timing filter and the pulse a step becomes
def _raised_cosine(nu, lo, hi):
    """0 below ``lo``, 1 above ``hi``, a raised cosine between (``nu`` in cycles/sample)."""
    r = np.clip((np.asarray(nu, float) - lo) / (hi - lo), 0.0, 1.0)
    return 0.5 - 0.5 * np.cos(np.pi * r)


def timing_filter_response(nu, settings: EventSettings):
    """Real, zero-phase response ``H(ν) = HP(ν)·LP(ν)`` of the timing filter (ν in cycles/sample)."""
    h0, h1 = settings.highpass_fractions
    l0, l1 = settings.lowpass_fractions
    nu = np.abs(np.asarray(nu, float))
    return _raised_cosine(nu, h0, h1) * (1.0 - _raised_cosine(nu, l0, l1))


def timing_signal(x, fs, *, settings: EventSettings | None = None):
    """Zero-phase timing filter of a record (FFT domain, zero-padded against wrap-around).

    Parameters
    ----------
    x : (n,) array
    fs : float
        Sampling rate, Hz (the filter is defined in fractions of it).
    settings : EventSettings, optional
    """
    settings = EventSettings() if settings is None else settings
    x = as_signal(x)
    check_fs(fs)
    pad = 128
    n_fft = sfft.next_fast_len(x.size + 2 * pad, real=True)
    y = np.zeros(n_fft)
    y[pad:pad + x.size] = x - x.mean()
    spec = sfft.rfft(y)
    spec *= timing_filter_response(sfft.rfftfreq(n_fft), settings)
    return sfft.irfft(spec, n_fft)[pad:pad + x.size]


@dataclass(frozen=True, eq=False)
class StepPulse:
    """The timing filter's response to a unit step, tabulated on a fine grid (samples).

    ``p(τ) = (1/π)·∫ H(ν)·sin(2πντ)/ν dν`` and ``p'(τ) = 2·∫ H(ν)·cos(2πντ) dν`` (τ in samples).
    ``p`` is odd about the step time (the response to ``u(τ) − ½``; the high-pass removes the ½), a
    short pulse whose zero crossing sits exactly at the step: no filter delay enters the timing.
    """

    tau: np.ndarray
    value: np.ndarray
    slope: np.ndarray
    step: float

    def __call__(self, t):
        """``p(t)`` by linear interpolation (zero outside the table)."""
        return self._interp(self.value, t)

    def derivative(self, t, order: int = 1):
        """``d^k p/dt^k`` (per sample^k) for ``order`` k in 1..3."""
        return self._interp(self._derivatives[order - 1], t)

    @functools.cached_property
    def _derivatives(self):
        d2 = np.gradient(self.slope, self.step)
        return (self.slope, d2, np.gradient(d2, self.step))

    def _interp(self, table, t):
        t = np.asarray(t, float)
        idx = (t - self.tau[0]) / self.step
        i0 = np.floor(idx)
        inside = (i0 >= 0) & (i0 < self.tau.size - 1)
        i0 = np.where(inside, i0, 0).astype(int)
        fr = idx - i0
        out = table[i0] * (1.0 - fr) + table[i0 + 1] * fr
        return np.where(inside, out, 0.0)


@functools.lru_cache(maxsize=16)
def _pulse_cached(hp, lp, half_samples, per_sample):
    settings = EventSettings(highpass_fractions=hp, lowpass_fractions=lp)
    nu = np.linspace(hp[0], lp[1], 1500)
    w = timing_filter_response(nu, settings) * np.gradient(nu)
    tau = np.arange(-half_samples * per_sample, half_samples * per_sample + 1) / per_sample
    arg = 2.0 * np.pi * np.outer(tau, nu)
    value = (np.sin(arg) @ (w / nu)) / np.pi
    slope = 2.0 * (np.cos(arg) @ w)
    for a in (tau, value, slope):
        a.setflags(write=False)
    return StepPulse(tau, value, slope, 1.0 / per_sample)


def step_pulse(settings: EventSettings | None = None, *, half_samples: int = 40, per_sample: int = 64):
    """The :class:`StepPulse` of a unit step through the timing filter of ``settings``."""
    s = EventSettings() if settings is None else settings
    return _pulse_cached(tuple(s.highpass_fractions), tuple(s.lowpass_fractions), half_samples, per_sample)


@functools.lru_cache(maxsize=16)
def _lowpass_step_cached(lp, half_samples, per_sample):
    nu = np.linspace(1e-4, lp[1], 1500)
    w = (1.0 - _raised_cosine(nu, *lp)) * np.gradient(nu)
    tau = np.arange(-half_samples * per_sample, half_samples * per_sample + 1) / per_sample
    value = 0.5 + (np.sin(2.0 * np.pi * np.outer(tau, nu)) @ (w / nu)) / np.pi
    slope = 2.0 * (np.cos(2.0 * np.pi * np.outer(tau, nu)) @ w)
    for a in (tau, value, slope):
        a.setflags(write=False)
    return StepPulse(tau, value, slope, 1.0 / per_sample)


def _lowpass_step(settings, *, half_samples=40, per_sample=64):
    """Unit step through the low-pass part of the timing filter only (for coarse onsets)."""
    return _lowpass_step_cached(tuple(settings.lowpass_fractions), half_samples, per_sample)


# ---------------------------------------------------------------------------------------------------
# in-band resonance
def _resonance_peak(x, settings: EventSettings, *, period_samples: float):
    """(centre ν, Q, peak-to-median ratio) of a resonance candidate inside the timing band, or None.

    The spectrum is smoothed over about one fault period (Welch segments no longer than the period), so
    the fault's harmonic comb does not pose as a sharp peak; a candidate must stand well above the
    band's median level. Whether it really is a resonance is decided by the pulse fit (see
    :func:`locate_events`).
    """
    nperseg = int(2 ** np.clip(np.floor(np.log2(period_samples)), 6, 9))
    f, pxx = signal.welch(x, fs=1.0, nperseg=min(nperseg, x.size))
    h0, _ = settings.highpass_fractions
    l0, _ = settings.lowpass_fractions
    band = (f >= 0.8 * h0) & (f <= l0)
    if band.sum() < 4:
        return None
    k = int(np.flatnonzero(band)[np.argmax(pxx[band])])
    peak = pxx[k]
    if peak < 5.0 * np.median(pxx[band]):
        return None
    lo, hi = k, k
    while lo > 0 and pxx[lo] > peak / 2:
        lo -= 1
    while hi < pxx.size - 1 and pxx[hi] > peak / 2:
        hi += 1
    # interpolate the half-power crossings for a width finer than a bin
    def cross(i, j):
        return f[i] + (f[j] - f[i]) * (pxx[i] - peak / 2) / (pxx[i] - pxx[j]) if pxx[i] != pxx[j] else f[i]
    width = max(cross(hi, hi - 1) - cross(lo, lo + 1), 0.25 * (f[1] - f[0]))
    centre = f[k]
    if 0 < k < pxx.size - 1:
        y0, y1, y2 = np.log(pxx[k - 1:k + 2])
        den = y0 - 2 * y1 + y2
        if den < 0:
            centre = f[k] + 0.5 * (y0 - y2) / den * (f[1] - f[0])
    q = float(centre / width)
    ratio = float(peak / np.median(pxx[band]))
    return (float(centre), q, ratio) if q >= settings.resonance_q_min else None


def invert_resonance(x, nu0: float, q: float):
    """Remove one resonance (centre ``nu0`` cycles/sample, quality ``q``) by its two-pole inverse.

    The resonance is modelled as the pole pair ``r·e^{±2πiν0}`` with ``r = exp(−πν0/q)``; the
    prediction-error filter ``1 − 2r·cos(2πν0)·z⁻¹ + r²·z⁻²`` cancels it (causal, unit lead tap: it
    delays every event alike by about one sample).
    """
    x = as_signal(x)
    r = math.exp(-math.pi * nu0 / max(q, 1.0))
    taps = np.array([1.0, -2.0 * r * math.cos(2.0 * math.pi * nu0), r * r])
    return signal.lfilter(taps, [1.0], x - x.mean())


# ---------------------------------------------------------------------------------------------------
# passages
def _envelope(y):
    return np.abs(signal.hilbert(y))


def _windows(y, starts, length, pad=16):
    """Rows ``y[s : s + length]`` for fractional starts ``s`` (band-limited FFT shift, batched)."""
    starts = np.asarray(starts, float)
    i = np.floor(starts).astype(int)
    frac = starts - i
    span = length + 2 * pad
    padded = np.pad(y, (span, span))
    idx = (i - pad + span)[:, None] + np.arange(span)[None, :]
    seg = padded[np.clip(idx, 0, padded.size - 1)]
    n_fft = sfft.next_fast_len(2 * span, real=True)
    spec = sfft.rfft(seg, n_fft, axis=1)
    spec *= np.exp(2j * np.pi * np.outer(frac, np.arange(spec.shape[1])) / n_fft)
    return sfft.irfft(spec, n_fft, axis=1)[:, pad:pad + length]


def _xcorr_lags(windows, ref, max_lag):
    """Sub-sample lag of each row of ``windows`` maximising its cross-correlation with ``ref``."""
    w = windows - windows.mean(axis=1, keepdims=True)
    r = ref - ref.mean()
    size = w.shape[1]
    n_fft = sfft.next_fast_len(2 * size, real=True)
    c = sfft.irfft(sfft.rfft(w, n_fft, axis=1) * np.conj(sfft.rfft(r, n_fft))[None, :], n_fft, axis=1)
    # lags -max_lag..max_lag: negative lags wrap to the end
    c = np.concatenate([c[:, n_fft - max_lag:], c[:, :max_lag + 1]], axis=1)
    j = np.argmax(c, axis=1)
    rows = np.arange(c.shape[0])
    inner = (j > 0) & (j < c.shape[1] - 1)
    jj = np.clip(j, 1, c.shape[1] - 2)
    y0, y1, y2 = c[rows, jj - 1], c[rows, jj], c[rows, jj + 1]
    den = y0 - 2 * y1 + y2
    frac = np.where(inner & (den < 0), 0.5 * (y0 - y2) / np.where(den < 0, den, -1.0), 0.0)
    return j - max_lag + frac


def find_passages(y, *, period_samples: float, slip_tolerance: float = 0.03):
    """Predicted exit-pulse positions (samples) of every complete passage of the fault period.

    The smoothed energy of the timing signal ``y`` is folded at the period; the densest phase marks the
    exit pulses, and each passage's pulse is then looked for within the slip tolerance around its
    prediction.

    Returns
    -------
    (k,) float array of sample positions, increasing.
    """
    p = float(period_samples)
    energy = np.convolve(y * y, np.ones(3) / 3, mode="same")
    n_bins = max(round(p), 8)
    phase = np.floor(np.mod(np.arange(y.size), p) / p * n_bins).astype(int) % n_bins
    folded = np.bincount(phase, weights=energy, minlength=n_bins)
    folded = np.convolve(np.r_[folded[-2:], folded, folded[:2]], np.ones(5) / 5, mode="valid")
    phi = (int(np.argmax(folded)) + 0.5) / n_bins * p
    reach = slip_tolerance * p + 3.0
    out = []
    k = 0
    while phi + k * p < y.size:
        c = phi + k * p
        lo, hi = int(max(c - reach, 0)), int(min(c + reach + 1, y.size))
        if hi - lo > 2:
            out.append(lo + int(np.argmax(energy[lo:hi])))
        k += 1
    return np.asarray(out, dtype=float)


def _align(y, anchors, pre, length, max_lag, n_iter=5):
    """Refine anchors by cross-correlation with the running average of ``y``.

    ``y`` is the record band-passed around its event energy (the ringing the steps excite carries most
    of it, so this works at low SNR). The first passes correlate envelopes (no cycle ambiguity of the
    ringing), then the waveform (wide enough to undo a one-cycle slip, then within ±3 samples). A
    residual misalignment moves A and B of a passage together: it blurs the template but does not bias
    T_AB.
    """
    anchors = np.asarray(anchors, float)
    for it in range(n_iter):
        windows = _windows(y, anchors - pre, length)
        ref = windows.mean(axis=0)
        if it < 2:
            env = np.abs(signal.hilbert(windows, axis=1))
            lags = _xcorr_lags(env, np.abs(signal.hilbert(ref)), max_lag if it == 0 else 3)
        else:
            # wide enough to undo a slip of one ringing cycle left by the envelope passes
            lags = _xcorr_lags(windows, ref, max(max_lag, 10) if it < n_iter - 1 else 3)
        anchors = anchors + lags
    return anchors


def _change_point(y):
    """Index where the variance of ``y`` changes most (maximum-likelihood two-segment split)."""
    n = y.size
    if n < 6:
        return n // 2
    c1 = np.cumsum(y * y)
    total = c1[-1]
    k = np.arange(2, n - 2)
    v1 = c1[k - 1] / k
    v2 = (total - c1[k - 1]) / (n - k)
    eps = 1e-12 * (total / n + 1e-300)
    cost = k * np.log(v1 + eps) + (n - k) * np.log(v2 + eps)
    # only a rise in activity marks an entry
    cost = np.where(v2 > v1, cost, np.inf)
    if not np.isfinite(cost).any():
        return n // 2
    return int(k[np.argmin(cost)])


# ---------------------------------------------------------------------------------------------------
# the fit
def _pair_design(pulse, n, t_a, t_b):
    """Columns ``p(n − tA), p(n − tB)``: the two steps of one passage."""
    return np.column_stack([pulse(n - t_a), pulse(n - t_b)])


def _pair_rss(y, n, pulse, t_a, t_b):
    m = _pair_design(pulse, n, t_a, t_b)
    coef, *_ = np.linalg.lstsq(m, y, rcond=None)
    r = y - m @ coef
    return float(r @ r), coef


def _single_scan(y, n, pulse, grid, *, sign=None, half=10.0):
    """Best single pulse position on ``grid`` (largest explained energy), optionally of one sign."""
    best = (0.0, None, 0.0)
    for t in grid:
        m = np.abs(n - t) < half
        v = pulse(n[m] - t)
        vv = v @ v
        if vv <= 0:
            continue
        a = (y[m] @ v) / vv
        if sign is not None and np.sign(a) != sign:
            continue
        gain = a * (y[m] @ v)
        if gain > best[0]:
            best = (gain, float(t), float(a))
    return best


def _onset_scan(y, n, step, grid, *, sign, before=6.0, after=2.0, keep=0.8, min_height=0.25):
    """Coarse onset of a band-limited step of the given sign.

    Over a short window reaching mostly before the onset (where the passage is still quiet), compare
    "linear background" with "linear background + step at t" by the share of the window's variance the
    step explains. Ringing later in the passage can look like a step over a few samples, but the entry
    is the *first* place where one appears: the earliest local maximum within ``keep`` of the best share
    — among steps at least ``min_height`` of the largest well-explained one (the share is scale-free, so
    a small noise dip in a quiet stretch must not pass for the entry).
    """
    shares = np.zeros(len(grid))
    heights = np.zeros(len(grid))
    for i, t in enumerate(grid):
        m = (n > t - before) & (n < t + after)
        if m.sum() < 5:
            continue
        base = np.column_stack([np.ones(m.sum()), n[m] - t])
        full = np.column_stack([base, step(n[m] - t)])
        c0, *_ = np.linalg.lstsq(base, y[m], rcond=None)
        c1, *_ = np.linalg.lstsq(full, y[m], rcond=None)
        r0 = y[m] - base @ c0
        r1 = y[m] - full @ c1
        if np.sign(c1[2]) == sign:
            shares[i] = 1.0 - (r1 @ r1) / max(r0 @ r0, 1e-300)
            heights[i] = abs(c1[2])
    if not shares.any():
        return None, 0.0
    good = shares >= 0.5 * shares.max()
    tall = heights >= min_height * heights[good].max()
    padded = np.r_[-1.0, shares, -1.0]
    local = (shares >= padded[:-2]) & (shares >= padded[2:])
    peaks = np.flatnonzero(local & tall & (shares >= keep * shares[tall].max()))
    if peaks.size == 0:
        peaks = np.flatnonzero(tall)
    return float(grid[peaks[0]]), float(shares[peaks[0]])


def _fit_pair(template, pulse, t_a0, t_b0, margin, *, max_move):
    """Joint least-squares onsets of the two pulses near (t_a0, t_b0) (Gauss–Newton; the amplitudes
    are linear and solved at every step, i.e. variable projection).

    Returns ``t_a, t_b, amplitudes, (lo, hi)`` with the window used; the start values come back when
    the optimum moves more than ``max_move`` samples (a sign the fit left the events).
    """
    n = np.arange(template.size, dtype=float)
    lo = max(0, int(t_a0 - margin))
    hi = min(template.size, int(t_b0 + margin) + 1)
    nn, yy = n[lo:hi], template[lo:hi]

    t_a, t_b = _gauss_newton(yy, nn, pulse, float(t_a0), float(t_b0), n_iter=8)
    if abs(t_a - t_a0) > max_move or abs(t_b - t_b0) > max_move or t_b <= t_a:
        t_a, t_b = float(t_a0), float(t_b0)
    _, coef = _pair_rss(yy, nn, pulse, t_a, t_b)
    return t_a, t_b, coef, (lo, hi)


def reject_outliers(values, *, k: float = 3.5) -> np.ndarray:
    """Inlier mask: ``|v − median| <= k·1.4826·MAD`` (all inliers when the MAD is 0)."""
    v = np.asarray(values, dtype=float)
    if k <= 0:
        raise ParameterError(f"k={k!r} must be > 0")
    med = np.median(v)
    mad = 1.4826 * np.median(np.abs(v - med))
    if mad == 0:
        return np.ones(v.size, bool)
    return np.abs(v - med) <= k * mad


def _gauss_newton(y, n, pulse, t_a, t_b, n_iter=3):
    """A few Gauss–Newton steps of the two-pulse fit from (t_a, t_b)."""
    for _ in range(n_iter):
        design = _pair_design(pulse, n, t_a, t_b)
        coef, *_ = np.linalg.lstsq(design, y, rcond=None)
        jac = np.column_stack([design, -coef[0] * pulse.derivative(n - t_a),
                               -coef[1] * pulse.derivative(n - t_b)])
        step, *_ = np.linalg.lstsq(jac, y - design @ coef, rcond=None)
        # a step larger than a sample means the linearisation is not to be trusted: damp it
        scale = min(1.0, 1.0 / max(abs(step[2]), abs(step[3]), 1e-12))
        t_a, t_b = t_a + scale * step[2], t_b + scale * step[3]
    return float(t_a), float(t_b)


def _bootstrap_t_ab(windows, n, pulse, t_a, t_b, *, n_boot, rng, n_iter=3):
    """T_AB (samples) of bootstrap templates: passages resampled with replacement, each re-fitted by a
    few (batched) Gauss–Newton steps from the template solution."""
    gen = np.random.default_rng(rng)
    k = windows.shape[0]
    tpl = windows[gen.integers(0, k, size=(int(n_boot), k))].mean(axis=1)
    ta = np.full(tpl.shape[0], float(t_a))
    tb = np.full(tpl.shape[0], float(t_b))
    for _ in range(n_iter):
        pa, pb = pulse(n[None, :] - ta[:, None]), pulse(n[None, :] - tb[:, None])
        da, db = pulse.derivative(n[None, :] - ta[:, None]), pulse.derivative(n[None, :] - tb[:, None])
        d = np.stack([pa, pb], axis=2)
        coef = np.linalg.solve(np.einsum("bwi,bwj->bij", d, d) + 1e-12 * np.eye(2),
                               np.einsum("bwi,bw->bi", d, tpl)[..., None])[..., 0]
        resid = tpl - np.einsum("bwi,bi->bw", d, coef)
        jac = np.stack([pa, pb, -coef[:, :1] * da, -coef[:, 1:] * db], axis=2)
        jtj = np.einsum("bwi,bwj->bij", jac, jac) + 1e-12 * np.eye(4)
        step = np.linalg.solve(jtj, np.einsum("bwi,bw->bi", jac, resid)[..., None])[..., 0]
        scale = np.minimum(1.0, 1.0 / np.maximum(np.abs(step[:, 2:]).max(axis=1), 1e-12))
        ta, tb = ta + scale * step[:, 2], tb + scale * step[:, 3]
    return tb - ta


def _scan_entry(y, n, pulse, t_b, amp_b, grid, settings):
    """Entry onset on ``grid``: two-pulse fit (B re-fitted) of least RSS whose A has B's opposite sign."""
    best = (math.inf, None, 0.0)
    for t_a in grid:
        m = (n > t_a - settings.fit_margin_samples) & (n < t_b + settings.fit_margin_samples)
        r, coef = _pair_rss(y[m], n[m], pulse, t_a, t_b)
        a, b = coef[0], coef[1]
        # compare windows of different length by the RSS per sample
        r /= m.sum()
        if np.sign(a) == -np.sign(amp_b) and np.sign(b) == np.sign(amp_b) and r < best[0]:
            best = (r, float(t_a), float(a))
    return best[1], best[2]


@dataclass(frozen=True, kw_only=True)
class EventAnalysis:
    """What the event stage found (times in seconds from the first sample unless noted).

    Attributes
    ----------
    t_entry_s, t_exit_s, t_ab_s : ndarray
        Per passage: A, B and B − A (linear influence of the passage on the template fit).
    jump_a, jump_b : ndarray
        Per passage pulse amplitudes at A and B (step heights in record units).
    passage_index : ndarray of int
        Fault-period number of each passage.
    anchors_samples : ndarray
        Aligned position of each passage (template sample ``pre`` sits there).
    template_t_a_samples, template_t_b_samples : float
        Fitted A and B in template samples; ``template_t_ab_s`` their difference in seconds.
    t_ab_bootstrap_s : ndarray
        T_AB of templates re-averaged from passages drawn with replacement (inliers only) and re-fitted
        (Gauss–Newton from the template solution): the sampling distribution of ``template_t_ab_s``.
    inliers : ndarray of bool
        Passages whose T_AB agrees with the others (robust MAD rule).
    template_jump_a, template_jump_b : float
        Step heights fitted on the template.
    evidence_a, evidence_b : float
        Pulse amplitudes over the template's noise along the pulse (measured from the scatter of the
        passages, so band-limited noise is not mistaken for white).
    onset_share : float
        Share of the local variance of the averaged (broadband) passage that a downward step explains at
        the coarse entry: the broadband evidence that the passage starts there.
    onset_offset_samples : float
        Fitted A minus the coarse broadband onset.
    period_s, fault_frequency_hz : float
        Fault period from the regression of the passage positions on their index, and its inverse.
    template, template_raw : ndarray
        Averaged aligned passage of the timing signal and of the (mean-removed) record.
    timing : ndarray
        The record's timing signal (what the pulses were fitted on).
    noise_rms : float
        Per-sample noise of the timing template (passage scatter / √N).
    fit_residual : float
        Share of the template's energy in the fit window that the two-pulse model leaves unexplained,
        beyond the template's own noise (≈ 0 when the model holds).
    resonance : dict or None
        The inverted in-band resonance (``frequency_hz``, ``q``), if any.
    secondary_events : int
        Other strong pulse groups in the passage (a second defect?).
    alternative_t_ab_s, alternative_fit_residual : float or None
        T_AB and fit residual of the other reading (resonance inverted or not), when a resonance
        candidate was tried.
    resonance_candidate : dict or None
        The spectral peak that was tried as an in-band resonance (``frequency_hz``, ``q``, ``ratio``).
    """

    t_entry_s: np.ndarray
    t_exit_s: np.ndarray
    t_ab_s: np.ndarray
    jump_a: np.ndarray
    jump_b: np.ndarray
    passage_index: np.ndarray
    anchors_samples: np.ndarray
    template_t_a_samples: float
    template_t_b_samples: float
    template_t_ab_s: float
    t_ab_bootstrap_s: np.ndarray
    inliers: np.ndarray
    template_jump_a: float
    template_jump_b: float
    evidence_a: float
    evidence_b: float
    onset_share: float
    onset_offset_samples: float
    period_s: float
    fault_frequency_hz: float
    fs_hz: float
    template: np.ndarray
    template_raw: np.ndarray
    timing: np.ndarray
    noise_rms: float
    fit_residual: float
    resonance: dict | None
    secondary_events: int
    notes: tuple[str, ...] = field(default=())
    settings: EventSettings = field(default_factory=EventSettings)
    alternative_t_ab_s: float | None = None
    alternative_fit_residual: float | None = None
    resonance_candidate: dict | None = None

    @property
    def n_passages(self) -> int:
        return int(self.t_ab_s.size)

    def summary(self) -> dict:
        """Scalars for JSON (per-passage arrays as lists)."""
        return {
            "n_passages": self.n_passages,
            "template_t_ab_s": self.template_t_ab_s,
            "template_jump_a": self.template_jump_a,
            "template_jump_b": self.template_jump_b,
            "evidence_a": self.evidence_a,
            "evidence_b": self.evidence_b,
            "period_s": self.period_s,
            "fault_frequency_hz": self.fault_frequency_hz,
            "noise_rms": self.noise_rms,
            "resonance": self.resonance,
            "secondary_events": self.secondary_events,
            "t_ab_s": self.t_ab_s.tolist(),
            "notes": list(self.notes),
            "settings": self.settings.to_dict(),
        }


def _other_pulse_groups(y, origin, period, t_a, t_b, *, after_b, rel_height=0.25):
    """Pulse groups elsewhere in the fault period than this passage's A and B.

    The timing signal's energy is folded at the period (circularly, so a second defect near the ends of
    the passage window is not missed), and peaks outside ``[A − 8, B + after_b]`` reaching
    ``rel_height`` of the exit pulse's energy are counted.
    """
    n_bins = max(round(period), 8)
    phase = np.mod(np.arange(y.size) - origin, period)
    bins = np.minimum((phase / period * n_bins).astype(int), n_bins - 1)
    counts = np.bincount(bins, minlength=n_bins)
    folded = np.bincount(bins, weights=y * y, minlength=n_bins) / np.maximum(counts, 1)
    folded = np.convolve(np.r_[folded[-2:], folded, folded[:2]], np.ones(5) / 5, mode="valid")
    centre = np.arange(n_bins) * period / n_bins
    guard = (centre > t_a - 8) & (centre < t_b + after_b)
    if not guard.any():
        return 0
    # above the noise floor (the median bin) by a share of the exit pulse, and beyond what averaging
    # ~N noise samples per bin leaves as fluctuation (chi-square: relative sd sqrt(2/N), 5 sd)
    floor = float(np.median(folded))
    per_bin = max(float(np.median(counts)), 1.0)
    level = max(floor + rel_height * (folded[guard].max() - floor), floor * (1 + 5 * np.sqrt(2 / per_bin)))
    peaks, _ = signal.find_peaks(np.r_[folded, folded[:1]], height=level, distance=6)
    peaks = peaks[peaks < n_bins]
    return int(np.sum(~guard[peaks]))


def _robust_period(index, position, period):
    """Slope of position on passage index (iteratively down-weighting slip outliers)."""
    k = np.asarray(index, float)
    t = np.asarray(position, float)
    keep = np.ones(k.size, bool)
    slope = period
    for _ in range(3):
        if keep.sum() < 3:
            break
        slope, icpt = np.polyfit(k[keep], t[keep], 1)
        r = t - (slope * k + icpt)
        mad = 1.4826 * np.median(np.abs(r[keep] - np.median(r[keep]))) + 1e-9
        keep = np.abs(r) <= 4 * mad + 0.5
    return float(slope)


def locate_events(x, fs, *, fault_frequency_hz: float, settings: EventSettings | None = None):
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
        Fewer than 3 complete passages, or no exit pulse can be fitted.
    """
    settings = EventSettings() if settings is None else settings
    x = as_signal(x, min_samples=16)
    fs = check_fs(fs)
    if not (math.isfinite(fault_frequency_hz) and 0 < fault_frequency_hz < fs / 4):
        raise ParameterError(f"fault_frequency_hz={fault_frequency_hz!r} must be in (0, fs/4 = {fs / 4:g})")
    notes = []
    period = fs / fault_frequency_hz
    # work at unit peak (every statistic here is scale-free; subnormal or huge records stay finite)
    scale = float(np.max(np.abs(x - x.mean())))
    if not scale > 0:
        raise SignalError("the record is constant: no entry/exit events")
    raw = (x - x.mean()) / scale
    return _rescale(_locate(raw, fs, period, settings, notes), scale)


def _rescale(ev, scale):
    """Back to record units: the amplitude-bearing fields of an :class:`EventAnalysis`."""
    return dataclasses.replace(
        ev, jump_a=ev.jump_a * scale, jump_b=ev.jump_b * scale, template_jump_a=ev.template_jump_a * scale,
        template_jump_b=ev.template_jump_b * scale, template=ev.template * scale,
        template_raw=ev.template_raw * scale, timing=ev.timing * scale, noise_rms=ev.noise_rms * scale,
    )


def _locate(raw, fs, period, settings, notes):
    """The two readings (resonance inverted or not) of a unit-peak record; see :func:`locate_events`."""
    error = None

    plain = None
    try:
        plain = _analyse(raw, fs, period, settings, None, notes)
    except SignalError as exc:
        error = exc
    if settings.invert_resonance == "never":
        if plain is None:
            raise error
        return plain
    peak = _resonance_peak(raw, settings, period_samples=period)
    if peak is None and plain is not None:
        # under noise the resonance hides in the record's spectrum but not in the averaged passage,
        # whose noise is N times lower
        peak = _resonance_peak(plain.template_raw, settings, period_samples=64)
    if peak is None and settings.invert_resonance == "auto":
        if plain is None:
            raise error
        return plain
    nu0, q, peak_ratio = peak if peak is not None else (None, None, None)
    if plain is not None and nu0 is not None:
        # the averaged passage rings with the resonance after B: its pole pair is measured there far
        # more precisely than from the spectrum's half-power width
        nu0, q = _resonance_from_template(plain.template_raw, plain.template_t_b_samples, nu0, q)
    if nu0 is None:
        return plain
    note = f"in-band resonance at {nu0 * fs:.0f} Hz (Q ≈ {q:.0f}) inverted before timing"
    try:
        inverted = _analyse(invert_resonance(raw, nu0, q), fs, period, settings,
                            {"frequency_hz": nu0 * fs, "q": q}, [*notes, note])
    except SignalError as exc:
        if plain is None:
            raise exc from None
        return plain
    # with and without inverting the resonance: keep the reading the pulse model explains best, and
    # remember the other one (when they disagree the events depend on the inversion)
    if plain is None or settings.invert_resonance == "always":
        return inverted
    best, other = sorted((plain, inverted), key=lambda r: r.fit_residual)
    return dataclasses.replace(best, alternative_t_ab_s=other.template_t_ab_s,
                               alternative_fit_residual=other.fit_residual,
                               resonance_candidate={"frequency_hz": nu0 * fs, "q": q, "ratio": peak_ratio})


def _resonance_from_template(template_raw, t_b, nu0, q, n_fit=48):
    """Pole pair (ν0, Q) of the resonance ringing after B in the averaged passage (least-squares AR(2)
    of the band around the spectral estimate); the spectral estimate when that fails."""
    lo = int(t_b) + 3
    seg_all = template_raw
    if lo + 16 > seg_all.size:
        return nu0, q
    band = (max(0.6 * nu0, 0.01), min(1.4 * nu0, 0.49))
    sos = signal.butter(2, [2 * band[0], 2 * band[1]], "bandpass", output="sos")
    y = signal.sosfiltfilt(sos, seg_all)[lo:lo + n_fit]
    a = np.column_stack([y[1:-1], y[:-2]])
    coef, *_ = np.linalg.lstsq(a, y[2:], rcond=None)
    roots = np.roots([1.0, -coef[0], -coef[1]])
    root = roots[np.argmax(roots.imag)]
    r, nu = float(abs(root)), float(abs(np.angle(root)) / (2 * np.pi))
    if not (0.5 < r < 0.9995 and abs(nu - nu0) < 0.25 * nu0):
        return nu0, q
    return nu, float(-np.pi * nu / np.log(r))


def _analyse(source, fs, period, settings, resonance, notes):
    """Passages, template and pulse fit of one reading of the record (see :func:`locate_events`)."""
    notes = list(notes)
    x = source
    y = timing_signal(source, fs, settings=settings)

    pre = math.ceil(0.6 * period)
    length = math.ceil(period)
    margin = 24
    anchors = find_passages(y, period_samples=period, slip_tolerance=settings.slip_tolerance)
    anchors = anchors[(anchors - pre - margin >= 0) & (anchors - pre + length + margin <= x.size)]
    if anchors.size < 3:
        raise SignalError(
            f"only {anchors.size} complete fault passages in {x.size} samples (period {period:.1f} samples); "
            "need >= 3 — use a longer record"
        )
    max_lag = int(max(3, math.ceil(settings.slip_tolerance * period)))
    align_band = signal.butter(4, [0.05, 0.8], "bandpass", output="sos")
    anchors = _align(signal.sosfiltfilt(align_band, source), anchors, pre, length, max_lag)
    anchors = anchors[(anchors - pre - margin >= 0) & (anchors - pre + length + margin <= x.size)]
    if anchors.size < 3:
        raise SignalError("fewer than 3 passages survive alignment; use a longer record")
    windows = _windows(y, anchors - pre, length)
    raw_windows = _windows(source, anchors - pre, length)
    template = windows.mean(axis=0)
    template_raw = raw_windows.mean(axis=0)
    n_pass = anchors.size
    scatter = windows - template
    noise_rms = float(np.sqrt(np.mean(scatter**2) * n_pass / max(n_pass - 1, 1)) / math.sqrt(n_pass))

    pulse = step_pulse(settings)
    step = _lowpass_step(settings)
    n = np.arange(length, dtype=float)
    # B: the strongest pulse near the aligned exit
    env = _envelope(template)
    b_c = float(np.argmax(env[pre - 8:pre + 9]) + pre - 8)
    _, t_b0, amp_b = _single_scan(template, n, pulse, np.arange(b_c - 4, b_c + 4.01, 0.25))
    if t_b0 is None:
        raise SignalError("no exit pulse could be fitted in the averaged passage")
    # A: where the passage's broadband activity starts, of the opposite sign
    t_max = settings.max_angle_fraction * period
    lo = int(max(2, t_b0 - t_max - 6))
    activity = signal.sosfiltfilt(signal.butter(2, 0.03, "highpass", output="sos"), template_raw)
    cp = lo + _change_point(activity[lo:int(t_b0)])
    # coarse entry: the downward band-limited step in the averaged record where activity starts
    # around where the activity starts, and right before B (for a small spall A sits there)
    onset_grid = np.union1d(np.arange(max(lo, cp - 8.0), min(t_b0 - 0.75, cp + 8.0) + 1e-9, 0.25),
                            np.arange(max(lo, t_b0 - 6.0), t_b0 - 0.75 + 1e-9, 0.25))
    t_on, onset_share = _onset_scan(template_raw, n, step, onset_grid, sign=-np.sign(amp_b))
    if t_on is None:
        t_on = float(cp)
        notes.append("no entry step found where the passage's activity starts")
    t_a0, amp_a = _scan_entry(template, n, pulse, t_b0, amp_b,
                              np.arange(max(lo, t_on - 1.5), min(t_b0 - 0.75, t_on + 1.5) + 1e-9, 0.125),
                              settings)
    if t_a0 is None:
        raise SignalError("no entry pulse of the opposite sign to the exit pulse")

    t_a, t_b, coef, (w_lo, w_hi) = _fit_pair(template, pulse, t_a0, t_b0, settings.fit_margin_samples,
                                             max_move=3.0)
    if (t_a, t_b) == (t_a0, t_b0):
        notes.append("joint fit moved far from the scan; kept the scan values")
    if settings.refine_highpass_fractions is not None and (t_b - t_a) >= settings.refine_min_samples:
        # second pass in a band further above the modes: the first pass has placed A and B, so the
        # longer pulse of the narrower band no longer risks a wrong lobe, and less ringing leaks in
        refine = EventSettings(highpass_fractions=settings.refine_highpass_fractions,
                               lowpass_fractions=settings.lowpass_fractions)
        y2 = timing_signal(source, fs, settings=refine)
        windows2 = _windows(y2, anchors - pre, length)
        pulse2 = step_pulse(refine)
        t_a2, t_b2, coef2, lims2 = _fit_pair(windows2.mean(axis=0), pulse2, t_a, t_b,
                                             settings.fit_margin_samples, max_move=1.5)
        if (t_a2, t_b2) != (t_a, t_b):
            y, windows, pulse = y2, windows2, pulse2
            template = windows.mean(axis=0)
            t_a, t_b, coef, (w_lo, w_hi) = t_a2, t_b2, coef2, lims2
            scatter = windows - template
            noise_rms = float(np.sqrt(np.mean(scatter**2) * n_pass / max(n_pass - 1, 1)) / math.sqrt(n_pass))
    nn = n[w_lo:w_hi]
    amp_a, amp_b = (float(c) for c in coef)
    seg = template[w_lo:w_hi]
    # unexplained share of the window's energy beyond what the template's own noise accounts for
    fit_residual = float((_pair_rss(seg, nn, pulse, t_a, t_b)[0] - seg.size * noise_rms**2)
                         / max(seg @ seg, 1e-300))

    # linear influence of each passage (delta method): d(theta) = pinv(J) @ (w - model)
    design = _pair_design(pulse, nn, t_a, t_b)
    jac = np.column_stack([
        design,
        -amp_a * pulse.derivative(nn - t_a),
        -amp_b * pulse.derivative(nn - t_b),
    ])
    model = design @ coef
    pinv = np.linalg.pinv(jac)
    delta = (windows[:, w_lo:w_hi] - model) @ pinv.T
    # The template's noise is band-limited like the pulse, so a pulse-shaped fit captures far more of it
    # than white noise of the same variance would: measure the noise *along the pulse* from the scatter
    # of the passages' projections on it, and express the evidence in that unit.
    p_b = pulse(nn - t_b)
    p_norm = float(np.sqrt(p_b @ p_b))
    proj = (windows[:, w_lo:w_hi] - windows[:, w_lo:w_hi].mean(axis=0)) @ (p_b / p_norm)
    pulse_noise = float(np.std(proj, ddof=1) / math.sqrt(n_pass)) if n_pass > 1 else 0.0
    p_a = pulse(nn - t_a)
    if pulse_noise > 0:
        evidence_a = float(abs(amp_a) * np.sqrt(p_a @ p_a) / pulse_noise)
        evidence_b = float(abs(amp_b) * p_norm / pulse_noise)
    else:
        evidence_a = evidence_b = math.inf

    t_a_i = t_a + delta[:, 2]
    t_b_i = t_b + delta[:, 3]
    inliers = reject_outliers(t_b_i - t_a_i, k=settings.outlier_k)
    if inliers.sum() < 3:
        inliers = np.ones(n_pass, bool)
    seg_windows = windows[:, w_lo:w_hi]
    if not inliers.all():
        # the fit on the agreeing passages only
        t_a, t_b = _gauss_newton(seg_windows[inliers].mean(axis=0), nn, pulse, t_a, t_b)
        notes.append(f"{int((~inliers).sum())} of {n_pass} passages dropped as outliers")
    boot = _bootstrap_t_ab(seg_windows[inliers], nn, pulse, t_a, t_b, n_boot=settings.n_bootstrap,
                           rng=settings.seed)
    start = anchors - pre
    k_index = np.rint((anchors - anchors[0]) / period).astype(int)
    period_fit = _robust_period(k_index, anchors, period)
    if abs(period_fit / period - 1) > 0.02:
        notes.append(f"passage spacing {period_fit:.2f} samples differs from the fault period {period:.2f}")
        period_fit = period

    # B's own ringing is no second defect: guard 1.6 ms after it (25 samples at 15,360 Hz)
    secondary = _other_pulse_groups(y, anchors[0] - pre, period, t_a, t_b, after_b=max(25.0, 1.6e-3 * fs))
    if secondary:
        notes.append(f"{secondary} other strong pulse group(s) in every fault period (a second defect?)")

    return EventAnalysis(
        t_entry_s=(start + t_a_i) / fs,
        t_exit_s=(start + t_b_i) / fs,
        t_ab_s=(t_b_i - t_a_i) / fs,
        jump_a=amp_a + delta[:, 0],
        jump_b=amp_b + delta[:, 1],
        passage_index=k_index,
        anchors_samples=anchors,
        template_t_a_samples=t_a,
        template_t_b_samples=t_b,
        template_t_ab_s=(t_b - t_a) / fs,
        t_ab_bootstrap_s=boot / fs,
        inliers=inliers,
        template_jump_a=float(amp_a),
        template_jump_b=float(amp_b),
        evidence_a=evidence_a,
        evidence_b=evidence_b,
        onset_share=onset_share,
        onset_offset_samples=float(t_a - t_on),
        period_s=period_fit / fs,
        fault_frequency_hz=fs / period_fit,
        fs_hz=fs,
        template=template,
        template_raw=template_raw,
        timing=y,
        noise_rms=noise_rms,
        fit_residual=fit_residual,
        resonance=resonance,
        secondary_events=secondary,
        notes=tuple(notes),
        settings=settings,
    )
