"""Ball entry (A) and exit (B) events of an outer-race spall, timed by fitting a band-limited step model.

Physics (Cui et al., JSV 364 (2016) 67–76, §3 and Fig. 5; Sawalhi & Randall, MSSP 22 (2008) 1924–1951):
when a ball enters the spall it unloads and the outer-race acceleration steps **down** (A); when it
strikes the far edge it re-loads and the acceleration steps **up** (B), 2.5–3 times larger. Between them
the shaft–contact mode (1.2–1.9 kHz) and the pedestal mode (~160 Hz) ring. At a rig rate the steps are
band-limited: an edge of one or two samples with Gibbs ripple. Cui's point C (the first maximum after A)
is *not* an event and is never used; no threshold is used either.

Method
------
1. **Timing signal.** The record is low-passed (zero phase, FFT domain) by a raised-cosine kernel
   ``h`` that is known exactly in continuous time. Whatever the record's own anti-alias filter is, as
   long as it is flat below the kernel's stop edge the record is now ``h * s`` with ``s`` the
   piecewise-smooth physical signal, so the shape of a band-limited step at any fractional onset time
   is known. An in-band structural resonance (a narrow, lightly damped peak, e.g. 3.5 kHz) is first
   inverted with its two-pole prediction-error filter, which is causal with unit lead coefficient and
   so adds no delay (the resonator's own input is recovered).
2. **Passages.** A smoothed event-energy signal is folded at the measured fault period, each passage's
   event cluster is located locally (tolerating slip jitter of a few per cent of the period), and the
   period is refined by a robust regression of the cluster times on the passage index.
3. **Template.** Passages are aligned by sub-sample cross-correlation of their derivatives and averaged.
   Slip moves each passage as a whole but leaves its A→B interval exact, so the average keeps sharp
   A and B edges while noise drops by √N.
4. **Fit.** On the template, A and B are found by a step-evidence scan (a generalised likelihood ratio of
   "background + step at t0" against "background") and then fitted jointly by variable projection:
   ``x(n) = background(n) + Σ_e Σ_k c_ek G_k(n − t_e)``, where ``G_k`` is the kernel response to
   ``u(τ)·τ^k`` (jump, kink) or to ``u(τ)·cos/sin(ωτ)`` (the mode excited at the event), and the
   background holds a low polynomial and the same mode (a mode set ringing by A is part of B's
   background — the trap at L ≈ 1 mm where B lies on the downswing after A). The onsets are continuous
   parameters; amplitudes are linear and projected out.
5. **Per passage.** Each passage's A and B follow from one Gauss–Newton step of the same fit from the
   template solution (the linear influence of its samples), which gives per-passage entry/exit times,
   T_AB values, step amplitudes and residuals for outlier rejection and the bootstrap in
   :mod:`diagnostics.width`.
"""

from __future__ import annotations

import logging
import math
from dataclasses import asdict, dataclass, field

import numpy as np
from scipy import fft as sfft
from scipy import optimize

from spall.errors import ParameterError, SignalError

__all__ = [
    "EventAnalysis",
    "EventSettings",
    "StepKernel",
    "TemplateFit",
    "find_passages",
    "invert_resonance",
    "locate_events",
    "timing_signal",
]

logger = logging.getLogger(__name__)


# ---------------------------------------------------------------------------------------------------
# settings
@dataclass(frozen=True, kw_only=True)
class EventSettings:
    """Settings of the A/B event fit.

    Parameters
    ----------
    pass_fraction, stop_fraction : float in (0, 0.5)
        Raised-cosine timing kernel: flat below ``pass_fraction·fs``, zero above ``stop_fraction·fs``.
        The record's own anti-alias filter must be flat below ``stop_fraction·fs`` (0.40·fs: 6.1 kHz at
        15,360 Hz).
    window_pre_samples, window_post_samples : int
        Fit window before and after each onset. Onsets closer than their sum are fitted in one window.
    background_degree : int >= 0
        Polynomial degree of the local background.
    post_order : int >= 0
        Polynomial order of the change at an onset (0: jump only, 1: jump and kink).
    oscillation : bool
        Model the dominant mode (frequency fitted on the template) in the background and as a mode
        excited at each onset.
    max_t_ab_fraction : float
        Largest A→B interval searched, as a fraction of the fault period.
    slip_tolerance : float
        Passage-to-passage jitter tolerated, as a fraction of the fault period.
    resonance : {"auto", "off"}
        Invert a narrow in-band structural resonance before timing ("auto": when one is detected).
    polarity : {"auto", "+1", "-1"}
        Sign convention: "+1" expects A down and B up (Cui et al. 2016); "auto" takes the sign of the
        larger step (B) from the template.
    """

    pass_fraction: float = 0.30
    stop_fraction: float = 0.40
    window_pre_samples: int = 4
    window_post_samples: int = 3
    background_degree: int = 2
    post_order: int = 2
    oscillation: bool = False
    max_t_ab_fraction: float = 0.40
    slip_tolerance: float = 0.03
    resonance: str = "auto"
    polarity: str = "+1"

    def __post_init__(self):
        if not 0.0 < self.pass_fraction < self.stop_fraction <= 0.5:
            raise ParameterError(
                f"pass_fraction={self.pass_fraction} and stop_fraction={self.stop_fraction} must satisfy "
                "0 < pass < stop <= 0.5 (fractions of fs)"
            )
        for name in ("window_pre_samples", "window_post_samples"):
            if int(getattr(self, name)) < 3:
                raise ParameterError(f"{name}={getattr(self, name)} must be >= 3 samples")
        if self.resonance not in ("auto", "off"):
            raise ParameterError(f"resonance={self.resonance!r} must be 'auto' or 'off'")
        if self.polarity not in ("auto", "+1", "-1"):
            raise ParameterError(f"polarity={self.polarity!r} must be 'auto', '+1' or '-1'")
        if not 0.0 < self.max_t_ab_fraction < 0.5:
            raise ParameterError(f"max_t_ab_fraction={self.max_t_ab_fraction} must be in (0, 0.5)")
        if not 0.0 <= self.slip_tolerance < 0.2:
            raise ParameterError(f"slip_tolerance={self.slip_tolerance} must be in [0, 0.2)")

    def to_dict(self) -> dict:
        return asdict(self)


# ---------------------------------------------------------------------------------------------------
# the timing kernel and the band-limited step basis
class StepKernel:
    """Raised-cosine low-pass kernel and its responses to one-sided functions (all in samples).

    ``h(t)`` has the spectrum 1 below ``pass_fraction`` (cycles/sample), a raised-cosine roll-off and 0
    above ``stop_fraction``; in time (Proakis, *Digital Communications*, Eq. 9.2-27)::

        h(t) = 2fc·sinc(2fc·t)·cos(2πβfc·t) / (1 − (4βfc·t)²),   fc = (f1+f2)/2,  β = (f2−f1)/(2fc)

    ``G_k(d) = ∫₀^∞ h(d−σ)·σ^k dσ`` is the sampled response to a jump (k=0) or a kink (k=1) at onset
    ``d = 0``; ``G_ω(d) = ∫₀^∞ h(d−σ)·e^{iωσ} dσ`` the response to a mode excited at the onset.
    """

    def __init__(
        self,
        *,
        pass_fraction: float,
        stop_fraction: float,
        support: int = 40,
        oversample: int = 256,
    ):
        self.pass_fraction = float(pass_fraction)
        self.stop_fraction = float(stop_fraction)
        self.support = int(support)
        self._step = 1.0 / oversample
        self.grid = np.arange(-support * oversample, support * oversample + 1) * self._step
        self.h = self.impulse(self.grid)
        # truncate to the support: renormalise so the step response ends exactly at 1
        self.h /= np.sum(self.h) * self._step
        self._g = [self._cumint(self.h)]
        self._g.append(self._cumint(self._g[0]))
        self._g.append(self._cumint(self._g[1]))
        self._osc_cache: dict[float, np.ndarray] = {}

    def _cumint(self, y):
        out = np.empty_like(y)
        out[0] = 0.0
        np.cumsum(0.5 * (y[1:] + y[:-1]) * self._step, out=out[1:])
        return out

    def impulse(self, t):
        """Continuous kernel ``h(t)`` (t in samples, unit area)."""
        f1, f2 = self.pass_fraction, self.stop_fraction
        fc = 0.5 * (f1 + f2)
        beta = (f2 - f1) / (2 * fc)
        t = np.asarray(t, dtype=float)
        den = 1.0 - (4.0 * beta * fc * t) ** 2
        sing = np.abs(den) < 1e-9
        safe = np.where(sing, 1.0, den)
        h = 2 * fc * np.sinc(2 * fc * t) * np.cos(2 * np.pi * beta * fc * t) / safe
        return np.where(sing, 2 * fc * np.sinc(2 * fc * t) * np.pi / 4, h)

    def response(self, f):
        """Frequency response at ``f`` in cycles/sample (real, zero phase)."""
        f = np.abs(np.asarray(f, dtype=float))
        f1, f2 = self.pass_fraction, self.stop_fraction
        r = 0.5 * (1.0 + np.cos(np.pi * (f - f1) / (f2 - f1)))
        return np.where(f <= f1, 1.0, np.where(f >= f2, 0.0, r))

    def poly(self, d, k):
        """``G_k(d)`` for k = 0, 1, 2 (jump, kink, curvature ×2)."""
        d = np.asarray(d, dtype=float)
        g = self._g[k]
        s = float(self.support)
        out = np.interp(d, self.grid, g, left=0.0)
        hi = d > s
        if np.any(hi):
            e = d[hi] - s
            if k == 0:
                out[hi] = 1.0
            elif k == 1:
                out[hi] = self._g[1][-1] + e
            else:
                out[hi] = self._g[2][-1] + self._g[1][-1] * e + 0.5 * e * e
        if k == 2:
            out = 2.0 * out
        return out

    def osc(self, d, omega):
        """``G_ω(d)`` (complex): real part = response to u·cos(ωτ), imaginary = to u·sin(ωτ).

        ``omega`` may be complex, ``ωr + iσ``: a mode decaying as ``e^{−στ}`` (rad/sample).
        """
        omega = complex(omega)
        key = (round(omega.real, 9), round(omega.imag, 9))
        c = self._osc_cache.get(key)
        if c is None:
            c = self._cumint(self.h * np.exp(-1j * omega * self.grid))
            if len(self._osc_cache) > 64:
                self._osc_cache.clear()
            self._osc_cache[key] = c
        d = np.asarray(d, dtype=float)
        dd = np.clip(d, self.grid[0], self.grid[-1])
        cr = np.interp(dd, self.grid, c.real) + 1j * np.interp(dd, self.grid, c.imag)
        cr = np.where(d < self.grid[0], 0.0, cr)
        return np.exp(1j * omega * np.maximum(d, self.grid[0])) * cr


def timing_signal(x, fs, *, kernel: StepKernel):
    """Apply the timing kernel to ``x`` (zero phase, FFT domain, mean removed, reflective padding).

    The output samples are exactly ``(h * s)(n/fs)`` for a record band-limited below the kernel's stop
    edge, which is what the step basis of :class:`StepKernel` assumes.
    """
    x = np.asarray(x, dtype=float)
    pad = min(x.size - 1, 256)
    xp = np.concatenate([x[pad:0:-1], x, x[-2 : -pad - 2 : -1]]) if pad > 0 else x
    xp = xp - np.mean(x)
    n = sfft.next_fast_len(xp.size, real=True)
    spec = sfft.rfft(xp, n)
    spec *= kernel.response(np.arange(spec.size) / n)
    y = sfft.irfft(spec, n)[: xp.size]
    return y[pad : pad + x.size]


# ---------------------------------------------------------------------------------------------------
# modes and the in-band resonance
@dataclass(frozen=True, kw_only=True)
class Mode:
    """A damped mode ``A·e^{(iω − σ)n}`` found by linear prediction (Prony), per sample."""

    omega_rad_per_sample: float
    decay_per_sample: float
    amplitude: float

    @property
    def complex_omega(self) -> complex:
        return complex(self.omega_rad_per_sample, self.decay_per_sample)

    def frequency_hz(self, fs: float) -> float:
        return self.omega_rad_per_sample * fs / (2 * math.pi)

    def damping_ratio(self) -> float:
        w = math.hypot(self.omega_rad_per_sample, self.decay_per_sample)
        return self.decay_per_sample / w if w > 0 else 1.0


def damped_modes(seg, *, order=6) -> list[Mode]:
    """Damped modes of a free-decay segment by least-squares linear prediction (Prony's method).

    Returns the oscillatory modes (0 < ω < π, decaying) strongest first.
    """
    x = np.asarray(seg, dtype=float)
    x = x - x.mean()
    n = x.size
    if n < 2 * order + 4:
        return []
    a_mat = np.column_stack([x[order - k - 1 : n - k - 1] for k in range(order)])
    coef, *_ = np.linalg.lstsq(a_mat, x[order:], rcond=None)
    z = np.roots(np.r_[1.0, -coef])
    z = z[(np.imag(z) > 1e-6) & (np.abs(z) < 1.0) & (np.abs(z) > 0.5)]
    if z.size == 0:
        return []
    powers = z[None, :] ** np.arange(n)[:, None]
    v = np.column_stack([powers.real, powers.imag])
    c, *_ = np.linalg.lstsq(v, x, rcond=None)
    amp = np.hypot(c[: z.size], c[z.size :])
    order_ = np.argsort(-amp)
    return [
        Mode(
            omega_rad_per_sample=float(np.angle(z[i])),
            decay_per_sample=float(-np.log(abs(z[i]))),
            amplitude=float(amp[i]),
        )
        for i in order_
    ]


@dataclass(frozen=True, kw_only=True)
class ResonanceInverse:
    """A narrow in-band structural resonance and its two-pole inverse (prediction-error) filter."""

    frequency_hz: float
    damping_ratio: float
    amplitude_ratio: float
    coefficients: tuple[float, float, float]

    def to_dict(self) -> dict:
        return asdict(self)


def detect_resonance(
    modes,
    fs,
    *,
    dominant: Mode | None = None,
    min_ratio=0.6,
    max_damping=0.12,
    band_fraction=(0.12, 0.42),
) -> ResonanceInverse | None:
    """Pick a structural resonance among the free-decay modes after the exit step.

    The outer-race acceleration itself rings at the shaft–contact mode (1.2–1.9 kHz) and, weakly, at
    its second harmonic (the Hertz contact is non-linear). A structural resonator between the race and
    the sensor shows up as a further lightly damped mode in the band, *as strong as* the shaft mode
    (a harmonic is 3–5× weaker). Returns its inverse filter, or None.
    """
    if not modes:
        return None
    dom = modes[0] if dominant is None else dominant
    lo, hi = band_fraction[0] * 2 * math.pi, band_fraction[1] * 2 * math.pi
    for m in modes:
        if m is dom or not lo <= m.omega_rad_per_sample <= hi:
            continue
        if (
            m.omega_rad_per_sample < 1.25 * dom.omega_rad_per_sample
            and dom.omega_rad_per_sample >= lo
        ):
            continue
        if m.amplitude >= min_ratio * dom.amplitude and m.damping_ratio() <= max_damping:
            r = math.exp(-m.decay_per_sample)
            coef = (1.0, -2.0 * r * math.cos(m.omega_rad_per_sample), r * r)
            return ResonanceInverse(
                frequency_hz=m.frequency_hz(fs),
                damping_ratio=m.damping_ratio(),
                amplitude_ratio=m.amplitude / dom.amplitude,
                coefficients=coef,
            )
    return None


def invert_resonance(x, resonance: ResonanceInverse):
    """Cancel the resonance's pole pair: ``y[n] = (x[n] + c1·x[n−1] + c2·x[n−2]) / (1 + c1 + c2)``.

    A resonator driven by the outer-race motion turns each step into the onset of a ringing burst, so
    A is found late and B on a later cycle (spec: model.md, "What we learned"). The FIR is causal with
    lead coefficient 1, so the resonator's input is recovered without delay (up to the resonator's own
    first-order zero, far above the band, which shifts A and B alike); unit DC gain keeps the units.
    """
    x = np.asarray(x, dtype=float)
    c = resonance.coefficients
    y = np.empty_like(x)
    y[0] = x[0]
    y[1] = x[1] + c[1] * x[0]
    y[2:] = x[2:] + c[1] * x[1:-1] + c[2] * x[:-2]
    return y / (c[0] + c[1] + c[2])


# ---------------------------------------------------------------------------------------------------
# passages
def _smooth(y, n):
    n = max(int(n), 1)
    if n == 1:
        return y
    w = np.hanning(n + 2)[1:-1]
    return np.convolve(y, w / w.sum(), mode="same")


def _parabolic(y, k):
    if 0 < k < y.size - 1:
        a, b, c = y[k - 1], y[k], y[k + 1]
        den = a - 2 * b + c
        if den < 0:
            return k + 0.5 * (a - c) / den
    return float(k)


def _robust_line(k, t):
    """Least-squares line t = t0 + T·k after dropping > 4·MAD residual outliers (twice)."""
    keep = np.ones(k.size, bool)
    for _ in range(2):
        coef = np.polyfit(k[keep], t[keep], 1)
        res = t - np.polyval(coef, k)
        mad = np.median(np.abs(res[keep] - np.median(res[keep]))) * 1.4826
        new = np.abs(res) <= max(4 * mad, 1e-9 * abs(coef[0]) + 1e-12)
        if new.sum() < 3 or np.array_equal(new, keep):
            break
        keep = new
    coef = np.polyfit(k[keep], t[keep], 1)
    return coef[0], coef[1], keep


def find_passages(marker, fs, *, period_s, slip_tolerance=0.03, margin_samples=0):
    """Locate one event cluster per fault period in an event-energy signal.

    Parameters
    ----------
    marker : ndarray
        Non-negative event energy (e.g. the smoothed squared derivative of the timing signal).
    fs : float
        Sampling rate, Hz.
    period_s : float
        Fault period from the fault-frequency estimate, s.
    slip_tolerance : float
        Passage-to-passage jitter tolerated, fraction of the period.
    margin_samples : int
        Clusters closer than this to either end of the record are dropped.

    Returns
    -------
    times : ndarray
        Sub-sample cluster positions, samples.
    index : ndarray of int
        Passage number of each cluster (consecutive fault periods).
    period_samples : float
        Period refined by robust regression of ``times`` on ``index``.
    """
    marker = np.asarray(marker, dtype=float)
    n = marker.size
    period = float(period_s) * fs
    if not np.isfinite(period) or period < 4:
        raise ParameterError(f"fault period {period_s!r} s is below 4 samples at fs={fs:g} Hz")
    n_per = int(n // period)
    if n_per < 3:
        raise SignalError(
            f"record of {n} samples holds {n / period:.1f} fault periods at {1 / period_s:.4g} Hz; "
            "at least 3 are needed"
        )
    # fold: the phase where the energy summed over all periods is largest
    phases = np.arange(int(period))
    k_all = np.arange(n_per)
    idx = np.rint(phases[:, None] + k_all[None, :] * period).astype(int)
    idx = np.clip(idx, 0, n - 1)
    fold = _smooth(marker[idx].sum(axis=1), 3)
    phase = float(np.argmax(fold))
    centers = phase + np.arange(-1, n_per + 1) * period
    times, index = [], []
    floor = float(np.median(marker))
    for half in (0.2 * period, 0.1 * period, slip_tolerance * period + 3.0):
        times, index = [], []
        for j, c in enumerate(centers):
            lo, hi = math.floor(c - half), math.ceil(c + half) + 1
            if lo < margin_samples or hi > n - margin_samples:
                continue
            seg = marker[lo:hi]
            k = int(np.argmax(seg))
            if seg[k] <= floor or k in (0, seg.size - 1):  # no event inside this window
                continue
            times.append(lo + _parabolic(seg, k))
            index.append(j)
        times, index = np.asarray(times), np.asarray(index)
        if times.size < 3:
            raise SignalError(
                f"only {times.size} complete fault periods fit in the record ({n} samples, period "
                f"{period:.1f} samples); at least 3 are needed"
            )
        period, t0, _ = _robust_line(index.astype(float), times)
        centers = t0 + np.arange(index.min() - 1, index.max() + 2) * period
    return times, index - index.min(), float(period)


def _extract(y, starts, length):
    """Segments ``y[s + m]``, m = 0..length-1, at fractional starts (FFT fractional delay)."""
    starts = np.asarray(starts, dtype=float)
    pad = 16
    base = np.floor(starts).astype(int)
    frac = starts - base
    lp = sfft.next_fast_len(length + 2 * pad, real=True)
    idx = base[:, None] - pad + np.arange(lp)[None, :]
    idx = np.clip(idx, 0, y.size - 1)
    seg = y[idx]
    spec = sfft.rfft(seg, axis=1)
    f = np.arange(spec.shape[1]) / lp
    spec *= np.exp(2j * np.pi * f[None, :] * frac[:, None])
    if lp % 2 == 0:  # the Nyquist bin cannot carry a fractional delay; the kernel has none there
        spec[:, -1] = 0.0
    out = sfft.irfft(spec, lp, axis=1)
    return out[:, pad : pad + length]


# ---------------------------------------------------------------------------------------------------
# the local model
@dataclass(frozen=True, kw_only=True)
class TemplateFit:
    """The joint A/B fit on the passage template (times in template samples)."""

    t_a: float
    t_b: float
    omega_between: complex
    omega_after: complex
    jump_a: float
    jump_b: float
    residual_rms: float
    signal_rms: float
    r_squared: float
    evidence_a: float
    evidence_b: float
    windows: tuple[tuple[int, int], ...]
    polarity: int

    def to_dict(self) -> dict:
        d = asdict(self)
        d["windows"] = [list(w) for w in self.windows]
        for key in ("omega_between", "omega_after"):
            d[key] = [self.__getattribute__(key).real, self.__getattribute__(key).imag]
        return d


class _Model:
    """Variable-projection model of the template around A and B.

    Window before A: a low polynomial. A: jump, kink and the mode excited at entry (``w1``, decaying).
    B: jump, the mode after exit (``w2``) and a change of the entry mode (``w1``). A window that starts
    after A has the entry mode in its background. Everything passes through the kernel.
    """

    split = 40  # A→B longer than this (samples): two windows

    def __init__(
        self, kernel: StepKernel, settings: EventSettings, length: int, w1: complex, w2: complex
    ):
        self.k, self.s, self.length = kernel, settings, length
        self.w1, self.w2 = complex(w1), complex(w2)
        self.distinct = abs(self.w2.real - self.w1.real) > 0.08 * abs(self.w2.real)
        if not settings.oscillation:
            self.split = settings.window_pre_samples + settings.window_post_samples

    def windows(self, ta, tb):
        pre, post, mid = self.s.window_pre_samples, self.s.window_post_samples, self.split // 2
        spans = (
            [(ta - pre, tb + post)]
            if tb - ta <= self.split
            else [(ta - pre, ta + mid), (tb - mid, tb + post)]
        )
        return [(max(math.floor(a), 0), min(math.ceil(b) + 1, self.length)) for a, b in spans]

    def design(self, lo, hi, ta, tb):
        n = np.arange(lo, hi, dtype=float)
        mid, half = 0.5 * (lo + hi - 1), max(0.5 * (hi - 1 - lo), 1.0)
        u = (n - mid) / half
        deg = self.s.background_degree
        cols = list(np.polynomial.legendre.legvander(u, deg).T)
        jump = [None, None]
        if lo > ta + 3 and self.s.oscillation:  # the entry mode rings through this window
            e = np.exp(1j * self.w1 * (n - lo))
            cols += [e.real, e.imag]
        if lo - 3 <= ta <= hi + 2:
            d = n - ta
            jump[0] = [len(cols)]
            cols.append(self.k.poly(d, 0))
            for order in range(1, self.s.post_order + 1):
                cols.append(self.k.poly(d, order))
            if self.s.oscillation:
                g = self.k.osc(d, self.w1)
                jump[0].append(len(cols))
                cols += [g.real, g.imag]
        if lo - 3 <= tb <= hi + 2:
            d = n - tb
            jump[1] = [len(cols)]
            cols.append(self.k.poly(d, 0))
            for order in range(1, self.s.post_order + 1):
                cols.append(self.k.poly(d, order))
            if self.s.oscillation:
                g = self.k.osc(d, self.w2)
                jump[1].append(len(cols))
                cols += [g.real, g.imag]
                if self.distinct:
                    g = self.k.osc(d, self.w1)
                    jump[1].append(len(cols))
                    cols += [g.real, g.imag]
        return np.column_stack(cols), jump

    def residual(self, ta, tb, ys, wins=None):
        wins = self.windows(ta, tb) if wins is None else wins
        ys = np.atleast_2d(ys)
        out = []
        for lo, hi in wins:
            phi, _ = self.design(lo, hi, ta, tb)
            seg = ys[:, lo:hi].T
            coef, *_ = np.linalg.lstsq(phi, seg, rcond=None)
            out.append((seg - phi @ coef).T)
        return np.concatenate(out, axis=1), wins

    def rss(self, ta, tb, y):
        r, _ = self.residual(ta, tb, y)
        return float(np.sum(r * r))

    def jumps(self, ta, tb, ys, wins):
        """Step amplitudes at A and B for every row of ``ys`` (sum of the terms' values at 0+)."""
        ys = np.atleast_2d(ys)
        out = [np.zeros(ys.shape[0]), np.zeros(ys.shape[0])]
        done = [False, False]
        for lo, hi in wins:
            phi, jc = self.design(lo, hi, ta, tb)
            coef, *_ = np.linalg.lstsq(phi, ys[:, lo:hi].T, rcond=None)
            for e in (0, 1):
                if jc[e] is not None and not done[e]:
                    out[e] = sum(coef[c] for c in jc[e])
                    done[e] = True
        return out[0], out[1]


def _one_window(t0, settings, length):
    lo = max(math.floor(t0 - settings.window_pre_samples), 0)
    hi = min(math.ceil(t0 + settings.window_post_samples) + 1, length)
    return lo, hi


def _one_design(lo, hi, kernel, settings, t0, other):
    """One onset's window: polynomial background, jump and Taylor terms at ``t0``; the other onset's
    jump when it falls inside (or just outside) the window."""
    n = np.arange(lo, hi, dtype=float)
    mid, half = 0.5 * (lo + hi - 1), max(0.5 * (hi - 1 - lo), 1.0)
    cols = list(np.polynomial.legendre.legvander((n - mid) / half, settings.background_degree).T)
    j = len(cols)
    d = n - t0
    cols += [kernel.poly(d, k) for k in range(settings.post_order + 1)]
    if other is not None and lo - 3 <= other <= hi + 2:
        cols.append(kernel.poly(n - other, 0))
    return np.column_stack(cols), j


def _one_fit(ys, kernel, settings, t0, other):
    """Jump amplitude at ``t0`` and residuals of its window for every row of ``ys``."""
    lo, hi = _one_window(t0, settings, ys.shape[1])
    phi, j = _one_design(lo, hi, kernel, settings, t0, other)
    seg = ys[:, lo:hi].T
    coef, *_ = np.linalg.lstsq(phi, seg, rcond=None)
    return coef[j], (seg - phi @ coef).T


def _one_rss(y, kernel, settings, t0, other):
    _, r = _one_fit(y[None, :], kernel, settings, t0, other)
    return float(np.sum(r * r))


def _highband_envelope(y, kernel, *, lo_fraction=0.25):
    """Envelope of ``y`` in the kernel's top band (raised-cosine high-pass from ``lo_fraction``).

    Smooth signal parts (the 1.2–1.9 kHz mode, the pedestal mode) have almost no energy there; a jump
    or kink at t0 gives a band-passed response whose envelope is symmetric about t0.
    """
    n = y.size
    nfft = sfft.next_fast_len(2 * n)
    spec = sfft.fft(y - y.mean(), nfft)
    f = sfft.fftfreq(nfft)
    w = np.clip((np.abs(f) - 0.8 * lo_fraction) / (0.4 * lo_fraction), 0, 1)
    gain = kernel.response(f) * np.sin(0.5 * np.pi * w) ** 2
    analytic = sfft.ifft(spec * gain * (2.0 * (f > 0) + 1.0 * (f == 0)))[:n]
    return np.abs(analytic)


def _scan(y, kernel, settings):
    """Step-evidence scan over onsets on a quarter-sample grid.

    At each candidate onset t0 the window ``[t0 − pre, t0 + post]`` is fitted by "polynomial background
    + band-limited jump and Taylor terms at t0" and by the background alone; the RSS reduction is a
    generalised likelihood ratio, the jump coefficient gives the step's sign.
    """
    pre, post = settings.window_pre_samples, settings.window_post_samples
    width = pre + post + 1
    view = np.lib.stride_tricks.sliding_window_view(y, width)
    n_pos = view.shape[0]
    fracs = (0.0, 0.25, 0.5, 0.75)
    red = np.empty(len(fracs) * n_pos)
    amp = np.empty_like(red)
    pos = np.empty_like(red)
    for j, frac in enumerate(fracs):
        te = pre + frac
        phi, jc = _one_design(0, width, kernel, settings, te, None)
        qf, _ = np.linalg.qr(phi)
        qb, _ = np.linalg.qr(phi[:, :jc])
        red[j :: len(fracs)] = np.sum((view @ qf) ** 2, axis=1) - np.sum((view @ qb) ** 2, axis=1)
        amp[j :: len(fracs)] = view @ np.linalg.pinv(phi)[jc]
        pos[j :: len(fracs)] = np.arange(n_pos) + te
    return pos, red, amp


# ---------------------------------------------------------------------------------------------------
# results of this stage
@dataclass(frozen=True, kw_only=True)
class EventAnalysis:
    """Everything the event stage found (times in seconds from the first sample unless noted).

    Attributes
    ----------
    t_entry_s, t_exit_s, t_ab_s : ndarray
        Per passage: A, B and B − A (one Gauss–Newton step of the template fit on that passage).
    jump_a, jump_b : ndarray
        Per passage step amplitudes at A and B (record units, after the timing kernel).
    residual_rms : ndarray
        Per passage RMS residual of the fit windows.
    passage_index : ndarray of int
        Fault-period number of each passage.
    passage_start_s : ndarray
        Start of each aligned passage segment (template sample 0), s.
    template_t_ab_s : float
        A→B interval of the template fit.
    period_s, fault_frequency_hz : float
        Fault period refined by regression of passage times on passage index, and its inverse.
    template : ndarray
        Aligned average of the passages (timing signal).
    fit : TemplateFit
    timing : ndarray
        The timing signal (resonance-inverted, kernel-filtered record) the events were fitted on.
    resonance : ResonanceInverse or None
    noise_rms : float
        Per-sample noise of the template (passage scatter / √N).
    secondary_events : int
        Strong step groups elsewhere in the passage (a second defect?).
    notes : tuple of str
    settings : EventSettings
    """

    t_entry_s: np.ndarray
    t_exit_s: np.ndarray
    t_ab_s: np.ndarray
    jump_a: np.ndarray
    jump_b: np.ndarray
    residual_rms: np.ndarray
    passage_index: np.ndarray
    passage_start_s: np.ndarray
    template_t_ab_s: float
    template_t_a_samples: float
    template_t_b_samples: float
    period_s: float
    fault_frequency_hz: float
    fs_hz: float
    template: np.ndarray
    fit: TemplateFit
    timing: np.ndarray
    resonance: ResonanceInverse | None
    noise_rms: float
    secondary_events: int
    notes: tuple[str, ...] = field(default=())
    settings: EventSettings = field(default_factory=EventSettings)

    @property
    def n_passages(self) -> int:
        return int(self.t_ab_s.size)

    def summary(self) -> dict:
        return {
            "n_passages": self.n_passages,
            "template_t_ab_s": self.template_t_ab_s,
            "period_s": self.period_s,
            "fault_frequency_hz": self.fault_frequency_hz,
            "noise_rms": self.noise_rms,
            "secondary_events": self.secondary_events,
            "fit": self.fit.to_dict(),
            "resonance": None if self.resonance is None else self.resonance.to_dict(),
            "settings": self.settings.to_dict(),
            "notes": list(self.notes),
        }


# ---------------------------------------------------------------------------------------------------
# the stage
def _check_signal(x):
    from diagnostics._checks import as_signal

    return as_signal(x, name="x", min_samples=16)


def _align(y, starts, length, *, max_lag, n_iter=3):
    """Refine fractional segment starts by leave-one-out cross-correlation of derivatives."""
    starts = np.asarray(starts, dtype=float).copy()
    nt = max(length // 8, 2)
    taper = np.ones(length)
    ramp = 0.5 * (1 - np.cos(np.linspace(0, np.pi, nt)))
    taper[:nt], taper[-nt:] = ramp, ramp[::-1]
    corr_peak = np.ones(starts.size)
    n = starts.size
    nfft = sfft.next_fast_len(2 * length, real=True)
    for it in range(n_iter):
        seg = _extract(y, starts, length)
        d = np.gradient(seg, axis=1) * taper
        fd = sfft.rfft(d, nfft, axis=1)
        loo = (n * fd.mean(axis=0)[None, :] - fd) / (n - 1)  # leave-one-out templates
        cross = sfft.irfft(fd * np.conj(loo), nfft, axis=1)
        lag = int(max_lag if it == 0 else 2)
        lags = np.arange(-lag, lag + 1)
        c = cross[:, lags % nfft]
        k = np.argmax(c, axis=1)
        shift = np.array([lags[0] + _parabolic(c[i], k[i]) for i in range(n)])
        e_loo = np.sum(np.abs(loo) ** 2, axis=1) * 2 / nfft
        corr_peak = c[np.arange(n), k] / np.sqrt(np.maximum(np.sum(d * d, axis=1) * e_loo, 1e-300))
        starts += shift
        if np.max(np.abs(shift)) < 1e-3:
            break
    return starts, corr_peak


def _modes_of(tpl, center, length, t_max):
    """Entry mode (between A and B, if long enough) and exit mode (after B) of the template."""
    after = tpl[min(int(center) + 3, length - 20) : min(int(center) + 70, length)]
    modes_after = damped_modes(after, order=6)
    return modes_after


def locate_events(
    x,
    fs,
    *,
    fault_frequency_hz,
    settings: EventSettings | None = None,
    kernel: StepKernel | None = None,
) -> EventAnalysis:
    """Find A (entry, down-step) and B (exit, up-step) in every passage of an outer-race fault.

    Parameters
    ----------
    x : array_like, shape (n,)
        Record (raw or offset-removed; not mutated). Acceleration, any unit.
    fs : float
        Sampling rate, Hz.
    fault_frequency_hz : float
        Measured outer-race fault frequency (BPFO) from the envelope spectrum; refined here.
    settings : EventSettings, optional
    kernel : StepKernel, optional
        Re-use a kernel built for the same settings (saves a few ms).

    Returns
    -------
    EventAnalysis

    Raises
    ------
    SignalError
        Fewer than 3 complete fault periods, or no step pair could be fitted.
    """
    s = EventSettings() if settings is None else settings
    x = _check_signal(x)
    fs = float(fs)
    if not (np.isfinite(fault_frequency_hz) and 0 < fault_frequency_hz < fs / 8):
        raise ParameterError(
            f"fault_frequency_hz={fault_frequency_hz!r} must be in (0, fs/8 = {fs / 8:g}) Hz"
        )
    if kernel is None or (kernel.pass_fraction, kernel.stop_fraction) != (
        s.pass_fraction,
        s.stop_fraction,
    ):
        kernel = StepKernel(pass_fraction=s.pass_fraction, stop_fraction=s.stop_fraction)
    notes: list[str] = []
    y = timing_signal(x, fs, kernel=kernel)
    period0 = fs / fault_frequency_hz
    pre, post = s.window_pre_samples, s.window_post_samples
    t_max = s.max_t_ab_fraction * period0
    half = int(min(0.48 * period0, t_max + pre + post + 12))
    length = 2 * half + 1
    dy = np.gradient(y)
    marker = _smooth(dy * dy, round(1e-3 * fs))
    times, index, period = find_passages(
        marker, fs, period_s=period0 / fs, slip_tolerance=s.slip_tolerance, margin_samples=half + 20
    )
    starts, corr = _align(y, times - half, length, max_lag=int(s.slip_tolerance * period0) + 3)
    tpl = _extract(y, starts, length).mean(axis=0)

    # -- the ringing after the exit: shaft mode, and maybe a structural resonance to invert ----------
    env = _smooth(np.gradient(tpl) ** 2, 5)
    inside = slice(pre + 2, length - post - 2)
    center = pre + 2 + int(np.argmax(env[inside]))
    modes = damped_modes(tpl[center + 3 : min(center + 3 + int(0.3 * period0), length)], order=6)
    res = detect_resonance(modes, fs) if s.resonance == "auto" else None
    if res is not None:
        notes.append(
            f"in-band resonance at {res.frequency_hz:.0f} Hz (damping ratio "
            f"{res.damping_ratio:.3f}) inverted before timing"
        )
        logger.info(notes[-1])
        y = timing_signal(invert_resonance(x, res), fs, kernel=kernel)
        starts, corr = _align(y, starts, length, max_lag=3)
        tpl = _extract(y, starts, length).mean(axis=0)
        env = _smooth(np.gradient(tpl) ** 2, 5)
        center = pre + 2 + int(np.argmax(env[inside]))
        modes = damped_modes(
            tpl[center + 3 : min(center + 3 + int(0.3 * period0), length)], order=6
        )
    # passages that do not resemble the others (a transient, a knock) are left out of the template
    med = np.median(corr)
    mad = np.median(np.abs(corr - med)) * 1.4826
    ok = corr >= min(med - 5 * mad, 0.5 * med)
    if np.count_nonzero(~ok):
        notes.append(
            f"{np.count_nonzero(~ok)} passage(s) left out: they do not correlate with the others"
        )
    starts, index = starts[ok], index[ok]
    if starts.size < 3:
        raise SignalError(f"only {starts.size} passages resemble each other; at least 3 are needed")
    seg = _extract(y, starts, length)
    n_pass = seg.shape[0]
    tpl = seg.mean(axis=0)
    noise_rms = float(np.sqrt(np.mean(np.var(seg, axis=0, ddof=1)) / n_pass))
    period, _, _ = _robust_line(index.astype(float), starts)
    osc_modes = [m for m in modes if 0.02 * 2 * np.pi < m.omega_rad_per_sample < 0.3 * 2 * np.pi]
    w2 = osc_modes[0].complex_omega if osc_modes else complex(2 * np.pi * 0.11, 0.04)

    # -- coarse A and B: peaks of the high-band envelope (a jump's band-passed envelope is centred on it)
    dt = np.gradient(tpl)
    pos, red, amp = _scan(tpl, kernel, s)
    ev = red / max(noise_rms**2, 1e-300)
    ok_pos = (pos > pre + 2) & (pos < length - post - 3)
    polarity = 1 if s.polarity == "+1" else -1
    lo_b, hi_b = pre + 2 + int(0.3 * t_max), length - post - 3

    # A is the first event of a passage (the signal before it has decayed): the first of the steep
    # falls before the steepest rise; B is the first of the steep rises after A (the swings after B
    # can be steeper than B itself at the rig rate, so "steepest" alone would take a later swing).
    def first_peak(v, lo, hi, frac):
        seg_ = v[lo:hi]
        loc_ = [
            k
            for k in range(1, seg_.size - 1)
            if seg_[k] >= seg_[k - 1] and seg_[k] >= seg_[k + 1] and seg_[k] > 0
        ]
        if not loc_:
            return None
        top = max(seg_[k] for k in loc_)
        k = min(k for k in loc_ if seg_[k] >= frac * top)
        return lo + _parabolic(seg_, k)

    lo_b, hi_b = pre + 2, length - post - 3
    k_rise = lo_b + int(np.argmax(polarity * dt[lo_b:hi_b]))
    ta_first = first_peak(-polarity * dt, lo_b, k_rise, 0.25)
    if ta_first is None:
        raise SignalError("no down-step (entry, A) found in the passage template")
    tb_first = first_peak(
        polarity * dt, int(ta_first + 1.5), min(hi_b, int(ta_first + t_max) + 2), 0.5
    )
    if tb_first is None:
        raise SignalError("no up-step (exit, B) found after the entry step in the passage template")
    tb0 = tb_first
    starts_a = [ta_first]
    kb = int(np.argmin(np.abs(pos - tb0)))

    # -- fine fit: each onset by a bounded 1-D variable-projection fit of its own window ------------
    def fit_one(t0, other, bound=1.0):
        f = lambda t: _one_rss(tpl, kernel, s, t, other)  # noqa: E731
        r = optimize.minimize_scalar(
            f, bounds=(t0 - bound, t0 + bound), method="bounded", options={"xatol": 1e-4}
        )
        return float(r.x), float(r.fun)

    best = None
    for ta0 in starts_a:
        ta1, _ = fit_one(ta0, tb0)
        tb1, _ = fit_one(tb0, ta1)
        ta1, ra = fit_one(ta1, tb1, bound=0.5)
        tb1, _ = fit_one(tb1, ta1, bound=0.5)
        ja_t, _ = _one_fit(tpl[None, :], kernel, s, ta1, tb1)
        jb_t, _ = _one_fit(tpl[None, :], kernel, s, tb1, ta1)
        good = polarity * ja_t[0] < 0 < polarity * jb_t[0] and tb1 - ta1 > 1.0
        key = (not good, ra)
        if best is None or key < best[0]:
            best = (key, ta1, tb1)
    _, ta, tb = best
    logger.debug("A starts %s, B %.2f -> A %.3f B %.3f", starts_a, tb0, ta, tb)

    # -- per passage: one Gauss–Newton step of each onset fit from the template solution -------------
    infl = np.empty((n_pass, 2))
    jumps_i = []
    resid_sq = np.zeros(n_pass)
    n_res = 0
    for e, (t_e, t_o) in enumerate(((ta, tb), (tb, ta))):
        h = 1e-3
        _, rp = _one_fit(tpl[None, :], kernel, s, t_e + h, t_o)
        _, rm = _one_fit(tpl[None, :], kernel, s, t_e - h, t_o)
        jac = (rp[0] - rm[0]) / (2 * h)
        _, rdev = _one_fit(seg - tpl[None, :], kernel, s, t_e, t_o)
        infl[:, e] = -(rdev @ jac) / max(float(jac @ jac), 1e-300)
        amp_i, r_i = _one_fit(seg, kernel, s, t_e, t_o)
        jumps_i.append(amp_i)
        resid_sq += np.sum(r_i**2, axis=1)
        n_res += r_i.shape[1]
    ja, jb = jumps_i
    (tja,), r_a = _one_fit(tpl[None, :], kernel, s, ta, tb)
    (tjb,), r_b = _one_fit(tpl[None, :], kernel, s, tb, ta)
    wins = [_one_window(ta, s, length), _one_window(tb, s, length)]
    win_idx = np.concatenate([np.arange(lo, hi) for lo, hi in wins])
    yw = tpl[win_idx]
    rss = float(np.sum(r_a**2) + np.sum(r_b**2))
    sst = float(np.sum((yw - yw.mean()) ** 2))
    se_a = max(float(np.std(ja, ddof=1)) / math.sqrt(n_pass), 1e-300)
    se_b = max(float(np.std(jb, ddof=1)) / math.sqrt(n_pass), 1e-300)
    fit = TemplateFit(
        t_a=ta,
        t_b=tb,
        omega_between=complex(w2),
        omega_after=complex(w2),
        jump_a=float(tja),
        jump_b=float(tjb),
        residual_rms=math.sqrt(rss / yw.size),
        signal_rms=float(np.sqrt(np.mean((yw - yw.mean()) ** 2))),
        r_squared=1.0 - rss / max(sst, 1e-300),
        evidence_a=float((tja / se_a) ** 2),
        evidence_b=float((tjb / se_b) ** 2),
        windows=tuple((int(a), int(b)) for a, b in wins),
        polarity=polarity,
    )
    resid = np.sqrt(resid_sq / max(n_res, 1))
    # -- strong steps away from this A/B pair: a second defect? -------------------------------------
    # (the ringing after B is part of this event; a second defect shows up as steps before A)
    away = ok_pos & (pos < ta - 2 * pre)
    strong = away & (ev > 0.3 * ev[kb]) & (polarity * amp > 0)
    secondary = 0
    if np.any(strong):
        secondary = int(1 + np.count_nonzero(np.diff(np.sort(pos[strong])) > 2 * (pre + post)))
        notes.append(f"{secondary} other strong step group(s) in each passage (a second defect?)")
    t_a_i = starts + ta + infl[:, 0]
    t_b_i = starts + tb + infl[:, 1]
    return EventAnalysis(
        t_entry_s=t_a_i / fs,
        t_exit_s=t_b_i / fs,
        t_ab_s=(t_b_i - t_a_i) / fs,
        jump_a=ja,
        jump_b=jb,
        residual_rms=resid,
        passage_index=index.astype(int),
        passage_start_s=starts / fs,
        template_t_ab_s=(tb - ta) / fs,
        template_t_a_samples=ta,
        template_t_b_samples=tb,
        period_s=period / fs,
        fault_frequency_hz=fs / period,
        fs_hz=fs,
        template=tpl,
        fit=fit,
        timing=y,
        resonance=res,
        noise_rms=noise_rms,
        secondary_events=secondary,
        notes=tuple(notes),
        settings=s,
    )
