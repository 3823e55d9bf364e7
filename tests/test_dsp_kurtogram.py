"""Spectral kurtosis, fast kurtogram, band selection."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_dsp_signals import FS, N, impulse_train

from diagnostics.kurtogram import fast_kurtogram, select_band, spectral_kurtosis
from spall_core.bearing import get_bearing
from spall_core.errors import ParameterError

FF = get_bearing("6307").fault_frequencies_hz(25.0)


def _with_distractor(x, seed, *, f_hz=6000.0, n_bursts=4):
    """Add a few non-periodic strong bursts at f_hz: high kurtosis, no fault comb."""
    rng = np.random.default_rng(seed)
    t = np.arange(x.size) / FS
    y = x.copy()
    for t0 in rng.uniform(0.01, 0.5, n_bursts):
        tau = t - t0
        y += 3 * np.std(x) * np.where(tau >= 0, np.exp(-300 * tau) * np.sin(2 * np.pi * f_hz * tau), 0.0)
    return y


def test_spectral_kurtosis_of_gaussian_noise_is_zero_and_of_bursts_peaks_at_resonance():
    noise = np.random.default_rng(0).standard_normal(N)
    f, sk = spectral_kurtosis(noise, FS, nperseg=256)
    assert f.shape == sk.shape == (129,)
    # 125 frames: SK estimate std ≈ 2/sqrt(125) ≈ 0.18 per bin; the mean over bins is ~0
    assert abs(np.mean(sk[2:-2])) < 0.1
    x, _ = impulse_train(75.65, snr_db=0, seed=1)
    # frames (4.2 ms) shorter than the 13 ms impulse period, so frames with and without a burst alternate
    f, sk = spectral_kurtosis(x, FS, nperseg=64)
    assert abs(f[np.argmax(sk)] - 3500.0) <= FS / 64


def test_kurtogram_layout_follows_the_one_third_binary_tree():
    kg = fast_kurtogram(np.random.default_rng(0).standard_normal(N), FS, n_levels=4)
    np.testing.assert_allclose(kg.levels, [0, 1, 1.585, 2, 2.585, 3, 3.585, 4], atol=1e-3)
    assert kg.kurtosis_map.shape == (8, 48)
    counts = np.bincount(kg.band_row)
    np.testing.assert_array_equal(counts, [1, 2, 3, 4, 6, 8, 12, 16])
    width = kg.band_hi_hz - kg.band_lo_hz
    np.testing.assert_allclose(width[kg.band_row == 4], FS / 12)  # level 2.6: fs/(3·2^2)
    assert not kg.band_kurtosis.flags.writeable
    # Gaussian noise: complex-envelope kurtosis ≈ 0 in every band (64+ samples per band)
    assert np.max(np.abs(kg.band_kurtosis)) < 2.5
    assert kg.to_dict()["best_band_hz"] == list(kg.best_band_hz)


def test_kurtogram_selects_the_band_of_band_limited_impulses():
    x, _ = impulse_train(75.65, snr_db=-5, seed=3)
    kg = fast_kurtogram(x, FS)
    assert kg.n_levels == 6
    lo, hi = kg.best_band_hz
    assert lo <= 3500.0 <= hi
    assert kg.best_kurtosis > 1.0


@pytest.mark.parametrize("seed", range(5))
def test_select_band_at_minus_10_db_ignores_a_kurtotic_distractor(seed):
    x, _ = impulse_train(FF["outer_race"] * 0.99, snr_db=-10, jitter=0.01, seed=seed)
    x = _with_distractor(x, 100 + seed)
    sel = select_band(x, FS, fault_frequencies_hz=FF)
    assert sel.method == "fault_harmonics"
    assert sel.fault_type == "outer_race"
    assert sel.band_hz[0] <= 3500.0 <= sel.band_hz[1]
    # the plain kurtogram maximum is fooled by the non-periodic 6 kHz bursts
    lo, hi = sel.kurtogram.best_band_hz
    assert lo <= 6000.0 <= hi
    assert sel.candidates[0].score >= sel.score
    assert sel.to_dict()["method"] == "fault_harmonics"


def test_select_band_without_fault_frequencies_reports_max_kurtosis():
    x, _ = impulse_train(75.65, snr_db=0, seed=4)
    sel = select_band(x, FS, fault_frequencies_hz=None)
    assert sel.method == "max_kurtosis"
    assert sel.band_hz == sel.kurtogram.best_band_hz
    assert np.isnan(sel.score)
    assert sel.to_dict()["score"] is None


def test_select_band_on_noise_falls_back_honestly(caplog):
    x = np.random.default_rng(5).standard_normal(N)
    with caplog.at_level("INFO", logger="diagnostics.kurtogram"):
        sel = select_band(x, FS, fault_frequencies_hz=FF, threshold_score=6.0)
    assert sel.method == "max_kurtosis_fallback"
    assert sel.band_hz == sel.kurtogram.best_band_hz
    assert "no band shows a significant fault comb" in caplog.text


@settings(max_examples=10, deadline=None)
@given(gain=st.floats(1e-3, 1e3), offset=st.floats(-10, 10), shift=st.integers(-100, 100))
def test_kurtogram_properties(gain, offset, shift):
    x, _ = impulse_train(75.65, snr_db=0, seed=6)
    x.flags.writeable = False
    k0 = fast_kurtogram(x, FS, n_levels=4)
    k1 = fast_kurtogram(gain * x + offset, FS, n_levels=4)
    np.testing.assert_allclose(k1.band_kurtosis, k0.band_kurtosis, atol=1e-8)
    # a circular shift by a multiple of the coarsest decimation (n / 256 envelope samples at level 4 =
    # 32 samples) permutes every band's envelope samples: identical kurtosis
    # (binary rows only; the 1/3 rows' bands hold unequal bin counts)
    k2 = fast_kurtogram(np.roll(x, 32 * shift), FS, n_levels=4)
    binary = np.isin(k0.band_row, np.flatnonzero(k0.levels == np.round(k0.levels)))
    np.testing.assert_allclose(k2.band_kurtosis[binary], k0.band_kurtosis[binary], rtol=1e-6, atol=1e-8)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"nperseg": 2}, r"nperseg=2 must be an int in \[4, 8192\]"),
        ({"nperseg": 256, "noverlap": 256}, r"noverlap=256 must be an int in \[0, nperseg=256\)"),
        ({"nperseg": 8000, "noverlap": 0}, "gives 1 frame"),
    ],
)
def test_spectral_kurtosis_validation(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        spectral_kurtosis(np.ones(N), FS, **kwargs)


def test_kurtogram_level_validation():
    with pytest.raises(ParameterError, match=r"n_levels=9 must be an int in \[1, 8\] for a 8192-sample"):
        fast_kurtogram(np.ones(N), FS, n_levels=9)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"fault_frequencies_hz": {"outer": 75.0}}, "unknown fault type 'outer'.*valid keys: ball, cage"),
        ({"fault_frequencies_hz": {}}, "must be a non-empty dict"),
        ({"fault_frequencies_hz": {"cage": -1.0}}, "must be a positive finite frequency"),
        ({"fault_frequencies_hz": {"cage": 8000.0}}, r"is not below fs/2=7680 Hz"),
        ({"fault_frequencies_hz": FF, "n_harmonics": 0}, r"n_harmonics=0 must be an int in \[1, 20\]"),
        ({"fault_frequencies_hz": FF, "slip_tolerance": 0.5}, r"slip_tolerance=0.5 must be in \[0, 0.1\]"),
        ({"fault_frequencies_hz": FF, "threshold_score": 0}, "threshold_score=0 must be a positive number"),
        ({"fault_frequencies_hz": FF, "wide_band_margin": 0}, r"wide_band_margin=0 must be in \(0, 1\]"),
        ({"fault_frequencies_hz": FF, "n_candidates": 0}, "n_candidates=0 must be an int >= 1"),
    ],
)
def test_select_band_validation(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        select_band(np.ones(N), FS, **kwargs)
