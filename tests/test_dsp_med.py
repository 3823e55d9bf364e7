"""Minimum entropy deconvolution."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import signal as sps

from diagnostics.med import med
from spall_core.errors import ParameterError, SignalError

FS = 15360.0
N = 8192


def _resonant_train(resonance_hz, zeta, *, seed=0, noise=0.05, spacing=203):
    """On-grid impulses (random amplitudes) through a discrete 2-pole resonance h[0] = 1."""
    rng = np.random.default_rng(seed)
    th = 2 * np.pi * resonance_hz / FS
    r = np.exp(-zeta * th)
    idx = np.arange(50, N - 50, spacing)
    s = np.zeros(N)
    s[idx] = 1.0 + 0.2 * rng.standard_normal(idx.size)
    x = sps.lfilter([1.0], [1.0, -2 * r * np.cos(th), r * r], s)
    return x + noise * np.std(x) * rng.standard_normal(N), idx


def _kurt(y):
    return np.mean(y**4) / np.mean(y**2) ** 2


@pytest.mark.parametrize(("resonance_hz", "zeta"), [(3500.0, 0.05), (6000.0, 0.05), (2000.0, 0.02)])
def test_med_raises_kurtosis_and_output_aligns_with_the_impulses(resonance_hz, zeta):
    x, idx = _resonant_train(resonance_hz, zeta)
    res = med(x, filter_length=32)
    assert res.kurtosis_history[-1] > 3 * res.kurtosis_history[0]
    assert res.kurtosis_history[-1] > 50  # 39 impulses in 8192 samples: ideal spike train ≈ 200
    # the initial filter is a spike at L//8 = 4: its valid output is x[27 : N - 4]
    assert res.kurtosis_history[0] == pytest.approx(_kurt((x - x.mean())[27 : N - 4]), rel=1e-12)
    # every deconvolved impulse is at its input onset (the filter delay has been removed)
    offsets = [int(np.argmax(np.abs(res.output[i - 10 : i + 11]))) - 10 for i in idx[1:-1]]
    assert offsets == [0] * len(offsets)
    assert 0 < res.delay_samples < 32
    assert np.linalg.norm(res.filter) == pytest.approx(1.0)
    assert res.valid_samples == (31 - res.delay_samples, N - res.delay_samples)


def test_med_raw_output_is_late_by_the_reported_delay():
    x, idx = _resonant_train(3500.0, 0.05, seed=1)
    res = med(x, filter_length=40, initial_delay=20)
    raw = np.convolve(x - x.mean(), res.filter)[:N]
    i = idx[5]
    assert int(np.argmax(np.abs(raw[i : i + 40]))) == res.delay_samples
    np.testing.assert_allclose(res.output[: N - 40], raw[res.delay_samples : res.delay_samples + N - 40])


def test_med_stops_at_tolerance():
    x, _ = _resonant_train(3500.0, 0.05, seed=2)
    res = med(x, n_iter=100, tol=1e-3)
    assert res.converged and res.n_iterations < 100
    assert res.kurtosis_history.size == res.n_iterations + 1
    k = res.kurtosis_history
    assert abs(k[-1] - k[-2]) < 1e-3 * k[-2]
    assert res.to_dict()["delay_samples"] == res.delay_samples


@settings(max_examples=10, deadline=None)
@given(gain=st.floats(1e-3, 1e3), offset=st.floats(-100, 100), shift=st.integers(200, 2000))
def test_med_properties(gain, offset, shift):
    x, _ = _resonant_train(3500.0, 0.05, seed=3)
    x.flags.writeable = False
    r0 = med(x)
    r1 = med(gain * x + offset)
    np.testing.assert_allclose(r1.filter, r0.filter, atol=1e-6)
    np.testing.assert_allclose(r1.output, gain * r0.output, atol=1e-6 * gain * np.abs(r0.output).max())
    # a circular shift moves the output with it (away from the wrap and the edges; the wrapped
    # samples change R and b slightly: up to ~3 % of the impulse height seen, 5 % allowed)
    r2 = med(np.roll(x, shift))
    assert r2.delay_samples == r0.delay_samples
    np.testing.assert_allclose(
        r2.output[shift + 100 : -100], r0.output[100 : -100 - shift], atol=5e-2 * np.abs(r0.output).max()
    )


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"filter_length": 1}, r"filter_length=1 must be in \[2, n/4=2048\]"),
        ({"filter_length": 3000}, r"filter_length=3000 must be in \[2, n/4=2048\]"),
        ({"filter_length": 2.5}, "filter_length=2.5 must be an int"),
        ({"n_iter": 0}, "n_iter=0 must be an int >= 1"),
        ({"tol": 0.0}, "tol=0.0 must be a positive number"),
        ({"initial_delay": 32}, r"initial_delay=32 must be an int in \[0, filter_length=32\)"),
        ({"regularization": -1.0}, r"regularization=-1.0 must be in \[0, 1\)"),
    ],
)
def test_med_validation(kwargs, match):
    x, _ = _resonant_train(3500.0, 0.05)
    with pytest.raises(ParameterError, match=match):
        med(x, **kwargs)


def test_med_refuses_constant_signal():
    with pytest.raises(SignalError, match="x is constant"):
        med(np.full(1000, 2.0))
