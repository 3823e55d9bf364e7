"""The A/B event stage: timing filter, step pulse, passages, and the fit on simulator records."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import fft as sfft

from diagnostics.events import (
    EventSettings,
    find_passages,
    locate_events,
    reject_outliers,
    step_pulse,
    timing_filter_response,
    timing_signal,
)
from spall_core.errors import ParameterError, SignalError


@lru_cache(maxsize=8)
def _sim(width_mm, snr_db=None, slip=0.0, seed=0, resonance_hz=None):
    from simulator import simulate_record

    return simulate_record(width_mm * 1e-3, snr_db=snr_db, slip=slip, seed=seed, resonance_hz=resonance_hz)


@lru_cache(maxsize=8)
def _events(*key):
    rec = _sim(*key)
    return locate_events(rec.signal, rec.fs_hz, fault_frequency_hz=rec.bpfo_hz)


def _band_limited_step(n, t0, up=64):
    """A unit step at fractional time t0 (samples), ideally band-limited to fs/2 and sampled: made on
    a 64x finer grid, low-passed in the FFT domain, then every 64th point taken."""
    fine = (np.arange(n * up) >= t0 * up).astype(float) - 0.5
    spec = sfft.rfft(fine)
    spec[n // 2 + 1:] = 0.0
    return sfft.irfft(spec, n * up)[::up]


def test_timing_filter_is_zero_phase_and_rejects_the_modes():
    s = EventSettings()
    nu = np.linspace(0, 0.5, 501)
    h = timing_filter_response(nu, s)
    assert np.all(h[nu <= s.highpass_fractions[0]] == 0)  # shaft-contact mode and its harmonic removed
    assert np.all(h[nu >= s.lowpass_fractions[1]] == 0)
    assert np.all(h[(nu >= s.highpass_fractions[1]) & (nu <= s.lowpass_fractions[0])] == 1)
    # zero phase: an impulse in the middle stays symmetric about its sample
    x = np.zeros(257)
    x[128] = 1.0
    y = timing_signal(x, 15360.0)
    np.testing.assert_allclose(y[:128], y[129:][::-1], atol=1e-12)


@pytest.mark.parametrize("t0", [100.0, 100.25, 100.5, 100.8])
def test_step_pulse_is_what_the_filter_makes_of_a_step(t0):
    # the tabulated pulse must equal the timing filter applied to a band-limited step at any sub-sample
    # onset: this is what makes the fit free of filter delay
    x = _band_limited_step(256, t0)
    y = timing_signal(x, 15360.0)
    p = step_pulse()
    n = np.arange(256.0)
    core = slice(60, 140)
    # (table quadrature and linear interpolation: about 1 % of the peak)
    np.testing.assert_allclose(y[core], p(n[core] - t0), atol=0.02 * np.abs(y).max())
    # odd about the step time: zero crossing exactly at t0
    tau = np.linspace(0.1, 10, 50)
    np.testing.assert_allclose(p(tau), -p(-tau), atol=1e-9)


def test_find_passages_on_a_jittered_pulse_train():
    rng = np.random.default_rng(3)
    period = 203.03
    truth = 150 + period * np.arange(38) + rng.normal(0, 1.5, 38)
    x = np.zeros(8192)
    x[np.round(truth).astype(int)] = 1.0
    found = find_passages(x, period_samples=period, passage_jitter=0.03)
    nearest = found[np.argmin(np.abs(found[None, :] - truth[:, None]), axis=1)]
    np.testing.assert_allclose(nearest, truth, atol=1.6)  # ±1 of the 3-sample energy smoothing


def _drifting_train(rng, *, n_periods, period, drift_samples, noise, width=3):
    """Pulses whose times wander sinusoidally by ±drift_samples around a constant period (a slow
    speed fluctuation), each `width` samples wide, in white noise of standard deviation `noise`."""
    k = np.arange(n_periods)
    truth = 100 + period * k + drift_samples * np.sin(2 * np.pi * k / (0.7 * n_periods))
    x = noise * rng.standard_normal(int(truth[-1] + period))
    for t in truth:
        x[round(t):round(t) + width] += 1.0
    return x, truth


def test_find_passages_follows_a_slow_speed_fluctuation(monkeypatch):
    # ±30 samples of phase wander over 200 periods of 250 samples (a 0.9 % speed fluctuation):
    # the constant-period prediction (reach 0.03·250 + 3 = 10.5 samples) loses most pulses
    import diagnostics.events.passages as passages

    rng = np.random.default_rng(11)
    x, truth = _drifting_train(rng, n_periods=200, period=250.0, drift_samples=30.0, noise=0.3)

    def hits():
        found = find_passages(x, period_samples=250.0, passage_jitter=0.03)
        return np.mean(np.min(np.abs(found[None, :] - truth[:, None]), axis=1) <= 3)

    assert hits() >= 0.95
    with monkeypatch.context() as m:
        m.setattr(passages, "TRACK_MIN_BLOCKS", 10**9)  # the constant-period prediction alone
        assert hits() < 0.6
    energy = np.convolve(x * x, np.ones(3) / 3, mode="same")
    from diagnostics.events.passages import _fold, _phase_bins, fold_phase_track

    phase = _phase_bins(energy.size, 250.0, 250)
    phi = int(np.argmax(_fold(energy, phase, 250))) + 0.5
    _, offsets, followed = fold_phase_track(energy, phase, 250.0, 250, phi)
    assert followed and np.ptp(offsets) == pytest.approx(60.0, abs=12.0)


@pytest.mark.parametrize("seed", range(5))
def test_find_passages_keeps_the_constant_period_without_drift(seed):
    # no drift: whatever the noise, the track is not followed and the picks are the constant-period
    # prediction's (a noisy track would gain only what chasing noise gains)
    from diagnostics.events.passages import _fold, _phase_bins, fold_phase_track

    rng = np.random.default_rng(seed)
    for noise in (0.05, 0.6, 3.0):
        x, _ = _drifting_train(rng, n_periods=120, period=203.0, drift_samples=0.0, noise=noise)
        energy = np.convolve(x * x, np.ones(3) / 3, mode="same")
        phase = _phase_bins(energy.size, 203.0, 203)
        phi = (int(np.argmax(_fold(energy, phase, 203))) + 0.5) / 203 * 203.0
        assert not fold_phase_track(energy, phase, 203.0, 203, phi)[2]


def test_reject_outliers():
    v = np.r_[np.full(20, 10.0) + np.linspace(-0.1, 0.1, 20), 30.0]
    keep = reject_outliers(v)
    assert keep[:20].all() and not keep[20]
    assert reject_outliers(np.ones(5)).all()
    with pytest.raises(ParameterError, match="k=0 must be > 0"):
        reject_outliers(v, k=0)


@pytest.mark.parametrize("width_mm", [1.0, 2.0, 5.0])
def test_noise_free_events_match_the_labels(width_mm):
    # every passage's A and B land on the simulator's kinematic entry/exit times
    rec, ev = _sim(width_mm), _events(width_mm)
    assert ev.template_t_ab_s == pytest.approx(rec.t_ab_s, rel=0.005)
    fs = rec.fs_hz
    for a, b in zip(ev.t_entry_s, ev.t_exit_s, strict=True):
        k = np.argmin(np.abs(rec.exits_s - b))
        assert abs(a - rec.entries_s[k]) * fs < 0.2
        assert abs(b - rec.exits_s[k]) * fs < 0.2
    # A is a downward step, B an upward and larger one (Cui et al. 2016, Fig. 5)
    assert ev.template_jump_a < 0 < ev.template_jump_b
    assert abs(ev.template_jump_b) > 1.5 * abs(ev.template_jump_a)
    assert ev.fault_frequency_hz == pytest.approx(rec.bpfo_hz, rel=1e-3)


def test_the_one_millimetre_trap():
    # spec: at L ~ 1 mm B lands on the downswing of the shaft mode A excited; a slope rule takes the
    # next swing (+1 cycle = +8 samples). The fit must not.
    rec, ev = _sim(1.0), _events(1.0)
    assert abs(ev.template_t_ab_s - rec.t_ab_s) * rec.fs_hz < 0.1


def test_slip_moves_passages_but_not_t_ab():
    rec, ev = _sim(2.0, None, 0.02), _events(2.0, None, 0.02)
    fs = rec.fs_hz
    assert np.std(np.diff(ev.t_exit_s)) * fs > 1.0  # the passages really jitter
    assert ev.template_t_ab_s == pytest.approx(rec.t_ab_s, rel=0.005)
    for b in ev.t_exit_s:
        assert np.min(np.abs(rec.exits_s - b)) * fs < 0.3  # labels and events follow the jitter


def test_noise_gives_an_honest_bootstrap():
    rec, ev = _sim(3.5, 0.0, 0.01), _events(3.5, 0.0, 0.01)
    lo, hi = np.quantile(ev.t_ab_bootstrap_s, [0.025, 0.975])
    assert hi > lo  # the passages scatter under noise
    assert lo - 0.1 / rec.fs_hz <= rec.t_ab_s <= hi + 0.1 / rec.fs_hz
    assert ev.evidence_b > ev.evidence_a > 1


def test_in_band_resonance_is_detected_and_inverted():
    rec, ev = _sim(1.3, None, 0.0, 0, 3500.0), _events(1.3, None, 0.0, 0, 3500.0)
    assert ev.resonance is not None
    assert ev.resonance["frequency_hz"] == pytest.approx(3500, rel=0.1)
    assert ev.template_t_ab_s == pytest.approx(rec.t_ab_s, rel=0.01)


@settings(max_examples=8, deadline=None)
@given(gain=st.floats(1e-3, 1e3), offset=st.floats(-1e3, 1e3), shift=st.integers(0, 200))
def test_t_ab_is_invariant_to_gain_offset_and_time_shift(gain, offset, shift):
    rec = _sim(2.0)
    base = _events(2.0)
    x = np.asarray(rec.signal)[shift:] * gain + offset
    ev = locate_events(x, rec.fs_hz, fault_frequency_hz=rec.bpfo_hz)
    assert ev.template_t_ab_s == pytest.approx(base.template_t_ab_s, rel=2e-3)
    # event times follow the shift: x starts `shift` samples later
    later = ev.t_entry_s + shift / rec.fs_hz
    nearest = base.t_entry_s[np.argmin(np.abs(base.t_entry_s[None, :] - later[:, None]), axis=1)]
    np.testing.assert_allclose(later, nearest, atol=0.05 / rec.fs_hz)


def test_input_is_not_mutated():
    rec = _sim(2.0)
    x = np.array(rec.signal)
    x.setflags(write=False)
    locate_events(x, rec.fs_hz, fault_frequency_hz=rec.bpfo_hz)
    np.testing.assert_array_equal(x, rec.signal)


def test_too_few_passages_is_a_signal_error():
    rec = _sim(2.0)
    with pytest.raises(SignalError, match="complete fault passages"):
        locate_events(rec.signal[:500], rec.fs_hz, fault_frequency_hz=rec.bpfo_hz)


# one bad value per field: each is refused at construction, under its own name
BAD_SETTINGS = [
    ("highpass_fractions", (0.3, 0.2)),
    ("highpass_fractions", (0.24,)),
    ("highpass_fractions", (0.0, 0.29)),
    ("lowpass_fractions", (0.38, 0.6)),
    ("lowpass_fractions", (0.2, 0.45)),
    ("lowpass_fractions", (0.32, 0.45)),  # bug 2: below the default refining band (0.29, 0.33)
    ("max_angle_fraction", 1.5),
    ("max_angle_fraction", 0.0),
    ("fit_margin_samples", 0.5),
    ("fit_margin_samples", float("nan")),
    ("refine_highpass_fractions", (0.33, 0.29)),
    ("refine_highpass_fractions", (0.30, 0.40)),
    ("refine_min_samples", -1.0),
    ("passage_jitter", 0.7),
    ("passage_jitter", -0.01),
    ("invert_resonance", "maybe"),
    ("outlier_k", 0.0),
    ("outlier_k", "3"),
    ("n_bootstrap", 1),
    ("n_bootstrap", 200.5),
    ("seed", -1),
    ("seed", True),
    ("resonance_q_min", -3.0),
    ("resonance_q_min", float("inf")),
]


@pytest.mark.parametrize(("name", "value"), BAD_SETTINGS)
def test_every_settings_field_is_validated(name, value):
    with pytest.raises(ParameterError) as info:
        EventSettings(**{name: value})
    # the message names the field the user set (for the band pair: both edges of the conflict)
    named = "timing band" if name in ("highpass_fractions", "lowpass_fractions") else name
    assert name in str(info.value) or named in str(info.value)


def test_every_settings_field_has_a_bad_value_tested():
    import dataclasses

    assert {f.name for f in dataclasses.fields(EventSettings)} == {name for name, _ in BAD_SETTINGS}


def test_bug2_lowpass_below_the_refining_band_is_refused_up_front():
    # was accepted, then failed deep inside with a ParameterError about the internal refining band
    with pytest.raises(ParameterError, match=r"lowpass_fractions=\(0\.32, 0\.45\)"):
        EventSettings(lowpass_fractions=(0.32, 0.45))
    # without the refining pass the same low-pass is a valid timing band, and it works
    s = EventSettings(lowpass_fractions=(0.32, 0.45), refine_highpass_fractions=None)
    rec = _sim(2.0)
    ev = locate_events(rec.signal, rec.fs_hz, fault_frequency_hz=rec.bpfo_hz, settings=s)
    assert ev.n_passages >= 3


@pytest.mark.parametrize("mode", ["always", "auto", "never"])
def test_bug3_too_short_record_raises_signal_error_in_every_mode(mode):
    # two fault periods at 0 dB: no reading can be fitted and the spectrum shows no resonance to
    # invert; with "always" the stage returned nothing and the caller raised an AttributeError
    rec = _sim(2.0, 0.0)
    n = int(2 * rec.fs_hz / rec.bpfo_hz)
    with pytest.raises(SignalError, match="complete fault passages"):
        locate_events(rec.signal[:n], rec.fs_hz, fault_frequency_hz=rec.bpfo_hz,
                      settings=EventSettings(invert_resonance=mode))


def test_fault_frequency_is_validated():
    rec = _sim(2.0)
    with pytest.raises(ParameterError, match="fault_frequency_hz=-1 must be in"):
        locate_events(rec.signal, rec.fs_hz, fault_frequency_hz=-1)


def test_resonance_fit_of_a_resonance_below_its_fitting_band_keeps_the_spectral_estimate():
    """A resonance at ν0 < 0.01/1.4 of fs (below ~290 Hz at 40.96 kHz) leaves the AR fit an empty band:
    the spectral estimate stands (this raised "Wn[0] must be less than Wn[1]" on a realistic record)."""
    from diagnostics.events.resonance import resonance_from_template

    rng = np.random.default_rng(3)
    template = rng.standard_normal(2048)
    assert resonance_from_template(template, 100, 0.006, 12.0) == (0.006, 12.0)
    nu, q = resonance_from_template(template, 100, 0.2, 12.0)
    assert 0 < nu < 0.5 and q > 0
