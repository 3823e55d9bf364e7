"""Fault detection as a calibrated test: is there a bearing fault at all, at a stated false-alarm rate?

A localised fault makes an impact (a force step) at every roller passage; the impacts excite the
structure's resonances far above the fault frequency, and the energy in such a band is modulated
at the fault frequency (Randall & Antoni, MSSP 25 (2011) 485–520, Sec. 2 and 5). A healthy bearing
is not silent: the rollers passing through the load zone make a *varying-compliance* vibration at
the ball-pass frequency (Sawalhi & Randall, MSSP 22 (2008) 1924–1951, Sec. 2) — a smooth, strong,
low-frequency periodic vibration, which is BPFO. Its harmonics, and the modes it drives, carry
the same BPFO comb in their squared envelope; only *how much* of the record's power sits in the
modulated high-frequency bursts tells the two apart. A significance test against noise alone
(how unlikely is the comb under stationary Gaussian noise) therefore cannot be the decision:
on a quiet healthy record it is arbitrarily significant. The test here has two parts.

1. **Noise part.** In every band of the kurtogram tree above ``min_order · f`` (the band where the
   varying-compliance response itself lives is not searched), the comb's noise-only score
   ``S = −log10 p_Fisher`` (:func:`diagnostics.faults.harmonic_evidence`: SES bins of Gaussian
   noise over the local median are Rayleigh, the harmonics Fisher-combined). The band and the
   frequency search (slip window, sub-bin grid) make the largest ``S`` of a record a maximum of
   many correlated tests; its null is ``P(S_max > s) = 1 − (1 − 10^(−s))^M`` with the effective
   number of tests ``M`` calibrated by Monte-Carlo on white and coloured Gaussian noise
   (:mod:`diagnostics.detection_table`).
2. **Healthy part.** The effect size ``Z = (1/H) Σ_h (A_h − m_h)₊ / σ²``: the SES line amplitude
   ``A_h`` of harmonic ``h`` in the band, less its local noise median ``m_h`` (the noise's own
   contribution), as a fraction of the record's mean power ``σ²`` — the share of the record's power
   that is modulated at the fault frequency in that band. Its null distribution (the largest
   ``Z`` over the allowed bands) is calibrated by Monte-Carlo on simulated healthy bearings
   (varying compliance, with and without noise, over speed, load, resonance, bearing, rate and
   length) and shaft/mesh harmonics; the threshold is its ``1 − α`` quantile.

A comb is detected when both parts reject at level ``α`` (an intersection–union test: the p-value is
the larger of the two, and the false-alarm probability per record is at most ``α`` under either
null). The fault statistic reported is ``Z`` of the strongest comb, with its threshold and p-value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.fft as sfft

from diagnostics.faults import harmonic_evidence
from diagnostics.kurtogram import _check_levels, _filter_bank
from spall.errors import ParameterError

__all__ = [
    "DetectionSettings",
    "CombEvidence",
    "Detection",
    "comb_statistics",
    "detect_fault",
]


@dataclass(frozen=True, kw_only=True)
class DetectionSettings:
    """Settings of the detection test (defaults: the ones the stored null table was calibrated with).

    Attributes
    ----------
    false_alarm : float in (0, 0.5]
        Per-record false-alarm probability of the decision (default 1 %).
    n_harmonics : int
        Harmonics ``h·f`` combined (the calibration used 3).
    slip_tolerance : float
        Relative search half-width of each harmonic (the calibration used 0.02).
    min_order : float
        Bands whose lower edge is below ``min_order · f`` are not searched: that is where the
        varying-compliance vibration and its directly forced response live.
    """

    false_alarm: float = 0.01
    n_harmonics: int = 3
    slip_tolerance: float = 0.02
    min_order: float = 20.0
    normalise: str = "low"

    def to_dict(self) -> dict:
        return {k: getattr(self, k) for k in ("false_alarm", "n_harmonics", "slip_tolerance", "min_order",
                                              "normalise")}

    def __post_init__(self):
        if not (isinstance(self.false_alarm, int | float) and 0.0 < self.false_alarm <= 0.5):
            raise ParameterError(
                f"false_alarm={self.false_alarm!r} must be in (0, 0.5] (a probability per record; 0.01 is "
                "the default)"
            )
        if isinstance(self.n_harmonics, bool) or not isinstance(self.n_harmonics, int) or not (
            2 <= self.n_harmonics <= 10
        ):
            raise ParameterError(f"n_harmonics={self.n_harmonics!r} must be an int in [2, 10] (3 is the default)")
        if not (isinstance(self.slip_tolerance, int | float) and 0.0 <= self.slip_tolerance <= 0.1):
            raise ParameterError(f"slip_tolerance={self.slip_tolerance!r} must be in [0, 0.1] (0.02 is the default)")
        if self.normalise not in ("low", "total"):
            raise ParameterError(f"normalise={self.normalise!r}; choose 'low' (the default) or 'total'")
        if not (isinstance(self.min_order, int | float) and 1.0 <= self.min_order <= 200.0):
            raise ParameterError(f"min_order={self.min_order!r} must be in [1, 200] (20 is the default)")


@dataclass(frozen=True, kw_only=True)
class CombEvidence:
    """The strongest evidence for one fault comb over the searched bands.

    Attributes
    ----------
    fault_type : str
    frequency_hz : float
        Nominal comb frequency searched, Hz.
    effect : float
        ``Z``: the largest modulated-power share over the bands (dimensionless, ≥ 0).
    effect_band_hz : (float, float) or None
        Band of that ``Z``.
    score : float
        ``S``: the largest noise-only score (−log10 p) over the bands.
    n_bands : int
        Bands searched (0: no band above ``min_order · f`` holds the comb).
    """

    fault_type: str
    frequency_hz: float
    effect: float
    effect_band_hz: tuple | None
    score: float
    n_bands: int

    def to_dict(self) -> dict:
        return {
            "fault_type": self.fault_type,
            "frequency_hz": self.frequency_hz,
            "effect": self.effect,
            "effect_band_hz": None if self.effect_band_hz is None else list(self.effect_band_hz),
            "score": self.score,
            "n_bands": self.n_bands,
        }


def _line_power(xc, fs, f_max):
    """Power of the discrete (periodic) content of ``xc`` below ``f_max``: the broadband floor removed.

    Hann-windowed periodogram bins in ``(0, f_max)`` less their median (the noise floor: lines are
    sparse, so the median is the floor's level), summed; in the units of ``mean(xc²)``.
    """
    n = xc.size
    win = np.hanning(n)
    p = np.abs(sfft.rfft(xc * win)) ** 2
    p *= 2.0 / (n * np.sum(win**2))  # one-sided: sum(p) ≈ mean(xc²)
    k = max(2, min(int(f_max * n / fs), p.size - 1))
    band = p[1:k]
    return float(np.sum(np.maximum(band - np.median(band), 0.0)))


def comb_statistics(x, fs, *, fault_frequencies_hz: dict, settings: DetectionSettings | None = None,
                    n_levels: int | None = None) -> dict[str, CombEvidence]:
    """``Z`` and ``S`` of every fault comb, maximised over the kurtogram bands above ``min_order · f``.

    Parameters
    ----------
    x : ndarray, shape (n,)
        The raw record (any unit; validated upstream). Its level spectrum matters: do not
        pre-whiten it.
    fs : float
        Sampling rate, Hz.
    fault_frequencies_hz : dict[str, float]
        Nominal fault frequencies (``BearingGeometry.fault_frequencies_hz``).
    settings : DetectionSettings, optional
    n_levels : int, optional
        Kurtogram depth (default as :func:`diagnostics.kurtogram.fast_kurtogram`).

    Returns
    -------
    dict[str, CombEvidence]
        One entry per key of ``fault_frequencies_hz``.

    Notes
    -----
    Each band's complex envelope comes from the same ideal filter bank as the kurtogram
    (oversampled ×2 so the squared envelope is not aliased), its SES from a Hann window scaled to
    line amplitude: a band whose squared envelope is ``P·(1 + m cos 2πft)`` gives a line of height
    ``P·m`` at ``f``. ``σ²`` is the record's mean power after removing the mean.
    """
    s = DetectionSettings() if settings is None else settings
    x = np.asarray(x, dtype=float)
    n = x.size
    # bands narrower than fs/2^5 add little (a resonance narrower than that still fills one) and
    # cost most of the time
    n_levels = _check_levels(n_levels, n)
    native_df = fs / n
    xc = x - x.mean()
    power = float(np.mean(xc**2))
    kinds = list(fault_frequencies_hz)
    f0s = np.array([fault_frequencies_hz[k] for k in kinds], dtype=float)
    if s.normalise == "low":
        low_power = np.array([_line_power(xc, fs, s.min_order * f) for f in f0s])
        low_power = np.maximum(low_power, 1e-12 * power)
    else:
        low_power = np.full(len(kinds), power)
    best_z = np.zeros(len(kinds))
    best_s = np.zeros(len(kinds))
    best_band: list = [None] * len(kinds)
    n_bands = np.zeros(len(kinds), dtype=int)
    n_h = s.n_harmonics
    if power <= 0:
        return {k: CombEvidence(fault_type=k, frequency_hz=float(f), effect=0.0, effect_band_hz=None, score=0.0,
                                n_bands=0) for k, f in zip(kinds, f0s, strict=True)}
    los, his, sess = [], [], []
    for _level, lo, hi, env in _filter_bank(xc, fs, n_levels, oversample=2):
        width = hi[0] - lo[0]
        ok_type = width >= (n_h + 0.5) * f0s / 0.9
        rows = lo >= s.min_order * f0s[ok_type].min() if ok_type.any() else np.zeros(lo.size, bool)
        if not rows.any():
            continue
        m2 = env.shape[1]
        e2 = env.real[rows] ** 2 + env.imag[rows] ** 2
        # the filter bank's envelope is ifft(band bins, 2m): the band's analytic signal is
        # z = env·2m·2/n and its power |z|²/2, so this scale makes mean(e2) the band power
        e2 *= 0.5 * (2.0 * m2 / n) ** 2
        e2 -= e2.mean(axis=-1, keepdims=True)
        win = np.hanning(m2 + 2)[1:-1]
        los.append(lo[rows])
        his.append(hi[rows])
        sess.append(np.abs(sfft.rfft(e2 * win, axis=-1)) * (2.0 / win.sum()))
    if los:
        # every band's SES is on the same grid fs/n: one padded matrix, one vectorised evaluation
        lo, hi = np.concatenate(los), np.concatenate(his)
        ses = np.zeros((lo.size, max(a.shape[1] for a in sess)))
        r0 = 0
        for a in sess:
            ses[r0 : r0 + a.shape[0], : a.shape[1]] = a
            r0 += a.shape[0]
        width = hi - lo
        ev = harmonic_evidence(ses, native_df, f0s, n_harmonics=n_h, slip_tolerance=s.slip_tolerance,
                               native_df_hz=native_df, max_hz=0.9 * width)
        ratio = np.nan_to_num(ev["ratio"], nan=0.0)  # (bands, types, H)
        peak = np.take_along_axis(ses, ev["peak_index"].reshape(lo.size, -1), axis=-1).reshape(ratio.shape)
        med = np.where(ratio > 0, peak / np.where(ratio > 0, ratio, 1.0), 0.0)
        # the line's height less the noise median under it: what the modulation adds to the noise
        excess = np.where(ev["available"], np.maximum(peak - med, 0.0), 0.0)
        z = excess.sum(axis=-1) / n_h / low_power[None, :]
        enough = ev["available"].sum(axis=-1) >= n_h
        allowed = (lo[:, None] >= s.min_order * f0s[None, :]) & enough
        z = np.where(allowed, z, 0.0)
        sc = np.where(allowed, ev["score"], 0.0)
        n_bands = allowed.sum(axis=0)
        i = np.argmax(z, axis=0)
        for j in range(len(kinds)):
            if z[i[j], j] > 0:
                best_z[j] = z[i[j], j]
                best_band[j] = (float(lo[i[j]]), float(hi[i[j]]))
        best_s = sc.max(axis=0)
    return {
        k: CombEvidence(fault_type=k, frequency_hz=float(f0s[j]), effect=float(best_z[j]),
                        effect_band_hz=best_band[j], score=float(best_s[j]), n_bands=int(n_bands[j]))
        for j, k in enumerate(kinds)
    }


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


def healthy_p_value(effect: float, fault_type: str) -> float:
    """``P(Z_max > effect)`` on healthy bearings (varying compliance, shaft and mesh lines, noise).

    Interpolated (log10 Z against log exceedance) in the stored Monte-Carlo quantiles; beyond the
    largest calibrated quantile the value is the bound ``1 / (N + 1)`` of that calibration.
    """
    tab = _null()
    exc = np.asarray(tab.HEALTHY_EXCEEDANCE, float)  # decreasing
    q = np.asarray(tab.HEALTHY_LOG10_Z[fault_type], float)  # increasing
    lz = math.log10(effect) if effect > 0 else -math.inf
    if lz <= q[0]:  # at or below the smallest calibrated value (exceedance 1)
        return 1.0
    if lz >= q[-1]:
        return float(1.0 / (tab.HEALTHY_N[fault_type] + 1))
    return float(10 ** np.interp(lz, q, np.log10(exc)))


def effect_threshold(fault_type: str, false_alarm: float) -> float:
    """Smallest ``Z`` whose healthy p-value is at most ``false_alarm`` (the effect part's threshold)."""
    tab = _null()
    exc = np.asarray(tab.HEALTHY_EXCEEDANCE, float)
    q = np.asarray(tab.HEALTHY_LOG10_Z[fault_type], float)
    if false_alarm >= exc[0]:
        return float(10 ** q[0])
    if false_alarm < exc[-1]:
        raise ParameterError(
            f"false_alarm={false_alarm:g} is below the smallest calibrated exceedance {exc[-1]:g} of the stored "
            "healthy null; recalibrate with more records (bench/calibrate_detection.py) or use a larger value"
        )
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
        ``max(p_noise, p_healthy)`` per type: the false-alarm probability of calling it.
    effect_thresholds, score_thresholds : dict[str, float]
        ``Z`` and ``S`` a type must exceed at ``false_alarm``.
    detected : tuple[str, ...]
        Types with ``p ≤ false_alarm``, strongest first.
    strongest : str
        Type with the smallest p-value (ties: the largest ``Z`` over its threshold).
    false_alarm : float
    settings : DetectionSettings
    """

    combs: dict
    p_values: dict
    effect_thresholds: dict
    score_thresholds: dict
    detected: tuple
    strongest: str
    false_alarm: float
    settings: DetectionSettings = field(default_factory=DetectionSettings)

    def is_detected(self, fault_type: str) -> bool:
        return fault_type in self.detected

    def note(self, fault_type: str | None = None) -> str:
        """``"strongest candidate: outer race at 75.7 Hz, p = 0.2; not significant"``-style text."""
        k = self.strongest if fault_type is None else fault_type
        c = self.combs[k]
        return (f"strongest candidate: {k.replace('_', ' ')} at {c.frequency_hz:.1f} Hz, "
                f"p = {self.p_values[k]:.2g}; not significant at the {self.false_alarm:g} false-alarm level "
                f"(modulated-power statistic {c.effect:.3g}, threshold {self.effect_thresholds[k]:.3g})")

    def to_dict(self) -> dict:
        return {
            "combs": {k: c.to_dict() for k, c in self.combs.items()},
            "p_values": dict(self.p_values),
            "effect_thresholds": dict(self.effect_thresholds),
            "score_thresholds": dict(self.score_thresholds),
            "detected": list(self.detected),
            "strongest": self.strongest,
            "false_alarm": self.false_alarm,
            "settings": self.settings.to_dict(),
        }


def detect_fault(x, fs, *, fault_frequencies_hz: dict, settings: DetectionSettings | None = None) -> Detection:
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

    Returns
    -------
    Detection
        A type is detected when ``Z > effect_threshold`` and ``S > score_threshold`` (both at
        ``false_alarm``), i.e. ``max(p_noise, p_healthy) ≤ false_alarm``.
    """
    s = DetectionSettings() if settings is None else settings
    combs = comb_statistics(x, fs, fault_frequencies_hz=fault_frequencies_hz, settings=s)
    p, zt, st = {}, {}, {}
    for k, c in combs.items():
        zt[k] = effect_threshold(k, s.false_alarm)
        st[k] = score_threshold(k, s.false_alarm)
        p[k] = 1.0 if c.n_bands == 0 else max(noise_p_value(c.score, k), healthy_p_value(c.effect, k))
    margin = {k: combs[k].effect / zt[k] for k in combs}
    order = sorted(combs, key=lambda k: (p[k], -margin[k]))
    detected = tuple(k for k in order if p[k] <= s.false_alarm and combs[k].effect > zt[k]
                     and combs[k].score > st[k])
    return Detection(combs=combs, p_values=p, effect_thresholds=zt, score_thresholds=st, detected=detected,
                     strongest=order[0], false_alarm=float(s.false_alarm), settings=s)
