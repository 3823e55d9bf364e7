"""Fault identification from the squared-envelope spectrum (SES).

Each candidate fault type predicts a comb of lines ``h·f`` (BPFO, BPFI, 2·BSF, FTF from
:meth:`spall_core.bearing.BearingGeometry.fault_frequencies_hz`). Its evidence is the prominence of
those lines over the local SES background, turned into a probability under the noise-only
hypothesis and combined over harmonics (Randall & Antoni, MSSP 25 (2011) 485–520, Sec. 3.4 and 5;
the decision statistic below is ours and documented in :func:`harmonic_evidence`).

The null model: for a stationary Gaussian band, the DFT of the (mean-removed) squared envelope is a
complex Gaussian at every bin, so SES magnitudes are Rayleigh distributed and a bin exceeds ``ρ``
times the local median with probability ``2^(−ρ²)``. The largest of ``w`` bins in a search window
(the slip tolerance) exceeds it with ``p = 1 − (1 − 2^(−ρ²))^w``; the harmonics' ``p`` are combined by
Fisher's method (``−2 Σ ln p ~ χ²(2H)``). The score is ``−log10`` of the combined ``p``.
"""

from __future__ import annotations

import functools
import itertools
import logging
import math
from dataclasses import dataclass, field

import numpy as np
import scipy.fft as sfft

from diagnostics import _fft
from diagnostics._checks import as_signal, check_fs
from diagnostics._chirp import build_chirp_plan
from diagnostics._memory import release_memory
from diagnostics.envelope import squared_envelope
from diagnostics.filters import bandpass
from spall_core.errors import ParameterError

__all__ = [
    "FAULT_TYPES",
    "FaultIdentification",
    "HarmonicLine",
    "check_fault_frequencies",
    "harmonic_evidence",
    "harmonic_scores_rows",
    "identify_fault",
]

log = logging.getLogger(__name__)

#: Fault types in the order of BearingGeometry.fault_frequencies_hz.
FAULT_TYPES = ("outer_race", "inner_race", "ball", "cage")

_LN2 = math.log(2.0)
#: a fault line that coincides with a shaft harmonic must be this many times more prominent than
#: the strongest shaft line elsewhere to count as bearing evidence
_SHAFT_MARGIN = 2.0
#: The SES a FaultIdentification keeps reaches this multiple of the highest fault frequency.
SES_KEEP_FAULT_MULTIPLE = 10.0
#: Records longer than this get only the SES bins the combs and the kept SES read, computed in
#: chunks (:func:`padded_spectrum_bins`), instead of the whole zero-padded FFT — that FFT (an 8·N
#: real input and a 4·N complex output) was the memory peak of a long record's diagnosis (≈ 1.3 GB at
#: 10⁷ samples); above it the bins agree with it to ~1e-12 of the spectrum's peak. Up to this length
#: (the rigs' 8192-point records, HIT-SM's 262,144) the bins come from :func:`chirp_spectrum_bins`
#: (below), or from the whole FFT where most of its bins are needed.
BINS_ONLY_MIN_SAMPLES = 1 << 18
#: Records up to this length get the same bins from Bluestein's chirp transform
#: (:func:`chirp_spectrum_bins`): one transform of about ``N + bins`` points instead of the padded one
#: of ``8·N`` (3–4 × less work), its chirp filter cached per length up to :data:`CHIRP_CACHE_SAMPLES`
#: (a longer record's is rebuilt for each of its two identifications: its ~40 bytes a sample are not
#: kept). They agree with the padded FFT to ~1e-13 of the spectrum's peak. Above it (2·10⁶ samples;
#: the transform's temporaries are ~80 bytes a sample), :func:`padded_spectrum_bins` (its memory is
#: one phase; at 10⁶ samples it took 0.35 s against the chirp's ~0.1 s).
CHIRP_MAX_SAMPLES = 1 << 21
CHIRP_CACHE_SAMPLES = 1 << 18
#: Bins kept beyond the last one a comb's background reaches: a line is usable only while its
#: background ends at least one bin before the array's end (``bhi + 1 < n_bins``).
BINS_MARGIN = 4
#: Samples of the twiddled input built at once in :func:`padded_spectrum_bins` (bounds temporaries).
_TWIDDLE_CHUNK = 1 << 20


def check_fault_frequencies(fault_frequencies_hz, *, fs: float | None = None) -> dict[str, float]:
    """Validate ``{"outer_race": Hz, ...}``: known keys, positive finite values (below fs/2 if given).

    Raises
    ------
    ParameterError
        Empty, not a mapping, unknown key (the message lists the valid ones), bad value.
    """
    if not hasattr(fault_frequencies_hz, "items") or len(fault_frequencies_hz) == 0:
        raise ParameterError(
            f"fault_frequencies_hz={fault_frequencies_hz!r} must be a non-empty dict such as "
            "BearingGeometry.fault_frequencies_hz(shaft_speed_hz)"
        )
    out = {}
    for key, value in fault_frequencies_hz.items():
        if key not in FAULT_TYPES:
            raise ParameterError(
                f"unknown fault type {key!r} in fault_frequencies_hz; "
                f"valid keys: {', '.join(sorted(FAULT_TYPES))}"
            )
        try:
            f = float(value)
        except (TypeError, ValueError):
            f = float("nan")
        if not math.isfinite(f) or f <= 0:
            raise ParameterError(
                f"fault_frequencies_hz[{key!r}]={value!r} must be a positive finite frequency in Hz"
            )
        if fs is not None and f >= 0.5 * fs:
            raise ParameterError(
                f"fault_frequencies_hz[{key!r}]={f:g} Hz is not below fs/2={0.5 * fs:g} Hz (check rpm and fs)"
            )
        out[key] = f
    return out


def _check_tolerance(slip_tolerance) -> float:
    try:
        tol = float(slip_tolerance)
    except (TypeError, ValueError):
        tol = float("nan")
    if not 0.0 <= tol <= 0.1:
        raise ParameterError(f"slip_tolerance={slip_tolerance!r} must be in [0, 0.1] (0.01-0.02 is typical)")
    return tol


def _check_n_harmonics(n_harmonics) -> int:
    if (
        isinstance(n_harmonics, bool)
        or not isinstance(n_harmonics, int | np.integer)
        or not 1 <= n_harmonics <= 20
    ):
        raise ParameterError(f"n_harmonics={n_harmonics!r} must be an int in [1, 20] (3 is typical)")
    return int(n_harmonics)


def _log_p_line(rho, w_eff):
    """ln P(max of w Rayleigh bins > rho · median) — stable for large rho."""
    q = np.exp(-_LN2 * rho**2)
    with np.errstate(divide="ignore"):
        exact = np.log(-np.expm1(w_eff * np.log1p(-np.minimum(q, 1.0 - 1e-16))))
    approx = np.log(w_eff) - _LN2 * rho**2
    return np.where(q < 1e-8, approx, exact)


def _fisher_log10_sf(log_p):
    """-log10 of Fisher's combined p for an array (..., H) of ln p (NaN = harmonic not available)."""
    valid = np.isfinite(log_p)
    n = valid.sum(axis=-1)
    y = np.maximum(-np.where(valid, log_p, 0.0).sum(axis=-1), 1e-300)  # X/2, X = -2 Σ ln p ~ χ²(2n)
    # ln sf_χ²(2y; 2n) = -y + ln Σ_{i<n} y^i / i!   (closed form for even degrees of freedom)
    i = np.arange(log_p.shape[-1])
    lgam = np.array([math.lgamma(k + 1) for k in i])
    terms = np.where(i < n[..., None], i * np.log(y)[..., None] - lgam, -np.inf)
    top = terms.max(axis=-1)
    top = np.where(np.isfinite(top), top, 0.0)
    total = np.exp(terms - top[..., None]).sum(axis=-1)
    log_sf = -y + top + np.log(np.where(n > 0, total, 1.0))
    return np.where(n > 0, np.maximum(-log_sf / math.log(10.0), 0.0), 0.0)


#: Elements of one gathered block of background bins in :func:`_background_median`: bounds the
#: temporary memory on long records (a background window grows with the record length).
_MEDIAN_BLOCK = 1 << 21


def _background_median(ses, bg_idx):
    """Median of ``ses[..., r]`` for every index row ``r`` of ``bg_idx`` → (..., len(bg_idx)).

    One line at a time, in blocks of rows, by partial sorting (``np.partition``): the two middle
    order statistics are exactly those a full sort gives, without the padded (rows × lines × bins)
    matrix a single sort needs — several GiB at 10⁷ samples.
    """
    lead = ses.shape[:-1]
    flat = ses.reshape(-1, ses.shape[-1])
    med = np.empty((flat.shape[0], len(bg_idx)))
    for i, r in enumerate(bg_idx):
        k = r.size
        step = max(1, _MEDIAN_BLOCK // max(k, 1))
        for a in range(0, flat.shape[0], step):
            low, high = _middle_order_statistics(flat[a:a + step, r])
            med[a:a + step, i] = 0.5 * (low + high)
    return med.reshape(*lead, len(bg_idx))


def _middle_order_statistics(values):
    """Order statistics ``(k − 1)//2`` and ``k//2`` along the last axis of ``values`` (k columns):
    the columns ``(k − 1)//2`` and ``k//2`` of ``np.partition(values, ((k − 1)//2, k//2))``, from one
    partial sort at the lower one (np.partition at two indices costs 2.5 × one) and, for an even k,
    the smallest of the values above it (NaN last, as the sort orders them: ``fmin`` ignores NaN
    unless all are)."""
    k = values.shape[-1]
    lo = (k - 1) // 2
    part = np.partition(values, lo, axis=-1)
    low = part[..., lo]
    return low, (low if k % 2 else np.fmin.reduce(part[..., lo + 1:], axis=-1))


#: SES rows up to this many bins have their comb index matrices cached (:func:`_comb_lines`).
_CACHED_BINS = 1 << 17


def _window_peaks(ses, widx, wmask):
    """Index in the window (interior position) and height of the largest local maximum of every
    search window ``ses[..., widx[l]]`` → two arrays (..., L); height 0 where there is none.

    Computed a block of rows at a time (the gathered rows × lines × window array and its
    temporaries grow with the record length); every row's result is the same either way.
    """
    lead = ses.shape[:-1]
    flat = ses.reshape(-1, ses.shape[-1])
    k = np.empty((flat.shape[0], widx.shape[0]), dtype=np.intp)
    peak = np.empty((flat.shape[0], widx.shape[0]))
    step = max(1, _MEDIAN_BLOCK // max(widx.size, 1))
    for a in range(0, flat.shape[0], step):
        seg = np.where(wmask, flat[a:a + step][:, widx], -np.inf)  # (rows, L, W)
        interior = seg[..., 1:-1]
        is_max = (interior >= seg[..., :-2]) & (interior > seg[..., 2:]) & wmask[:, 2:]
        cand = np.where(is_max, interior, -np.inf)
        kb = np.argmax(cand, axis=-1)
        pb = np.take_along_axis(cand, kb[..., None], axis=-1)[..., 0]
        k[a:a + step], peak[a:a + step] = kb, np.where(np.isfinite(pb), pb, 0.0)
    return k.reshape(*lead, -1), peak.reshape(*lead, -1)


@functools.lru_cache(maxsize=256)
def _comb_lines(f0s, n_h, slip_tolerance, df_hz, native_df, n_bins, exclude_hz):
    """Index matrices of every line of :func:`harmonic_evidence`'s combs (cached, read-only).

    They depend only on the grid and the combs, which repeat over the bands of a kurtogram row,
    over the two identification passes and over the records of one machine.
    """
    gap = max(round(native_df / df_hz), 1)
    # per line (T·H of them): search [lo, hi], background [blo, bhi] minus [lo-gap, hi+gap]
    win_idx, bg_idx, line_ok, w_eff, top_hz = [], [], [], [], []
    for f0 in f0s:
        for j in range(n_h):
            fh = (j + 1) * f0
            half = slip_tolerance * fh + native_df
            bg_half = max(0.5 * f0, 12.0 * native_df) + half
            lo, hi = max(math.floor((fh - half) / df_hz), 1), math.ceil((fh + half) / df_hz)
            blo, bhi = math.floor((fh - bg_half) / df_hz), math.ceil((fh + bg_half) / df_hz)
            ok = not any(abs(e - fh) <= half for e in exclude_hz) and blo >= 1 and bhi + 1 < n_bins
            ok = ok and hi > lo
            if not ok:
                lo, hi, blo, bhi = 1, 2, 1, 3
            win_idx.append(np.arange(lo - 1, hi + 2))
            bg_idx.append(np.r_[blo : max(lo - gap, blo + 1), hi + 1 + gap : bhi + 1])
            line_ok.append(ok)
            w_eff.append(max(1.0, (hi - lo + 1) * df_hz / native_df))
            top_hz.append(bhi * df_hz)

    def padded(rows):
        width = max(r.size for r in rows)
        idx = np.zeros((len(rows), width), dtype=int)
        mask = np.zeros((len(rows), width), dtype=bool)
        for i, r in enumerate(rows):
            idx[i, : r.size], mask[i, : r.size] = r, True
        return idx, mask

    widx, wmask = padded(win_idx)
    return (_ro(widx), _ro(wmask), tuple(_ro(r) for r in bg_idx), _ro(np.asarray(line_ok)),
            _ro(np.asarray(w_eff)), _ro(np.asarray(top_hz)))


def _ro(a):
    a.setflags(write=False)
    return a


def padded_spectrum_bins(x, n_fft: int, n_bins: int) -> np.ndarray:
    """``|rfft(x, n=n_fft)[:n_bins]|`` without the zero-padded transform: the first bins of a long
    zero-padded DFT from a few short ones.

    With ``n_fft = D·M`` (``M >= x.size``) and bin ``k = D·q + r``,
    ``X[k] = Σ_m x[m]·e^{−2πi·r·m/n_fft}·e^{−2πi·q·m/M}``: the bins of residue ``r`` are the
    length-``M`` DFT of ``x`` twiddled by ``e^{−2πi·r·m/n_fft}``. ``x`` is real, so
    ``X[n_fft − k] = conj X[k]``: residue ``D − r`` is residue ``r``'s DFT read backwards
    (``|X_{D−r}[q]| = |X_r[M − 1 − q]|``), and only residues ``0 .. D/2`` are transformed. One
    phase is held at a time (a complex array of ``M`` values instead of the ``n_fft`` real input
    and ``n_fft/2`` complex output of ``rfft``). The same DFT, rounded differently: equal to the
    padded ``rfft``'s magnitudes to ~1e-12 of the largest.

    Parameters
    ----------
    x : (n,) float array
    n_fft : int >= n
        Length of the zero-padded DFT.
    n_bins : int in [1, n_fft // 2 + 1]
        How many bins from 0 to return.
    """
    x = np.asarray(x, dtype=float)
    n = x.size
    d = next((d for d in range(max(1, n_fft // max(n, 1)), 0, -1) if n_fft % d == 0), 1)
    if d < 2:  # no shorter transform: the padded one itself
        return np.abs(_fft.rfft(x, n=n_fft)[:n_bins])
    m_len = n_fft // d
    q_len = -(-n_bins // d)
    out = np.empty(q_len * d)
    out[0::d] = np.abs(_fft.rfft(x, n=m_len)[:q_len])
    buf = np.empty(m_len, dtype=complex)
    for r in range(1, d // 2 + 1):
        for a in range(0, n, _TWIDDLE_CHUNK):
            # r·m < n_fft for every m < n <= M: an angle of at most one turn
            angle = np.arange(a, min(a + _TWIDDLE_CHUNK, n), dtype=float) * (-2.0 * np.pi * r / n_fft)
            seg = buf[a:a + angle.size]
            np.cos(angle, out=seg.real)
            np.sin(angle, out=seg.imag)
            seg *= x[a:a + angle.size]
        buf[n:] = 0.0
        spec = _fft.fft(buf, overwrite_x=True)
        out[r::d] = np.abs(spec[:q_len])
        if d - r != r:
            out[d - r::d] = np.abs(spec[m_len - 1:m_len - 1 - q_len:-1]) if q_len < m_len else np.abs(
                spec[::-1])
        del spec
    return out[:n_bins]


@functools.lru_cache(maxsize=4)
def _chirp_plan(n: int, n_fft: int, n_bins: int):
    """Bluestein's chirp ``c[j] = e^{−iπ·j²/n_fft}`` (j < max(n, n_bins)) and the spectrum of its
    conjugate laid out for a circular convolution of ``L >= n + n_bins − 1`` points (cached, read-only;
    :func:`diagnostics._chirp.build_chirp_plan`)."""
    return build_chirp_plan(n, n_fft, n_bins, -1)


def chirp_spectrum_bins(x, n_fft: int, n_bins: int) -> np.ndarray:
    """``|rfft(x, n=n_fft)[:n_bins]|`` by Bluestein's chirp transform (Bluestein, IEEE Trans. Audio
    Electroacoust. 18 (1970) 451–455): ``X[k] = c[k]·Σ_m (x[m]·c[m])·c*[k − m]`` with
    ``c[j] = e^{−iπ·j²/n_fft}`` (from ``m·k = (m² + k² − (k − m)²)/2``), the sum a circular convolution
    of about ``x.size + n_bins`` points. ``|c[k]| = 1``: the magnitude is the convolution's.

    Parameters
    ----------
    x : (n,) float array
    n_fft : int >= n
        Length of the zero-padded DFT whose first bins are wanted.
    n_bins : int in [1, n_fft // 2 + 1]
    """
    x = np.asarray(x, dtype=float)
    plan = _chirp_plan if x.size <= CHIRP_CACHE_SAMPLES else _chirp_plan.__wrapped__
    chirp, filt, size = plan(x.size, int(n_fft), int(n_bins))
    spec = _fft.fft(x * chirp[:x.size], n=size)
    spec *= filt
    return np.abs(_fft.ifft(spec, overwrite_x=True)[:n_bins])


def comb_reach_hz(f0s_and_harmonics, slip_tolerance: float, native_df_hz: float) -> float:
    """Highest frequency :func:`harmonic_evidence` reads for combs ``[(f0, H), ...]``: the top of the
    last harmonic's background window, ``H·f0·(1 + tol) + max(f0/2, 12·native_df) + native_df``."""
    return max(h * f0 * (1.0 + slip_tolerance) + max(0.5 * f0, 12.0 * native_df_hz) + native_df_hz
               for f0, h in f0s_and_harmonics)


def harmonic_evidence(
    ses, df_hz, f0_hz, *, n_harmonics, slip_tolerance, native_df_hz=None, max_hz=None, exclude_hz=()
):
    """Prominence of the comb ``h·f0`` (h = 1..n_harmonics) in one or several SES rows.

    Parameters
    ----------
    ses : ndarray, shape (..., n_bins)
        SES magnitudes on the grid ``k·df_hz``.
    df_hz : float
        Grid spacing, Hz (may be finer than the record's resolution after zero-padding).
    f0_hz : float or sequence of float, shape (T,)
        Nominal line frequency (or several, scored at once), Hz.
    n_harmonics : int
    slip_tolerance : float
        Relative search half-width: harmonic h is searched in ``h·f0·(1 ± tol)`` widened by one
        native bin for leakage.
    native_df_hz : float, optional
        Record resolution ``fs/N`` (default ``df_hz``); sets the number of independent bins ``w``.
    max_hz : float or ndarray (...), optional
        Highest usable frequency per row (band width for a band's SES); harmonics whose background
        window would pass it are marked unavailable (NaN).
    exclude_hz : sequence of float
        Frequencies whose search windows are left out (a harmonic whose window contains one of
        them counts as unavailable).

    Returns
    -------
    dict
        ``score`` (..., [T]) −log10 combined p; ``log_p`` (..., [T], H) ln p per harmonic;
        ``ratio`` (..., [T], H) peak / local median; ``peak_index`` (..., [T], H) grid index of the
        peak; ``available`` (..., [T], H). The ``T`` axis is present only for a sequence ``f0_hz``.

    Notes
    -----
    The peak must be a local maximum inside the search window (the skirt of a strong line just
    outside it, e.g. the shaft line next to a cage harmonic, is no evidence for this comb).
    Background of harmonic h: grid bins within ``max(f0/2, 12 native bins)`` of the search
    window, excluding the window widened by one native bin; its median estimates the Rayleigh
    median (robust to the few lines other fault types put there). Vectorised: all lines of all
    combs are gathered into padded index matrices and reduced at once.
    """
    ses = np.asarray(ses, dtype=float)
    scalar = np.ndim(f0_hz) == 0
    f0s = np.atleast_1d(np.asarray(f0_hz, dtype=float))
    native_df = float(native_df_hz if native_df_hz is not None else df_hz)
    n_bins = ses.shape[-1]
    lead = ses.shape[:-1]
    if max_hz is None:
        max_hz = (n_bins - 1) * df_hz
    max_hz = np.broadcast_to(np.asarray(max_hz, dtype=float), lead)
    n_t, n_h = f0s.size, int(n_harmonics)
    # the index matrices of a long record's fine grid are large and rarely met again: not kept
    lines_of = _comb_lines if n_bins <= _CACHED_BINS else _comb_lines.__wrapped__
    widx, wmask, bg_idx, line_ok, w_eff, top_hz = lines_of(
        tuple(float(f) for f in f0s), n_h, float(slip_tolerance), float(df_hz), native_df, int(n_bins),
        tuple(float(e) for e in exclude_hz))
    k, peak = _window_peaks(ses, widx, wmask)
    med = _background_median(ses, bg_idx)
    lines = np.arange(len(bg_idx))
    ok = np.asarray(line_ok) & (np.asarray(top_hz) <= max_hz[..., None]) & (med > 0)
    rho = np.where(ok, peak / np.where(med > 0, med, 1.0), np.nan)
    lp = np.where(ok, _log_p_line(np.nan_to_num(rho), np.asarray(w_eff)), np.nan)
    shape = (*lead, n_t, n_h)
    out = {
        "log_p": lp.reshape(shape),
        "ratio": rho.reshape(shape),
        "peak_index": widx[:, 1:-1][lines, k].reshape(shape),
    }
    out["available"] = np.isfinite(out["log_p"])
    out["score"] = _fisher_log10_sf(out["log_p"])
    if scalar:
        out = {key: v[..., 0, :] if v.ndim == len(shape) else v[..., 0] for key, v in out.items()}
    return out


def harmonic_scores_rows(ses_rows, df_hz, f0_hz, *, n_harmonics, slip_tolerance, native_df_hz, max_hz_rows,
                         details: bool = False):
    """``score`` and ``available`` of :func:`harmonic_evidence` for several SES matrices of different
    lengths at once (the rows of a kurtogram: bands × bins, the bins halving from row to row).

    Parameters
    ----------
    ses_rows : sequence of ndarray, shapes (bands_r, n_bins_r)
        SES magnitudes, all on the grid ``k·df_hz``.
    df_hz, f0_hz, n_harmonics, slip_tolerance, native_df_hz
        As for :func:`harmonic_evidence` (``f0_hz`` a sequence of T frequencies).
    max_hz_rows : sequence of float or of (bands_r,) arrays
        Highest usable frequency of each matrix (or of each of its bands); it must stay below
        ``(n_bins_r − 2)·df_hz`` (a band's SES reaches its band width, and 0.9 of it is used), so
        that every line it allows lies inside the matrix.
    details : bool
        Also return ``ratio`` and ``peak_index`` (bands_r, T, H) as :func:`harmonic_evidence` does
        (NaN ratio, and an unspecified index, where a line is unavailable).

    Returns
    -------
    list of (score (bands_r, T), available (bands_r, T, H)[, ratio, peak_index]), one per matrix,
    equal to those of ``harmonic_evidence(ses_rows[r], ..., max_hz=max_hz_rows[r])`` bit for bit
    (``peak_index`` where the line is available).

    Notes
    -----
    The lines' bins depend only on the grid and the combs, not on a matrix's length (a longer
    matrix only lets more lines pass the ``top_hz <= max_hz`` test), so every band of every matrix
    is scored in one pass: each line's window and background bins gathered from all the bands that
    can use it, one partial sort per line instead of one per line and matrix. A line a band cannot
    use (its background passes ``max_hz``) is not read there: it is unavailable whatever its bins.
    """
    f0s = np.atleast_1d(np.asarray(f0_hz, dtype=float))
    n_t, n_h = f0s.size, int(n_harmonics)
    sizes = [s.shape[-1] for s in ses_rows]
    counts = [s.shape[0] for s in ses_rows]
    # one number per matrix (band selection's rows) or one per band
    scalar = all(isinstance(m, float | int) for m in max_hz_rows)
    for s, m in zip(sizes, max_hz_rows, strict=True):
        top = m if scalar else np.max(m)
        if not top <= (s - 2) * df_hz:
            raise ParameterError(f"max_hz={top!r} reaches the end of a {s}-bin SES (df {df_hz!r} Hz)")
    widx, wmask, bg_idx, line_ok, w_eff, top_hz = _comb_lines(
        tuple(float(f) for f in f0s), n_h, float(slip_tolerance), float(df_hz), float(native_df_hz),
        int(max(sizes)), ())
    flat = np.concatenate([np.asarray(s, dtype=float).ravel() for s in ses_rows])
    # per band (all matrices in turn): where its bins start in ``flat``
    offsets = np.cumsum([0, *[c * s for c, s in zip(counts, sizes, strict=True)]])
    first_band = np.repeat(np.cumsum([0, *counts[:-1]]), counts)  # each band's matrix's first band
    starts = (np.repeat(offsets[:-1], counts)
              + (np.arange(first_band.size) - first_band) * np.repeat(sizes, counts))
    if scalar:
        max_hz = np.repeat(np.array(max_hz_rows, dtype=float), counts)
    else:
        max_hz = np.concatenate([np.broadcast_to(np.asarray(m, dtype=float), (c,))
                                 for m, c in zip(max_hz_rows, counts, strict=True)])
    usable = np.asarray(line_ok) & (np.asarray(top_hz) <= max_hz[:, None])  # (bands, L)
    # only the (band, line) pairs a band can use are read (the others are marked unavailable
    # whatever is read there: a fine row's narrow bands hold few of a long record's lines)
    band_of, line_of = np.nonzero(usable)
    seg = np.where(wmask[line_of], flat[starts[band_of, None] + widx[line_of]], -np.inf)  # (pairs, W)
    interior = seg[:, 1:-1]
    is_max = (interior >= seg[:, :-2]) & (interior > seg[:, 2:]) & wmask[line_of, 2:]
    cand = np.where(is_max, interior, -np.inf)
    if details:
        k_peak = np.argmax(cand, axis=-1) if cand.shape[-1] else np.zeros(cand.shape[0], dtype=np.intp)
        peak_index = np.zeros(usable.shape, dtype=widx.dtype)
        peak_index[band_of, line_of] = widx[line_of, 1 + k_peak]
    top = cand.max(axis=-1, initial=-np.inf)
    peak = np.zeros(usable.shape)
    peak[band_of, line_of] = np.where(np.isfinite(top), top, 0.0)
    med = np.zeros_like(peak)
    for i, r in enumerate(bg_idx):
        rows = np.flatnonzero(usable[:, i])
        if rows.size == 0:
            continue
        low, high = _middle_order_statistics(flat[starts[rows, None] + r[None, :]])
        med[rows, i] = 0.5 * (low + high)
    ok = usable & (med > 0)
    rho = np.where(ok, peak / np.where(med > 0, med, 1.0), np.nan)
    lp = np.where(ok, _log_p_line(np.nan_to_num(rho), np.asarray(w_eff)), np.nan).reshape(-1, n_t, n_h)
    score, available = _fisher_log10_sf(lp), np.isfinite(lp)
    edges = np.cumsum([0, *counts])
    if details:
        rho, peak_index = rho.reshape(-1, n_t, n_h), peak_index.reshape(-1, n_t, n_h)
        return [(score[a:b], available[a:b], rho[a:b], peak_index[a:b]) for a, b in itertools.pairwise(edges)]
    return [(score[a:b], available[a:b]) for a, b in itertools.pairwise(edges)]


@dataclass(frozen=True, kw_only=True)
class HarmonicLine:
    """One searched line of a fault comb.

    Attributes
    ----------
    order : int
        Harmonic number h.
    expected_hz : float
        ``h × nominal fault frequency``.
    found_hz : float or None
        Refined peak frequency in the search window (None when unavailable).
    ratio : float or None
        Peak / local-median SES (Rayleigh median of noise ≈ 1).
    log10_p : float or None
        log10 of the chance that noise alone gives such a peak in the window.
    """

    order: int
    expected_hz: float
    found_hz: float | None
    ratio: float | None
    log10_p: float | None

    def to_dict(self) -> dict:
        return {k: getattr(self, k) for k in ("order", "expected_hz", "found_hz", "ratio", "log10_p")}


@dataclass(frozen=True, kw_only=True)
class FaultIdentification:
    """Result of :func:`identify_fault`.

    Attributes
    ----------
    fault_type : {"outer_race", "inner_race", "ball", "cage", "none"}
    frequency_hz : float or None
        Measured fault frequency (sub-bin, harmonics combined); None for "none".
    expected_frequency_hz : float or None
        Nominal frequency of the identified type; None for "none".
    slip : float or None
        ``1 − frequency_hz / expected_frequency_hz`` (positive = slower than nominal).
    frequency_std_hz : float or None
        Rough 1-σ of ``frequency_hz`` from the line SNRs (Rife & Boorstyn-type bound ×2).
    scores : dict[str, float]
        −log10 combined p per candidate type (higher = stronger evidence).
    threshold_score : float
        Score a type must exceed to be reported.
    harmonics : dict[str, tuple[HarmonicLine, ...]]
    explained_by_shaft : tuple[str, ...]
        Types whose lines coincide with significant shaft-speed harmonics and were scored without
        the coinciding lines (only when ``shaft_speed_hz`` is given).
    shaft_score : float or None
        −log10 p of the shaft-harmonic comb (lines not coinciding with any fault comb).
    band_hz : tuple[float, float] or None
    resolution_hz : float
        Record resolution fs/N.
    n_harmonics, slip_tolerance : as given.
    ses_frequencies_hz, ses : ndarray or None
        The squared-envelope spectrum this identification analysed (Hann window, zero-padded, scaled to
        line amplitude; read-only), so figures and reports show what was decided on.
    """

    fault_type: str
    frequency_hz: float | None
    expected_frequency_hz: float | None
    slip: float | None
    frequency_std_hz: float | None
    scores: dict = field(default_factory=dict)
    threshold_score: float
    harmonics: dict = field(default_factory=dict)
    explained_by_shaft: tuple = ()
    shaft_score: float | None = None
    band_hz: tuple | None = None
    resolution_hz: float
    n_harmonics: int
    slip_tolerance: float
    ses_frequencies_hz: np.ndarray | None = field(default=None, repr=False, compare=False)
    ses: np.ndarray | None = field(default=None, repr=False, compare=False)

    def to_dict(self) -> dict:
        return {
            "fault_type": self.fault_type,
            "frequency_hz": self.frequency_hz,
            "expected_frequency_hz": self.expected_frequency_hz,
            "slip": self.slip,
            "frequency_std_hz": self.frequency_std_hz,
            "scores": dict(self.scores),
            "threshold_score": self.threshold_score,
            "harmonics": {k: [h.to_dict() for h in v] for k, v in self.harmonics.items()},
            "explained_by_shaft": list(self.explained_by_shaft),
            "shaft_score": self.shaft_score,
            "band_hz": None if self.band_hz is None else list(self.band_hz),
            "resolution_hz": self.resolution_hz,
            "n_harmonics": self.n_harmonics,
            "slip_tolerance": self.slip_tolerance,
        }


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


#: Windows up to this length are cached (:func:`hann_inner`: the same lengths recur on every record).
HANN_CACHE_MAX = 1 << 18


def hann_inner(n):
    """``np.hanning(n + 2)[1:-1]`` (the SES window: no zero end points) and its sum, read-only
    (cached up to :data:`HANN_CACHE_MAX` points)."""
    return _hann_inner_cached(n) if n <= HANN_CACHE_MAX else _hann_inner_cached.__wrapped__(n)


@functools.lru_cache(maxsize=64)
def _hann_inner_cached(n):
    win = np.hanning(n + 2)[1:-1]
    win.setflags(write=False)
    return win, win.sum()


@functools.lru_cache(maxsize=64)
def _shaft_lines_near_faults(ff_items: tuple, fr: float, n_h: int, n_shaft: int, tol: float,
                             native_df: float) -> tuple:
    """The shaft harmonics ``k·fr`` (k ≤ n_shaft) within a line's tolerance of a fault line: every
    fault line up to the top shaft harmonic (the cage only to n_h: its dense high harmonics would
    cover the whole axis). Cached: one machine's records repeat the same combs."""
    top_hz = n_shaft * fr
    comb_hz = [
        h * f
        for k, f in ff_items
        for h in range(1, (n_h if k == "cage" else math.ceil(top_hz / f)) + 1)
    ]
    shaft_lines = [(k + 1) * fr for k in range(n_shaft)]
    return tuple(s for s in shaft_lines if any(abs(s - c) <= tol * c + native_df for c in comb_hz))


def _refine_peak(spec, k):
    """Gaussian (log-parabolic) interpolation of a peak at index k; returns fractional index."""
    if k <= 0 or k >= spec.size - 1:
        return float(k)
    a, b, c = np.log(np.maximum(spec[k - 1 : k + 2], 1e-300))
    den = a - 2 * b + c
    if den >= 0:
        return float(k)
    return float(k + 0.5 * (a - c) / den)


def identify_fault(
    x,
    fs,
    *,
    fault_frequencies_hz,
    n_harmonics: int = 3,
    slip_tolerance: float = 0.02,
    band_hz=None,
    shaft_speed_hz: float | None = None,
    threshold_score: float = 6.0,
    zero_pad: int = 8,
) -> FaultIdentification:
    """Identify the fault type from the squared-envelope spectrum and measure its frequency.

    Parameters
    ----------
    x : array_like, shape (n,)
        Signal (band-passed, pre-whitened ...); its squared envelope is analysed.
    fs : float > 0
        Sampling rate, Hz.
    fault_frequencies_hz : dict[str, float]
        Nominal frequencies, keys among "outer_race", "inner_race", "ball" (2·BSF), "cage"
        (``BearingGeometry.fault_frequencies_hz(shaft_speed_hz)``).
    n_harmonics : int in [1, 20]
        Lines ``h·f`` searched per type.
    slip_tolerance : float in [0, 0.1]
        Relative search half-width around each line (1–2 % covers cage slip).
    band_hz : (float, float), optional
        Band-pass ``x`` first (zero-phase).
    shaft_speed_hz : float, optional
        When given, shaft harmonics ``k·fr`` that coincide with no fault line are scored
        (``shaft_score``). If that comb is significant, outer-race lines that coincide with a shaft
        harmonic and are not at least twice as prominent as the strongest shaft line elsewhere
        are dropped from the outer-race score. On the 6307 at 1500 rpm BPFO = 3.03·fr and
        BPFI − 2·fr ≈ BPFO: without this check shaft modulation (unbalance, or an inner-race
        fault's load-zone modulation) could be read as an outer-race fault — the one type the
        toolkit goes on to size. Only the outer race is checked this way (BPFI ≈ 5·fr there, and
        dropping those lines would turn genuine inner-race faults into "ball" via their sidebands).
    threshold_score : float > 0
        A type is reported only if its score (−log10 of the combined noise-only p) exceeds this.
        The default 6 (p < 1e-6) keeps white noise at "none" even after the band selector has
        searched ~200 bands × 4 types for the most prominent comb (≈ 1e3 tests at p ≈ 1e-3 each).
    zero_pad : int in [1, 64]
        Zero-padding factor for the frequency refinement (the grid becomes fs/(zero_pad·N)).

    Returns
    -------
    FaultIdentification

    Notes
    -----
    The SES uses a Hann window (leakage from strong low-frequency lines would otherwise bias the
    refinement), scaled to line amplitude. Refinement: the peak of each significant harmonic
    (line p < 1e-3) on the zero-padded grid, Gaussian interpolation, then the weighted
    least-squares fit of ``f_h = h·f`` with weights ``ρ_h²·h²``-type (``w_h = ρ_h²``):
    ``f = Σ w_h h f_h / Σ w_h h²``.
    """
    fs = check_fs(fs)
    ff = check_fault_frequencies(fault_frequencies_hz, fs=fs)
    n_h = _check_n_harmonics(n_harmonics)
    tol = _check_tolerance(slip_tolerance)
    if not (
        isinstance(threshold_score, int | float) and math.isfinite(threshold_score) and threshold_score > 0
    ):
        raise ParameterError(
            f"threshold_score={threshold_score!r} must be a positive number (6 is the default)"
        )
    if isinstance(zero_pad, bool) or not isinstance(zero_pad, int | np.integer) or not 1 <= zero_pad <= 64:
        raise ParameterError(f"zero_pad={zero_pad!r} must be an int in [1, 64]")
    if shaft_speed_hz is not None:
        shaft_speed_hz = check_fs(shaft_speed_hz, name="shaft_speed_hz")
    x = as_signal(x, min_samples=16)
    if band_hz is not None:
        x = bandpass(x, fs, band_hz=band_hz)
    n = x.size
    e2 = squared_envelope(x)
    del x  # the band-passed copy (a record's size) is done with before the padded transform's peak
    release_memory(n)
    e2 -= e2.mean()
    win, win_sum = hann_inner(n)
    n_fft = sfft.next_fast_len(int(zero_pad) * n, real=True)
    df = fs / n_fft
    native_df = fs / n
    e2 *= win
    n_full = n_fft // 2 + 1
    # the bins the fault combs and the shaft comb read, and the kept SES (figures)
    combs = [(f, n_h) for f in ff.values()]
    if shaft_speed_hz is not None:
        combs.append((shaft_speed_hz, max(n_h, math.ceil(n_h * max(ff.values()) / shaft_speed_hz))))
    reach_hz = max(comb_reach_hz(combs, tol, native_df), SES_KEEP_FAULT_MULTIPLE * max(ff.values()))
    n_need = min(n_full, math.ceil(reach_hz / df) + 1 + BINS_MARGIN)
    if n_need < n_full and n <= CHIRP_MAX_SAMPLES and 2 * n_need <= n_full:
        ses = chirp_spectrum_bins(e2, n_fft, n_need)
        del e2
    elif n_need < n_full and n > BINS_ONLY_MIN_SAMPLES:
        ses = padded_spectrum_bins(e2, n_fft, n_need)
        del e2
    else:
        spec = _fft.rfft(e2, n=n_fft)
        del e2  # the zero-padded spectrum is the memory peak of a long record: free what is done with
        # |spec| written over the spectrum's own real parts (element i is read before it is written),
        # so the magnitude needs no second array of the padded length
        ses = np.abs(spec, out=spec.real)
    ses *= 2.0 / win_sum
    release_memory(n)

    def evidence(f0, exclude=()):
        return harmonic_evidence(
            ses, df, f0, n_harmonics=n_h, slip_tolerance=tol, native_df_hz=native_df, exclude_hz=exclude
        )

    # every type's comb in one pass (the lines are independent: each type's numbers are those of
    # its own call, split off the (types, harmonics) arrays)
    together = evidence(list(ff.values()))
    results = {k: {key: v[i] for key, v in together.items()} for i, k in enumerate(ff)}
    n_keep = min(ses.size, math.ceil(SES_KEEP_FAULT_MULTIPLE * max(ff.values()) / df) + 1)
    scores = {k: float(r["score"]) for k, r in results.items()}
    explained: list[str] = []
    shaft_score = None
    if shaft_speed_hz is not None:
        fr = shaft_speed_hz
        n_shaft = max(n_h, math.ceil(n_h * max(ff.values()) / fr))
        shaft_lines = [(k + 1) * fr for k in range(n_shaft)]
        near = list(_shaft_lines_near_faults(tuple(ff.items()), fr, n_h, n_shaft, tol, native_df))
        shaft_res = harmonic_evidence(
            ses, df, fr, n_harmonics=n_shaft, slip_tolerance=tol, native_df_hz=native_df, exclude_hz=near
        )
        shaft_score = float(shaft_res["score"])
        ratios = shaft_res["ratio"][shaft_res["available"]]
        ref = float(ratios.max()) if ratios.size else 0.0
        if shaft_score > threshold_score:
            for k, f in ff.items():
                if k != "outer_race":
                    continue
                r = results[k]
                drop = [
                    (h + 1) * f
                    for h in range(n_h)
                    if r["available"][h]
                    and r["ratio"][h] <= _SHAFT_MARGIN * ref
                    and any(abs(s - (h + 1) * f) <= tol * (h + 1) * f + native_df for s in shaft_lines)
                ]
                if drop:
                    explained.append(k)
                    results[k] = evidence(f, exclude=drop)
                    scores[k] = float(results[k]["score"])
    harmonics = {}
    for k, r in results.items():
        lines = []
        for j in range(n_h):
            ok = bool(r["available"][j])
            found = df * _refine_peak(ses, int(r["peak_index"][j])) if ok else None
            lines.append(
                HarmonicLine(
                    order=j + 1,
                    expected_hz=(j + 1) * ff[k],
                    found_hz=found,
                    ratio=float(r["ratio"][j]) if ok else None,
                    log10_p=float(r["log_p"][j] / math.log(10.0)) if ok else None,
                )
            )
        harmonics[k] = tuple(lines)
    best = max(scores, key=scores.get)
    strong = [k for k in scores if scores[k] > threshold_score]
    if len(strong) > 1:
        # several combs are significant (a strong comb's lines fall in another's slip windows, and
        # p-values saturate on clean records): the fault is the comb whose harmonics are strong
        # *throughout* — the mean log peak-to-background ratio over its usable harmonics, which does
        # not saturate (harmonics set aside, e.g. on shaft lines, count neither way)
        def strength(k):
            r = results[k]
            ratios = np.asarray(r["ratio"], float)[np.asarray(r["available"], bool)]
            return float(np.mean(np.log(np.maximum(ratios, 1.0)))) if ratios.size else 0.0

        best = max(strong, key=strength)
    common = {
        "scores": scores,
        "threshold_score": float(threshold_score),
        "harmonics": harmonics,
        "explained_by_shaft": tuple(explained),
        "shaft_score": shaft_score,
        "band_hz": None if band_hz is None else tuple(float(b) for b in band_hz),
        "resolution_hz": native_df,
        "n_harmonics": n_h,
        "slip_tolerance": tol,
        # kept for figures and reports up to 10 × the highest fault frequency (they show up to 6.5 ×),
        # not to fs/2: at 8× padding the whole SES and its frequency axis were 16 bytes × 4 N per
        # identification pass (1.2 GiB for the two passes of a 10^7-sample record)
        "ses_frequencies_hz": _readonly(np.arange(n_keep) * df),
        "ses": _readonly(ses[:n_keep].copy()),
    }
    if scores[best] <= threshold_score:
        log.info(
            "no fault comb significant (best %s score %.1f <= %.1f)", best, scores[best], threshold_score
        )
        return FaultIdentification(
            fault_type="none",
            frequency_hz=None,
            expected_frequency_hz=None,
            slip=None,
            frequency_std_hz=None,
            **common,
        )
    # weighted LS over individually significant harmonics: f_h = h f
    num = den = 0.0
    inv_var = 0.0
    for line in harmonics[best]:
        if line.found_hz is None or line.log10_p is None or line.log10_p > -3.0:
            continue
        w = line.ratio**2
        num += w * line.order * line.found_hz
        den += w * line.order**2
        # Rife & Boorstyn: σ_f ≈ sqrt(6/((2π)² SNR N³)) fs · ... ; here ≈ native_df/(π·ratio) per line, ×2
        sigma_h = 2.0 * native_df / (math.pi * max(line.ratio, 1.0)) / line.order
        inv_var += 1.0 / sigma_h**2
    if den == 0.0:  # significant only in combination: use the strongest line
        line = max((h for h in harmonics[best] if h.found_hz is not None), key=lambda h: h.ratio)
        freq, std = line.found_hz / line.order, native_df / line.order
    else:
        freq, std = num / den, math.sqrt(1.0 / inv_var)
    expected = ff[best]
    log.info("fault %s at %.3f Hz (nominal %.3f, score %.1f)", best, freq, expected, scores[best])
    return FaultIdentification(
        fault_type=best,
        frequency_hz=float(freq),
        expected_frequency_hz=expected,
        slip=float(1.0 - freq / expected),
        frequency_std_hz=float(std),
        **common,
    )
