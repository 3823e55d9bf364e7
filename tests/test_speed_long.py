"""The long-record speed pass's kernels give the numbers of the forms they replace: the envelope
path's closed-form passage alignment, its smoothing of the passage matrix, its bootstrap averages
from passage counts, and the products kept on the calling thread."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.lib.stride_tricks import sliding_window_view
from scipy import signal as sps


def _ncc_reference(e, starts, tmpl, n_lags):
    """The window-by-window normalised cross-correlation ``impacts._align`` computed before."""
    out = []
    for s in starts:
        wins = sliding_window_view(e[s: s + tmpl.size + n_lags - 1], tmpl.size)
        wins = wins - wins.mean(axis=1, keepdims=True)
        out.append(wins @ tmpl / (np.linalg.norm(wins, axis=1) + 1e-300))
    return np.array(out)


def _envelope_record(n, period, seed):
    """A squared-envelope-like record: decaying bursts once a period (with jitter) over a floor."""
    rng = np.random.default_rng(seed)
    e = 0.05 * rng.random(n) ** 2
    t = np.arange(200)
    burst = np.exp(-t / 15.0) * (1 + 0.3 * np.sin(t / 3.0))
    for c in np.arange(50, n - 300, period):
        c = int(c + rng.integers(-5, 6))
        e[c: c + 200] += (1 + 0.2 * rng.standard_normal()) * burst
    return e


@pytest.mark.parametrize(("period", "n_lags"), [(400, 25), (731, 45), (97, 7)])
def test_closed_form_alignment_correlation_is_the_window_by_window_one(period, n_lags):
    from diagnostics.events.impacts import _ncc

    e = _envelope_record(40 * period, period, period)
    size = period - 10
    starts = np.arange(20, 40 * period - size - n_lags - 20, period)
    tmpl = e[starts[3]: starts[3] + size].copy()
    tmpl -= tmpl.mean()
    tmpl /= np.linalg.norm(tmpl)
    got, ref = _ncc(e, starts, tmpl, n_lags), _ncc_reference(e, starts, tmpl, n_lags)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-10)
    assert np.array_equal(np.argmax(got, axis=1), np.argmax(ref, axis=1))
    assert np.ptp(np.argmax(ref, axis=1)) > 0  # the jitter is found: the lags differ between passages


@pytest.mark.parametrize("n", [3, 4, 5, 8])
def test_row_smoothing_is_scipys_same_convolution(n):
    from diagnostics.events.impacts import _convolve_rows_same

    rng = np.random.default_rng(n)
    w = rng.random((30, 211)) ** 4
    k = np.hanning(n + 2)[1:-1]
    k /= k.sum()
    ref = sps.convolve(w, k[None, :], mode="same", method="direct")
    np.testing.assert_allclose(_convolve_rows_same(w, k), ref, rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize(("m", "k", "n"), [(100, 366, 715), (3, 40, 50), (1, 1000, 1000), (700, 10, 3)])
def test_blocked_products_are_the_product(m, k, n):
    from diagnostics._products import rows_matmul

    rng = np.random.default_rng(m + k + n)
    a, b = rng.standard_normal((m, k)), rng.standard_normal((k, n))
    np.testing.assert_allclose(rows_matmul(a, b), a @ b, rtol=1e-12, atol=1e-12)


def test_bootstrap_averages_from_counts_are_the_resampled_means():
    from diagnostics._products import rows_matmul

    rng = np.random.default_rng(3)
    wins = rng.random((57, 130)) ** 2
    draw = np.random.default_rng(0)
    picks = [draw.integers(0, 57, 57) for _ in range(20)]
    counts = np.stack([np.bincount(p, minlength=57) for p in picks]) / 57
    ref = np.array([wins[p].mean(axis=0) for p in picks])
    np.testing.assert_allclose(rows_matmul(counts, wins), ref, rtol=1e-12, atol=0)


def test_table_phasors_are_the_complex_exp_to_rounding():
    from diagnostics.events.passages import _table_phasors

    rng = np.random.default_rng(8)
    for n_rows, n_fft in [(366, 1500), (40, 480), (3, 1001), (5, 2), (200, 97)]:
        frac = rng.random(n_rows)
        ref = np.exp(2j * np.pi * np.outer(frac, np.arange(n_fft // 2 + 1)) / n_fft)
        got = _table_phasors(frac, n_fft // 2 + 1, n_fft)
        assert got.shape == ref.shape
        np.testing.assert_allclose(got, ref, rtol=0, atol=4e-15)


def test_long_record_windows_are_the_plain_windows_to_rounding(monkeypatch):
    from diagnostics.events import passages

    rng = np.random.default_rng(5)
    y = rng.standard_normal(6000)
    starts = np.sort(rng.uniform(-5.0, 5800.0, 50))
    exact = passages._windows(y, starts, 120)
    monkeypatch.setattr(passages, "TABLE_PHASORS_MIN_SAMPLES", 1000)
    table = passages._windows(y, starts, 120)
    assert not np.array_equal(table, exact)  # the long-record path was taken
    np.testing.assert_allclose(table, exact, rtol=0, atol=1e-13 * np.abs(exact).max())


@pytest.mark.parametrize(("n", "n_levels"), [(8192, 6), (20001, 7), (65536, 8)])
def test_filter_bank_rows_are_the_padded_inverse_transforms_bit_for_bit(n, n_levels):
    import scipy.fft as sfft

    from diagnostics import kurtogram

    x = np.random.default_rng(n).standard_normal(n)
    spec = sfft.rfft(x - x.mean())
    for level, lo, hi, env in kurtogram._filter_bank(x, 15360.0, n_levels, oversample=2):
        n_bands = round(7680.0 / (hi[0] - lo[0]))
        m = kurtogram._envelope_length(kurtogram._band_starts(n, n_bands)[2])
        idx, mask = kurtogram._band_bins(n, n_bands)
        ref = sfft.ifft(np.where(mask, spec[idx], 0.0), n=2 * m, axis=-1)  # the form it replaces
        assert np.array_equal(env, ref), level


@pytest.mark.parametrize("n", [262144, 4097, 1000, 64, 7])
def test_analytic_power_is_the_squared_hilbert_envelope(n):
    from diagnostics.events.impacts import _analytic_power

    rng = np.random.default_rng(n)
    y = sps.sosfilt(sps.butter(4, (0.1, 0.3), "bandpass", output="sos"), rng.standard_normal(n))
    ref = np.abs(sps.hilbert(y)) ** 2
    np.testing.assert_allclose(_analytic_power(y), ref, rtol=0, atol=4e-15 * ref.max())
