"""Envelope and squared-envelope spectrum."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from diagnostics.envelope import analytic_envelope, squared_envelope, squared_envelope_spectrum
from spall_core.errors import ParameterError

FS = 15360.0
N = 8192


def _am(m=0.5, fm=75.0, fc=3000.0, amp=2.0, n=N):
    t = np.arange(n) / FS
    return amp * (1 + m * np.cos(2 * np.pi * fm * t)) * np.cos(2 * np.pi * fc * t)


def test_envelope_of_am_tone_is_the_modulation():
    t = np.arange(N) / FS
    env = analytic_envelope(_am())
    # fm=75 Hz and fc=3 kHz are on the DFT grid (multiples of fs/N=1.875 Hz): exact up to rounding
    np.testing.assert_allclose(env, 2.0 * (1 + 0.5 * np.cos(2 * np.pi * 75.0 * t)), atol=1e-9)


def test_ses_of_am_tone_peaks_at_modulation_frequency_with_identity_height():
    f, ses = squared_envelope_spectrum(_am(), FS)
    assert f[1] == pytest.approx(FS / N)
    k = 1 + np.argmax(ses[1:])
    assert f[k] == pytest.approx(75.0)
    # e² = A²(1 + m cos)² -> line 2 m A² at fm and m² A²/2 at 2 fm (A=2, m=0.5)
    assert ses[k] == pytest.approx(2 * 0.5 * 4.0, rel=1e-9)
    assert ses[2 * k] == pytest.approx(0.25 * 4.0 / 2, rel=1e-9)
    assert ses[0] == pytest.approx(0.0, abs=1e-9)


def test_ses_off_grid_modulation_with_band_and_padding():
    x = _am(fm=81.3, fc=3100.0) + 3.0 * np.sin(2 * np.pi * 40.0 * np.arange(N) / FS)
    f, ses = squared_envelope_spectrum(x, FS, band_hz=(2500.0, 3700.0), n_fft=4 * N)
    assert f.size == 2 * N + 1
    assert abs(f[np.argmax(ses)] - 81.3) < FS / N / 4


def test_ses_rejects_short_n_fft():
    with pytest.raises(ParameterError, match="n_fft=100 must be an int >= the record length 8192"):
        squared_envelope_spectrum(_am(), FS, n_fft=100)


def test_squared_envelope_equals_envelope_squared():
    x = np.random.default_rng(3).standard_normal(1000)
    np.testing.assert_allclose(squared_envelope(x), analytic_envelope(x) ** 2, rtol=1e-12)


@settings(max_examples=20, deadline=None)
@given(gain=st.floats(1e-4, 1e4), offset=st.floats(-100, 100), shift=st.integers(-2000, 2000))
def test_ses_properties(gain, offset, shift):
    x = _am(fm=75.0)
    x.flags.writeable = False
    _f, s0 = squared_envelope_spectrum(x, FS)
    _, sg = squared_envelope_spectrum(gain * x + offset, FS)
    np.testing.assert_allclose(sg, gain**2 * s0, rtol=1e-7, atol=1e-9 * gain**2 * s0.max())
    # a circular time shift changes phases only; the amplitude spectrum is invariant
    _, ss = squared_envelope_spectrum(np.roll(x, shift), FS)
    np.testing.assert_allclose(ss, s0, atol=1e-9 * s0.max())
