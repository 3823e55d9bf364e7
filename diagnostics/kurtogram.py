"""Spectral kurtosis, the fast kurtogram and a fault-aware band selector.

* :func:`spectral_kurtosis` — STFT-based SK (Antoni, MSSP 20 (2006) 282–307, Eq. 9):
  ``SK(f) = <|X(t,f)|⁴> / <|X(t,f)|²>² − 2``.
* :func:`fast_kurtogram` — Antoni's fast kurtogram (MSSP 21 (2007) 108–124): kurtosis of the
  complex envelope in every band of the 1/3-binary tree (levels 0, 1, 1.6, 2, 2.6, …; level ``k``
  has ``2^k`` bands of width ``fs/2^(k+1)``, level ``k + log2(3) − 1`` has ``3·2^(k−1)`` bands of
  width ``fs/(3·2^k)``). The filter bank is computed in the frequency domain: one real FFT of the
  record, then for each level the bins of every band are gathered into one matrix and inverse
  transformed together — the band's complex envelope, exactly decimated to the band width. This
  keeps Antoni's band layout and statistic but replaces his quasi-analytic FIR tree by ideal
  (brick-wall) bands; it is vectorised over bands and costs one short inverse FFT per level.
* :func:`select_band` — picks the band for envelope analysis and event timing. The kurtogram's
  maximum is unreliable at −10 dB on 8192-point records (one noise burst or a non-periodic
  transient wins); here every kurtogram band is scored by the prominence of the fault-frequency
  harmonics in *its own* squared-envelope spectrum (:func:`diagnostics.faults.harmonic_evidence`),
  and the maximum-kurtosis band is used, and said to be used, only when no fault frequencies are
  given or no band shows a significant comb.
"""

from __future__ import annotations

import functools
import logging
import math
from dataclasses import dataclass

import numpy as np
import scipy.fft as sfft
from numpy.lib.stride_tricks import sliding_window_view
from scipy import signal as sps

from diagnostics import _fft
from diagnostics._checks import as_signal, check_fs
from diagnostics._chirp import chirp_dft_rows
from diagnostics._memory import release_memory
from diagnostics.faults import (
    _check_n_harmonics,
    _check_tolerance,
    check_fault_frequencies,
    comb_reach_hz,
    hann_inner,
    harmonic_evidence,
    harmonic_scores_rows,
)
from spall_core.errors import ParameterError

__all__ = [
    "BandCandidate",
    "BandSelection",
    "BandSpectra",
    "Kurtogram",
    "band_spectra",
    "fast_kurtogram",
    "select_band",
    "ses_columns",
    "spectral_kurtosis",
]

log = logging.getLogger(__name__)

_LOG2_3M1 = math.log2(3.0) - 1.0  # 0.585: offset of the 1/3 levels


def _ro(a) -> np.ndarray:
    a = np.array(a)
    a.flags.writeable = False
    return a


def spectral_kurtosis(x, fs, *, nperseg: int, noverlap: int | None = None, window="hann"):
    """STFT-based spectral kurtosis (Antoni 2006, Eq. 9).

    Parameters
    ----------
    x : array_like, shape (n,)
    fs : float > 0
        Sampling rate, Hz.
    nperseg : int in [4, n]
        Frame length (e.g. 256 samples = 16.7 ms at 15,360 Hz, 60 Hz resolution). Short frames
        see short transients; long frames resolve narrow resonances.
    noverlap : int in [0, nperseg), optional
        Default ``3·nperseg/4``.
    window : str or tuple
        ``scipy.signal.get_window`` spec.

    Returns
    -------
    f_hz : ndarray, shape (nperseg // 2 + 1,)
    sk : ndarray, same shape
        Dimensionless; ≈ 0 for stationary Gaussian noise (at DC and Nyquist, where the STFT is
        real, the real-Gaussian value 3 is subtracted instead of 2), large where impulsive
        content dominates.

    Raises
    ------
    ParameterError
        ``nperseg``/``noverlap`` out of range or fewer than 2 frames.
    """
    fs = check_fs(fs)
    x = as_signal(x, min_samples=4)
    if isinstance(nperseg, bool) or not isinstance(nperseg, int | np.integer) or not 4 <= nperseg <= x.size:
        raise ParameterError(f"nperseg={nperseg!r} must be an int in [4, {x.size}] (the record length)")
    if noverlap is None:
        noverlap = 3 * int(nperseg) // 4
    if (
        isinstance(noverlap, bool)
        or not isinstance(noverlap, int | np.integer)
        or not 0 <= noverlap < nperseg
    ):
        raise ParameterError(f"noverlap={noverlap!r} must be an int in [0, nperseg={nperseg})")
    step = int(nperseg) - int(noverlap)
    frames = sliding_window_view(x - x.mean(), int(nperseg))[::step]
    if frames.shape[0] < 2:
        raise ParameterError(
            f"nperseg={nperseg} with noverlap={noverlap} gives {frames.shape[0]} frame(s) of the "
            f"{x.size}-sample record; at least 2 are needed (use a shorter nperseg)"
        )
    spec = _fft.rfft(frames * sps.get_window(window, int(nperseg)), axis=-1)
    p2 = spec.real**2 + spec.imag**2
    m2 = p2.mean(axis=0)
    m4 = (p2**2).mean(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(m2 > 0, m4 / np.where(m2 > 0, m2, 1.0) ** 2, 2.0)
    # DC and Nyquist bins are real: a real Gaussian has <x⁴>/<x²>² = 3, a circular complex one 2
    real_bins = np.zeros(ratio.size, dtype=bool)
    real_bins[0] = True
    real_bins[-1] = int(nperseg) % 2 == 0
    sk = ratio - np.where(real_bins, 3.0, 2.0)
    return sfft.rfftfreq(int(nperseg), d=1.0 / fs), sk


@dataclass(frozen=True, kw_only=True)
class Kurtogram:
    """The fast kurtogram of a record (Antoni 2007).

    Attributes
    ----------
    fs_hz : float
    n_samples : int
    n_levels : int
        Finest binary level K (rows: 0, 1, 1.6, …, K − 0.4, K; ``2K`` rows).
    levels : ndarray, shape (n_rows,)
        Level number of each row (``k`` or ``k + log2(3) − 1``).
    kurtosis_map : ndarray, shape (n_rows, 3·2^K)
        Display matrix: each band's kurtosis repeated across the columns it spans
        (column ``j`` covers ``[j, j+1]·fs/(6·2^K)`` Hz).
    band_row, band_lo_hz, band_hi_hz, band_kurtosis : ndarray, shape (n_bands,)
        Every band of the tree, coarse rows first (the candidates of :func:`select_band`).
    best_band_hz : (float, float)
        Band of maximum kurtosis (ties: the coarsest).
    best_kurtosis : float
    best_level : float

    All arrays are read-only. The kurtosis is that of the complex envelope,
    ``<|c|⁴>/<|c|²>² − 2`` (0 for Gaussian noise).
    """

    fs_hz: float
    n_samples: int
    n_levels: int
    levels: np.ndarray
    kurtosis_map: np.ndarray
    band_row: np.ndarray
    band_lo_hz: np.ndarray
    band_hi_hz: np.ndarray
    band_kurtosis: np.ndarray
    best_band_hz: tuple
    best_kurtosis: float
    best_level: float

    def to_dict(self) -> dict:
        return {
            "fs_hz": self.fs_hz,
            "n_samples": self.n_samples,
            "n_levels": self.n_levels,
            "levels": self.levels.tolist(),
            "kurtosis_map": self.kurtosis_map.tolist(),
            "best_band_hz": list(self.best_band_hz),
            "best_kurtosis": self.best_kurtosis,
            "best_level": self.best_level,
        }


def _rows(n_levels: int):
    """(level, n_bands) of the 1/3-binary tree down to binary level n_levels."""
    rows = [(0.0, 1)]
    for k in range(1, n_levels + 1):
        rows.append((float(k), 2**k))
        if k < n_levels:
            rows.append((k + _LOG2_3M1, 3 * 2 ** (k - 1)))
    return rows


@functools.lru_cache(maxsize=64)
def _band_starts(n: int, n_bands: int):
    """First rfft bin and bin count of each equal-width band, and the largest count (cached, read-only)."""
    # bins 0 .. ceil(n/2) - 1: the (real) Nyquist bin of an even n is left out, so that binary
    # bands of a power-of-two record hold exactly n / 2^(k+1) bins (integer decimation)
    n_bins = (n + 1) // 2
    j = np.arange(n_bins)
    band_of = np.minimum((2 * j * n_bands) // n, n_bands - 1)
    start = np.searchsorted(band_of, np.arange(n_bands), side="left")
    count = np.bincount(band_of, minlength=n_bands)
    return _ro(start), _ro(count), int(count.max())


#: Records up to this many samples keep each row's whole gather matrices cached (n integers a row).
CACHED_BANK_SAMPLES = 1 << 18


@functools.lru_cache(maxsize=64)
def _band_bins_cached(n: int, n_bands: int):
    """:func:`_band_bins` of all bands of a row, cached read-only (short records: the same rows recur)."""
    idx, mask = _band_bins(n, n_bands)
    return _ro(idx), _ro(mask)


def _band_bins(n: int, n_bands: int, rows=slice(None)):
    """Gather indices (bands, m) and mask of the rfft bins of the equal-width bands ``rows``.

    Built when needed from the cached band starts (whole matrices of every row are n integers each:
    cached, they held ~0.8 GB at 10⁷ samples).
    """
    start, count, m = _band_starts(n, n_bands)
    start, count = start[rows], count[rows]
    idx = start[:, None] + np.arange(m)[None, :]
    mask = np.arange(m)[None, :] < count[:, None]
    return np.where(mask, idx, 0), mask


def _check_levels(n_levels, n: int) -> int:
    k_max = max(1, math.floor(math.log2(n)) - 5)  # finest bands keep >= 16 envelope samples
    if n_levels is None:
        return int(min(max(1, math.floor(math.log2(n)) - 7), 8, k_max))
    if isinstance(n_levels, bool) or not isinstance(n_levels, int | np.integer) or not 1 <= n_levels <= k_max:
        raise ParameterError(
            f"n_levels={n_levels!r} must be an int in [1, {k_max}] for a {n}-sample record "
            "(finer bands would hold fewer than 16 envelope samples)"
        )
    return int(n_levels)


#: Complex envelope samples the filter bank yields at once: a row of many bands comes in blocks of
#: bands (every band is transformed on its own either way), so a long record's rows never sit in
#: memory whole (a row of a 10⁷-sample record is 10⁷ complex samples, 160 MB, before temporaries).
BANK_BLOCK = 1 << 22


#: Bands of more bins than this get their envelope on a slightly finer grid, the next length whose
#: FFT is fast (:func:`scipy.fft.next_fast_len`, < 0.1 % more samples). The band count of the 1/3
#: levels leaves band lengths with large prime factors (166,667 bins per band at 10⁶ samples), whose
#: FFTs cost 5–10 × more: 3/4 of the diagnosis of a 10⁷-sample record. The envelope is the same band-
#: limited signal sampled at other instants (zero-padding in frequency), so its kurtosis and SES change
#: only in the last digits; shorter bands (every record up to 393,216 samples: the rigs' 8192-point
#: records, HIT-SM's 262,144) keep their exact lengths, i.e. bit-identical results.
EXACT_BAND_BINS = 1 << 16


def _envelope_length(m: int) -> int:
    """Samples per band of the critically sampled envelope (``m`` bins, or a fast length above
    :data:`EXACT_BAND_BINS`)."""
    return m if m <= EXACT_BAND_BINS else sfft.next_fast_len(m)


def _filter_bank(x, fs, n_levels, *, oversample: int = 1, keep=None):
    """Yield (level, lo_hz, hi_hz, complex envelopes (bands, oversample·m)) per row, a row of a long
    record in consecutive blocks of its bands (:data:`BANK_BLOCK`; see :func:`_whole_rows`).

    ``keep(lo_hz, hi_hz)``, optional: a row's bands to compute (boolean mask over its band edges);
    the others are left out, and a row without any is not yielded (each band is transformed on its
    own: the kept bands' envelopes are those of the whole row, bit for bit)."""
    n = x.size
    spec = _fft.rfft(x - x.mean())
    for level, n_bands in _rows(n_levels):
        m = _envelope_length(_band_starts(n, n_bands)[2])
        edges = np.arange(n_bands + 1) * (0.5 * fs / n_bands)
        los, his = edges[:-1], edges[1:]
        chosen = None
        if keep is not None:
            sel = np.asarray(keep(los, his), dtype=bool)
            if not sel.any():
                continue
            if not sel.all():
                chosen = np.flatnonzero(sel)
                los, his = los[chosen], his[chosen]
        n_out = n_bands if chosen is None else chosen.size
        step = max(1, BANK_BLOCK // (oversample * m))
        for a in range(0, n_out, step):
            whole = a == 0 and step >= n_out and n <= CACHED_BANK_SAMPLES and chosen is None
            rows = slice(a, a + step) if chosen is None else chosen[a:a + step]
            idx, mask = _band_bins_cached(n, n_bands) if whole else _band_bins(n, n_bands, rows)
            # the bins gathered straight into the zero-padded transform input, transformed in place
            # (the numbers of ``ifft(where(mask, spec[idx], 0), n=oversample·m)``, one copy fewer)
            bands = np.zeros((idx.shape[0], oversample * m), dtype=complex)
            np.take(spec, idx, out=bands[:, :idx.shape[1]], mode="clip")
            bands[:, :idx.shape[1]][~mask] = 0.0
            env = _fft.ifft(bands, axis=-1, overwrite_x=True)
            yield level, los[a:a + step], his[a:a + step], env
        # a long record's rows each transform at their own lengths: their plans are not kept
        release_memory(n)


def _whole_rows(rows_out):
    """Join the blocks of one row of (level, lo, hi, kurtosis) that :func:`_filter_bank` split."""
    out = []
    for level, lo, hi, kurt in rows_out:
        if out and out[-1][0] == level:
            _, lo0, hi0, k0 = out[-1]
            out[-1] = (level, np.r_[lo0, lo], np.r_[hi0, hi], np.r_[k0, kurt])
        else:
            out.append((level, lo, hi, kurt))
    return out


def _kurt(env):
    # the numbers of ``c = env - env.mean(-1)``, ``p = (c.real/s)**2 + (c.imag/s)**2``,
    # ``p.mean(-1)`` and ``(p**2).mean(-1)``, the products formed in place (sum / count is what
    # ndarray.mean computes; ~26 calls per record, where the temporaries cost as much as the sums)
    m = env.shape[-1]
    c = env - np.add.reduce(env, axis=-1, keepdims=True) / m
    # kurtosis is scale-free: normalise each band so the 4th powers neither overflow nor underflow
    # (real divisions of parts no larger than the divisor: no overflow even for subnormal bands)
    s = np.abs(c).max(axis=-1, keepdims=True)
    s[~(s > 0)] = 1.0
    p = c.real / s
    p *= p
    im = c.imag / s
    im *= im
    p += im
    m2 = np.add.reduce(p, axis=-1) / m
    p *= p
    m4 = np.add.reduce(p, axis=-1) / m
    return np.where(m2 > 0, m4 / np.where(m2 > 0, m2, 1.0) ** 2 - 2.0, 0.0)


def _assemble(fs, n, n_levels, rows_out) -> Kurtogram:
    n_cols = 3 * 2**n_levels
    levels, kmap, b_row, b_lo, b_hi, b_k = [], [], [], [], [], []
    for r, (level, lo, hi, kurt) in enumerate(rows_out):
        levels.append(level)
        kmap.append(np.repeat(kurt, n_cols // kurt.size))
        b_row.append(np.full(kurt.size, r))
        b_lo.append(lo)
        b_hi.append(hi)
        b_k.append(kurt)
    b_k = np.concatenate(b_k)
    b_lo, b_hi, b_row = np.concatenate(b_lo), np.concatenate(b_hi), np.concatenate(b_row)
    best = int(np.argmax(b_k))
    return Kurtogram(
        fs_hz=fs,
        n_samples=n,
        n_levels=n_levels,
        levels=_ro(levels),
        kurtosis_map=_ro(np.vstack(kmap)),
        band_row=_ro(b_row),
        band_lo_hz=_ro(b_lo),
        band_hi_hz=_ro(b_hi),
        band_kurtosis=_ro(b_k),
        best_band_hz=(float(b_lo[best]), float(b_hi[best])),
        best_kurtosis=float(b_k[best]),
        best_level=float(levels[b_row[best]]),
    )


def fast_kurtogram(x, fs, *, n_levels: int | None = None) -> Kurtogram:
    """Fast kurtogram on the 1/3-binary tree (Antoni, MSSP 21 (2007) 108–124).

    Parameters
    ----------
    x : array_like, shape (n,), n >= 64
    fs : float > 0
        Sampling rate, Hz.
    n_levels : int, optional
        Finest binary level K (bands of width ``fs/2^(K+1)``). Default
        ``min(floor(log2 n) − 7, 8)``: 6 for 8192 samples (finest bands 120 Hz wide at
        15,360 Hz, 64 envelope samples each — fewer make the kurtosis estimate noisy).

    Returns
    -------
    Kurtogram

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> fs, n = 15360.0, 8192
    >>> t = np.arange(n) / fs
    >>> x = rng.standard_normal(n)
    >>> for t0 in np.arange(0.005, 0.5, 1 / 75.0):  # bursts ringing at 3.5 kHz
    ...     tau = t - t0
    ...     x += 20 * np.where(tau >= 0, np.exp(-1100 * tau) * np.sin(2 * np.pi * 3500 * tau), 0)
    >>> kg = fast_kurtogram(x, fs)
    >>> bool(kg.best_band_hz[0] <= 3500 <= kg.best_band_hz[1])
    True
    """
    fs = check_fs(fs)
    x = as_signal(x, min_samples=64)
    n_levels = _check_levels(n_levels, x.size)
    rows_out = [(lv, lo, hi, _kurt(env)) for lv, lo, hi, env in _filter_bank(x, fs, n_levels)]
    return _assemble(fs, x.size, n_levels, _whole_rows(rows_out))


def ses_columns(fs, n, fault_frequencies_hz, *, n_harmonics, slip_tolerance) -> int:
    """SES bins (from 0) a band's comb score reads: past the top harmonic's background window
    (:func:`diagnostics.faults.comb_reach_hz`) by a margin of a few bins."""
    df = fs / n
    reach = comb_reach_hz([(f, n_harmonics) for f in fault_frequencies_hz.values()], slip_tolerance, df)
    return math.ceil(reach / df) + SES_COLUMN_MARGIN


#: Bins kept past the last one a comb reads (its background window's end must lie inside the SES).
SES_COLUMN_MARGIN = 8


def _comb_fits(f0s, n_h, width):
    """Which combs a band of ``width`` Hz can carry (at least ``min(2, n_h)`` harmonics), read-only
    (cached: the same few band widths and combs recur on every row and record of a machine)."""
    return _comb_fits_cached(tuple(float(f) for f in f0s), int(n_h), float(width))


@functools.lru_cache(maxsize=512)
def _comb_fits_cached(f0s: tuple, n_h: int, width: float) -> np.ndarray:
    return _ro([math.floor(width / f0) >= min(2, n_h) + 0.5 for f0 in f0s])


@dataclass(frozen=True, kw_only=True)
class BandSpectra:
    """Every band of the kurtogram tree of one record: its kurtosis and the first ``n_cols`` bins of
    its squared-envelope spectrum (Hann window, scaled to line amplitude; :func:`band_spectra`).

    Band selection on the raw record and the detection test read the same filter bank of the same
    record: computed once, they share it. ``rows`` holds, per kurtogram row, ``(level, lo_hz, hi_hz,
    kurtosis, ses, m2)`` (``ses`` (bands, ≤ n_cols), ``m2`` the oversampled envelope length the SES
    was taken over). Internal plumbing: not part of any result.
    """

    fs_hz: float
    n_samples: int
    n_levels: int
    n_cols: int
    rows: tuple

    def serves(self, fs, n, n_levels, n_cols) -> bool:
        return (self.fs_hz == fs and self.n_samples == n and self.n_levels == n_levels
                and self.n_cols >= n_cols)


def _ses_rows(x, fs, n_levels, n_cols, need):
    """(level, lo, hi, kurtosis, SES bins ``[:n_cols]`` or None, m2) of every kurtogram row; the SES
    only of rows whose band width ``need`` accepts. Streams the rows (bounded memory)."""
    for level, lo, hi, env in _filter_bank(x, fs, n_levels, oversample=2):
        m2 = env.shape[1]
        kurt = _kurt(env[:, ::2])  # the critically sampled envelope, as fast_kurtogram uses
        if not need(hi[0] - lo[0]):
            yield level, lo, hi, kurt, None, m2
            continue
        e2 = env.real**2
        e2 += env.imag**2
        del env
        e2 -= e2.mean(axis=-1, keepdims=True)
        win, win_sum = hann_inner(m2)
        e2 *= win
        ses = ses_bins(e2, n_cols, x.size)
        ses *= 2.0 / win_sum
        yield level, lo, hi, kurt, ses, m2


#: Records longer than this take the first SES bins of a long band whose length is not a fast FFT
#: length by Bluestein's chirp (:func:`ses_bins`); shorter ones (the rigs' records, up to 65,536
#: samples) keep pocketfft's numbers bit for bit.
CHIRP_MIN_SAMPLES = 1 << 16
#: ... and only for band envelopes of at least this many samples, of which at most a
#: :data:`CHIRP_MAX_BIN_FRACTION` of the bins is wanted: there the convolution of about
#: ``length + bins`` fast points is 2–3.5 × cheaper than pocketfft's own transform (measured on this
#: machine; shorter or mostly wanted transforms gain nothing).
CHIRP_MIN_LENGTH = 1 << 15
CHIRP_MAX_BIN_FRACTION = 0.25


def ses_bins(e2w, n_cols: int, n_samples: int) -> np.ndarray:
    """``|rfft(e2w)[:, :n_cols]|`` of the windowed squared envelopes ``e2w`` (bands, length) of an
    ``n_samples`` record: by pocketfft, or, for a long band whose length has a large prime factor
    and of which only a few bins are read, by Bluestein's chirp over a fast length
    (:func:`diagnostics._chirp.chirp_dft_rows`; the same DFT to ~1e-15 of its peak). ``e2w`` may
    be overwritten."""
    length = e2w.shape[1]
    n_cols = min(int(n_cols), length // 2 + 1)
    # a length with a large prime factor only (not one of 2, 3, 5, 7, 11, which pocketfft transforms
    # directly): the bands above EXACT_BAND_BINS bins, which have fast lengths, never take the chirp
    if (n_samples > CHIRP_MIN_SAMPLES and length >= CHIRP_MIN_LENGTH
            and n_cols <= CHIRP_MAX_BIN_FRACTION * length
            and sfft.next_fast_len(length) != length):
        return np.abs(chirp_dft_rows(e2w, length, n_cols, sign=-1))
    return np.abs(_fft.rfft(e2w, axis=-1, overwrite_x=True)[:, :n_cols])


def _spectra_rows(spectra, x, fs, n_levels, n_cols, need):
    """The rows of ``spectra`` when it holds this record's bins, else computed (:func:`_ses_rows`)."""
    if spectra is not None and spectra.serves(fs, x.size, n_levels, n_cols):
        return spectra.rows
    return _ses_rows(x, fs, n_levels, n_cols, need)


#: A record's filter bank is held for band selection and the detection test to share while its SES
#: rows hold at most this many numbers (128 MB): every record up to :data:`CACHED_BANK_SAMPLES`, a
#: 10⁶-sample rig record (~6·10⁶ numbers, 46 MB), not a 10⁷-sample one (~6·10⁷). A longer record's
#: bank is computed once for each and streamed (bounded memory).
SHARED_BANK_FLOATS = 1 << 24


def bank_floats(n: int, n_cols: int, n_levels: int | None = None) -> int:
    """Numbers the SES rows of :func:`band_spectra` hold for an ``n``-sample record (``n_cols`` bins
    a band at most, fewer in a band whose SES is shorter)."""
    n_levels = _check_levels(n_levels, n)
    return sum(n_bands * min(int(n_cols), _envelope_length(_band_starts(n, n_bands)[2]) + 1)
               for _, n_bands in _rows(n_levels))


def shares_bank(n: int, n_cols: int, n_levels: int | None = None) -> bool:
    """Whether an ``n``-sample record's bank of ``n_cols`` SES bins is held for sharing
    (:data:`SHARED_BANK_FLOATS`)."""
    return n <= CACHED_BANK_SAMPLES or bank_floats(n, n_cols, n_levels) <= SHARED_BANK_FLOATS


def band_spectra(x, fs, *, n_levels: int | None = None, n_cols: int) -> BandSpectra:
    """The :class:`BandSpectra` of record ``x`` (every row held: for records whose rows are small
    enough, :func:`shares_bank`).

    Parameters
    ----------
    x : (n,) array
    fs : float
    n_levels : int, optional
        Kurtogram depth (as :func:`fast_kurtogram`).
    n_cols : int
        SES bins kept per band (the largest count its readers need: :func:`ses_columns`,
        :func:`diagnostics.detection.comb_columns`).
    """
    fs = check_fs(fs)
    x = as_signal(x, min_samples=64)
    n_levels = _check_levels(n_levels, x.size)
    rows = _ses_rows(x, fs, n_levels, int(n_cols), lambda width: True)
    return BandSpectra(fs_hz=fs, n_samples=x.size, n_levels=n_levels, n_cols=int(n_cols), rows=tuple(rows))


@dataclass(frozen=True, kw_only=True)
class BandCandidate:
    """One scored band. ``score`` is −log10 p of the best fault comb in the band's SES."""

    band_hz: tuple
    level: float
    kurtosis: float
    score: float
    fault_type: str | None

    def to_dict(self) -> dict:
        return {
            "band_hz": list(self.band_hz),
            "level": self.level,
            "kurtosis": self.kurtosis,
            "score": self.score,
            "fault_type": self.fault_type,
        }


@dataclass(frozen=True, kw_only=True)
class BandSelection:
    """Result of :func:`select_band`.

    Attributes
    ----------
    band_hz : (float, float)
        Chosen band, Hz.
    method : {"fault_harmonics", "max_kurtosis", "max_kurtosis_fallback"}
        ``fault_harmonics``: the band whose SES shows the most significant fault comb;
        ``max_kurtosis``: no fault frequencies given; ``max_kurtosis_fallback``: given, but no
        band's comb passed ``threshold_score`` — the kurtogram maximum is used and the band
        should not be trusted for fault identification.
    score : float
        −log10 p of the best comb in the chosen band (NaN for ``max_kurtosis``).
    fault_type : str or None
        Type whose comb gave the score.
    kurtosis : float
        Kurtogram value of the chosen band.
    kurtogram : Kurtogram
    candidates : tuple[BandCandidate, ...]
        The best ``n_candidates`` bands by score (by kurtosis without fault frequencies).
    threshold_score : float
    """

    band_hz: tuple
    method: str
    score: float
    fault_type: str | None
    kurtosis: float
    kurtogram: Kurtogram
    candidates: tuple
    threshold_score: float

    def to_dict(self) -> dict:
        return {
            "band_hz": list(self.band_hz),
            "method": self.method,
            "score": None if math.isnan(self.score) else self.score,
            "fault_type": self.fault_type,
            "kurtosis": self.kurtosis,
            "threshold_score": self.threshold_score,
            "candidates": [c.to_dict() for c in self.candidates],
            "kurtogram": self.kurtogram.to_dict(),
        }


def select_band(
    x,
    fs,
    *,
    fault_frequencies_hz: dict | None,
    n_harmonics: int = 3,
    slip_tolerance: float = 0.02,
    n_levels: int | None = None,
    threshold_score: float = 3.0,
    wide_band_margin: float = 0.8,
    n_candidates: int = 10,
    spectra: BandSpectra | None = None,
) -> BandSelection:
    """Choose the demodulation band: fault-comb prominence first, kurtosis as an honest fallback.

    Parameters
    ----------
    x : array_like, shape (n,), n >= 64
    fs : float > 0
        Sampling rate, Hz.
    fault_frequencies_hz : dict[str, float] or None
        Nominal fault frequencies (``BearingGeometry.fault_frequencies_hz``); None → the
        kurtogram maximum (``method="max_kurtosis"``).
    n_harmonics : int in [1, 20]
        Harmonics ``h·f`` scored per type (only those that fit in a band's SES, at least
        ``min(2, n_harmonics)``).
    slip_tolerance : float in [0, 0.1]
        Relative search half-width around each line.
    n_levels : int, optional
        Kurtogram depth (see :func:`fast_kurtogram`).
    threshold_score : float > 0
        Minimum −log10 p for a band's comb to count (default 3, p < 1e-3 per comb; selection
        only — :func:`diagnostics.faults.identify_fault` applies its own, stricter threshold).
    wide_band_margin : float in (0, 1]
        Among bands scoring at least this fraction of the best score, the widest (then the
        best-scoring) is chosen: wider bands keep the steps sharp for A/B timing. 1 = best only.
    n_candidates : int >= 1
        How many top candidates to report.
    spectra : BandSpectra, optional
        The bands of this very record ``x`` already computed (:func:`band_spectra`, shared with
        :func:`diagnostics.detection.detect_fault`); used when they hold the bins needed here.

    Returns
    -------
    BandSelection

    Notes
    -----
    Each band's SES is computed from the filter bank's complex envelope, oversampled ×2 so the
    squared envelope is not aliased; its grid is ``fs/n`` like the record's, and only its bins up to
    the top line's background window (:func:`ses_columns`) are kept. The score is
    the Fisher-combined noise-only probability of the comb (see :mod:`diagnostics.faults`).
    """
    fs = check_fs(fs)
    n_h = _check_n_harmonics(n_harmonics)
    tol = _check_tolerance(slip_tolerance)
    ff = None if fault_frequencies_hz is None else check_fault_frequencies(fault_frequencies_hz, fs=fs)
    if not (
        isinstance(threshold_score, int | float) and math.isfinite(threshold_score) and threshold_score > 0
    ):
        raise ParameterError(
            f"threshold_score={threshold_score!r} must be a positive number (3 is the default)"
        )
    if not (isinstance(wide_band_margin, int | float) and 0 < wide_band_margin <= 1):
        raise ParameterError(f"wide_band_margin={wide_band_margin!r} must be in (0, 1] (0.8 is the default)")
    if isinstance(n_candidates, bool) or not isinstance(n_candidates, int | np.integer) or n_candidates < 1:
        raise ParameterError(f"n_candidates={n_candidates!r} must be an int >= 1")
    x = as_signal(x, min_samples=64)
    n = x.size
    n_levels = _check_levels(n_levels, n)
    native_df = fs / n
    rows_out, row_scores, row_types = [], [], []
    # the rows of a record up to CACHED_BANK_SAMPLES are scored together once all are known (the same
    # scores: harmonic_scores_rows); a longer record's rows one at a time (bounded memory)
    together = n <= CACHED_BANK_SAMPLES
    pending = []
    if ff is not None:
        kinds = np.array(list(ff), dtype=object)
        f0s = np.array(list(ff.values()))
        n_cols = ses_columns(fs, n, ff, n_harmonics=n_h, slip_tolerance=tol)
        fits_of = functools.partial(_comb_fits, tuple(ff.values()), n_h)
        rows = _spectra_rows(spectra, x, fs, n_levels, n_cols, lambda width: fits_of(width).any())
    else:
        rows = ((lv, lo, hi, _kurt(env[:, ::2]), None, None)
                for lv, lo, hi, env in _filter_bank(x, fs, n_levels, oversample=2))
    for level, lo, hi, kurt, ses_all, _m2 in rows:
        rows_out.append((level, lo, hi, kurt))
        if ff is None:
            continue
        width = hi[0] - lo[0]
        fits = fits_of(width)
        if not fits.any():  # the band is too narrow to carry any comb
            row_scores.append(np.zeros(lo.size))
            row_types.append(np.full(lo.size, "", dtype=object))
            continue
        ses = ses_all[:, :n_cols]
        # only the bins up to the top line's background are read: a row's SES cut there scores
        # as the whole one (every line the band can use lies below both limits)
        max_hz = min(0.9 * width, (ses.shape[-1] - 2) * native_df)
        if together:
            pending.append((len(row_scores), ses, max_hz, fits))
            row_scores.append(None)
            row_types.append(None)
            continue
        ev = harmonic_evidence(
            ses,
            native_df,
            f0s[fits],
            n_harmonics=n_h,
            slip_tolerance=tol,
            native_df_hz=native_df,
            max_hz=max_hz,
        )
        enough = ev["available"].sum(axis=-1) >= min(2, n_h)
        sc = np.where(enough, ev["score"], 0.0)  # (n_bands, n_types)
        k = np.argmax(sc, axis=-1)
        best = sc[np.arange(lo.size), k]
        best_type = np.where(best > 0, kinds[fits][k], "")
        row_scores.append(best)
        row_types.append(best_type)
    if pending:
        scored = harmonic_scores_rows([p[1] for p in pending], native_df, f0s, n_harmonics=n_h,
                                      slip_tolerance=tol, native_df_hz=native_df,
                                      max_hz_rows=[p[2] for p in pending])
        # every pending band at once (the operations are per band): the types too wide for the band
        # take no part (-inf: argmax picks among the others, in their order, as when only they were
        # scored)
        score = np.concatenate([sc for sc, _ in scored])
        available = np.concatenate([av for _, av in scored])
        fits = np.concatenate([np.broadcast_to(p[3], (p[1].shape[0], p[3].size)) for p in pending])
        sc = np.where(available.sum(axis=-1) >= min(2, n_h), score, 0.0)
        sc[~fits] = -np.inf
        k = np.argmax(sc, axis=-1)
        best = sc[np.arange(sc.shape[0]), k]
        types = np.where(best > 0, kinds[k], "")
        a = 0
        for r, ses, _, _ in pending:
            row_scores[r], row_types[r] = best[a:a + ses.shape[0]], types[a:a + ses.shape[0]]
            a += ses.shape[0]
    kg = _assemble(fs, n, n_levels, _whole_rows(rows_out))
    width = kg.band_hi_hz - kg.band_lo_hz

    def cand(i, score, kind):
        return BandCandidate(
            band_hz=(float(kg.band_lo_hz[i]), float(kg.band_hi_hz[i])),
            level=float(kg.levels[kg.band_row[i]]),
            kurtosis=float(kg.band_kurtosis[i]),
            score=float(score),
            fault_type=kind or None,
        )

    if ff is None:
        order = np.argsort(-kg.band_kurtosis, kind="stable")[:n_candidates]
        log.info("band by maximum kurtosis (no fault frequencies given): %s Hz", kg.best_band_hz)
        return BandSelection(
            band_hz=kg.best_band_hz,
            method="max_kurtosis",
            score=float("nan"),
            fault_type=None,
            kurtosis=kg.best_kurtosis,
            kurtogram=kg,
            candidates=tuple(cand(i, float("nan"), None) for i in order),
            threshold_score=float(threshold_score),
        )
    scores = np.concatenate(row_scores)
    types = np.concatenate(row_types)
    order = np.argsort(-scores, kind="stable")
    candidates = tuple(cand(i, scores[i], types[i]) for i in order[:n_candidates])
    top = float(scores[order[0]])
    if top <= threshold_score:
        best = int(np.argmax(kg.band_kurtosis))
        # a decision, not a problem: the selection's ``method`` records it for the report
        log.info(
            "no band shows a significant fault comb (best score %.1f <= %.1f); using the kurtogram "
            "maximum %s Hz",
            top,
            threshold_score,
            kg.best_band_hz,
        )
        return BandSelection(
            band_hz=kg.best_band_hz,
            method="max_kurtosis_fallback",
            score=float(scores[best]),
            fault_type=types[best] or None,
            kurtosis=kg.best_kurtosis,
            kurtogram=kg,
            candidates=candidates,
            threshold_score=float(threshold_score),
        )
    near = np.flatnonzero(scores >= wide_band_margin * top)
    pick = int(near[np.lexsort((-scores[near], -width[near]))[0]])
    chosen = cand(pick, scores[pick], types[pick])
    log.info("band %s Hz by %s comb prominence (score %.1f)", chosen.band_hz, chosen.fault_type, chosen.score)
    return BandSelection(
        band_hz=chosen.band_hz,
        method="fault_harmonics",
        score=chosen.score,
        fault_type=chosen.fault_type,
        kurtosis=chosen.kurtosis,
        kurtogram=kg,
        candidates=candidates,
        threshold_score=float(threshold_score),
    )
