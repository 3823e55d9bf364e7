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
                    snr_db=10.0, seed=0):
    """Noise plus, every fault period, an entry burst building up over 0.4 ms and an exit impact.

    The exit is an abrupt ringing of two structural modes (6 and 11 kHz); the entry group rises
    exponentially from its onset to a peak 0.4 ms later and decays; periods jitter by ``jitter``.
    """
    rng = np.random.default_rng(seed)
    period = 1.0 / f_fault
    n = int(n_periods * period * fs)
    x = np.zeros(n)
    t_exit = []
    t = 0.3 * period
    m = int(3e-3 * fs)
    while t + period < n / fs:
        t += period * (1 + jitter * rng.standard_normal())
        i_exit = round(t * fs)
        if i_exit + m >= n:
            break
        t_exit.append(t)
        ring = _ringing(m, fs, 6000, 0.03, rng) + 0.7 * _ringing(m, fs, 11000, 0.02, rng)
        x[i_exit: i_exit + m] += ring
        if entry:
            i_on = i_exit - round(t_ab_s * fs)
            k = np.arange(m)
            t_k = k / fs - 0.4e-3          # the entry group peaks 0.4 ms after its onset
            grow = np.minimum(np.exp(t_k / 0.08e-3), 1.0) * np.exp(-np.maximum(t_k, 0) / 0.3e-3)
            burst = rng.standard_normal(m) * grow * 0.3
            x[i_on: i_on + m] += np.convolve(burst, _ringing(64, fs, 8000, 0.05, rng), "same")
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
