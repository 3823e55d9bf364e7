"""The per-record speed work of issue 12 on 8192-point records: every faster form gives the numbers of
the form it replaces, bit for bit (scipy.fft, scipy.signal.hilbert, np.median, np.polyfit, the band
kurtosis, the settings dict)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import scipy.fft as sfft
import scipy.signal as sps

from diagnostics import _fft, _numeric
from diagnostics.envelope import analytic_envelope, analytic_signal, squared_envelope
from diagnostics.kurtogram import _comb_fits, _kurt


def _reference_kurt(env):
    """The band kurtosis as it was written before the in-place form."""
    c = env - env.mean(axis=-1, keepdims=True)
    s = np.abs(c).max(axis=-1, keepdims=True)
    s = np.where(s > 0, s, 1.0)
    p = (c.real / s) ** 2 + (c.imag / s) ** 2
    m2 = p.mean(axis=-1)
    m4 = (p**2).mean(axis=-1)
    return np.where(m2 > 0, m4 / np.where(m2 > 0, m2, 1.0) ** 2 - 2.0, 0.0)


@pytest.mark.parametrize("seed", range(4))
def test_fft_functions_are_scipy_fft_bit_for_bit(seed):
    rng = np.random.default_rng(seed)
    for _ in range(40):
        shape = (int(rng.integers(1, 5)), int(rng.integers(1, 700)))
        x = rng.standard_normal(shape)
        z = x + 1j * rng.standard_normal(shape)
        n = None if rng.random() < 0.3 else int(rng.integers(1, 900))
        axis = int(rng.choice([-1, 0]))
        cases = [(_fft.rfft, sfft.rfft, x), (_fft.rfft, sfft.rfft, x[:, ::2]), (_fft.fft, sfft.fft, z),
                 (_fft.ifft, sfft.ifft, z), (_fft.ifft, sfft.ifft, z[:, ::2]), (_fft.irfft, sfft.irfft, z)]
        for ours, theirs, a in cases:
            try:
                want = theirs(a.copy(), n=n, axis=axis)
            except ValueError:
                with pytest.raises(ValueError):
                    ours(a.copy(), n=n, axis=axis)
                continue
            got = ours(a.copy(), n=n, axis=axis)
            assert got.shape == want.shape and got.dtype == want.dtype
            assert np.array_equal(got, want)
    # in place: the same numbers, written over the input
    a = z.copy()
    want = sfft.ifft(z.copy(), axis=-1)
    got = _fft.ifft(a, axis=-1, overwrite_x=True)
    assert np.array_equal(got, want)


def test_fft_functions_hand_other_input_to_scipy():
    x32 = np.arange(16, dtype=np.float32)
    assert np.array_equal(_fft.rfft(x32), sfft.rfft(x32)) and _fft.rfft(x32).dtype == np.complex64
    assert np.array_equal(_fft.rfft([1.0, 2.0, 3.0]), sfft.rfft([1.0, 2.0, 3.0]))
    real = np.arange(8.0)
    assert np.array_equal(_fft.fft(real), sfft.fft(real))
    assert np.array_equal(_fft.irfft(real), sfft.irfft(real))


def test_analytic_signal_is_scipy_hilbert_bit_for_bit():
    rng = np.random.default_rng(3)
    for n in [1, 2, 3, 4, 5, 16, 201, 683, 1366, 8192, *rng.integers(6, 5000, size=20).tolist()]:
        x = rng.standard_normal(int(n))
        assert np.array_equal(analytic_signal(x), sps.hilbert(x))
        z = sps.hilbert(x - x.mean())
        assert np.array_equal(squared_envelope(x), z.real**2 + z.imag**2)
        assert np.array_equal(analytic_envelope(x), np.abs(z))


def test_median_is_numpy_median_bit_for_bit():
    rng = np.random.default_rng(4)
    for t in range(3000):
        n = int(rng.integers(1, 60))
        a = rng.standard_normal(n) * 10.0 ** float(rng.integers(-300, 300))
        if t % 5 == 0:
            a = np.round(a)  # ties
        if t % 17 == 0:
            a[rng.integers(n)] = np.nan
        if t % 19 == 0:
            a[:] = -0.0
        if t % 23 == 0:
            a[rng.integers(n)] = np.inf
        want, got = np.median(a), _numeric.median(a)
        assert type(got) is type(want)
        assert np.array_equal(np.array(got), np.array(want), equal_nan=True)
        assert np.signbit(got) == np.signbit(want)
    # other input goes to np.median
    assert _numeric.median(np.array([3, 1, 2])) == np.median(np.array([3, 1, 2])) == 2.0
    assert np.array_equal(_numeric.median(np.ones((3, 4))), np.median(np.ones((3, 4))))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert np.isnan(_numeric.median(np.zeros(0)))


def test_line_fit_is_polyfit_bit_for_bit():
    rng = np.random.default_rng(5)
    for _ in range(2000):
        n = int(rng.integers(2, 80))
        x = np.sort(rng.choice(200, n, replace=False)).astype(float)
        y = x * rng.uniform(50, 300) + rng.standard_normal(n) * rng.uniform(0, 5) + rng.uniform(0, 8000)
        assert np.array_equal(_numeric.line_fit(x, y), np.polyfit(x, y, 1))
    # rank-deficient: np.polyfit's own answer and warning
    with pytest.warns(np.exceptions.RankWarning):
        got = _numeric.line_fit(np.full(5, 3.0), np.arange(5.0))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert np.array_equal(got, np.polyfit(np.full(5, 3.0), np.arange(5.0), 1))


def test_band_kurtosis_is_the_written_formula_bit_for_bit():
    rng = np.random.default_rng(6)
    with np.errstate(all="ignore"):
        for t in range(300):
            m = int(rng.integers(2, 500))
            env = (rng.standard_normal((3, m)) + 1j * rng.standard_normal((3, 1))) * 10.0 ** float(
                rng.integers(-300, 300))
            if t % 7 == 0:
                env[1] = 0.0  # a silent band
            if t % 11 == 0:
                env[2, 0] = np.nan
            view = env[:, ::2]  # the critically sampled envelope is a strided view
            assert np.array_equal(_kurt(view), _reference_kurt(view), equal_nan=True)
    # Gaussian noise: complex-envelope kurtosis near 0
    z = rng.standard_normal((1, 200_000)) + 1j * rng.standard_normal((1, 200_000))
    assert abs(float(_kurt(z)[0])) < 0.05


def test_comb_fits_cached_and_read_only():
    f0s = np.array([75.65, 124.35, 96.59, 9.46])
    for width in (100.0, 160.0, 240.0, 960.0):
        fits = _comb_fits(f0s, 3, width)
        assert fits.tolist() == [np.floor(width / f) >= 2.5 for f in f0s]
        assert not fits.flags.writeable
    assert _comb_fits(f0s, 1, 160.0).tolist() == [True, False, False, True]  # n_h = 1: two lines still


def test_results_carry_their_own_settings_dict():
    from diagnostics.pipeline import DiagnosisConfig, DiagnosisPipeline
    from simulator import simulate_record

    rec = simulate_record(2e-3, snr_db=10, seed=0)
    pipe = DiagnosisPipeline()
    a = pipe.run(rec.signal, rec.fs_hz, shaft_speed_hz=25.0, bearing="6307", warn=False)
    assert a.settings == pipe.config.to_dict()
    a.settings["events"]["seed"] = 99
    a.settings["events"]["highpass_fractions"] = None
    b = pipe.run(rec.signal, rec.fs_hz, shaft_speed_hz=25.0, bearing="6307", warn=False)
    assert b.settings == pipe.config.to_dict() and b.settings is not a.settings
    assert b.width_mm == a.width_mm
    # a new configuration is seen
    pipe.config = DiagnosisConfig(n_harmonics=4)
    c = pipe.run(rec.signal, rec.fs_hz, shaft_speed_hz=25.0, bearing="6307", warn=False)
    assert c.settings["n_harmonics"] == 4 and c.settings == pipe.config.to_dict()


def test_middle_order_statistics_are_the_two_index_partition():
    from diagnostics.faults import _middle_order_statistics

    rng = np.random.default_rng(7)
    for t in range(3000):
        k = int(rng.integers(1, 90))
        v = rng.standard_normal((int(rng.integers(1, 6)), k))
        if t % 3 == 0:
            v = np.round(v * 2)  # ties
        if t % 7 == 0:
            v[rng.random(v.shape) < 0.2] = np.nan
        if t % 11 == 0:
            v[rng.random(v.shape) < 0.6] = np.nan  # more NaN than values in some rows
        if t % 13 == 0:
            v[rng.random(v.shape) < 0.3] = np.inf
        mid = ((k - 1) // 2, k // 2)
        part = np.partition(v, mid, axis=-1)
        low, high = _middle_order_statistics(v)
        assert np.array_equal(0.5 * (part[:, mid[0]] + part[:, mid[1]]), 0.5 * (low + high), equal_nan=True)


def test_zero_phase_filter_is_scipy_sosfiltfilt_bit_for_bit():
    from diagnostics.filters import butter_sos, sosfiltfilt

    rng = np.random.default_rng(8)
    designs = [butter_sos(4, (0.05, 0.8), "bandpass"), butter_sos(2, 0.03, "highpass"),
               butter_sos(4, (1000.0, 3000.0), "bandpass", 15360.0)]
    for t in range(120):
        n = int(rng.integers(30, 9000))
        x = rng.standard_normal(n) * 10.0 ** float(rng.integers(-100, 100))
        sos = designs[t % 3]
        padlen = None if t % 2 else min(3 * (2 * sos.shape[0] + 1), n - 1)
        assert np.array_equal(sosfiltfilt(sos, x, padlen=padlen), sps.sosfiltfilt(sos, x, padlen=padlen))
        two = rng.standard_normal((2, n))  # not a record: scipy's own sosfilt
        assert np.array_equal(sosfiltfilt(sos, two, padlen=padlen), sps.sosfiltfilt(sos, two, padlen=padlen))


def test_timing_signal_from_a_shared_transform_is_the_same():
    from diagnostics.events.settings import EventSettings
    from diagnostics.events.timing import padded_spectrum, timing_signal
    from spall_core.errors import ParameterError

    rng = np.random.default_rng(9)
    first = EventSettings()
    refine = EventSettings(highpass_fractions=first.refine_highpass_fractions, refine_highpass_fractions=None)
    for n in (20, 201, 8192, *rng.integers(21, 9000, size=10).tolist()):
        x = rng.standard_normal(int(n))
        spectrum = padded_spectrum(x)
        for s in (first, refine):
            assert np.array_equal(timing_signal(x, 15360.0, settings=s, spectrum=spectrum),
                                  timing_signal(x, 15360.0, settings=s))
        assert np.array_equal(spectrum, padded_spectrum(x))  # the shared transform is not modified
    with pytest.raises(ParameterError, match="padded_spectrum"):
        timing_signal(np.ones(100), 15360.0, spectrum=np.ones(3, dtype=complex))
