"""The band-selection speed pass for long records gives the numbers of the forms it replaces:
Bluestein's chirp over fast lengths (``diagnostics._chirp``) for the first SES bins of long bands,
the detection's filter bank restricted to the bands it reads, and the raw filter bank shared by band
selection and detection above 2^18 samples while its rows fit the budget."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.fft as sfft
from test_speed_equivalence import _record  # bursts ringing at 3.5 kHz, 75 per second, at FS

FF = {"outer_race": 75.0, "inner_race": 124.0, "ball": 96.5, "cage": 9.4}
FS = 15360.0


@pytest.mark.parametrize(("n_in", "n_fft", "n_out"),
                         [(1, 1, 1), (7, 7, 7), (5, 13, 13), (331, 662, 40), (2731, 5462, 5462),
                          (43691, 87382, 2000)])
def test_chirp_rows_are_the_dft(n_in, n_fft, n_out):
    from diagnostics._chirp import chirp_dft_rows

    rng = np.random.default_rng(n_fft)
    x = rng.standard_normal((3, n_in)) + 1j * rng.standard_normal((3, n_in))
    fwd = sfft.fft(x, n=n_fft, axis=-1)[:, :n_out]
    inv = n_fft * sfft.ifft(x, n=n_fft, axis=-1)[:, :n_out]
    for sign, ref in ((-1, fwd), (1, inv)):
        got = chirp_dft_rows(x, n_fft, n_out, sign=sign)
        assert got.shape == (3, n_out)
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-13 * np.abs(ref).max())
    # real rows, written in place into an array they share memory with
    r = rng.standard_normal((2, n_in))
    buf = np.zeros((2, max(n_in, n_out)), dtype=complex)
    buf[:, :n_in] = r
    got = chirp_dft_rows(buf[:, :n_in], n_fft, n_out, sign=-1, out=buf)
    ref = sfft.fft(r, n=n_fft, axis=-1)[:, :n_out]
    np.testing.assert_allclose(got[:, :n_out], ref, rtol=0, atol=1e-13 * np.abs(ref).max())


def test_chirp_rows_of_a_long_transform_use_an_uncached_plan_with_the_same_numbers(monkeypatch):
    from diagnostics import _chirp

    x = np.random.default_rng(3).standard_normal((2, 3001))
    cached = _chirp.chirp_dft_rows(x, 6002, 300, sign=-1)
    monkeypatch.setattr(_chirp, "CHIRP_CACHE_MAX", 0)
    _chirp._chirp_plan_cached.cache_clear()
    assert np.array_equal(_chirp.chirp_dft_rows(x, 6002, 300, sign=-1), cached)
    assert _chirp._chirp_plan_cached.cache_info().currsize == 0


def test_ses_bins_by_chirp_are_the_rfft_bins_and_short_records_keep_pocketfft(monkeypatch):
    from diagnostics import kurtogram

    rng = np.random.default_rng(7)
    e2 = rng.standard_normal((3, 2 * 43691)) ** 2  # a 262,144-point record's 1/3-level band
    ref = np.abs(sfft.rfft(e2, axis=-1)[:, :2000])
    calls = []
    real = kurtogram.chirp_dft_rows
    monkeypatch.setattr(kurtogram, "chirp_dft_rows", lambda *a, **k: calls.append(1) or real(*a, **k))
    got = kurtogram.ses_bins(e2.copy(), 2000, 262144)
    assert calls and got.shape == ref.shape
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-13 * ref.max())
    # a record up to CHIRP_MIN_SAMPLES, most bins wanted, or a length without a large prime factor:
    # pocketfft, bit for bit
    calls.clear()
    for arr, cols, n in ((e2, 2000, 65536), (e2, 40000, 262144), (e2[:, :65536], 2000, 262144),
                         (e2[:, :70000], 2000, 262144)):  # 2^4·5^4·7: pocketfft transforms it directly
        ref = np.abs(sfft.rfft(arr, axis=-1)[:, :cols])
        assert np.array_equal(kurtogram.ses_bins(arr.copy(), cols, n), ref)
    assert not calls


def test_filter_bank_keeps_the_chosen_bands_bit_for_bit():
    from diagnostics.kurtogram import _filter_bank

    x = _record(20000, seed=2)
    whole = list(_filter_bank(x, FS, 6, oversample=2))

    def keep(lo, hi):
        return (lo >= 1000.0) & (hi - lo >= 400.0)

    part = list(_filter_bank(x, FS, 6, oversample=2, keep=keep))
    expect = [(lv, lo, hi, env) for lv, lo, hi, env in whole if keep(lo, hi).any()]
    assert len(part) == len(expect) < len(whole)
    for (lv, lo, hi, env), (lv0, lo0, hi0, env0) in zip(part, expect, strict=True):
        sel = keep(lo0, hi0)
        assert lv == lv0 and np.array_equal(lo, lo0[sel]) and np.array_equal(hi, hi0[sel])
        assert np.array_equal(env, env0[sel])


def test_bank_floats_count_the_shared_rows():
    from diagnostics import kurtogram

    for n, cols in ((8192, 600), (20000, 2100), (20001, 50)):
        sp = kurtogram.band_spectra(_record(n, seed=1), FS, n_cols=cols)
        assert kurtogram.bank_floats(n, cols) == sum(row[4].size for row in sp.rows)
    assert kurtogram.shares_bank(262144, 7565) and kurtogram.shares_bank(1_000_000, 28830)
    assert not kurtogram.shares_bank(10_000_000, 288211)


def test_a_long_record_shares_its_bank_with_the_numbers_of_two_banks(monkeypatch):
    from diagnostics import kurtogram, pipeline

    # a record "above 2^18 samples" in miniature: the rows scored one at a time and, with the budget
    # at 0, the bank computed once for band selection and once for detection (as before)
    x = _record(24000, seed=5)
    monkeypatch.setattr(kurtogram, "CACHED_BANK_SAMPLES", 1 << 12)
    calls = []
    real = kurtogram.band_spectra
    monkeypatch.setattr(pipeline, "band_spectra", lambda *a, **k: calls.append(1) or real(*a, **k))
    cfg = pipeline.DiagnosisConfig(prewhiten=False)
    got = pipeline.DiagnosisPipeline(cfg).run(x, FS, shaft_speed_hz=25.0, bearing="6307", warn=False)
    assert calls == [1]
    monkeypatch.setattr(kurtogram, "SHARED_BANK_FLOATS", 0)
    ref = pipeline.DiagnosisPipeline(cfg).run(x, FS, shaft_speed_hz=25.0, bearing="6307", warn=False)
    assert calls == [1]
    assert got.fault_type == ref.fault_type == "outer_race" and got.band_hz == ref.band_hz
    assert got.verdict == ref.verdict and got.width_mm == ref.width_mm
    assert got.fault_p_value == pytest.approx(ref.fault_p_value, rel=1e-12)
    assert got.fault_statistic == pytest.approx(ref.fault_statistic, rel=1e-12)
    a, b = got.stages.detection, ref.stages.detection
    for k in a.statistics:
        assert a.statistics[k] == pytest.approx(b.statistics[k], rel=1e-12, abs=1e-14)
    assert got.stages.band.to_dict() == ref.stages.band.to_dict()
