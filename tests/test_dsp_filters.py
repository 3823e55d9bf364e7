"""Zero-phase band-pass."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from diagnostics.filters import bandpass
from spall_core.errors import ParameterError, SignalError

FS = 15360.0


def _tones(n=8192):
    t = np.arange(n) / FS
    return np.sin(2 * np.pi * 3000 * t) + np.sin(2 * np.pi * 200 * t) + np.sin(2 * np.pi * 7000 * t)


def test_bandpass_keeps_in_band_tone_and_rejects_others():
    t = np.arange(8192) / FS
    y = bandpass(_tones(), FS, band_hz=(2000.0, 4000.0))
    ref = np.sin(2 * np.pi * 3000 * t)
    mid = slice(1000, -1000)
    # Butterworth order 4 applied twice: |H|^2 at 3 kHz is 1 to < 1e-3, at 200 Hz / 7 kHz < 1e-6
    np.testing.assert_allclose(y[mid], ref[mid], atol=2e-3)


def test_bandpass_is_zero_phase():
    # An impulse through a zero-phase filter gives an output symmetric about the impulse (MNE's test)
    x = np.zeros(4097)
    x[2048] = 1.0
    y = bandpass(x, FS, band_hz=(1000.0, 4000.0))
    np.testing.assert_allclose(y[2048 - 500 : 2048], y[2049 : 2049 + 500][::-1], atol=1e-12)
    assert np.argmax(np.abs(y)) == 2048


def test_band_edges_at_zero_and_nyquist_give_low_high_and_no_pass():
    t = np.arange(8192) / FS
    low, high = np.sin(2 * np.pi * 200 * t), np.sin(2 * np.pi * 7000 * t)
    x = low + high
    mid = slice(1000, -1000)
    np.testing.assert_allclose(bandpass(x, FS, band_hz=(0.0, 1000.0))[mid], low[mid], atol=2e-3)
    np.testing.assert_allclose(bandpass(x, FS, band_hz=(5000.0, FS / 2))[mid], high[mid], atol=2e-3)
    np.testing.assert_array_equal(bandpass(x, FS, band_hz=(0.0, FS / 2)), x)


def test_bandpass_short_record_pads_safely():
    y = bandpass(np.random.default_rng(1).standard_normal(20), FS, band_hz=(1000.0, 3000.0))
    assert y.shape == (20,) and np.all(np.isfinite(y))


@settings(max_examples=20, deadline=None)
@given(gain=st.floats(1e-6, 1e6), offset=st.floats(-1e3, 1e3), shift=st.integers(0, 300))
def test_bandpass_properties(gain, offset, shift):
    rng = np.random.default_rng(7)
    x = rng.standard_normal(2048)
    x.flags.writeable = False
    y = bandpass(x, FS, band_hz=(1000.0, 3000.0))
    # gain: linear
    np.testing.assert_allclose(
        bandpass(gain * x, FS, band_hz=(1000.0, 3000.0)), gain * y, rtol=1e-9, atol=1e-9 * gain
    )
    # DC offset is rejected (away from the odd-extension edges)
    yo = bandpass(x + offset, FS, band_hz=(1000.0, 3000.0))
    np.testing.assert_allclose(yo[200:-200], y[200:-200], atol=1e-9 * max(1.0, abs(offset)))
    # time shift commutes with filtering (away from edges)
    ys = bandpass(np.roll(x, shift), FS, band_hz=(1000.0, 3000.0))
    np.testing.assert_allclose(ys[shift + 300 : -300], y[300 : -300 - shift], atol=1e-9)


@pytest.mark.parametrize(
    "band",
    [(2000.0, 1000.0), (1000.0, 7690.0), (1000.0, float("nan")), (-5.0, 100.0), (100.0, 100.0)],
)
def test_bandpass_rejects_bad_band(band):
    with pytest.raises(ParameterError, match=r"0 <= lo < hi <= fs/2 \(fs=15360 -> fs/2=7680 Hz\)"):
        bandpass(np.ones(100), FS, band_hz=band)


def test_bandpass_rejects_non_pair():
    with pytest.raises(ParameterError, match="must be a pair"):
        bandpass(np.ones(100), FS, band_hz=1000.0)


@pytest.mark.parametrize("order", [0, 13, 2.5, True])
def test_bandpass_rejects_bad_order(order):
    with pytest.raises(ParameterError, match=r"order=.* must be an int in \[1, 12\]"):
        bandpass(np.ones(100), FS, band_hz=(1000.0, 2000.0), order=order)


def test_bandpass_rejects_bad_fs_and_signal():
    with pytest.raises(ParameterError, match="positive and finite"):
        bandpass(np.ones(100), -1.0, band_hz=(1000.0, 2000.0))
    with pytest.raises(SignalError, match="non-finite"):
        bandpass(np.array([1.0, np.nan]), FS, band_hz=(1000.0, 2000.0))
