"""Step 1 — the timing signal: a zero-phase band filter under which a step becomes a known pulse.

A step is the only part of the record whose spectrum reaches the top of the band with a ``1/f``
slope; the ringing it excites is narrow-band and lower. The record is filtered, zero-phase in the FFT
domain, by ``H(f) = HP(f)·LP(f)``: a raised-cosine high-pass that removes the modes and a
raised-cosine low-pass that stands for the acquisition's anti-alias filter. A step of height J at
time t0 then becomes ``J·p(t − t0)`` with ``p`` known exactly (:class:`StepPulse`), odd about t0, so
the fit is free of filter delay.
"""

from __future__ import annotations

import functools
import hashlib
import os
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import fft as sfft

from diagnostics import _fft
from diagnostics._checks import as_signal, check_fs
from diagnostics.events.settings import EventSettings
from spall_core.errors import ParameterError

__all__ = [
    "StepPulse", "lowpass_step", "padded_spectrum", "step_pulse", "timing_filter_response", "timing_signal",
    "warm_tables",
]

#: Zero padding on each side of the record before the FFT filter (samples): longer than the timing
#: pulse's support (±40 samples tabulated, the lobes decay within ~10), so no wrap-around reaches the
#: record's ends.
PAD_SAMPLES = 128
#: Frequency points of the pulse integrals (cycles/sample): the raised-cosine edges are a few
#: hundredths of fs wide, resolved by 1,500 points to far below the fit's sub-sample precision.
N_PULSE_FREQUENCIES = 1500
#: Lowest frequency of the low-pass step integral (cycles/sample): its ``1/ν`` kernel is singular at 0.
LOWPASS_STEP_NU_MIN = 1e-4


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


def timing_signal(x, fs, *, settings: EventSettings | None = None, spectrum: np.ndarray | None = None):
    """Zero-phase timing filter of a record (FFT domain, zero-padded against wrap-around).

    Parameters
    ----------
    x : (n,) array
    fs : float
        Sampling rate, Hz (the filter is defined in fractions of it).
    settings : EventSettings, optional
    spectrum : ndarray, optional
        ``padded_spectrum(x)``, when the record is filtered in more than one timing band (the
        step template's two passes): its transform is then taken once.
    """
    settings = EventSettings() if settings is None else settings
    x = as_signal(x)
    check_fs(fs)
    pad = PAD_SAMPLES
    n_fft = _padded_length(x.size)
    response = _response(n_fft, tuple(settings.highpass_fractions), tuple(settings.lowpass_fractions))
    if spectrum is None:
        # the record's own transform, filtered in place (one spectrum of the record's size fewer
        # at once: the same products)
        spec = padded_spectrum(x)
        spec *= response
    elif spectrum.shape != (n_fft // 2 + 1,):
        raise ParameterError(f"spectrum of shape {spectrum.shape} is not the padded_spectrum of a "
                             f"{x.size}-sample record ({n_fft // 2 + 1} bins)")
    else:
        spec = spectrum * response
    del response
    return _fft.irfft(spec, n_fft)[pad:pad + x.size]


def _padded_length(n):
    return sfft.next_fast_len(n + 2 * PAD_SAMPLES, real=True)


def padded_spectrum(x) -> np.ndarray:
    """The transform :func:`timing_signal` filters: ``rfft`` of the mean-removed record with
    :data:`PAD_SAMPLES` zeros on each side, to a fast length."""
    x = as_signal(x)
    y = np.zeros(_padded_length(x.size))
    # the mean removed in place (``x - x.mean()`` was one more record-sized temporary)
    np.subtract(x, x.mean(), out=y[PAD_SAMPLES:PAD_SAMPLES + x.size])
    return _fft.rfft(y)


#: Transform lengths up to this many points keep their timing-filter response cached (a longer
#: one's response is half a record's size and is recomputed: ~0.1 s at 10^7 samples, beside a
#: diagnosis of a minute or more, instead of 40 MB per band held for the life of the process).
RESPONSE_CACHE_MAX = 1 << 20


def _response(n_fft: int, hp: tuple, lp: tuple) -> np.ndarray:
    """:func:`timing_filter_response` on the rfft grid of ``n_fft`` points (read-only; cached up to
    :data:`RESPONSE_CACHE_MAX` points)."""
    return (_response_cached if n_fft <= RESPONSE_CACHE_MAX else _response_cached.__wrapped__)(n_fft, hp, lp)


@functools.lru_cache(maxsize=16)
def _response_cached(n_fft: int, hp: tuple, lp: tuple) -> np.ndarray:
    """:func:`timing_filter_response` on the rfft grid of ``n_fft`` points (cached read-only: the same
    few grids recur on every record of a machine, in two timing bands)."""
    settings = EventSettings(highpass_fractions=hp, lowpass_fractions=lp, refine_highpass_fractions=None)
    h = timing_filter_response(sfft.rfftfreq(n_fft), settings)
    h.setflags(write=False)
    return h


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

    def with_derivative(self, t):
        """``(p(t), p'(t))``: both tables read at one set of interpolation weights (the same values
        as :meth:`__call__` and :meth:`derivative`, bit for bit, without computing them twice)."""
        i0, fr, inside = self._weights(t)
        w0 = 1.0 - fr
        return tuple(self._read(table, i0, fr, w0, inside) for table in (self.value, self.slope))

    def _weights(self, t):
        """Table index, fraction and inside mask of the points ``t`` (see :meth:`_interp`); the mask is
        None when every point is inside the table (the fits' points nearly always are: no masking)."""
        idx = (np.asarray(t, float) - self.tau[0]) / self.step
        i0 = np.floor(idx)
        inside = (i0 >= 0) & (i0 < self.tau.size - 1)
        if inside.all():
            return i0.astype(np.intp), idx - i0, None  # idx − i0: the same exact integer subtracted
        i0 = np.where(inside, i0, 0).astype(np.intp)
        return i0, idx - i0, inside

    @staticmethod
    def _read(table, i0, fr, w0, inside):
        out = table[i0] * w0
        out += table[1:][i0] * fr  # table[i0 + 1] without the index array's copy
        return out if inside is None else np.where(inside, out, 0.0)

    def _interp(self, table, t):
        i0, fr, inside = self._weights(t)
        return self._read(table, i0, fr, 1.0 - fr, inside)


def cache_dir() -> Path | None:
    """Where tabulated pulses are kept between processes, or None (``SPALL_CACHE_DIR=""``).

    ``$SPALL_CACHE_DIR``, else ``$XDG_CACHE_HOME/spall``, else ``~/.cache/spall``.
    """
    env = os.environ.get("SPALL_CACHE_DIR")
    if env is not None:
        return Path(env) if env.strip() else None
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "spall"


@functools.cache
def _source_digest() -> str:
    # a table is valid for the code that computed it: any edit of this module invalidates them all
    return hashlib.sha256(Path(__file__).read_bytes()).hexdigest()


def _disk_tables(kind: str, params: tuple, n_tau: int, compute):
    """``compute() -> (value, slope)``, stored once per machine in :func:`cache_dir`.

    The tables cost a few tenths of a second of sines and cosines, in every new process (each
    ``spall diagnose`` run, each pool worker); loading them back takes about a millisecond. The
    stored arrays are the computed ones, bit for bit. A missing, unreadable or unwritable cache
    only means computing them again.
    """
    folder = cache_dir()
    path = None
    if folder is not None:
        key = repr((kind, params, N_PULSE_FREQUENCIES, LOWPASS_STEP_NU_MIN, np.__version__, _source_digest()))
        path = folder / f"timing-{kind}-{hashlib.sha256(key.encode()).hexdigest()[:24]}.npz"
        try:
            with np.load(path, allow_pickle=False) as z:
                value, slope = z["value"], z["slope"]
            if value.shape == slope.shape == (n_tau,) and value.dtype == slope.dtype == np.float64:
                return value, slope
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
            pass
    value, slope = compute()
    if path is not None:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=".npz")
            try:
                with os.fdopen(fd, "wb") as f:
                    np.savez(f, value=value, slope=slope)
                os.replace(tmp, path)
            except BaseException:
                os.unlink(tmp)
                raise
        except OSError:
            pass
    return value, slope


def _tau_grid(half_samples, per_sample):
    return np.arange(-half_samples * per_sample, half_samples * per_sample + 1) / per_sample


def _odd_even_integrals(tau, nu, w_sin, w_cos):
    """``(Σ sin(2πτν)·w_sin, Σ cos(2πτν)·w_cos)`` over ν for a grid τ symmetric about 0.

    The sums are odd and even in τ, so they are computed for τ ≥ 0 only and mirrored: half the
    sines and cosines (the cost of the tables, paid on the first diagnosis of a process), and an
    exactly odd / even table.
    """
    mid = tau.size // 2
    arg = 2.0 * np.pi * np.outer(tau[mid:], nu)
    s_half = np.sin(arg) @ w_sin
    c_half = np.cos(arg, out=arg) @ w_cos
    odd = np.concatenate((-s_half[:0:-1], s_half))
    even = np.concatenate((c_half[:0:-1], c_half))
    return odd, even


@functools.lru_cache(maxsize=16)
def _pulse_cached(hp, lp, half_samples, per_sample):
    settings = EventSettings(highpass_fractions=hp, lowpass_fractions=lp, refine_highpass_fractions=None)
    nu = np.linspace(hp[0], lp[1], N_PULSE_FREQUENCIES)
    w = timing_filter_response(nu, settings) * np.gradient(nu)
    tau = _tau_grid(half_samples, per_sample)

    def compute():
        sin_sum, cos_sum = _odd_even_integrals(tau, nu, w / nu, w)
        return sin_sum / np.pi, 2.0 * cos_sum

    value, slope = _disk_tables("pulse", (hp, lp, half_samples, per_sample), tau.size, compute)
    for a in (tau, value, slope):
        a.setflags(write=False)
    return StepPulse(tau, value, slope, 1.0 / per_sample)


def step_pulse(settings: EventSettings | None = None, *, half_samples: int = 40, per_sample: int = 64):
    """The :class:`StepPulse` of a unit step through the timing filter of ``settings``."""
    s = EventSettings() if settings is None else settings
    return _pulse_cached(tuple(s.highpass_fractions), tuple(s.lowpass_fractions), half_samples, per_sample)


@functools.lru_cache(maxsize=16)
def _lowpass_step_cached(lp, half_samples, per_sample):
    nu = np.linspace(LOWPASS_STEP_NU_MIN, lp[1], N_PULSE_FREQUENCIES)
    w = (1.0 - _raised_cosine(nu, *lp)) * np.gradient(nu)
    tau = _tau_grid(half_samples, per_sample)

    def compute():
        sin_sum, cos_sum = _odd_even_integrals(tau, nu, w / nu, w)
        return 0.5 + sin_sum / np.pi, 2.0 * cos_sum

    value, slope = _disk_tables("lowpass-step", (lp, half_samples, per_sample), tau.size, compute)
    for a in (tau, value, slope):
        a.setflags(write=False)
    return StepPulse(tau, value, slope, 1.0 / per_sample)


def lowpass_step(settings, *, half_samples=40, per_sample=64):
    """Unit step through the low-pass part of the timing filter only (for coarse onsets)."""
    return _lowpass_step_cached(tuple(settings.lowpass_fractions), half_samples, per_sample)


def warm_tables(settings: EventSettings | None = None) -> None:
    """Tabulate now the pulses the two-event fit of ``settings`` will use (first pass, coarse step,
    refinement pass), e.g. once in a process that forks workers, so that none of them pays for it."""
    s = EventSettings() if settings is None else settings
    step_pulse(s)
    lowpass_step(s)
    if s.refine_highpass_fractions is not None:
        step_pulse(EventSettings(highpass_fractions=s.refine_highpass_fractions,
                                 lowpass_fractions=s.lowpass_fractions, refine_highpass_fractions=None))
