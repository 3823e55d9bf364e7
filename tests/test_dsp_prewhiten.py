"""Cepstrum pre-whitening."""

import numpy as np
import pytest
import scipy.fft as sfft
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import kurtosis
from test_dsp_signals import FS, N, impulse_train

from diagnostics.prewhiten import cepstrum_prewhiten
from spall_core.errors import ParameterError, SignalError


def test_output_has_flat_unit_spectrum_and_zero_cepstrum():
    x = np.random.default_rng(0).standard_normal(1024).cumsum()  # strongly coloured
    y = cepstrum_prewhiten(x)
    mag = np.abs(sfft.rfft(y))
    np.testing.assert_allclose(mag[1:], np.sqrt(1024), rtol=1e-9)
    assert mag[0] == pytest.approx(0.0, abs=1e-9)
    # real cepstrum of the whitened signal is zero at every non-zero quefrency (Borghesani 2013, Eq. 4)
    m = mag.copy()
    m[0] = np.sqrt(1024)
    ceps = sfft.irfft(np.log(m), n=1024)
    assert np.max(np.abs(ceps[1:])) < 1e-9
    assert np.std(y) == pytest.approx(np.sqrt(1023 / 1024), rel=1e-9)


def test_removes_discrete_shaft_tone_and_reveals_impulses():
    x, _ = impulse_train(75.65, snr_db=20, seed=2)
    t = np.arange(N) / FS
    shaft = 30 * np.std(x) * np.sin(2 * np.pi * 25.0 * t)  # off the DFT grid: leaks
    y = cepstrum_prewhiten(x + shaft)
    assert kurtosis(x + shaft) < 0  # the tone hides the impulses
    assert kurtosis(y) > 10  # after CPW the impulses dominate
    assert kurtosis(y) > 0.5 * kurtosis(cepstrum_prewhiten(x))


def test_phase_is_kept_so_impulse_times_stay():
    x = np.zeros(512)
    x[[100, 300]] = [1.0, 2.0]
    y = cepstrum_prewhiten(x + 0.001 * np.random.default_rng(1).standard_normal(512))
    assert set(np.argsort(np.abs(y))[-2:]) == {100, 300}


@settings(max_examples=25, deadline=None)
@given(gain=st.floats(1e-6, 1e6), offset=st.floats(-1e3, 1e3), shift=st.integers(-500, 500))
def test_properties(gain, offset, shift):
    x = np.random.default_rng(3).standard_normal(2048)
    x.flags.writeable = False
    y = cepstrum_prewhiten(x)
    np.testing.assert_allclose(cepstrum_prewhiten(gain * x), y, atol=1e-9)
    np.testing.assert_allclose(cepstrum_prewhiten(-gain * x), -y, atol=1e-9)
    np.testing.assert_allclose(cepstrum_prewhiten(x + offset), y, atol=1e-9)
    np.testing.assert_allclose(cepstrum_prewhiten(np.roll(x, shift)), np.roll(y, shift), atol=1e-9)


def test_constant_gives_zeros_and_short_input_is_refused():
    np.testing.assert_array_equal(cepstrum_prewhiten(np.full(16, 3.0)), np.zeros(16))
    with pytest.raises(SignalError, match="has 3 samples; at least 4"):
        cepstrum_prewhiten([1.0, 2.0, 3.0])


def test_rel_floor_validation():
    with pytest.raises(ParameterError, match=r"rel_floor=-1 must be in \[0, 1\)"):
        cepstrum_prewhiten(np.ones(16), rel_floor=-1)
