"""The envelope event path (entry onset → exit impact) on synthetic resonance-dominated records."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from diagnostics.events.impacts import (
    FiniteBallMapping,
    ImpactSettings,
    candidate_bands,
    locate_impacts,
)


def _ringing(n, fs, f_hz, zeta, rng):
    t = np.arange(n) / fs
    return np.exp(-zeta * 2 * np.pi * f_hz * t) * np.sin(2 * np.pi * f_hz * t + rng.uniform(0, 2 * np.pi))


def passages_record(*, fs=51200.0, f_fault=50.0, t_ab_s=2e-3, n_periods=120, entry=True, jitter=0.01,
                    snr_db=10.0, seed=0, swell=0.0):
    """Noise plus, every fault period, an entry burst building up over 0.4 ms and an exit impact.

    The exit is an abrupt ringing of two structural modes (6 and 11 kHz); the entry group rises
    exponentially from its onset to a peak 0.4 ms later and decays; periods jitter by ``jitter``.
    ``swell`` > 0 adds, at the exit and at the entry, a lightly damped 1.5 kHz mode (ζ = 0.01): at
    the exit it is driven by a re-loading force that rises over 1 ms, so its envelope keeps growing
    for milliseconds after the strike (what a low structural mode does on a real machine).
    """
    rng = np.random.default_rng(seed)
    period = 1.0 / f_fault
    n = int(n_periods * period * fs)
    x = np.zeros(n)
    t_exit = []
    t = 0.3 * period
    m = int(3e-3 * fs)
    k = np.arange(m)
    low = _ringing(m, fs, 1500, 0.01, rng) if swell else None  # (the default records' draws unchanged)
    reload_rate = np.diff(np.r_[0.0, np.clip(k / (1e-3 * fs), 0.0, 1.0)]) * fs * 1e-3
    while t + period < n / fs:
        t += period * (1 + jitter * rng.standard_normal())
        i_exit = round(t * fs)
        if i_exit + m >= n:
            break
        t_exit.append(t)
        ring = _ringing(m, fs, 6000, 0.03, rng) + 0.7 * _ringing(m, fs, 11000, 0.02, rng)
        x[i_exit: i_exit + m] += ring
        if swell:
            x[i_exit: i_exit + m] += swell * np.convolve(reload_rate, low)[:m]
        if entry:
            i_on = i_exit - round(t_ab_s * fs)
            t_k = k / fs - 0.4e-3          # the entry group peaks 0.4 ms after its onset
            grow = np.minimum(np.exp(t_k / 0.08e-3), 1.0) * np.exp(-np.maximum(t_k, 0) / 0.3e-3)
            burst = rng.standard_normal(m) * grow * 0.3
            response = _ringing(64, fs, 8000, 0.05, rng)
            if swell:
                response = response + _ringing(64, fs, 1500, 0.02, rng)
            x[i_on: i_on + m] += np.convolve(burst, response, "same")
    sig_power = np.mean(x**2)
    x = x + rng.standard_normal(n) * np.sqrt(sig_power / 10 ** (snr_db / 10))
    return x, np.asarray(t_exit)


def test_interval_from_onset_to_impact():
    """The interval grows one for one with the true entry-to-exit time, and with the causal band
    filter's delay removed from the exit it is the true one within 0.3 ms: what remains is this
    record's entry burst, whose ringing ("same"-mode convolution) starts before its nominal onset,
    and the smoothing. (With the zero-phase filter the offset was up to 0.45 ms.)"""
    true = np.array([2e-3, 3e-3, 5e-3])
    measured = []
    for t_ab_s in true:
        x, _ = passages_record(t_ab_s=t_ab_s, seed=1)
        ev = locate_impacts(x, 51200.0, fault_frequency_hz=50.0)
        assert ev.detected and ev.separable, ev.reason
        lo, hi = ev.t_ab_ci_s
        assert lo <= ev.t_ab_s <= hi
        measured.append(ev.t_ab_s)
    offset = np.asarray(measured) - true
    assert np.all(np.abs(offset) < 0.3e-3)
    # differences: within 3 samples of the true differences
    assert np.ptp(offset) < 3 / 51200


def test_exit_timed_by_the_faster_bands_when_a_slow_mode_swells():
    """A lightly damped low mode driven by the re-loading peaks milliseconds after the strike, and
    the low bands it dominates lead the reading (the clearest): their exit peak would read the
    interval ~2× too long (5.85 ms for 3 ms with the lead band's own exit). The faster bands see the
    strike when it comes; the interval runs from the lead's entry onset to their exit."""
    x, t_exit = passages_record(t_ab_s=3e-3, seed=1, swell=0.2)
    ev = locate_impacts(x, 51200.0, fault_frequency_hz=50.0)
    assert ev.detected and ev.separable, ev.reason
    assert ev.band_hz[1] <= 4000            # a low band leads
    assert ev.exit_bands_hz and min(b[0] for b in ev.exit_bands_hz) > ev.band_hz[0]
    assert ev.t_ab_read_s > 4.5e-3          # what the lead band reads
    assert abs(ev.t_ab_s - 3e-3) < 0.3e-3
    lo, hi = ev.t_ab_ci_s
    assert lo <= ev.t_ab_s <= hi and hi < ev.t_ab_read_s
    # the passages' exits are the strikes, not the swell's peaks
    d = ev.t_exit_s[:, None] - t_exit[None, :]
    assert np.median(d[np.arange(d.shape[0]), np.abs(d).argmin(axis=1)]) < 0.3e-3


def test_no_faster_band_leaves_the_reading_alone():
    """Without a swell the record's faster bands see the exit where the lead does (or lead
    themselves): the estimate stays the bands' agreed interval."""
    x, _ = passages_record(t_ab_s=3e-3, seed=1)
    ev = locate_impacts(x, 51200.0, fault_frequency_hz=50.0)
    assert ev.separable
    if not ev.exit_bands_hz:
        assert ev.t_ab_s == ev.t_ab_read_s
    assert abs(ev.t_ab_s - 3e-3) < 0.3e-3


def test_causal_band_filter_delay():
    from diagnostics.events.impacts import _band_lag, _squared_envelope

    fs = 51200.0
    for band in [(1000.0, 2000.0), (4000.0, 8000.0), (8000.0, 16000.0)]:
        lag = _band_lag(fs, band, 1e-4)
        # an impulse's squared envelope peaks a fraction of a millisecond after it, later in narrow
        # low bands, and never before it (the filter is causal)
        assert 0 < lag < 2e-3 * fs
        x = np.zeros(4096)
        x[1000] = 1.0
        e = _squared_envelope(x, fs, band)
        # (the FFT-based Hilbert envelope leaks a little before it, far below the response)
        assert e[:900].max() < 1e-9 * e.max()
    assert _band_lag(fs, (1000.0, 2000.0), 1e-4) > _band_lag(fs, (8000.0, 16000.0), 1e-4)


def test_single_event_group_is_not_separable():
    x, _ = passages_record(entry=False, n_periods=60, seed=2)
    ev = locate_impacts(x, 51200.0, fault_frequency_hz=50.0, settings=ImpactSettings(n_bootstrap=20))
    assert ev.detected
    assert not ev.separable


def test_noise_only_detects_nothing():
    rng = np.random.default_rng(3)
    x = rng.standard_normal(51200 * 2)
    ev = locate_impacts(x, 51200.0, fault_frequency_hz=50.0)
    assert not ev.separable


def test_exit_times_follow_the_passages():
    x, t_exit = passages_record(t_ab_s=3e-3, n_periods=60, seed=4)
    ev = locate_impacts(x, 51200.0, fault_frequency_hz=50.0, settings=ImpactSettings(n_bootstrap=20))
    # every located exit lies within 0.3 ms of a true exit (the envelope peak lags the impact slightly)
    d = np.abs(ev.t_exit_s[:, None] - t_exit[None, :]).min(axis=1)
    assert np.median(d) < 0.3e-3


_QUICK = ImpactSettings(n_bootstrap=20)


@settings(max_examples=4, deadline=None, derandomize=True)
@given(gain=st.floats(1e-6, 1e6), shift=st.integers(0, 500))
def test_scale_and_shift_invariance(gain, shift):
    x, _ = passages_record(t_ab_s=3e-3, n_periods=40, seed=5)
    a = locate_impacts(x, 51200.0, fault_frequency_hz=50.0, settings=_QUICK)
    b = locate_impacts(gain * x[shift:], 51200.0, fault_frequency_hz=50.0, settings=_QUICK)
    assert b.t_ab_s == pytest.approx(a.t_ab_s, abs=3 / 51200)


def test_bands_lie_above_the_fault_comb_and_below_nyquist():
    for fs, f0 in [(12000.0, 107.0), (51200.0, 36.0), (15360.0, 75.6)]:
        for lo, hi in candidate_bands(fs, f0, ImpactSettings()):
            assert lo >= 20 * f0 and lo >= 1000.0
            assert hi <= 0.45 * fs + 1e-9


def test_settings_are_validated():
    from spall_core.errors import ParameterError

    for bad in (dict(smoothing_s=0.0), dict(max_band_fraction=0.6), dict(n_bootstrap=5), dict(seed=1.5),
                dict(agree_tolerance=float("nan"))):
        with pytest.raises(ParameterError, match=next(iter(bad))):
            ImpactSettings(**bad)
    with pytest.raises(ParameterError, match="approach_max_m"):
        FiniteBallMapping(approach_max_m=-1.0)


def test_too_few_passages_is_a_signal_error():
    from spall_core.errors import SignalError

    x, _ = passages_record(t_ab_s=3e-3, n_periods=8, seed=6)
    with pytest.raises(SignalError, match="passages"):
        locate_impacts(x, 51200.0, fault_frequency_hz=50.0)


def test_finite_ball_mapping_reference_values():
    m = FiniteBallMapping(approach_max_m=10e-6, drop_max_m=100e-6)
    lo, hi = m.offsets_m(3.97e-3)
    # a = sqrt(r δ0) for r = 3.97 mm, δ0 = 10 µm; the trailing edge meets a ball dropped 100 µm
    # sqrt(2 r h) = 0.891 mm before the edge
    a = np.sqrt(3.97e-3 * 10e-6)
    assert lo == pytest.approx(-a)
    assert hi == pytest.approx(np.sqrt(2 * 3.97e-3 * 100e-6) - a)
    assert hi + a == pytest.approx(0.8912e-3, rel=1e-3)
    # the drop is at least the approach: a ball that unloads leaves the load path that far
    _, hi2 = FiniteBallMapping(approach_max_m=10e-6, drop_max_m=1e-6).offsets_m(3.97e-3)
    assert hi2 == pytest.approx(np.sqrt(2 * 3.97e-3 * 10e-6) - a)
    phi, (plo, phi_hi) = m.extent_rad(2e-3, (1.9e-3, 2.1e-3), cage_speed_rad_s=50.0, ball_radius_m=3.97e-3,
                                  raceway_diameter_m=0.04698)
    assert plo < phi < phi_hi
    assert phi == pytest.approx(0.1 + (hi + lo) / 2 / (0.04698 / 2))


# --- the two-event test on synthetic averaged passages --------------------------------------------

_FS = 51200.0
_BAND = (10000.0, 20480.0)   # 1/B below the 0.1 ms smoothing: the level's cells are the smoothing's


def _passage_stack(rng, events, *, n_pass=60, n=1024, tau=40.0):
    """Squared envelopes of ``n_pass`` passages: unit exponential background plus, per event
    ``(sample, power)``, an exponentially decaying burst with exponential (speckle) spread."""
    t = np.arange(n)
    w = rng.exponential(1.0, (n_pass, n))
    for t0, a in events:
        shape = np.where(t >= t0, a * np.exp(-(t - t0) / tau), 0.0)
        w += shape[None, :] * rng.exponential(1.0, (n_pass, n))
    return w


def _read(w, settings=None, se_scale=1.0):
    from diagnostics.events.impacts import _level_se, _read_band

    s = ImpactSettings() if settings is None else settings
    return _read_band(w.mean(axis=0), _FS, _BAND, s, se_scale * _level_se(w, _FS, s))


def test_separation_threshold_reference_value():
    from scipy.special import ndtri

    from diagnostics.events.impacts import _separation_z

    # cells of max(1/B, smoothing) = 5.12 samples: m = 200 in 1024 samples; alpha/2 over m
    assert _separation_z(1024, _FS, _BAND, ImpactSettings()) == pytest.approx(4.0556, abs=1e-4)
    assert _separation_z(1024, _FS, _BAND, ImpactSettings()) == pytest.approx(ndtri(1 - 0.01 / 400))


def test_one_event_is_not_separated_two_events_are():
    rng = np.random.default_rng(11)
    one = _read(_passage_stack(rng, [(700, 1000.0)]))
    assert one.valid and not one.separated and one.entry_contrast_db == 0.0
    two = _read(_passage_stack(rng, [(500, 100.0), (700, 1000.0)]))
    assert two.valid and two.separated
    # entry onset at 500, exit peak at 700 (this band's causal delay is under 2 samples)
    assert abs(two.interval - 200) <= 2
    # the entry's burst stands ~20 dB over the unit background (less the smoothing's loss)
    assert 16.0 < two.entry_contrast_db < 21.0
    assert two.valley_z > two.separation_z and two.valley_db >= ImpactSettings().min_valley_db


def test_background_bump_before_the_entry_is_not_the_entry():
    """A weak bump early in the gap (4 dB, far from the passage's core) is the background's own
    structure: the entry is the event group that reaches the core."""
    rng = np.random.default_rng(12)
    r = _read(_passage_stack(rng, [(150, 1.5), (500, 100.0), (700, 1000.0)]))
    assert r.separated and abs(r.interval - 200) <= 2


def test_two_event_false_positive_rate_is_within_its_level():
    """On one-event passages (the null), with the dB floor of the valley switched off so that only
    the statistic decides, the share read as two events stays within alpha = 1 % (binomial bound
    over 150 records); with the passage average's spread understated tenfold it does not: the
    statistic's spread is what holds the rate."""
    s = ImpactSettings(min_valley_db=1e-3)
    rng = np.random.default_rng(13)
    stacks = [_passage_stack(rng, [(350, 1000.0)], n=512) for _ in range(150)]
    fp = sum(_read(w, s).separated for w in stacks)
    assert fp <= 5   # alpha·150 = 1.5; P(X > 5 | p = 0.01) < 0.5 %
    fp_lax = sum(_read(w, s, se_scale=0.1).separated for w in stacks)
    assert fp_lax > 5


def test_a_width_beyond_the_ball_is_outside_the_model():
    from dataclasses import replace

    from diagnostics.width import estimate_width_from_impacts

    x, _ = passages_record(t_ab_s=3e-3, n_periods=60, seed=7)
    ev = locate_impacts(x, 51200.0, fault_frequency_hz=50.0, settings=_QUICK)
    assert ev.separable, ev.reason
    w = estimate_width_from_impacts(ev, bearing="6205", fault_frequency_hz=50.0)
    assert w.width_m is not None and w.width_m < 7.94e-3
    # 6205 at a 50 Hz outer-race rate: v = wc·D/2 ≈ 0.82 m/s; 11 ms ≈ 9 mm > the 7.94 mm ball
    far = replace(ev, t_ab_s=11e-3, t_ab_ci_s=(10.9e-3, 11.1e-3), echo=None)  # the onset reading alone
    w = estimate_width_from_impacts(far, bearing="6205", fault_frequency_hz=50.0)
    assert w.width_m is None and w.verdict_code == "no_width"
    assert [r.code for r in w.reasons] == ["model_misfit"]
    assert w.reasons[0].limit == pytest.approx(7.94e-3, rel=1e-3)


def test_exit_rise_widens_only_the_lower_side():
    m = FiniteBallMapping()
    kw = dict(cage_speed_rad_s=50.0, ball_radius_m=3.97e-3, raceway_diameter_m=0.04698)
    phi, (_, hi) = m.extent_rad(2e-3, (1.9e-3, 2.1e-3), **kw)
    phi2, (lo2, hi2) = m.extent_rad(2e-3, (1.9e-3, 2.1e-3), exit_rise_s=0.2e-3, **kw)
    a, b = m.offsets_m(3.97e-3)
    half = (b - a) / 2 / (0.04698 / 2)
    assert phi2 == phi and hi2 == hi
    assert lo2 == pytest.approx(phi - np.hypot(50.0 * 0.1e-3, half + 50.0 * 0.2e-3))


def test_an_exit_that_the_faster_bands_see_at_the_entry_is_a_swell():
    """The exit impact is the fastest bands' strongest event; where a faster band's strongest
    event sits at the claimed entry instead, the carrying band's later peak is its own mode swelling
    after one event (reference: positions in samples, the fast band's timing resolution its rise time,
    1/8 kHz + 0.1 ms = 11.5 samples at 51.2 kHz)."""
    from diagnostics.events.impacts import BandReading, _exit_is_a_swell

    fs, n, t_ab = 51200.0, 1024, 60.0
    s = ImpactSettings()

    def reading(band, exit_, dyn=25.0, lag=10):
        return BandReading(band_hz=band, dynamic_range_db=dyn, onset=exit_ - lag - int(t_ab), exit=exit_,
                           rise_s=1 / (band[1] - band[0]) + s.smoothing_s, lag=lag)

    carrying = reading((2000.0, 4000.0), 500)          # exit at 490, entry at 430
    bands = [carrying.band_hz]

    def swell(other):
        readings = [carrying, other]
        return _exit_is_a_swell(readings, [*bands, other.band_hz], [0], carrying, t_ab, n, fs, s)

    assert swell(reading((8000.0, 16000.0), 440))                    # fast band peaks at the entry
    assert not swell(reading((8000.0, 16000.0), 500))                # ... at the exit: an impact
    assert not swell(reading((8000.0, 16000.0), 440, dyn=5.0))       # too weak to speak
    assert swell(reading((3000.0, 6000.0), 440))                     # overlapping but faster
    assert not swell(reading((2000.0, 8000.0), 440))                 # not above the carrier's band
    assert swell(reading((8000.0, 16000.0), 440 + n))                # positions are circular
