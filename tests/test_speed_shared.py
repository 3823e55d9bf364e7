"""The fourth speed pass's kernels give the numbers of the forms they replace: the filter bank shared
by band selection and detection, the SES cut at the bins the combs read, the chirp-transform SES of
the identification, the direct alignment correlation and the passage-window phasors."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.fft as sfft
from test_speed_equivalence import _record  # bursts ringing at 3.5 kHz, 75 per second, at FS

FF = {"outer_race": 75.0, "inner_race": 124.0, "ball": 96.5, "cage": 9.4}
FS = 15360.0


def _n_cols(n):
    from diagnostics import detection, kurtogram

    return max(kurtogram.ses_columns(FS, n, FF, n_harmonics=3, slip_tolerance=0.02),
               detection.comb_columns(FS, n, FF))


@pytest.mark.parametrize("n", [8192, 20000])
def test_band_selection_from_shared_spectra_is_its_own(n):
    from diagnostics import kurtogram

    for seed in range(3):
        x = _record(n, seed) if seed < 2 else np.random.default_rng(seed).standard_normal(n)
        ref = kurtogram.select_band(x, FS, fault_frequencies_hz=FF)
        shared = kurtogram.band_spectra(x, FS, n_cols=_n_cols(n))
        got = kurtogram.select_band(x, FS, fault_frequencies_hz=FF, spectra=shared)
        assert got.to_dict() == ref.to_dict()


def test_band_selection_on_the_cut_ses_is_the_whole_ses_selection(monkeypatch):
    from diagnostics import kurtogram

    for seed in range(3):
        x = _record(12000, seed) if seed < 2 else np.random.default_rng(seed).standard_normal(12000)
        got = kurtogram.select_band(x, FS, fault_frequencies_hz=FF)
        monkeypatch.setattr(kurtogram, "ses_columns", lambda *a, **k: 10**9)  # every bin of every SES
        ref = kurtogram.select_band(x, FS, fault_frequencies_hz=FF)
        monkeypatch.undo()
        assert got.to_dict() == ref.to_dict()


def test_detection_from_shared_spectra_is_its_own_and_unfit_spectra_are_not_used():
    from diagnostics import detection, kurtogram

    x = _record(20000, seed=4)
    ref = detection.comb_statistics(x, FS, fault_frequencies_hz=FF)
    shared = kurtogram.band_spectra(x, FS, n_cols=_n_cols(x.size))
    got = detection.comb_statistics(x, FS, fault_frequencies_hz=FF, spectra=shared)
    for k, c in ref.items():
        g = got[k]
        assert g.band_hz == c.band_hz and g.n_bands == c.n_bands
        assert g.score == pytest.approx(c.score, rel=1e-12, abs=1e-12)
        assert g.effect_total == pytest.approx(c.effect_total, rel=1e-12)
        assert g.effect_vc == pytest.approx(c.effect_vc, rel=1e-12)
    # too few bins, or another record length: the filter bank is run (bit for bit the plain result)
    few = kurtogram.band_spectra(x, FS, n_cols=10)
    other = kurtogram.band_spectra(x[:-1], FS, n_cols=_n_cols(x.size))
    for sp in (few, other):
        got = detection.comb_statistics(x, FS, fault_frequencies_hz=FF, spectra=sp)
        assert {k: v.to_dict() for k, v in got.items()} == {k: v.to_dict() for k, v in ref.items()}


def test_comb_scores_with_details_are_harmonic_evidence_per_band_limits():
    from diagnostics.faults import harmonic_evidence, harmonic_scores_rows

    rng = np.random.default_rng(5)
    df, f0s = 0.5, np.array([7.3, 11.0, 3.1])
    ses = rng.rayleigh(1.0, (9, 400))
    ses[:, 15] += 8.0  # a line near 7.3 Hz
    max_hz = rng.uniform(5.0, 198.0, 9)
    ref = harmonic_evidence(ses, df, f0s, n_harmonics=4, slip_tolerance=0.02, native_df_hz=df, max_hz=max_hz)
    [(score, available, ratio, peak)] = harmonic_scores_rows(
        [ses], df, f0s, n_harmonics=4, slip_tolerance=0.02, native_df_hz=df, max_hz_rows=[max_hz],
        details=True)
    assert np.array_equal(score, ref["score"]) and np.array_equal(available, ref["available"])
    assert np.array_equal(np.isnan(ratio), np.isnan(ref["ratio"]))
    assert np.array_equal(ratio[available], ref["ratio"][available])
    assert np.array_equal(peak[available], ref["peak_index"][available])
    assert 0 < available.sum() < available.size  # the limits leave some lines out, not all


@pytest.mark.parametrize("n", [17, 1000, 8192, 8193, 40960])
def test_chirp_spectrum_bins_are_the_padded_rfft_magnitudes(n):
    from diagnostics.faults import chirp_spectrum_bins

    rng = np.random.default_rng(n)
    x = rng.standard_normal(n) ** 2 + np.cos(0.01 * np.arange(n))
    n_fft = sfft.next_fast_len(8 * n, real=True)
    ref = np.abs(sfft.rfft(x, n=n_fft))
    for n_bins in (1, 2, 37, n_fft // 10, n_fft // 2 + 1):
        got = chirp_spectrum_bins(x, n_fft, n_bins)
        assert got.shape == (n_bins,)
        np.testing.assert_allclose(got, ref[:n_bins], rtol=0, atol=1e-13 * ref.max())


def test_identification_from_chirp_bins_is_the_padded_fft_one(monkeypatch):
    from diagnostics import faults

    x = _record(8192, seed=6) + 0.3 * np.sin(2 * np.pi * 25.0 * np.arange(8192) / FS)
    kw = dict(fault_frequencies_hz=FF, band_hz=(2500.0, 4500.0), shaft_speed_hz=25.0)
    got = faults.identify_fault(x, FS, **kw)
    monkeypatch.setattr(faults, "CHIRP_MAX_SAMPLES", 0)  # the whole padded FFT
    ref = faults.identify_fault(x, FS, **kw)
    assert got.ses.size == ref.ses.size and got.fault_type == ref.fault_type == "outer_race"
    assert got.frequency_hz == pytest.approx(ref.frequency_hz, rel=1e-12)
    assert got.scores == pytest.approx(ref.scores, rel=1e-9)
    assert got.shaft_score == pytest.approx(ref.shaft_score, rel=1e-9)
    np.testing.assert_allclose(got.ses, ref.ses, rtol=0, atol=1e-12 * ref.ses.max())


def _xcorr_lags_fft(windows, ref, max_lag):
    # diagnostics.events.passages._xcorr_lags as it was: the whole correlation by FFT
    w = windows - windows.mean(axis=1, keepdims=True)
    r = ref - ref.mean()
    n_fft = sfft.next_fast_len(2 * w.shape[1], real=True)
    c = sfft.irfft(sfft.rfft(w, n_fft, axis=1) * np.conj(sfft.rfft(r, n_fft))[None, :], n_fft, axis=1)
    c = np.concatenate([c[:, n_fft - max_lag:], c[:, :max_lag + 1]], axis=1)
    from diagnostics.events.passages import peak_lags

    return peak_lags(c, max_lag)  # the same peak refinement: the correlations are compared


@pytest.mark.parametrize(("rows", "size", "max_lag"),
                         [(40, 202, 3), (40, 202, 10), (7, 731, 22), (300, 64, 6)])
def test_direct_alignment_lags_are_the_fft_correlation_ones(rows, size, max_lag):
    from diagnostics.events.passages import _xcorr_lags

    rng = np.random.default_rng(size + max_lag)
    base = np.sin(0.3 * np.arange(size)) * np.exp(-np.arange(size) / 40.0)
    w = np.array([np.roll(base, int(rng.integers(-max_lag, max_lag + 1))) for _ in range(rows)])
    w += 0.3 * rng.standard_normal(w.shape)
    got, ref = _xcorr_lags(w, base, max_lag), _xcorr_lags_fft(w, base, max_lag)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-10)
    assert np.abs(got).max() > 1  # the windows were shifted: the lags were found, not zero


def test_window_phasors_are_the_complex_exp_bit_for_bit():
    from diagnostics.events.passages import _phasors

    rng = np.random.default_rng(7)
    for n_rows, n_fft in [(40, 480), (1290, 480), (7, 96), (3, 1001)]:
        b = np.outer(rng.random(n_rows), np.arange(n_fft // 2 + 1))
        assert np.array_equal(_phasors(b, n_fft), np.exp(2j * np.pi * b / n_fft))
