"""Fault detection as a calibrated test: is there a bearing fault at all, at a stated false-alarm rate?

A localised fault makes an impact (a force step) at every roller passage; the impacts excite the
structure's resonances far above the fault frequency, and the energy in such a band is modulated
at the fault frequency (Randall & Antoni, MSSP 25 (2011) 485–520, Sec. 2 and 5). A healthy bearing
is not silent: the rollers passing through the load zone make a *varying-compliance* (VC)
vibration at the ball-pass frequency (Sawalhi & Randall, MSSP 22 (2008) 1924–1951), a strong
low-frequency periodic vibration at BPFO; in the 5-DOF model the rollers entering the load zone
also drive the resonances, so a quiet healthy record carries the BPFO comb in every band's squared
envelope. A significance test against noise alone cannot be the decision: on a quiet healthy
record it is arbitrarily significant. Here a comb is called only when three statistics of the
strongest band all exceed their null quantile at the false-alarm probability ``α``:

* ``S`` — noise significance. In every band of the kurtogram tree whose lower edge is above
  ``f_vc = min_order · BPFO`` (the VC region itself is not searched), the comb's Fisher-combined
  noise-only score ``S = −log10 p`` (:func:`diagnostics.faults.harmonic_evidence`: SES bins of
  Gaussian noise over their local median are Rayleigh). The band and frequency search make the
  record's largest ``S`` a maximum of many correlated tests; its null is
  ``P(S_max > s) = 1 − (1 − 10^(−s))^M`` with the effective number of tests ``M`` calibrated by
  Monte-Carlo on white and coloured Gaussian noise.
* ``Z_tot`` — modulated share of the record's power above ``f_vc``. ``A_h`` is the power of the SES line of
  harmonic ``h`` summed over its slip window (so a line smeared by speed fluctuation keeps its
  power), less the Rayleigh noise expectation ``med²/ln 2`` per bin, over the Hann ENBW, square
  rooted: an unbiased line amplitude (a band whose squared envelope is ``P·(1 + m cos 2πft)`` gives
  ``P·m``). ``Z_tot = (1/H) Σ_h A_h / σ²``, ``σ²`` the record's mean power above ``f_vc``, where
  the bands are read (content below it — sensor drift, an ICP settling transient, cable motion,
  shaft lines — carries no bearing impacts; counted in ``σ²``, a 2 Hz wander of 3× the vibration's
  RMS hid the spalls of HIT-SM MFS OR5_1200 and OR8_900). Null: Gaussian noise (white, coloured)
  with shaft harmonics and an amplitude-modulated gear mesh.
* ``Z_vc`` — modulated power against the VC vibration: ``(1/H) Σ_h A_h / P_vc``, ``P_vc`` the
  *velocity-weighted* power of the first lines ``k·BPFO``, ``k ≤ 6``, of the raw spectrum
  (``Σ_k P_k/k²``, noise removed without bias: :func:`_vc_power`). Why velocity: in the 5-DOF
  model a healthy bearing's bursts are the contact onsets of the rollers entering the load zone,
  ``F = K·δ^1.5`` with ``δ`` growing at the roller's approach velocity ``v``, whose spectrum
  ``K·Γ(2.5)·v^1.5·ω^−2.5`` is set by that velocity; the ring's VC velocity is its measurable part.
  A healthy bearing's modulation is driven by its own VC, so ``Z_vc`` is bounded on healthy
  bearings whatever the noise; a spall adds impacts without a matching VC line. A long spall
  adds its own displacement train to those lines (acceleration power growing as ``k⁴`` up to
  ``k ≈ 1/(BPFO·T)``); the ``1/k²`` weight counts it less than the plain acceleration power of
  ``k ≤ 3`` did (the first design, under which the real HIT-SM 8° spalls scored below the
  healthy quantile; the weight and the line count were chosen by measurement, see the README).
  Null: simulated healthy bearings (width 0) over bearing, speed, load, resonance, rate, length,
  slip and SNR (noise-free included), with and without shaft and gear-mesh lines; the stored
  quantile at exceedance ``α`` is that of ``Z_vc`` over the healthy records that also pass ``S``
  and ``Z_tot`` at ``α`` (the others count as 0), so the three parts together call at most a
  fraction ``α`` of them faulty.

The p-value of a comb is the largest of the three (an intersection–union test: the false-alarm
probability is at most ``α`` under each null). The reported ``fault_statistic`` is the smallest of
the three statistic-to-threshold ratios (≥ 1: detected), so its threshold is 1. The stored null
table (:mod:`diagnostics.detection_null`) is regenerated, seeded, by
``bench/calibrate_detection.py``; the real healthy recordings are the check, not the calibration.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from diagnostics import _fft, _numeric
from diagnostics.faults import hann_inner, harmonic_scores_rows
from diagnostics.kurtogram import BandSpectra, _check_levels, _filter_bank, ses_bins
from spall_core.errors import ParameterError

__all__ = [
    "CombEvidence",
    "Detection",
    "DetectionSettings",
    "comb_columns",
    "comb_statistics",
    "detect_fault",
]


@dataclass(frozen=True, kw_only=True)
class DetectionSettings:
    """Settings of the detection test (defaults: the ones the stored null table was calibrated with).

    Attributes
    ----------
    false_alarm : float in [0.003, 0.5]
        Per-record false-alarm probability of the decision (default 1 %); the stored healthy
        quantiles reach 0.3 %.
    n_harmonics : int in [2, 10]
        Harmonics ``h·f`` combined (the calibration used 3).
    slip_tolerance : float in [0, 0.1]
        Relative search half-width of each harmonic (the calibration used 0.02).
    min_order : float in [5, 200]
        ``f_vc = min_order · BPFO``: bands below it are not searched (the calibration used 15).
    vc_harmonics : int in [1, 20]
        The VC vibration's power ``P_vc`` is the velocity-weighted power (``Σ P_k/k²``) of the lines
        ``k·BPFO``, ``k ≤ vc_harmonics`` (the calibration used 6).
    vc_test : bool
        Apply the ``Z_vc`` part (against simulated healthy bearings; default on). Off, the decision
        is ``S`` and ``Z_tot`` only: it then calls most of the simulator's healthy bearings faulty
        (their varying compliance drives the resonances with BPFO-periodic bursts that pass
        ``S`` and ``Z_tot``; 74 of the honesty set's 90); on the shared real healthy recordings
        (CWRU 97, HIT-SM Normal ×3) ``S`` and ``Z_tot`` already say "none". See the README's
        detection section for the measured rates.
    """

    false_alarm: float = 0.01
    n_harmonics: int = 3
    slip_tolerance: float = 0.02
    min_order: float = 15.0
    vc_harmonics: int = 6
    vc_test: bool = True

    def __post_init__(self):
        if not (isinstance(self.false_alarm, int | float) and 0.003 <= self.false_alarm <= 0.5):
            raise ParameterError(
                f"false_alarm={self.false_alarm!r} must be in [0.003, 0.5] (a probability per record; "
                "0.01 is the default; smaller values need a larger calibration, bench/calibrate_detection.py)"
            )
        if isinstance(self.n_harmonics, bool) or not isinstance(self.n_harmonics, int) or not (
            2 <= self.n_harmonics <= 10
        ):
            raise ParameterError(
                f"n_harmonics={self.n_harmonics!r} must be an int in [2, 10] (3 is the default)")
        if not (isinstance(self.slip_tolerance, int | float) and 0.0 <= self.slip_tolerance <= 0.1):
            raise ParameterError(
                f"slip_tolerance={self.slip_tolerance!r} must be in [0, 0.1] (0.02 is the default)")
        if isinstance(self.vc_harmonics, bool) or not isinstance(self.vc_harmonics, int) or not (
            1 <= self.vc_harmonics <= 20
        ):
            raise ParameterError(
                f"vc_harmonics={self.vc_harmonics!r} must be an int in [1, 20] (3 is the default)")
        if not isinstance(self.vc_test, bool):
            raise ParameterError(f"vc_test={self.vc_test!r} must be True or False")
        if not (isinstance(self.min_order, int | float) and 5.0 <= self.min_order <= 200.0):
            raise ParameterError(f"min_order={self.min_order!r} must be in [5, 200] (15 is the default)")

    def to_dict(self) -> dict:
        return {k: getattr(self, k) for k in ("false_alarm", "n_harmonics", "slip_tolerance", "min_order",
                                              "vc_harmonics", "vc_test")}


@dataclass(frozen=True, kw_only=True)
class CombEvidence:
    """The strongest evidence for one fault comb over the searched bands.

    Attributes
    ----------
    fault_type : str
    frequency_hz : float
        Nominal comb frequency searched, Hz.
    score : float
        ``S``: the largest noise-only score (−log10 p) over the bands.
    effect_total : float
        ``Z_tot``: the largest modulated share of the record's power above ``f_vc`` over the bands.
    effect_vc : float
        ``Z_vc``: the same modulated power over the velocity-weighted VC line power.
    band_hz : (float, float) or None
        Band of the largest modulated power.
    n_bands : int
        Bands searched (0: no band above ``f_vc`` holds the comb).
    """

    fault_type: str
    frequency_hz: float
    score: float
    effect_total: float
    effect_vc: float
    band_hz: tuple | None
    n_bands: int

    def to_dict(self) -> dict:
        return {
            "fault_type": self.fault_type,
            "frequency_hz": self.frequency_hz,
            "score": self.score,
            "effect_total": self.effect_total,
            "effect_vc": self.effect_vc,
            "band_hz": None if self.band_hz is None else list(self.band_hz),
            "n_bands": self.n_bands,
        }


def _periodogram(xc):
    """One-sided Hann periodogram scaled so its sum is ≈ ``mean(xc²)``."""
    n = xc.size
    win, win_energy = _hann(n) if n <= HANN_CACHE_MAX else _hann.__wrapped__(n)
    p = np.abs(_fft.rfft(xc * win)) ** 2
    return p * (2.0 / (n * win_energy))


#: Periodogram windows up to this length are cached (a long record's, up to its length, are not kept).
HANN_CACHE_MAX = 1 << 18


@functools.lru_cache(maxsize=8)
def _hann(n):
    """``np.hanning(n)`` and ``np.sum(np.hanning(n)**2)``, read-only: the same few record lengths recur
    on every record of a machine (the window's cosines were ~0.1 ms of an 8192-point record)."""
    win = np.hanning(n)
    win.setflags(write=False)
    return win, np.sum(win**2)


def _vc_power(p, df, f_vc_hz, f_max, slip_tolerance):
    """Velocity-weighted power of the varying-compliance lines ``k·f_vc_hz < f_max`` of ``p``.

    ``P_vc = Σ_k (P_k − n_k·floor) / k²``: the power ``P_k`` of line ``k`` summed over its slip
    window (± slip·k·f + 2 bins, ``n_k`` bins) less the noise it holds, weighted by ``1/k²`` — the VC
    *velocity* power expressed as an acceleration at ``f_vc_hz``. ``floor`` is the mean noise power
    per bin, ``median/ln 2`` of the bins below ``f_max`` outside the line windows (a Gaussian-noise
    periodogram bin is exponential, whose median is ``ln 2`` times its mean): the estimate is
    unbiased in noise, lines are not clipped one by one (that biased it upwards at low SNR). It is
    bounded below by a tenth of its noise standard error ``floor·√(Σ n_k/k⁴)``, so a record without
    lines does not divide by zero.
    """
    k_max = max(2, min(int(f_max / df), p.size - 1))
    windows = []
    for k in range(1, int(f_max / f_vc_hz) + 1):
        fk = k * f_vc_hz
        half = slip_tolerance * fk + 2 * df
        a, b = max(math.floor((fk - half) / df), 1), min(math.ceil((fk + half) / df), p.size - 1)
        windows.append((k, a, b))
    # the floor from the bins between the line windows (lines in the median would raise it)
    between = np.ones(k_max, bool)
    between[0] = False
    for _k, a, b in windows:
        between[a : b + 1] = False
    ref = p[:k_max][between] if between.sum() >= 8 else p[1:k_max]
    floor = float(_numeric.median(ref)) / math.log(2.0)
    c = np.concatenate([[0.0], np.cumsum(p)])
    total, var = 0.0, 0.0
    for k, a, b in windows:
        total += (c[b + 1] - c[a] - (b - a + 1) * floor) / k**2
        var += (b - a + 1) * floor**2 / k**4
    return max(total, 0.1 * math.sqrt(var))


#: SES elements :func:`comb_statistics` evaluates at once (consecutive blocks of bands are joined
#: up to this size, each padded only to the widest SES among them).
COMB_BLOCK = 1 << 21


def _groups(sess):
    """Consecutive runs of the SES blocks ``sess`` whose padded matrix stays within :data:`COMB_BLOCK`."""
    group, rows, width = [], 0, 0
    for a in sess:
        r, w = rows + a.shape[0], max(width, a.shape[1])
        if group and r * w > COMB_BLOCK:
            yield group
            group, r, w = [], a.shape[0], a.shape[1]
        group.append(a)
        rows, width = r, w
    if group:
        yield group


def _comb_block(ses, df, f0s, n_h, s, max_hz):
    """(available, score, line amplitude) of every comb in a block of band SES rows, zero beyond each
    band's own bins (:func:`comb_statistics`)."""
    # harmonic_evidence's numbers, each line read only in the bands that can use it (the others are
    # unavailable whatever their bins; a usable line lies below (cols - 2) bins, so the cap changes none)
    cap = np.minimum(max_hz, (ses.shape[1] - 2) * df)
    [(score, available, ratio, peak_index)] = harmonic_scores_rows(
        [ses], df, f0s, n_harmonics=n_h, slip_tolerance=s.slip_tolerance, native_df_hz=df, max_hz_rows=[cap],
        details=True)
    ratio = np.nan_to_num(ratio, nan=0.0)  # (bands, types, H)
    rows = ses.shape[0]
    peak = np.take_along_axis(ses, peak_index.reshape(rows, -1), axis=-1).reshape(ratio.shape)
    med = np.where(ratio > 0, peak / np.where(ratio > 0, ratio, 1.0), 0.0)
    # line power over the slip window, less the Rayleigh noise expectation med²/ln 2 per bin,
    # over the Hann ENBW (1.5 bins): an unbiased line amplitude, smeared lines included
    c2 = np.concatenate([np.zeros((rows, 1)), np.cumsum(ses**2, axis=-1)], axis=-1)
    amp = np.zeros(ratio.shape)
    for j, f0 in enumerate(f0s):
        for h in range(n_h):
            fh = (h + 1) * f0
            half = s.slip_tolerance * fh + df
            a = max(math.floor((fh - half) / df), 1)
            b = min(math.ceil((fh + half) / df), ses.shape[1] - 1)
            if a >= ses.shape[1]:  # beyond these bands' bins: a line none of them can use
                continue
            e2w = c2[:, b + 1] - c2[:, a] - (b - a + 1) * med[:, j, h] ** 2 / math.log(2.0)
            amp[:, j, h] = np.sqrt(np.maximum(e2w, 0.0) / 1.5)
    return available, score, amp


def comb_columns(fs, n, fault_frequencies_hz: dict, *, settings: DetectionSettings | None = None) -> int:
    """SES bins (from 0) :func:`comb_statistics` reads in a band of an ``n``-sample record: up to the
    top harmonic's background window (the rest of a band's SES is never read)."""
    s = DetectionSettings() if settings is None else settings
    df = fs / n
    f_top = float(max(fault_frequencies_hz.values()))
    top = s.n_harmonics * f_top * (1 + s.slip_tolerance) + max(0.5 * f_top, 12 * df) + 2 * df
    return math.ceil(top / df) + 6


def comb_statistics(x, fs, *, fault_frequencies_hz: dict, settings: DetectionSettings | None = None,
                    n_levels: int | None = None,
                    spectra: BandSpectra | None = None) -> dict[str, CombEvidence]:
    """``S``, ``Z_tot`` and ``Z_vc`` of every fault comb over the kurtogram bands above ``f_vc``.

    Parameters
    ----------
    x : ndarray, shape (n,)
        The raw record (validated upstream). Its level spectrum matters: do not pre-whiten it.
    fs : float
        Sampling rate, Hz.
    fault_frequencies_hz : dict[str, float]
        Nominal fault frequencies (``BearingGeometry.fault_frequencies_hz``); ``outer_race``
        (BPFO, the VC frequency) sets ``f_vc`` (without it, the highest frequency given).
    settings : DetectionSettings, optional
    n_levels : int, optional
        Kurtogram depth (default as :func:`diagnostics.kurtogram.fast_kurtogram`).
    spectra : BandSpectra, optional
        This record's bands as band selection computed them (:func:`diagnostics.kurtogram.band_spectra`);
        used when they hold the bins needed here, else the filter bank is run.

    Returns
    -------
    dict[str, CombEvidence]
        One entry per key of ``fault_frequencies_hz``.

    Notes
    -----
    Each band's complex envelope comes from the kurtogram's ideal filter bank (oversampled ×2 so
    the squared envelope is not aliased), scaled so ``mean(e²)`` is the band's power; its SES has
    a Hann window scaled to line amplitude. All bands share the grid ``fs/n`` and are evaluated
    as one padded matrix.
    """
    s = DetectionSettings() if settings is None else settings
    x = np.asarray(x, dtype=float)
    n = x.size
    n_levels = _check_levels(n_levels, n)
    df = fs / n
    xc = x - x.mean()
    power = float(np.mean(xc**2))
    kinds = list(fault_frequencies_hz)
    f0s = np.array([fault_frequencies_hz[k] for k in kinds], dtype=float)
    f_bpfo = float(fault_frequencies_hz.get("outer_race", f0s.max()))
    f_vc = s.min_order * f_bpfo
    n_h = s.n_harmonics
    empty = {k: CombEvidence(fault_type=k, frequency_hz=float(f), score=0.0, effect_total=0.0, effect_vc=0.0,
                             band_hz=None, n_bands=0) for k, f in zip(kinds, f0s, strict=True)}
    if power <= 0:
        return empty
    f_lines = min(f_vc, (s.vc_harmonics + 0.5) * f_bpfo)
    spectrum = _periodogram(xc)
    p_vc = _vc_power(spectrum, df, f_bpfo, f_lines, s.slip_tolerance)
    p_vc = max(p_vc, 1e-12 * power)
    # the share is of the power where the bands are read (above f_vc): content below it — sensor
    # drift, an ICP settling transient, shaft lines — carries no bearing impacts and must not dilute it
    power_read = max(float(spectrum[math.ceil(f_vc / df):].sum()), 1e-12 * power)
    max_cols = comb_columns(fs, n, fault_frequencies_hz, settings=s)
    los, his, sess = [], [], []

    def reads(lo, hi):  # the bands the statistics read: above f_vc, wide enough for the combs
        return (lo >= f_vc) & (hi - lo >= (n_h + 0.5) * f0s.min() / 0.9)

    if spectra is not None and spectra.serves(fs, n, n_levels, max_cols):
        # the bands band selection computed on this record (the same filter bank): their SES scaled
        # as below (the SES is linear in the squared envelope)
        for _level, lo, hi, _kurt, ses, m2 in spectra.rows:
            rows = reads(lo, hi)
            if not rows.any():
                continue
            los.append(lo[rows])
            his.append(hi[rows])
            sess.append(ses[rows, :max_cols] * (0.5 * (2.0 * m2 / n) ** 2))
    else:
        # the filter bank computes only the bands read
        for _level, lo, hi, env in _filter_bank(xc, fs, n_levels, oversample=2, keep=reads):
            m2 = env.shape[1]
            e2 = env.real**2 + env.imag**2
            # the filter bank's envelope is ifft(band bins, 2m): the band's analytic signal is
            # z = env·2m·2/n and its power |z|²/2, so this scale makes mean(e2) the band power
            e2 *= 0.5 * (2.0 * m2 / n) ** 2
            e2 -= e2.mean(axis=-1, keepdims=True)
            win, win_sum = hann_inner(m2)  # np.hanning(m2 + 2)[1:-1] and its sum, cached
            los.append(lo)
            his.append(hi)
            e2 *= win
            sess.append(ses_bins(e2, max_cols, n) * (2.0 / win_sum))
    if not los:
        return empty
    lo, hi = np.concatenate(los), np.concatenate(his)
    # each block of bands on its own SES bins (one matrix padded to the widest band's SES was
    # ~1.6 GB at 1e7 samples); a line any band can use lies inside that band's own bins, so every
    # score, amplitude and band is the same as from the padded matrix
    n_cols = max(a.shape[1] for a in sess)
    parts, r0 = [], 0
    for group in _groups(sess):
        rows = sum(a.shape[0] for a in group)
        ses = np.zeros((rows, min(n_cols, max(4, *(a.shape[1] for a in group)))))
        k = 0
        for a in group:
            ses[k : k + a.shape[0], : a.shape[1]] = a
            k += a.shape[0]
        parts.append(_comb_block(ses, df, f0s, n_h, s, 0.9 * (hi[r0 : r0 + rows] - lo[r0 : r0 + rows])))
        r0 += rows
    available = np.concatenate([p[0] for p in parts])
    score = np.concatenate([p[1] for p in parts])
    amp = np.concatenate([p[2] for p in parts])
    ev = {"available": available, "score": score}
    allowed = ev["available"].sum(axis=-1) >= n_h  # every harmonic inside the band
    mod = np.where(allowed, np.where(ev["available"], amp, 0.0).sum(axis=-1) / n_h, 0.0)
    sc = np.where(allowed, ev["score"], 0.0)
    best = np.argmax(mod, axis=0)
    out = {}
    for j, k in enumerate(kinds):
        i = int(best[j])
        ok = mod[i, j] > 0
        out[k] = CombEvidence(
            fault_type=k, frequency_hz=float(f0s[j]), score=float(sc[:, j].max()),
            effect_total=float(mod[i, j] / power_read), effect_vc=float(mod[i, j] / p_vc),
            band_hz=(float(lo[i]), float(hi[i])) if ok else None, n_bands=int(allowed[:, j].sum()),
        )
    return out


def _null():
    # imported lazily: the table is regenerated by bench/calibrate_detection.py, which imports this
    # module to compute the statistics it stores
    from diagnostics import detection_null

    return detection_null


def noise_p_value(score: float, fault_type: str) -> float:
    """``P(S_max > score)`` under stationary Gaussian noise, the band and frequency search included.

    ``1 − (1 − 10^(−S))^M`` with ``M`` the effective number of independent tests of the search,
    calibrated by Monte-Carlo (:mod:`diagnostics.detection_null`, ``NOISE_TESTS``).
    """
    m = float(_null().NOISE_TESTS[fault_type])
    q = 10.0 ** (-max(float(score), 0.0))
    return float(-np.expm1(m * np.log1p(-min(q, 1.0 - 1e-16)))) if q > 1e-12 else min(1.0, m * q)


def _quantile_table(name: str, fault_type: str):
    tab = _null()
    return (np.asarray(tab.EXCEEDANCE, float), np.asarray(getattr(tab, name)[fault_type], float),
            int(getattr(tab, name + "_N")))


def quantile_p_value(value: float, name: str, fault_type: str) -> float:
    """Exceedance probability of ``value`` in the stored Monte-Carlo null ``name`` (log10 quantiles).

    Interpolated (log10 value against log exceedance); beyond the largest stored quantile it is
    the bound ``1/(N + 1)`` of that calibration, below the smallest it is 1.
    """
    exc, q, n = _quantile_table(name, fault_type)
    lz = math.log10(value) if value > 0 else -math.inf
    if lz <= q[0]:
        return 1.0
    if lz >= q[-1]:
        return float(min(exc[-1], 1.0 / (n + 1)))
    return float(10 ** np.interp(lz, q, np.log10(exc)))


def quantile_threshold(name: str, fault_type: str, false_alarm: float) -> float:
    """The ``1 − false_alarm`` quantile of the stored null ``name`` (a value, not its log)."""
    exc, q, _ = _quantile_table(name, fault_type)
    return float(10 ** np.interp(math.log10(false_alarm), np.log10(exc[::-1]), q[::-1]))


def score_threshold(fault_type: str, false_alarm: float) -> float:
    """Noise score ``S`` whose search-corrected p-value equals ``false_alarm``."""
    m = float(_null().NOISE_TESTS[fault_type])
    return float(-math.log10(-math.expm1(math.log1p(-false_alarm) / m)))


@dataclass(frozen=True, kw_only=True)
class Detection:
    """Result of :func:`detect_fault`.

    Attributes
    ----------
    combs : dict[str, CombEvidence]
    p_values : dict[str, float]
        ``max(p_S, p_Ztot, p_Zvc)`` per type: the false-alarm probability of calling it.
    thresholds : dict[str, dict[str, float]]
        ``{"score": S*, "effect_total": Z_tot*, "effect_vc": Z_vc*}`` per type at ``false_alarm``.
    statistics : dict[str, float]
        ``min(S/S*, Z_tot/Z_tot*, Z_vc/Z_vc*)`` per type (≥ 1: every part rejects its null).
    detected : tuple[str, ...]
        Types whose statistic exceeds 1, strongest first.
    strongest : str
        The type with the largest statistic (the candidate named when nothing is detected).
    false_alarm : float
    settings : DetectionSettings
    """

    combs: dict
    p_values: dict
    thresholds: dict
    statistics: dict
    detected: tuple
    strongest: str
    false_alarm: float
    settings: DetectionSettings = field(default_factory=DetectionSettings)

    def is_detected(self, fault_type: str) -> bool:
        return fault_type in self.detected

    def note(self, fault_type: str | None = None) -> str:
        """``"strongest candidate: outer race at 75.7 Hz, p = 0.2; not significant …"``."""
        k = self.strongest if fault_type is None else fault_type
        c = self.combs[k]
        return (f"strongest candidate: {k.replace('_', ' ')} at {c.frequency_hz:.1f} Hz, "
                f"p = {self.p_values[k]:.2g}; not significant at the {self.false_alarm:g} false-alarm level "
                f"(statistic {self.statistics[k]:.2f} < 1: {self._binding(k)})")

    def _binding(self, k) -> str:
        c, t = self.combs[k], self.thresholds[k]
        parts = {"noise significance S": (c.score, t["score"]),
                 "modulated share of the record's power above the VC region": (c.effect_total,
                                                                              t["effect_total"])}
        if self.settings.vc_test:
            parts["modulated power over the varying-compliance velocity lines"] = (c.effect_vc,
                                                                                 t["effect_vc"])
        name, (v, thr) = min(parts.items(), key=lambda it: it[1][0] / it[1][1])
        return f"{name} {v:.3g} against {thr:.3g}"

    def to_dict(self) -> dict:
        return {
            "combs": {k: c.to_dict() for k, c in self.combs.items()},
            "p_values": dict(self.p_values),
            "thresholds": {k: dict(v) for k, v in self.thresholds.items()},
            "statistics": dict(self.statistics),
            "detected": list(self.detected),
            "strongest": self.strongest,
            "false_alarm": self.false_alarm,
            "settings": self.settings.to_dict(),
        }


def detect_fault(x, fs, *, fault_frequencies_hz: dict,
                 settings: DetectionSettings | None = None, spectra: BandSpectra | None = None) -> Detection:
    """Test every fault comb at the false-alarm probability ``settings.false_alarm`` per record.

    Parameters
    ----------
    x : ndarray, shape (n,)
        The raw (validated, not pre-whitened) record.
    fs : float
        Sampling rate, Hz.
    fault_frequencies_hz : dict[str, float]
        Nominal fault frequencies, keys among :data:`diagnostics.faults.FAULT_TYPES`.
    settings : DetectionSettings, optional
    spectra : BandSpectra, optional
        The record's bands already computed for band selection (see :func:`comb_statistics`).

    Returns
    -------
    Detection
        A type is detected when ``S``, ``Z_tot`` and ``Z_vc`` all exceed their thresholds
        (the module docstring gives the three nulls).
    """
    s = DetectionSettings() if settings is None else settings
    a = s.false_alarm
    combs = comb_statistics(x, fs, fault_frequencies_hz=fault_frequencies_hz, settings=s, spectra=spectra)
    p, thr, stat = {}, {}, {}
    for k, c in combs.items():
        thr[k] = {"score": score_threshold(k, a),
                  "effect_total": quantile_threshold("NOISE_LOG10_ZTOT", k, a),
                  "effect_vc": quantile_threshold("HEALTHY_LOG10_ZVC", k, a)}
        if c.n_bands == 0:
            p[k], stat[k] = 1.0, 0.0
            continue
        parts_p = [noise_p_value(c.score, k), quantile_p_value(c.effect_total, "NOISE_LOG10_ZTOT", k)]
        parts = [c.score / thr[k]["score"], c.effect_total / thr[k]["effect_total"]]
        if s.vc_test:
            parts_p.append(quantile_p_value(c.effect_vc, "HEALTHY_LOG10_ZVC", k))
            parts.append(c.effect_vc / thr[k]["effect_vc"])
        p[k], stat[k] = max(parts_p), min(parts)
    order = sorted(combs, key=lambda k: -stat[k])
    detected = tuple(k for k in order if stat[k] > 1.0)
    return Detection(combs=combs, p_values=p, thresholds=thr, statistics=stat, detected=detected,
                     strongest=order[0], false_alarm=float(a), settings=s)
