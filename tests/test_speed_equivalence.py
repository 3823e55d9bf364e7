"""The faster forms of the diagnosis's kernels give the numbers of the plain forms they replace."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from diagnostics.events.resonance import welch_psd
from diagnostics.events.settings import EventSettings
from diagnostics.events.timing import N_PULSE_FREQUENCIES, lowpass_step, step_pulse, timing_filter_response
from diagnostics.filters import butter_sos
from spall_core.errors import ParameterError


@pytest.mark.parametrize("n", [64, 65, 1000, 8192, 8193, 65536])
@pytest.mark.parametrize("nperseg", [64, 128, 512])
def test_welch_psd_is_scipys_welch_bit_for_bit(n, nperseg):
    rng = np.random.default_rng(n + nperseg)
    x = 3.0 * rng.standard_normal(n) + 1.0 + np.sin(0.3 * np.arange(n))
    nperseg = min(nperseg, n)
    f0, p0 = signal.welch(x, fs=1.0, nperseg=nperseg)
    f1, p1 = welch_psd(x, nperseg)
    assert np.array_equal(f0, f1) and np.array_equal(p0, p1)


def test_welch_psd_leaves_other_dtypes_to_scipy():
    x = np.random.default_rng(0).standard_normal(4096).astype(np.float32)
    _, p0 = signal.welch(x, fs=1.0, nperseg=256)
    _, p1 = welch_psd(x, 256)
    assert p1.dtype == p0.dtype == np.float32 and np.array_equal(p0, p1)


def _direct_pulse(settings, half_samples=40, per_sample=64):
    # the defining integrals over the whole tau grid (no symmetry used)
    hp, lp = settings.highpass_fractions, settings.lowpass_fractions
    nu = np.linspace(hp[0], lp[1], N_PULSE_FREQUENCIES)
    w = timing_filter_response(nu, settings) * np.gradient(nu)
    tau = np.arange(-half_samples * per_sample, half_samples * per_sample + 1) / per_sample
    arg = 2.0 * np.pi * np.outer(tau, nu)
    return tau, (np.sin(arg) @ (w / nu)) / np.pi, 2.0 * (np.cos(arg) @ w)


@pytest.mark.parametrize("highpass", [None, (0.29, 0.33)])
def test_step_pulse_tables_equal_the_direct_integrals_and_are_odd_even(highpass):
    s = EventSettings() if highpass is None else EventSettings(highpass_fractions=highpass,
                                                                 refine_highpass_fractions=None)
    p = step_pulse(s)
    tau, value, slope = _direct_pulse(s)
    assert np.array_equal(p.tau, tau)
    np.testing.assert_allclose(p.value, value, rtol=0, atol=1e-15)
    np.testing.assert_allclose(p.slope, slope, rtol=0, atol=1e-13)
    mid = p.tau.size // 2
    assert p.value[mid] == 0.0
    assert np.array_equal(p.value[:mid][::-1], -p.value[mid + 1:])
    assert np.array_equal(p.slope[:mid][::-1], p.slope[mid + 1:])


def test_lowpass_step_rises_from_0_to_1_through_one_half_at_the_step():
    s = lowpass_step(EventSettings())
    mid = s.tau.size // 2
    assert s.value[mid] == 0.5
    assert abs(s.value[0]) < 0.02 and abs(s.value[-1] - 1.0) < 0.02
    np.testing.assert_allclose(s.value[:mid][::-1] - 0.5, 0.5 - s.value[mid + 1:], rtol=0, atol=1e-15)


def test_butter_sos_is_scipys_design_and_each_caller_gets_its_own_copy():
    ref = signal.butter(4, [0.1, 0.3], "bandpass", output="sos")
    a = butter_sos(4, (0.1, 0.3), "bandpass")
    assert np.array_equal(a, ref)
    a[:] = 0.0
    assert np.array_equal(butter_sos(4, [0.1, 0.3], "bandpass"), ref)
    assert np.array_equal(butter_sos(2, 3000.0, "highpass", 15360.0),
                          signal.butter(2, 3000.0, "highpass", fs=15360.0, output="sos"))


def _fresh_tables(settings):
    from diagnostics.events import timing

    timing._pulse_cached.cache_clear()
    timing._lowpass_step_cached.cache_clear()
    return timing.step_pulse(settings), timing.lowpass_step(settings)


def test_tables_stored_on_disk_come_back_bit_for_bit_and_a_bad_file_is_recomputed(tmp_path, monkeypatch):
    monkeypatch.setenv("SPALL_CACHE_DIR", str(tmp_path / "cache"))
    s = EventSettings(highpass_fractions=(0.25, 0.3), refine_highpass_fractions=None)
    computed = _fresh_tables(s)
    files = sorted((tmp_path / "cache").glob("timing-*.npz"))
    assert len(files) == 2
    loaded = _fresh_tables(s)
    for a, b in zip(computed, loaded, strict=True):
        assert a is not b and np.array_equal(a.value, b.value) and np.array_equal(a.slope, b.slope)
    for f in files:
        f.write_bytes(b"not an npz")
    again = _fresh_tables(s)
    assert np.array_equal(again[0].value, computed[0].value)
    assert all(f.stat().st_size > 1000 for f in files)  # rewritten whole
    _fresh_tables(EventSettings())  # leave the process's own caches as the rest of the tests expect


def test_an_empty_cache_dir_turns_the_disk_cache_off(tmp_path, monkeypatch):
    monkeypatch.setenv("SPALL_CACHE_DIR", "")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    s = EventSettings(highpass_fractions=(0.26, 0.3), refine_highpass_fractions=None)
    p, _ = _fresh_tables(s)
    assert np.array_equal(p.tau, _direct_pulse(s)[0])
    assert not any(tmp_path.rglob("*.npz"))


def _foot_full_scan(level, crossing, core):
    # diagnostics.events.impacts._foot as it was: the exact error of every hinge, one by one
    top = core + int(np.argmax(level[core: core + max(1, core - crossing) + 1]))
    lo = max(0, crossing - 2 * (top - crossing) - 4)
    seg = level[lo: top + 1]
    if seg.size < 6:
        return crossing
    t = np.arange(seg.size, dtype=float)
    best, best_k = np.inf, crossing - lo
    for k in range(1, min(seg.size - 2, top - lo)):
        flat = seg[:k].mean()
        tt = t[k:] - t[k]
        slope = np.dot(tt, seg[k:] - flat) / max(np.dot(tt, tt), 1e-12)
        sse = float(np.sum((seg[:k] - flat) ** 2) + np.sum((seg[k:] - flat - slope * tt) ** 2))
        if sse < best:
            best, best_k = sse, k
    return lo + best_k


def test_entry_foot_is_the_full_scans_choice_including_ties():
    from diagnostics.events.impacts import _foot

    rng = np.random.default_rng(7)
    for trial in range(240):
        n = int(rng.integers(20, 600))
        x = np.arange(n)
        h = int(rng.integers(2, n - 5))
        rise = -30.0 + (x - h) * rng.uniform(0.01, 2.0)
        if trial % 3 == 0:  # a noisy flat-then-rising dB level
            lev = np.where(x < h, -30.0, rise) + rng.normal(0.0, rng.uniform(0.01, 3.0), n)
        elif trial % 3 == 1:  # whole dB steps: many hinges with exactly equal errors
            lev = np.round(np.where(x < h, -40.0, -40.0 + (x - h) * 0.5))
        else:  # noise only
            lev = rng.normal(-20.0, 5.0, n)
        lev = np.minimum(lev, 0.0)
        lev[-1] = 0.0
        core = int(rng.integers(n // 2, n - 1))
        crossing = int(rng.integers(0, core + 1))
        assert _foot(lev, crossing, core) == _foot_full_scan(lev, crossing, core), trial


def _background_median_full_sort(ses, bg_idx):
    # diagnostics.faults.harmonic_evidence's median as it was: one padded matrix, fully sorted
    width = max(r.size for r in bg_idx)
    idx = np.zeros((len(bg_idx), width), dtype=int)
    mask = np.zeros((len(bg_idx), width), dtype=bool)
    for i, r in enumerate(bg_idx):
        idx[i, : r.size], mask[i, : r.size] = r, True
    bg = np.sort(np.where(mask, ses[..., idx], np.inf), axis=-1)
    cnt = mask.sum(axis=-1)
    lines = np.arange(cnt.size)
    return 0.5 * (bg[..., lines, (cnt - 1) // 2] + bg[..., lines, cnt // 2])


@pytest.mark.parametrize("lead", [(), (7,), (3, 5)])
def test_background_median_by_partition_is_the_full_sorts(lead, monkeypatch):
    from diagnostics import faults

    rng = np.random.default_rng(len(lead))
    for trial in range(40):
        n_bins = int(rng.integers(20, 400))
        ses = rng.rayleigh(1.0, (*lead, n_bins))
        if trial % 2:  # many exact ties
            ses = np.round(ses, 1)
        bg_idx = tuple(np.sort(rng.choice(n_bins, int(rng.integers(1, n_bins)), replace=False))
                       for _ in range(int(rng.integers(1, 9))))
        ref = _background_median_full_sort(ses, bg_idx)
        assert np.array_equal(faults._background_median(ses, bg_idx), ref)
        monkeypatch.setattr(faults, "_MEDIAN_BLOCK", 7)  # blocks of one or a few rows
        assert np.array_equal(faults._background_median(ses, bg_idx), ref)
        monkeypatch.undo()


def test_comb_line_indices_are_cached_and_read_only():
    from diagnostics.faults import _comb_lines, harmonic_evidence

    ses = np.random.default_rng(1).rayleigh(1.0, (4, 3000))
    a = harmonic_evidence(ses, 1.875, [60.5, 91.0], n_harmonics=3, slip_tolerance=0.02)
    hits = _comb_lines.cache_info().hits
    b = harmonic_evidence(ses, 1.875, [60.5, 91.0], n_harmonics=3, slip_tolerance=0.02)
    assert _comb_lines.cache_info().hits == hits + 1
    assert all(np.array_equal(a[k], b[k], equal_nan=True) for k in a)
    widx = _comb_lines.__wrapped__((60.5,), 3, 0.02, 1.875, 1.875, 3000, ())[0]
    with pytest.raises(ValueError):
        _comb_lines((60.5,), 3, 0.02, 1.875, 1.875, 3000, ())[0][0, 0] = widx[0, 0] + 1


def test_stacked_least_squares_are_lstsq_bit_for_bit():
    from diagnostics.events.fit import _lstsq_stack

    rng = np.random.default_rng(5)
    for m, p in [(8, 2), (7, 3), (30, 2), (3, 3)]:
        a, b = rng.normal(size=(25, m, p)), rng.normal(size=(25, m))
        a[3, :, -1] = a[3, :, 0]  # a rank-deficient one
        ref = np.array([np.linalg.lstsq(ai, bi, rcond=None)[0] for ai, bi in zip(a, b, strict=True)])
        assert np.array_equal(_lstsq_stack(a, b), ref)


def _onset_scan_one_by_one(y, n, step, grid, *, sign, before=6.0, after=2.0, keep=0.8, min_height=0.25):
    # diagnostics.events.fit._onset_scan as it was: two lstsq calls per onset
    from diagnostics.events.fit import _first_onset

    shares, heights = np.zeros(len(grid)), np.zeros(len(grid))
    for i, t in enumerate(grid):
        m = (n > t - before) & (n < t + after)
        n_in = int(np.count_nonzero(m))
        if n_in < 5:
            continue
        ym, rel = y[m], n[m] - t
        base = np.column_stack([np.ones(n_in), rel])
        full = np.column_stack([base, step(rel)])
        c0, *_ = np.linalg.lstsq(base, ym, rcond=None)
        c1, *_ = np.linalg.lstsq(full, ym, rcond=None)
        r0, r1 = ym - base @ c0, ym - full @ c1
        if np.sign(c1[2]) == sign:
            shares[i] = 1.0 - (r1 @ r1) / max(r0 @ r0, 1e-300)
            heights[i] = abs(c1[2])
    return _first_onset(grid, shares, heights, keep=keep, min_height=min_height)  # the shared peak rule


def _scan_entry_one_by_one(y, n, pulse, t_b, amp_b, grid, margin):
    # diagnostics.events.fit._scan_entry as it was: one _pair_rss (lstsq) per onset
    best = (np.inf, None, 0.0)
    for t_a in grid:
        m = (n > t_a - margin) & (n < t_b + margin)
        d = np.column_stack([pulse(n[m] - t_a), pulse(n[m] - t_b)])
        coef, *_ = np.linalg.lstsq(d, y[m], rcond=None)
        res = y[m] - d @ coef
        r = float(res @ res) / m.sum()
        if np.sign(coef[0]) == -np.sign(amp_b) and np.sign(coef[1]) == np.sign(amp_b) and r < best[0]:
            best = (r, float(t_a), float(coef[0]))
    return best[1], best[2]


def test_batched_onset_and_entry_scans_are_the_one_by_one_scans():
    from diagnostics.events.fit import _onset_scan, _scan_entry

    s = EventSettings()
    step, pulse = lowpass_step(s), step_pulse(s)
    rng = np.random.default_rng(11)
    for trial in range(120):
        size = int(rng.integers(60, 700))
        n = np.arange(size, dtype=float)
        y = rng.normal(size=size).cumsum() * rng.uniform(0.01, 10.0)
        if trial % 4 == 0:  # coarse values: exact ties between onsets
            y = np.round(y, 1)
        lo = rng.uniform(2.0, size - 30.0)
        grid = np.union1d(np.arange(lo, lo + 16.0, 0.25), np.arange(lo + 10.0, lo + 18.0, 0.25))
        t_b = lo + 20.0
        entry = np.arange(t_b - 12.0, t_b - 0.75, 0.125)
        for sign in (-1.0, 1.0):
            ref = _onset_scan_one_by_one(y, n, step, grid, sign=sign)
            assert _onset_scan(y, n, step, grid, sign=sign) == ref
            assert (_scan_entry(y, n, pulse, t_b, sign, entry, s)
                    == _scan_entry_one_by_one(y, n, pulse, t_b, sign, entry, s.fit_margin_samples))


def test_bootstrap_in_blocks_is_the_bootstrap_in_one_gather(monkeypatch):
    from diagnostics.events import bootstrap

    rng = np.random.default_rng(2)
    pulse = step_pulse(EventSettings())
    n = np.arange(40, 80, dtype=float)
    windows = 0.05 * rng.normal(size=(57, n.size)) + pulse(n - 55.3) - 0.8 * pulse(n - 61.9)
    ref = bootstrap._bootstrap_t_ab(windows, n, pulse, 55.3, 61.9, n_boot=50, rng=3)
    monkeypatch.setattr(bootstrap, "_GATHER_BLOCK", 3 * 57 * n.size)  # blocks of 3 replicates
    assert np.array_equal(bootstrap._bootstrap_t_ab(windows, n, pulse, 55.3, 61.9, n_boot=50, rng=3), ref)


def _record(n, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 15360.0
    x = rng.standard_normal(n)
    for t0 in np.arange(0.003, t[-1], 1 / 75.0):  # bursts ringing at 3.5 kHz, 75 per second
        tau = np.maximum(t - t0, 0.0)
        x += 8.0 * np.where(t >= t0, np.exp(-900 * tau) * np.sin(2 * np.pi * 3500 * tau), 0.0)
    return x


def test_filter_bank_in_blocks_of_bands_gives_the_same_selection(monkeypatch):
    from diagnostics import kurtogram

    ff = {"outer_race": 75.0, "inner_race": 124.0, "ball": 96.5, "cage": 9.4}
    x = _record(20000)
    ref = kurtogram.select_band(x, 15360.0, fault_frequencies_hz=ff)
    ref_k = kurtogram.fast_kurtogram(x, 15360.0)
    monkeypatch.setattr(kurtogram, "BANK_BLOCK", 700)  # a few bands per block, a band per block
    got = kurtogram.select_band(x, 15360.0, fault_frequencies_hz=ff)
    got_k = kurtogram.fast_kurtogram(x, 15360.0)
    assert got.to_dict() == ref.to_dict() and got_k.to_dict() == ref_k.to_dict()


def test_only_long_bands_get_a_fast_envelope_length():
    from scipy import fft as sfft

    from diagnostics.kurtogram import EXACT_BAND_BINS, _envelope_length

    assert _envelope_length(43691) == 43691  # HIT-SM's 1/3-level bands: exact
    assert _envelope_length(EXACT_BAND_BINS) == EXACT_BAND_BINS
    m = 166667  # a prime: the 1/3 level of a 10^6-sample record
    assert _envelope_length(m) == sfft.next_fast_len(m) and 0 < _envelope_length(m) - m < 1e-3 * m


def test_windows_in_blocks_and_pairs_are_the_plain_windows(monkeypatch):
    from test_speed_events import _plain_windows as plain  # passages._windows as it was

    from diagnostics.events import passages

    rng = np.random.default_rng(4)
    y, x = rng.standard_normal(5000), rng.standard_normal(5000)
    starts = np.sort(rng.uniform(-5.0, 4900.0, 60))
    a, b = plain(y, starts, 90), plain(x, starts, 90)
    for block in (passages.WINDOW_BLOCK, 500, 1):
        monkeypatch.setattr(passages, "WINDOW_BLOCK", block)
        c, d = passages._windows_of((y, x), starts, 90)
        assert np.array_equal(a, c) and np.array_equal(b, d) and a.strides == c.strides
        assert np.array_equal(passages._windows(y, starts, 90), a)


@pytest.mark.parametrize("block", [1 << 21, 3000])
def test_comb_statistic_by_blocks_is_the_one_padded_matrix(monkeypatch, block):
    from diagnostics import detection

    calls, real = [], detection._comb_block

    def spy(ses, *rest):
        calls.append((ses, rest))
        return real(ses, *rest)

    monkeypatch.setattr(detection, "_comb_block", spy)
    monkeypatch.setattr(detection, "COMB_BLOCK", block)
    ff = {"outer_race": 75.0, "inner_race": 124.0, "ball": 96.5, "cage": 9.4}
    detection.comb_statistics(_record(30000, seed=3), 15360.0, fault_frequencies_hz=ff)
    assert (len(calls) > 3) == (block < 1 << 20)
    # the statistic as it was: every band in one matrix padded to the widest band's SES
    width = max(b.shape[1] for b, _ in calls)
    padded = np.zeros((sum(b.shape[0] for b, _ in calls), width))
    r0 = 0
    for b, _ in calls:
        padded[r0:r0 + b.shape[0], :b.shape[1]] = b
        r0 += b.shape[0]
    df, f0s, n_h, s, _ = calls[0][1]
    avail, score, amp = real(padded, df, f0s, n_h, s, np.concatenate([rest[-1] for _, rest in calls]))
    parts = [real(b, *rest) for b, rest in calls]
    assert np.array_equal(np.concatenate([p[0] for p in parts]), avail)
    assert np.array_equal(np.concatenate([p[1] for p in parts]), score)
    amp_blocks = np.concatenate([p[2] for p in parts])
    assert np.array_equal(np.where(avail, amp_blocks, 0.0), np.where(avail, amp, 0.0))


def test_pulse_and_slope_read_together_are_the_separate_reads():
    for p in (step_pulse(EventSettings()), lowpass_step(EventSettings())):
        rng = np.random.default_rng(8)
        # inside, outside and on the table's ends, in 1-, 2- and 3-D
        t = np.r_[rng.uniform(-45.0, 45.0, 500), p.tau[0], p.tau[-1], p.tau[-2], -1e9, 1e9, np.nan]
        for shape in [(t.size,), (t.size // 7, 7), (t.size // 14, 2, 7)]:
            tt = t[: int(np.prod(shape))].reshape(shape)
            value, slope = p.with_derivative(tt)
            assert np.array_equal(value, p(tt)) and np.array_equal(slope, p.derivative(tt))
            # the plain interpolation as it was
            idx = (tt - p.tau[0]) / p.step
            i0 = np.floor(idx)
            inside = (i0 >= 0) & (i0 < p.tau.size - 1)
            i0 = np.where(inside, i0, 0).astype(int)
            fr = idx - i0
            ref = np.where(inside, p.value[i0] * (1.0 - fr) + p.value[i0 + 1] * fr, 0.0)
            assert np.array_equal(value, ref)


def test_pair_columns_and_single_lstsq_are_the_plain_forms():
    from diagnostics.events.fit import _lstsq1, _pair_columns

    pulse = step_pulse(EventSettings())
    n = np.arange(30.0, 75.0)
    rng = np.random.default_rng(9)
    for t_a, t_b in [(41.3, 52.9), (40.0, 60.0), (np.float64(44.125), 47.5)]:
        design, slope_a, slope_b = _pair_columns(pulse, n, t_a, t_b)
        assert np.array_equal(design, np.column_stack([pulse(n - t_a), pulse(n - t_b)]))
        assert np.array_equal(slope_a, pulse.derivative(n - t_a))
        assert np.array_equal(slope_b, pulse.derivative(n - t_b))
        y = rng.normal(size=n.size)
        assert np.array_equal(_lstsq1(design, y), np.linalg.lstsq(design, y, rcond=None)[0])


@pytest.mark.parametrize("axis", [-1, 0])
def test_sosfiltfilt_with_cached_initial_conditions_is_scipys(axis):
    from diagnostics.filters import sosfiltfilt

    rng = np.random.default_rng(10)
    x = rng.standard_normal((300, 4)) if axis == 0 else rng.standard_normal((3, 500))
    for sos in (butter_sos(4, (0.05, 0.8), "bandpass"), butter_sos(2, 0.03, "highpass"),
                butter_sos(4, 3000.0, "lowpass", 15360.0)):
        for padlen in (None, 0, 7):
            ref = signal.sosfiltfilt(sos, x, axis=axis, padlen=padlen)
            assert np.array_equal(sosfiltfilt(sos, x, axis=axis, padlen=padlen), ref)
            assert np.array_equal(sosfiltfilt(sos, x, axis=axis, padlen=padlen), ref)  # from the cache
    with pytest.raises(ValueError):  # scipy's own check of a record shorter than the padding
        sosfiltfilt(butter_sos(4, (0.05, 0.8), "bandpass"), np.ones(20))


def test_window_runs_are_the_rows_flatnonzero():
    from diagnostics.events.fit import _runs

    n = np.arange(80, dtype=float)
    grid = np.r_[np.arange(-9.0, 90.0, 0.25), 3.0, 79.5]
    for lo, hi in [(6.0, 2.0), (12.0, 12.0), (0.1, 0.1)]:
        inside = (n[None, :] > grid[:, None] - lo) & (n[None, :] < grid[:, None] + hi)
        got = _runs(inside)
        assert len(got) == grid.size
        assert all(np.array_equal(g, np.flatnonzero(r)) for g, r in zip(got, inside, strict=True))


def test_kurtogram_rows_scored_together_are_scored_one_by_one():
    from diagnostics.faults import harmonic_evidence, harmonic_scores_rows

    rng = np.random.default_rng(12)
    f0s = np.array([75.3, 124.1, 96.5, 9.4])
    for trial in range(6):
        df = 15360.0 / 8192 * (1 + trial % 3)
        rows, max_hz = [], []
        for level in range(7):  # bands x bins as a kurtogram's rows: bins halving as bands double
            m = 4096 >> level
            ses = rng.rayleigh(1.0, (2**level, m + 1))
            if trial % 2:  # exact ties, and a comb in some bands
                ses = np.round(ses, 1)
                lines = f0s[0] * np.arange(1, 4)
                ses[:, np.rint(lines[lines < m * df] / df).astype(int)] += 9.0
            rows.append(ses)
            max_hz.append(0.9 * m * df)
        got = harmonic_scores_rows(rows, df, f0s, n_harmonics=3, slip_tolerance=0.02, native_df_hz=df,
                                   max_hz_rows=max_hz)
        for ses, mx, (score, available) in zip(rows, max_hz, got, strict=True):
            ref = harmonic_evidence(ses, df, f0s, n_harmonics=3, slip_tolerance=0.02, native_df_hz=df,
                                    max_hz=mx)
            assert np.array_equal(score, ref["score"]) and np.array_equal(available, ref["available"])
    with pytest.raises(ParameterError):  # lines past the end of a row would be read
        harmonic_scores_rows([rows[-1]], df, f0s, n_harmonics=3, slip_tolerance=0.02, native_df_hz=df,
                             max_hz_rows=[rows[-1].shape[1] * df])


@pytest.mark.parametrize("n", [8192, 20000])
def test_band_selection_with_rows_scored_together_is_the_row_by_row_selection(monkeypatch, n):
    from diagnostics import kurtogram

    ff = {"outer_race": 75.0, "inner_race": 124.0, "ball": 96.5, "cage": 9.4}
    for seed in range(3):
        x = _record(n, seed=seed) if seed < 2 else np.random.default_rng(seed).standard_normal(n)
        ref = kurtogram.select_band(x, 15360.0, fault_frequencies_hz=ff)
        monkeypatch.setattr(kurtogram, "CACHED_BANK_SAMPLES", 64)  # every row on its own, as before
        got = kurtogram.select_band(x, 15360.0, fault_frequencies_hz=ff)
        monkeypatch.undo()
        assert got.to_dict() == ref.to_dict()


def _bootstrap_gauss_newton_einsum(tpl, n, pulse, t_a, t_b, n_iter=3):
    # diagnostics.events.bootstrap's Gauss-Newton steps as they were: einsum over (replicates, width, k)
    ta, tb = np.full(tpl.shape[0], float(t_a)), np.full(tpl.shape[0], float(t_b))
    for _ in range(n_iter):
        pa, pb = pulse(n[None, :] - ta[:, None]), pulse(n[None, :] - tb[:, None])
        da, db = pulse.derivative(n[None, :] - ta[:, None]), pulse.derivative(n[None, :] - tb[:, None])
        d = np.stack([pa, pb], axis=2)
        coef = np.linalg.solve(np.einsum("bwi,bwj->bij", d, d) + 1e-12 * np.eye(2),
                               np.einsum("bwi,bw->bi", d, tpl)[..., None])[..., 0]
        resid = tpl - np.einsum("bwi,bi->bw", d, coef)
        jac = np.stack([pa, pb, -coef[:, :1] * da, -coef[:, 1:] * db], axis=2)
        jtj = np.einsum("bwi,bwj->bij", jac, jac) + 1e-12 * np.eye(4)
        step = np.linalg.solve(jtj, np.einsum("bwi,bw->bi", jac, resid)[..., None])[..., 0]
        scale = np.minimum(1.0, 1.0 / np.maximum(np.abs(step[:, 2:]).max(axis=1), 1e-12))
        ta, tb = ta + scale * step[:, 2], tb + scale * step[:, 3]
    return tb - ta


def test_bootstrap_sums_in_window_order_are_the_einsum_steps():
    from diagnostics.events import bootstrap

    pulse = step_pulse(EventSettings())
    rng = np.random.default_rng(13)
    for trial in range(60):
        w, k, n_boot = int(rng.integers(8, 90)), int(rng.integers(3, 60)), int(rng.choice([2, 3, 50, 200]))
        n = np.arange(40, 40 + w, dtype=float)
        t_a, t_b = 40 + rng.uniform(3, w / 2), 40 + rng.uniform(w / 2, w - 3)
        windows = rng.uniform(0.001, 0.5) * rng.normal(size=(k, w)) + pulse(n - t_a) - 0.8 * pulse(n - t_b)
        draws = np.random.default_rng(trial).integers(0, k, size=(n_boot, k))
        ref = _bootstrap_gauss_newton_einsum(windows[draws].mean(axis=1), n, pulse, t_a, t_b)
        got = bootstrap._bootstrap_t_ab(windows, n, pulse, t_a, t_b, n_boot=n_boot, rng=trial)
        assert np.array_equal(got, ref, equal_nan=True)


@pytest.mark.parametrize("n", [1000, 4097, 30011, 300000])
def test_bins_only_padded_spectrum_is_the_padded_ffts_bins(n):
    from scipy import fft as sfft

    from diagnostics.faults import padded_spectrum_bins

    rng = np.random.default_rng(n)
    x = rng.standard_normal(n) ** 2 + np.cos(2 * np.pi * 0.013 * np.arange(n))
    x = (x - x.mean()) * np.hanning(n + 2)[1:-1]
    for factor in (8, 3, 1):  # 8: eight phases; 3: an odd count; 1: no shorter transform exists
        n_fft = sfft.next_fast_len(factor * n, real=True)
        ref = np.abs(sfft.rfft(x, n=n_fft))
        for n_bins in (1, 2, 17, n_fft // 16 + 3, n_fft // 2 + 1):
            got = padded_spectrum_bins(x, n_fft, n_bins)
            assert got.shape == (n_bins,)
            np.testing.assert_allclose(got, ref[:n_bins], rtol=1e-9, atol=1e-12 * ref.max())


def test_a_long_records_fault_identification_from_the_bins_only_ses_is_the_full_ses_one(monkeypatch):
    from diagnostics import faults

    fs, n = 15360.0, 300000
    ff = {"outer_race": 75.0, "inner_race": 124.0, "ball": 96.5, "cage": 9.4}
    t = np.arange(n) / fs
    rng = np.random.default_rng(14)
    # bursts ringing at 3.5 kHz, 75.2 per second (an outer-race comb slightly off nominal), in noise
    train = np.zeros(n)
    train[np.rint(np.arange(0.003, t[-1], 1 / 75.2) * fs).astype(int)] = 3.0
    ring = np.exp(-900 * t[:400]) * np.sin(2 * np.pi * 3500 * t[:400])
    x = rng.standard_normal(n) + signal.fftconvolve(train, ring)[:n] + 0.3 * np.sin(2 * np.pi * 25.0 * t)
    kw = dict(fault_frequencies_hz=ff, band_hz=(2500.0, 4500.0), shaft_speed_hz=25.0)
    got = faults.identify_fault(x, fs, **kw)
    assert got.ses.size < 0.2 * 4 * n  # only the bins the combs and the kept SES read were computed
    monkeypatch.setattr(faults, "BINS_ONLY_MIN_SAMPLES", n)  # the whole padded FFT
    ref = faults.identify_fault(x, fs, **kw)
    assert got.fault_type == ref.fault_type == "outer_race"
    assert got.frequency_hz == pytest.approx(ref.frequency_hz, rel=1e-12)
    assert got.scores == pytest.approx(ref.scores, rel=1e-9)
    assert got.shaft_score == pytest.approx(ref.shaft_score, rel=1e-9)
    for k, lines in ref.harmonics.items():
        for a, b in zip(got.harmonics[k], lines, strict=True):
            assert (a.found_hz is None) == (b.found_hz is None)
            if b.found_hz is not None:
                assert a.found_hz == pytest.approx(b.found_hz, rel=1e-12)
                assert a.ratio == pytest.approx(b.ratio, rel=1e-9)
    assert np.array_equal(got.ses_frequencies_hz, ref.ses_frequencies_hz)
    np.testing.assert_allclose(got.ses, ref.ses, rtol=1e-9, atol=1e-12 * ref.ses.max())


def test_compact_windows_of_long_records_hold_the_windows_values(monkeypatch):
    from diagnostics.events import passages

    rng = np.random.default_rng(15)
    y, x = rng.standard_normal(5000), rng.standard_normal(5000)
    starts = np.sort(rng.uniform(-5.0, 4900.0, 60))
    ref = passages._windows_of((y, x), starts, 90)
    monkeypatch.setattr(passages, "COMPACT_WINDOWS_MIN_SAMPLES", 1000)
    got = passages._windows_of((y, x), starts, 90)
    for a, b in zip(got, ref, strict=True):
        assert a.flags.c_contiguous and not b.flags.c_contiguous and np.array_equal(a, b)


@pytest.mark.skipif(not __import__("os").path.exists("/proc/self/statm"), reason="needs Linux /proc")
def test_released_fft_plans_give_their_memory_back_and_the_same_transforms():
    import os

    from scipy import fft as sfft

    from diagnostics._memory import release_memory

    def rss_mib():
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20

    # a prime length (a Bluestein plan), complex (the complex plans), as the filter bank's envelopes
    x = np.random.default_rng(16).standard_normal(1_000_003) + 0j
    release_memory()
    before = rss_mib()
    ref = sfft.fft(x)
    ref_mib = ref.nbytes / 2**20
    held = rss_mib() - before - ref_mib  # the plan kept in scipy.fft's cache
    release_memory(10)  # a short record: nothing is released
    assert rss_mib() - before - ref_mib > 0.5 * held
    release_memory(1 << 20)
    assert held > 20 and rss_mib() - before - ref_mib < 0.5 * held
    assert np.array_equal(sfft.fft(x), ref)  # the rebuilt plan transforms alike
