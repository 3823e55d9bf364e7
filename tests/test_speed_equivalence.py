"""The faster forms of the diagnosis's kernels give the numbers of the plain forms they replace."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from diagnostics.events.resonance import welch_psd
from diagnostics.events.settings import EventSettings
from diagnostics.events.timing import N_PULSE_FREQUENCIES, lowpass_step, step_pulse, timing_filter_response
from diagnostics.filters import butter_sos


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
