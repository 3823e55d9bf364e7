"""Step 2 — passages: fold the timing energy at the fault period, align the passages, average them.

The timing signal's energy is folded at the measured fault period; each passage's exit pulse is
located near its predicted time (tolerating slip), and passages are aligned to sub-sample precision
by cross-correlating the band-passed record, envelope first, then waveform, with the running
average. Slip moves a passage as a whole and leaves its A→B interval exact, so the average keeps
sharp pulses while noise drops by √N.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numpy.lib.stride_tricks import as_strided
from scipy import fft as sfft
from scipy import signal

from diagnostics import _fft, _numeric
from diagnostics.envelope import analytic_signal
from diagnostics.events.settings import EventSettings
from diagnostics.filters import butter_sos, sosfiltfilt
from spall_core.errors import SignalError

__all__ = [
    "MIN_PASSAGES",
    "Passages",
    "average",
    "find_passages",
    "fold_align_average",
    "other_pulse_groups",
    "robust_period",
]

#: Fewest complete passages the stage works with (an average, a scatter and a bootstrap need three).
MIN_PASSAGES = 3
#: The passage window starts this fraction of a period before the exit pulse (a spall spans at most
#: half a period, ``EventSettings.max_angle_fraction``, plus room for the entry's onset scan).
PRE_FRACTION = 0.6
#: Samples kept clear of the record's ends around every window (the band-limited fractional shift of
#: :func:`_windows` reads 16 samples beyond the window, the filters' edge effects a few more).
EDGE_MARGIN_SAMPLES = 24
#: Alignment band (4th-order Butterworth, fractions of Nyquist): everything but the slow drift and
#: the top of the band, so the ringing the steps excite carries the correlation at low SNR.
ALIGN_BAND = (0.05, 0.8)
#: Smallest alignment search (samples), whatever the jitter setting.
MIN_ALIGN_LAG = 3
#: Folded-energy smoothing (bins) and the peak-distance of pulse groups (bins).
FOLD_SMOOTH_BINS = 5
PEAK_DISTANCE_BINS = 6
#: Energy smoothing before the fold (samples): the exit pulse's main lobe is about 3 samples wide.
ENERGY_SMOOTH_SAMPLES = 3
#: Fewest phase bins of the fold (a very short period still gets a usable phase histogram).
MIN_FOLD_BINS = 8
#: Search around each predicted exit beyond the jitter (samples): the pulse's own half-width.
EXTRA_REACH_SAMPLES = 3.0
#: Alignment passes: two on envelopes (no cycle ambiguity), then on the waveform; the first pass
#: searches the full jitter, the later envelope and the last waveform pass only ±3 samples, the
#: middle waveform passes at least ±10 samples (one ringing cycle of the 1.2–1.9 kHz mode at
#: 15,360 Hz is 8–13 samples).
N_ALIGN_PASSES, N_ENVELOPE_PASSES, FINE_LAG, CYCLE_LAG = 5, 2, 3, 10
#: A's own pulse reaches this far before A (samples): no second defect is counted there.
ENTRY_GUARD_SAMPLES = 8


@dataclass(frozen=True, kw_only=True, eq=False)
class Passages:
    """Aligned passages of one reading of the record.

    Attributes
    ----------
    anchors : ndarray
        Aligned exit position of each passage, samples (window sample ``pre`` sits there).
    pre, length : int
        Window start before the anchor and window length, samples.
    windows, raw_windows : ndarray, shape (n_passages, length)
        The aligned windows of the timing signal and of the record.
    template, template_raw : ndarray
        Their averages.
    noise_rms : float
        Per-sample noise of ``template`` (passage scatter / √N).
    """

    anchors: np.ndarray
    pre: int
    length: int
    windows: np.ndarray
    raw_windows: np.ndarray
    template: np.ndarray
    template_raw: np.ndarray
    noise_rms: float

    @property
    def n(self) -> int:
        return int(self.anchors.size)


def average(windows):
    """Template (mean of the windows) and its per-sample noise (scatter / √N)."""
    template = windows.mean(axis=0)
    n_pass = windows.shape[0]
    scatter = windows - template
    np.square(scatter, out=scatter)  # in place: the passage matrix's size once, not twice
    noise_rms = float(np.sqrt(np.mean(scatter) * n_pass / max(n_pass - 1, 1)) / math.sqrt(n_pass))
    return template, noise_rms


def fold_align_average(source, y, period, settings: EventSettings) -> Passages:
    """Find, align and average the complete passages of ``source`` (timing signal ``y``).

    Raises
    ------
    SignalError
        Fewer than :data:`MIN_PASSAGES` complete passages, before or after alignment.
    """
    pre = math.ceil(PRE_FRACTION * period)
    length = math.ceil(period)

    def complete(a):
        edge = EDGE_MARGIN_SAMPLES
        return a[(a - pre - edge >= 0) & (a - pre + length + edge <= source.size)]

    anchors = complete(find_passages(y, period_samples=period, passage_jitter=settings.passage_jitter))
    if anchors.size < MIN_PASSAGES:
        raise SignalError(
            f"only {anchors.size} complete fault passages in {source.size} samples (period {period:.1f} "
            f"samples); need >= {MIN_PASSAGES} — use a longer record"
        )
    max_lag = int(max(MIN_ALIGN_LAG, math.ceil(settings.passage_jitter * period)))
    align_band = butter_sos(4, ALIGN_BAND, "bandpass")
    # the band-passed copy lives only through the alignment (a record's size: 76 MiB at 10^7 samples)
    anchors = complete(_align(sosfiltfilt(align_band, source), anchors, pre, length, max_lag))
    if anchors.size < MIN_PASSAGES:
        raise SignalError(f"fewer than {MIN_PASSAGES} passages survive alignment; use a longer record")
    windows, raw_windows = _windows_of((y, source), anchors - pre, length)
    template, noise_rms = average(windows)
    return Passages(anchors=anchors, pre=pre, length=length, windows=windows, raw_windows=raw_windows,
                    template=template, template_raw=raw_windows.mean(axis=0), noise_rms=noise_rms)


#: Complex spectrum bins :func:`_windows_of` shifts at once: the passages of a long record come in
#: blocks (each row is transformed alone either way), bounding the (passages × bins) temporaries.
WINDOW_BLOCK = 1 << 19
#: Samples read beyond each end of a window by its band-limited fractional shift (:func:`_windows`).
WINDOW_PAD = 16
#: Records longer than this keep their passage windows as compact arrays (see :func:`_windows_of`).
COMPACT_WINDOWS_MIN_SAMPLES = 1 << 18
#: Records longer than this take the shift phasors from products of two short tables
#: (:func:`_table_phasors`; shorter records keep the complex ``exp``'s numbers bit for bit).
TABLE_PHASORS_MIN_SAMPLES = 1 << 17


def _windows(y, starts, length, pad=WINDOW_PAD):
    """Rows ``y[s : s + length]`` for fractional starts ``s`` (band-limited FFT shift, batched)."""
    return _windows_of((y,), starts, length, pad)[0]


def _windows_of(ys, starts, length, pad=WINDOW_PAD):
    """:func:`_windows` of several records at the same starts (the shift phasors computed once)."""
    return _padded_windows(ys, ys[0].size, starts, length, pad)


def _padded_windows(records, n, starts, length, pad=WINDOW_PAD):
    """:func:`_windows_of` of ``records`` of ``n`` samples: each row's ``length + 2·pad`` samples
    around its start, zero beyond the record's ends (:func:`_zero_padded_rows`), shifted by its
    fractional start in the frequency domain.

    The rows are gathered from the records themselves, not from zero-padded copies: a copy is a
    record's size (76 MiB at 10^7 samples, two at once for the final windows) and the rows read the
    same samples and zeros either way.
    """
    starts = np.asarray(starts, float)
    i = np.floor(starts).astype(int)
    frac = starts - i
    span = length + 2 * pad
    n_fft = sfft.next_fast_len(2 * span, real=True)
    n_bins = n_fft // 2 + 1
    # a long record's windows are kept compact (only the window's samples of each transform: 2/5 of
    # the memory, ~0.4 GB less at 10^7 samples); a shorter one's rows stay views into the whole
    # inverse transforms, laid out as they always were
    compact = n > COMPACT_WINDOWS_MIN_SAMPLES
    step = max(1, WINDOW_BLOCK // n_bins)
    whole = 0 < starts.size <= step and not compact
    tables = n > TABLE_PHASORS_MIN_SAMPLES
    out = [None if whole else np.empty((starts.size, length if compact else n_fft)) for _ in records]
    for a in range(0, starts.size, step):
        first = i[a:a + step] - pad  # each row's first sample in the record (< 0: before its start)
        shift = (_shift_cached(frac.tobytes(), n_fft, tables) if whole
                 else _shift_phasors(frac[a:a + step], n_bins, n_fft, tables))
        for k, y in enumerate(records):
            spec = _fft.rfft(_zero_padded_rows(y, first, span, n_fft), axis=1, overwrite_x=True)
            spec *= shift
            rows = _fft.irfft(spec, n_fft, axis=1, overwrite_x=True)
            if whole:  # one block: the inverse transforms are the output
                out[k] = rows
            else:
                out[k][a:a + step] = rows[:, pad:pad + length] if compact else rows
    return out if compact else [o[:, pad:pad + length] for o in out]


def _shift_phasors(frac, n_bins, n_fft, tables):
    """The fractional-shift phasors ``exp(2πi·f·b/n_fft)`` of starts ``frac`` (rows) and bins
    ``b < n_bins``: from two short tables on long records (:func:`_table_phasors`), else exactly."""
    if tables:
        return _table_phasors(frac, n_bins, n_fft)
    return _phasors(np.outer(frac, np.arange(n_bins)), n_fft)


@functools.lru_cache(maxsize=2)
def _shift_cached(frac_bytes: bytes, n_fft: int, tables: bool) -> np.ndarray:
    """The shift phasors of one block of fractional starts (given as their bytes), read-only: the
    passages' final windows and the refining pass's windows are shifted by the same starts."""
    shift = _shift_phasors(np.frombuffer(frac_bytes, dtype=float), n_fft // 2 + 1, n_fft, tables)
    shift.setflags(write=False)
    return shift


def _zero_padded_rows(y, first, span, n_fft):
    """Rows ``y[f : f + span]`` (samples before 0 and from ``y.size`` on read as zeros) followed by
    zeros to ``n_fft`` samples: what ``rfft(rows, n_fft)`` zero-pads itself, gathered straight into
    the padded block (the transform of the same numbers, at half the cost of rfft's own padding
    copy)."""
    out = np.zeros((first.size, n_fft), dtype=y.dtype)
    if not first.size:
        return out
    if first.min() >= 0 and first.max() <= y.size - span:
        out[:, :span] = _window_view(y, span)[first]
    else:  # rows reaching past an end of the record: gathered where they overlap it, zeros elsewhere
        idx = first[:, None] + np.arange(span)[None, :]
        inside = (idx >= 0) & (idx < y.size)
        out[:, :span][inside] = y[idx[inside]]
    return out


def _window_view(x, width):
    """``sliding_window_view(x, width)`` of a contiguous 1-D ``x`` (read-only rows ``x[i : i + width]``),
    without its checks: a fifth of its cost, ~30 calls per record."""
    x = np.ascontiguousarray(x)
    step = x.strides[0]
    return as_strided(x, shape=(x.size - width + 1, width), strides=(step, step), writeable=False)


def _phasors(bins_times_frac, n_fft):
    """``exp(2πi·b/n_fft)`` of a real array ``b``, its cosine and sine written into one complex array:
    the same numbers as the complex ``exp`` of ``2j·π·b/n_fft`` (whose angle is ``(2π·b)·(1/n_fft)``),
    at a third of its cost."""
    angle = (2.0 * np.pi) * bins_times_frac
    angle *= 1.0 / n_fft
    out = np.empty(angle.shape, dtype=complex)
    np.cos(angle, out=out.real)
    np.sin(angle, out=out.imag)
    return out


def _table_phasors(frac, n_bins, n_fft):
    """``exp(2πi·f·b/n_fft)`` for every ``f`` of ``frac`` (rows) and bin ``b < n_bins`` (columns), as
    the product of a coarse and a fine table (``b = q·t + r``, ``t ≈ √n_bins``).

    The cosines and sines of ``~2·√n_bins`` angles per row instead of ``n_bins`` (they were ~40 % of
    the passage windows' cost on a 262,144-point record); each product is within a few units in the
    last place of the direct phasor (the angle's own rounding is of that size).
    """
    frac = np.asarray(frac, float)
    t = math.isqrt(max(n_bins - 1, 0)) + 1
    q = -(-n_bins // t)
    fine = _phasors(np.outer(frac, np.arange(t)), n_fft)
    coarse = _phasors(np.outer(frac, np.arange(q) * t), n_fft)
    return (coarse[:, :, None] * fine[:, None, :]).reshape(frac.size, q * t)[:, :n_bins]


#: Multiply-adds of one block of :func:`_xcorr_lags`'s product (OpenBLAS runs products up to 2^18 on
#: one thread).
XCORR_BLOCK = 1 << 18
#: Window samples :func:`_xcorr_lags` transforms at once (the envelope passes): the analytic signals
#: of all ~50,000 passages of a 10^7-sample record were 3 record sizes of temporaries (~230 MiB).
XCORR_TRANSFORM_BLOCK = 1 << 19


def _xcorr_lags(windows, ref, max_lag, transform=None):
    """Sub-sample lag of each row of ``windows`` maximising its cross-correlation with ``ref``.

    ``transform`` (e.g. the rows' envelopes), when given, is applied to blocks of rows of
    ``windows`` before they are correlated: each row is transformed alone, so the blocks give the
    numbers of one transform of all rows, without holding it.
    """
    r = ref - ref.mean()
    size = windows.shape[1]
    # only lags -max_lag..max_lag are read: c[lag] = Σ_t w[t + lag]·r[t] directly, one product of the
    # windows with the 2·max_lag + 1 shifted copies of the reference (the whole correlation by FFT
    # was ~10 × the work; the same sums, rounded differently)
    r_pad = np.zeros(size + 2 * max_lag)
    r_pad[max_lag:max_lag + size] = r
    shifted = np.ascontiguousarray(_window_view(r_pad, size)[::-1]).T  # column j: lag j - max_lag
    # in blocks of windows small enough for BLAS to compute each product on the calling thread: its
    # worker threads cost far more than they gain on a loaded machine (3-10 x the single-thread time).
    # The rows are transformed and centred in outer blocks of whole product blocks (row by row, the
    # numbers of the whole matrix at once; a record up to ~2^19 samples has one outer block)
    step = max(1, XCORR_BLOCK // (size * shifted.shape[1]))
    outer = step * max(1, XCORR_TRANSFORM_BLOCK // (step * max(size, 1)))
    parts = []
    for b in range(0, max(windows.shape[0], 1), outer):
        w = windows[b:b + outer] if transform is None else transform(windows[b:b + outer])
        w = w - w.mean(axis=1, keepdims=True)
        parts += [w[a:a + step] @ shifted for a in range(0, max(w.shape[0], 1), step)]
    return peak_lags(np.concatenate(parts), max_lag)


def _envelopes(rows):
    """The analytic envelope of each row (:func:`diagnostics.envelope.analytic_signal`)."""
    return np.abs(analytic_signal(rows))


def peak_lags(c, first_lag=0):
    """Sub-sample lag of each row's maximum of ``c`` (columns = lags −first_lag, 1 − first_lag, ...):
    the vertex of the parabola through the peak and its neighbours, the integer peak at an edge or a
    flat top."""
    j = np.argmax(c, axis=1)
    rows = np.arange(c.shape[0])
    inner = (j > 0) & (j < c.shape[1] - 1)
    jj = np.minimum(np.maximum(j, 1), c.shape[1] - 2)  # np.clip's numbers, without its overhead
    y0, y1, y2 = c[rows, jj - 1], c[rows, jj], c[rows, jj + 1]
    den = y0 - 2 * y1 + y2
    frac = np.where(inner & (den < 0), 0.5 * (y0 - y2) / np.where(den < 0, den, -1.0), 0.0)
    return j - first_lag + frac


def find_passages(y, *, period_samples: float, passage_jitter: float = 0.03):
    """Predicted exit-pulse positions (samples) of every complete passage of the fault period.

    The smoothed energy of the timing signal ``y`` is folded at the period; the densest phase marks the
    exit pulses, and each passage's pulse is then looked for within ``passage_jitter`` (a fraction
    of the period) around its prediction. A machine's speed drifts: where the phase of the pulses,
    followed through the record (:func:`fold_phase_track`), wanders farther than that reach from
    the constant-period prediction, the predictions follow it.

    Returns
    -------
    (k,) float array of sample positions, increasing.
    """
    p = float(period_samples)
    energy = np.convolve(y * y, np.ones(ENERGY_SMOOTH_SAMPLES) / ENERGY_SMOOTH_SAMPLES, mode="same")
    n_bins = max(round(p), MIN_FOLD_BINS)
    phase = _phase_bins(energy.size, p, n_bins)
    phi = (int(np.argmax(_fold(energy, phase, n_bins))) + 0.5) / n_bins * p
    reach = passage_jitter * p + EXTRA_REACH_SAMPLES
    # every predicted pulse c = phi + k·p inside the record (moved with the speed where it drifts),
    # searched in [c − reach, c + reach]
    c = phi + np.arange(math.ceil((y.size - phi) / p) + 1, dtype=float) * p
    c = c[c < y.size]
    t_block, drift, followed = fold_phase_track(energy, phase, p, n_bins, phi)
    followed = followed and np.max(np.abs(drift)) > reach
    if followed:
        c = c + np.interp(c, t_block, drift)
        c = c[c < y.size]
    lo = np.maximum(c - reach, 0).astype(int)
    hi = np.minimum(c + reach + 1, y.size).astype(int)
    keep = hi - lo > 2
    lo, hi = lo[keep], hi[keep]
    if lo.size == 0:
        return np.zeros(0)
    # the first maximum of each search window (np.argmax of energy[lo:hi]), all windows at once:
    # the samples past a window's end read as -inf
    width = int((hi - lo).max())
    padded = np.r_[energy, np.full(width, -np.inf)]
    rows = _window_view(padded, width)[lo]
    rows = np.where(np.arange(width)[None, :] < (hi - lo)[:, None], rows, -np.inf)
    found = (lo + np.argmax(rows, axis=1)).astype(float)
    # neighbouring searches of a followed track may find the same pulse: each is kept once
    return np.unique(found) if followed else found


#: Speed tracking of :func:`fold_phase_track`: periods per block (blocks overlap by half), and the
#: largest relative speed deviation followed from one block to the next (a slip of 2 % is the
#: fault identification's tolerance too).
TRACK_BLOCK_PERIODS, TRACK_MAX_SPEED_DEVIATION = 16, 0.02
#: Fewest blocks for a track (a shorter record keeps the constant-period prediction: over fewer
#: than about 64 periods a 1 % speed drift moves the pulses by less than the passage search reach).
TRACK_MIN_BLOCKS = 8
#: A track is followed only when it collects this many times more folded energy than chasing
#: noise does: the best of the bins within ±step gains about two noise deviations per block.
TRACK_MIN_GAIN = 4.0


def _phase_bins(n, p, n_bins):
    """Phase bin (of ``n_bins`` per period ``p``, the phase of sample 0 at 0) of samples ``0 … n−1``."""
    return np.floor(np.mod(np.arange(n), p) / p * n_bins).astype(np.int32) % np.int32(n_bins)


def _fold(energy, phase, n_bins):
    """Energy folded by phase bin (:func:`_phase_bins`), smoothed circularly (:func:`_smooth_fold`)."""
    return _smooth_fold(np.bincount(phase, weights=energy, minlength=n_bins))


def _smooth_fold(folded):
    """A folded profile (one period, so circular) averaged over :data:`FOLD_SMOOTH_BINS` bins."""
    half = FOLD_SMOOTH_BINS // 2
    kernel = np.ones(FOLD_SMOOTH_BINS) / FOLD_SMOOTH_BINS
    return np.convolve(np.r_[folded[-half:], folded, folded[:half]], kernel, mode="valid")


def fold_phase_track(energy, phase, period_samples, n_bins, phase0):
    """The pulses' phase through the record, and whether it is followed.

    The energy (``phase``: each sample's phase bin, :func:`_phase_bins`) is folded in
    half-overlapping blocks of :data:`TRACK_BLOCK_PERIODS` periods; the
    track is the path through the blocks' folded profiles (each over its median) with the largest
    total that moves by at most ``TRACK_MAX_SPEED_DEVIATION`` of the period per period between
    blocks (dynamic programming): a slow speed change is followed, a block whose own peak is noise
    is carried by its neighbours. It is followed when the record holds at least
    :data:`TRACK_MIN_BLOCKS` blocks and the path's total exceeds that of the constant phase
    ``phase0`` by :data:`TRACK_MIN_GAIN` times the profiles' summed noise deviation (the median
    absolute deviation of each normalised profile).

    Returns
    -------
    centres, offsets : ndarray
        Block centres (samples) and the pulse phase's offset from ``phase0`` at each (samples).
    followed : bool
    """
    p = float(period_samples)
    hop = int(TRACK_BLOCK_PERIODS * p) // 2
    n_chunks = energy.size // hop if hop > 0 else 0
    if n_chunks - 1 < TRACK_MIN_BLOCKS:
        return np.array([]), np.array([]), False
    scores = _block_folds(energy, phase, n_bins, hop, n_chunks)
    scores = scores / (np.median(scores, axis=1, keepdims=True) + 1e-300)
    noise = 1.4826 * np.median(np.abs(scores - 1.0), axis=1)
    step = max(1, int(TRACK_MAX_SPEED_DEVIATION * hop / p * n_bins))
    # best total score ending in each bin, from the previous block's bin within ±step (circular):
    # a running maximum over the 2·step + 1 bins around each bin
    total, back = scores[0].copy(), np.empty((scores.shape[0] - 1, n_bins), dtype=np.intp)
    for j, row in enumerate(scores[1:]):
        around = _window_view(np.concatenate((total[-step:], total, total[:step])), 2 * step + 1)
        best = np.argmax(around, axis=1)  # 0 ↔ bin b − step, …
        back[j] = best
        total = row + around[np.arange(n_bins), best]
    b = int(np.argmax(total))
    path = [b]
    for best in back[::-1]:
        b = (b + int(best[b]) - step) % n_bins
        path.append(b)
    bins = np.asarray(path[::-1])
    rows = np.arange(bins.size)
    gain = scores[rows, bins].sum() - scores[rows, int(phase0 / p * n_bins) % n_bins].sum()
    offset = (bins + 0.5) / n_bins * p - phase0
    # unwrap along the track (it moves by at most `step` bins per block), then centre on phase0
    offset = np.unwrap(offset / p * 2 * np.pi) * p / (2 * np.pi)
    offset -= p * np.round(_numeric.median(offset) / p)
    return hop * (np.arange(bins.size) + 1.0), offset, bool(gain > TRACK_MIN_GAIN * noise.sum())


#: Samples :func:`_block_folds` indexes at once (bounds its index array on a long record).
FOLD_SEGMENT = 1 << 20


def _block_folds(energy, phase, n_bins, hop, n_chunks):
    """:func:`_fold` of every block ``energy[j·hop : (j + 2)·hop]``, ``j < n_chunks − 1``: (blocks,
    n_bins). Each run of ``hop`` samples is folded once, and a block is the sum of two neighbouring
    runs."""
    runs = np.empty((n_chunks, n_bins))
    per = max(1, FOLD_SEGMENT // hop)  # runs folded at once (bounds the index array)
    for a in range(0, n_chunks, per):
        k = min(per, n_chunks - a)
        sl = slice(a * hop, (a + k) * hop)
        idx = np.repeat(np.arange(k, dtype=np.intp) * n_bins, hop) + phase[sl]
        runs[a:a + k] = np.bincount(idx, weights=energy[sl], minlength=k * n_bins).reshape(k, n_bins)
    return np.array([_smooth_fold(block) for block in runs[:-1] + runs[1:]])


def _align(y, anchors, pre, length, max_lag, n_iter=N_ALIGN_PASSES):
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
        if it < N_ENVELOPE_PASSES:
            lags = _xcorr_lags(windows, _envelopes(ref), max_lag if it == 0 else FINE_LAG,
                               transform=_envelopes)
        else:
            # wide enough to undo a slip of one ringing cycle left by the envelope passes
            lags = _xcorr_lags(windows, ref, max(max_lag, CYCLE_LAG) if it < n_iter - 1 else FINE_LAG)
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


def other_pulse_groups(y, origin, period, t_a, t_b, *, after_b, rel_height=0.25):
    """Pulse groups elsewhere in the fault period than this passage's A and B.

    The timing signal's energy is folded at the period (circularly, so a second defect near the ends of
    the passage window is not missed), and peaks outside ``[A − 8, B + after_b]`` reaching
    ``rel_height`` of the exit pulse's energy are counted.
    """
    n_bins = max(round(period), MIN_FOLD_BINS)
    phase = np.mod(np.arange(y.size) - origin, period)
    bins = np.minimum((phase / period * n_bins).astype(int), n_bins - 1)
    counts = np.bincount(bins, minlength=n_bins)
    folded = _smooth_fold(np.bincount(bins, weights=y * y, minlength=n_bins) / np.maximum(counts, 1))
    centre = np.arange(n_bins) * period / n_bins
    guard = (centre > t_a - ENTRY_GUARD_SAMPLES) & (centre < t_b + after_b)
    if not guard.any():
        return 0
    # above the noise floor (the median bin) by a share of the exit pulse, and beyond what averaging
    # ~N noise samples per bin leaves as fluctuation (chi-square: relative sd sqrt(2/N), 5 sd)
    floor = float(_numeric.median(folded))
    per_bin = max(float(np.median(counts)), 1.0)
    level = max(floor + rel_height * (folded[guard].max() - floor), floor * (1 + 5 * np.sqrt(2 / per_bin)))
    peaks, _ = signal.find_peaks(np.r_[folded, folded[:1]], height=level, distance=PEAK_DISTANCE_BINS)
    peaks = peaks[peaks < n_bins]
    return int(np.sum(~guard[peaks]))


def robust_period(index, position, period):
    """Slope of position on passage index (iteratively down-weighting slip outliers)."""
    k = np.asarray(index, float)
    t = np.asarray(position, float)
    keep = np.ones(k.size, bool)
    slope = period
    for _ in range(3):
        if keep.sum() < 3:
            break
        slope, icpt = _numeric.line_fit(k[keep], t[keep])
        r = t - (slope * k + icpt)
        mad = 1.4826 * _numeric.median(np.abs(r[keep] - _numeric.median(r[keep]))) + 1e-9
        keep = np.abs(r) <= 4 * mad + 0.5
    return float(slope)
