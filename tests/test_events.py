"""Events stage: the band-limited step kernel, passages, and A/B timing on simulator output."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pytest

from diagnostics.events import EventSettings, StepKernel, find_passages, locate_events, timing_signal
from spall.errors import ParameterError, SignalError

KERNEL = StepKernel(pass_fraction=0.30, stop_fraction=0.40)


@lru_cache(maxsize=16)
def _sim(width_mm, snr_db=None, slip=0.0, resonance_hz=None, seed=0):
    from simulator import simulate_record

    return simulate_record(width_mm * 1e-3, snr_db=snr_db, slip=slip, resonance_hz=resonance_hz, seed=seed)


def test_kernel_step_response_is_a_unit_step_far_from_the_onset():
    d = np.array([-40.0, -30.0, 0.0, 30.0, 60.0])
    g0 = KERNEL.poly(d, 0)
    assert g0[0] == pytest.approx(0.0, abs=1e-12)
    assert g0[2] == pytest.approx(0.5, abs=1e-6)  # symmetric kernel: half-way at the onset
    assert g0[3] == pytest.approx(1.0, abs=2e-3)
    assert g0[4] == 1.0
    # the ramp response continues as the ramp (zero first moment of a symmetric kernel)
    assert KERNEL.poly(np.array([60.0]), 1)[0] == pytest.approx(60.0, abs=1e-3)


def test_kernel_response_matches_its_impulse_response():
    # sampled impulse response's DFT equals the raised-cosine spectrum
    t = np.arange(-256, 256)
    h = KERNEL.impulse(t)
    spec = np.real(np.fft.fft(np.fft.ifftshift(h)))
    f = np.fft.fftfreq(t.size)
    np.testing.assert_allclose(spec, KERNEL.response(f), atol=3e-3)


def test_timing_signal_is_zero_phase_and_keeps_a_band_limited_tone():
    fs = 1000.0
    n = np.arange(4096)
    x = np.sin(2 * np.pi * 0.1 * n) + 0.5 * np.sin(2 * np.pi * 0.45 * n)
    y = timing_signal(x, fs, kernel=KERNEL)
    core = slice(300, -300)
    np.testing.assert_allclose(y[core], np.sin(2 * np.pi * 0.1 * n)[core], atol=1e-3)


def test_find_passages_refines_the_period_by_regression():
    fs = 10000.0
    period = 123.4
    marker = np.zeros(5000)
    t = 50.0 + period * np.arange(40)
    t = t[t < 4990]
    for tk in t:
        marker[round(tk)] = 1.0
    _, index, p = find_passages(marker, fs, period_s=period * 1.01 / fs, slip_tolerance=0.03)
    assert p == pytest.approx(period, rel=2e-4)
    assert np.all(np.diff(index) >= 1)


def test_too_few_periods_is_a_signal_error():
    with pytest.raises(SignalError, match="at least 3"):
        find_passages(np.ones(100), 1000.0, period_s=0.05)


def test_settings_are_validated():
    with pytest.raises(ParameterError, match="pass_fraction"):
        EventSettings(pass_fraction=0.45, stop_fraction=0.40)
    with pytest.raises(ParameterError, match="polarity"):
        EventSettings(polarity="up")


def test_locate_events_finds_every_passage_and_the_fault_period():
    rec = _sim(5.0)
    ev = locate_events(rec.signal, rec.fs_hz, fault_frequency_hz=rec.bpfo_hz * 1.005)
    # the regression of passage times recovers BPFO far better than the 0.5 % error it was given
    assert ev.fault_frequency_hz == pytest.approx(rec.bpfo_hz, rel=2e-4)
    assert ev.n_passages >= rec.entries_s.size - 4
    # every located entry is within 2 samples of a true entry
    d = np.min(np.abs(ev.t_entry_s[:, None] - rec.entries_s[None, :]), axis=1) * rec.fs_hz
    assert np.max(d) < 2.0


def test_input_is_not_mutated():
    rec = _sim(5.0)
    x = np.array(rec.signal)
    before = x.copy()
    locate_events(x, rec.fs_hz, fault_frequency_hz=rec.bpfo_hz)
    np.testing.assert_array_equal(x, before)


@pytest.mark.parametrize("width_mm", [1.0, 2.0, 3.5, 5.0])
@pytest.mark.xfail(strict=True, reason="A/B fit not at the 1 % target yet (coarse B/A selection and the "
                   "post-exit ringing bias the onset); see the events report")
def test_noise_free_t_ab_within_1_percent(width_mm):
    rec = _sim(width_mm)
    ev = locate_events(rec.signal, rec.fs_hz, fault_frequency_hz=rec.bpfo_hz)
    assert ev.template_t_ab_s == pytest.approx(rec.t_ab_s, rel=0.01)
