"""The per-record speed pass (issue 12: the event stage of an 8192-point record) gives the numbers of
the forms it replaces, bit for bit: only the kept reading is finished, the passage windows gathered into
the padded block, |hilbert| from half a transform, the passage search, the exit scan and the unmasked
pulse reads."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from diagnostics.events import EventSettings, locate_events
from diagnostics.events import step_template as st
from diagnostics.events.analysis import rescale
from diagnostics.events.resonance import invert_resonance


def _same(a, b):
    """Two EventAnalysis equal field by field (arrays bit for bit)."""
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            assert np.array_equal(x, y), f.name
        else:
            assert x == y, f.name


@pytest.mark.parametrize("resonance_hz", [None, 3500.0])
def test_only_the_kept_reading_is_finished_and_it_is_the_full_analysis(monkeypatch, resonance_hz):
    from simulator import simulate_record

    rec = simulate_record(2e-3, snr_db=10, seed=0, resonance_hz=resonance_hz)
    finished = []
    finish = st.finish
    monkeypatch.setattr(st, "finish", lambda r: finished.append(r) or finish(r))
    ev = locate_events(rec.signal, rec.fs_hz, fault_frequency_hz=rec.bpfo_hz)
    assert len(finished) == 1 and ev.resonance_candidate is not None  # two readings, one finished
    # the reference: both readings analysed in full, the better one kept, the other remembered
    x = rec.signal - rec.signal.mean()
    scale = float(np.max(np.abs(x)))
    raw, period, s = x / scale, rec.fs_hz / rec.bpfo_hz, EventSettings()
    cand = ev.resonance_candidate
    nu0, q = cand["frequency_hz"] / rec.fs_hz, cand["q"]
    plain = st.analyse(raw, rec.fs_hz, period, s, None, [])
    note = f"in-band resonance at {nu0 * rec.fs_hz:.0f} Hz (Q ≈ {q:.0f}) inverted before timing"
    inverted = st.analyse(invert_resonance(raw, nu0, q), rec.fs_hz, period, s,
                          {"frequency_hz": nu0 * rec.fs_hz, "q": q}, [note])
    best, other = sorted((plain, inverted), key=lambda r: r.fit_residual)
    ref = dataclasses.replace(best, alternative_t_ab_s=other.template_t_ab_s,
                              alternative_fit_residual=other.fit_residual, resonance_candidate=cand)
    _same(ev, rescale(ref, scale))


def _plain_windows(y, starts, length, pad=16):
    """diagnostics.events.passages._windows as it was: np.pad, clipped gather, rfft's own padding."""
    from scipy import fft as sfft

    i = np.floor(starts).astype(int)
    frac = starts - i
    span = length + 2 * pad
    padded = np.pad(y, (span, span))
    idx = (i - pad + span)[:, None] + np.arange(span)[None, :]
    n_fft = sfft.next_fast_len(2 * span, real=True)
    spec = sfft.rfft(padded[np.clip(idx, 0, padded.size - 1)], n_fft, axis=1)
    spec *= np.exp(2j * np.pi * np.outer(frac, np.arange(spec.shape[1])) / n_fft)
    return sfft.irfft(spec, n_fft, axis=1)[:, pad:pad + length]


@pytest.mark.parametrize("lo, hi", [(30.0, 4800.0), (-400.0, 5200.0)])
def test_windows_gathered_into_the_padded_block_are_the_plain_windows(lo, hi):
    # (-400, 5200): rows reaching past the zero padding take the clipped gather
    from diagnostics.events import passages

    rng = np.random.default_rng(5)
    y = rng.standard_normal(5000)
    starts = np.sort(rng.uniform(lo, hi, 45))
    ref = _plain_windows(y, starts, 97)
    got = passages._windows(y, starts, 97)
    assert np.array_equal(got, ref) and got.strides == ref.strides
    assert np.array_equal(passages._padded_windows([y], y.size, starts, 97)[0], ref)
    assert np.array_equal(passages._windows(y, starts[:0], 97), ref[:0])


@pytest.mark.parametrize("shape", [(204,), (203,), (39, 204), (7, 97), (3, 2), (1,)])
def test_analytic_envelope_is_scipys_hilbert_magnitude_bit_for_bit(shape):
    from scipy import signal

    from diagnostics.envelope import analytic_signal

    x = np.random.default_rng(shape[-1]).standard_normal(shape)
    assert np.array_equal(np.abs(analytic_signal(x)), np.abs(signal.hilbert(x, axis=-1)))


def _find_passages_loop(y, *, period_samples, passage_jitter=0.03):
    """diagnostics.events.passages.find_passages as it was (one search window at a time)."""
    from diagnostics.events import passages as ps

    p = float(period_samples)
    energy = np.convolve(y * y, np.ones(ps.ENERGY_SMOOTH_SAMPLES) / ps.ENERGY_SMOOTH_SAMPLES, mode="same")
    n_bins = max(round(p), ps.MIN_FOLD_BINS)
    phase = np.floor(np.mod(np.arange(y.size), p) / p * n_bins).astype(int) % n_bins
    folded = np.bincount(phase, weights=energy, minlength=n_bins)
    folded = np.convolve(np.r_[folded[-2:], folded, folded[:2]],
                         np.ones(ps.FOLD_SMOOTH_BINS) / ps.FOLD_SMOOTH_BINS, mode="valid")
    phi = (int(np.argmax(folded)) + 0.5) / n_bins * p
    reach = passage_jitter * p + ps.EXTRA_REACH_SAMPLES
    out, k = [], 0
    while phi + k * p < y.size:
        c = phi + k * p
        lo, hi = int(max(c - reach, 0)), int(min(c + reach + 1, y.size))
        if hi - lo > 2:
            out.append(lo + int(np.argmax(energy[lo:hi])))
        k += 1
    return np.asarray(out, dtype=float)


def test_passage_search_windows_at_once_are_the_one_by_one_search():
    from diagnostics.events import find_passages

    rng = np.random.default_rng(8)
    for trial in range(100):
        n = int(rng.integers(8, 3000))
        y = rng.standard_normal(n)
        if trial % 3 == 0:  # coarse values: ties inside the search windows
            y = np.round(y)
        period = float(rng.uniform(2.0, 400.0))
        jitter = float(rng.choice([0.0, 0.03, 0.2]))
        ref = _find_passages_loop(y, period_samples=period, passage_jitter=jitter)
        got = find_passages(y, period_samples=period, passage_jitter=jitter)
        assert got.dtype == ref.dtype and np.array_equal(got, ref), trial


def _single_scan_loop(y, n, pulse, grid, *, sign=None, half=10.0):
    """diagnostics.events.fit._single_scan as it was: one grid point at a time."""
    best = (0.0, None, 0.0)
    shifted = n[None, :] - np.asarray(grid, float)[:, None]
    for t, m, row in zip(grid, np.abs(shifted) < half, pulse(shifted), strict=True):
        v = row[m]
        vv = v @ v
        if vv <= 0:
            continue
        a = (y[m] @ v) / vv
        if sign is not None and np.sign(a) != sign:
            continue
        gain = a * (y[m] @ v)
        if gain > best[0]:
            best = (gain, float(t), float(a))
    return best


def test_exit_scan_at_once_is_the_one_by_one_scan():
    from diagnostics.events.fit import _single_scan
    from diagnostics.events.timing import step_pulse

    pulse = step_pulse(EventSettings())
    rng = np.random.default_rng(12)
    for trial in range(150):
        size = int(rng.integers(30, 300))
        n = np.arange(size, dtype=float)
        y = rng.normal(size=size) * rng.uniform(0.01, 10.0)
        if trial % 4 == 0:  # coarse values: exact ties between grid points
            y = np.round(y)
        c = rng.uniform(-15.0, size + 15.0)  # grids reaching past the passage's ends too
        grid = np.arange(c - 4.0, c + 4.01, 0.25)
        for sign in (None, -1.0, 1.0):
            ref = _single_scan_loop(y, n, pulse, grid, sign=sign)
            assert _single_scan(y, n, pulse, grid, sign=sign) == ref, trial


@pytest.mark.parametrize("shape", [(300,), (2, 150), (2, 30, 5)])
def test_pulse_read_with_every_point_inside_is_the_masked_read(shape):
    # the fits' points all lie inside the table: read without masking, the same numbers
    from diagnostics.events.timing import lowpass_step, step_pulse

    for p in (step_pulse(EventSettings()), lowpass_step(EventSettings())):
        t = np.random.default_rng(3).uniform(p.tau[0], p.tau[-2], size=shape)
        t.flat[0] = p.tau[0]  # the table's first point
        idx = (t - p.tau[0]) / p.step
        i0 = np.floor(idx).astype(int)
        fr = idx - i0
        value, slope = p.with_derivative(t)
        for got, table in ((value, p.value), (slope, p.slope)):
            ref = np.where(i0 >= 0, table[i0] * (1.0 - fr) + table[i0 + 1] * fr, 0.0)
            assert np.array_equal(got, ref)
        assert np.array_equal(p(t), value) and np.array_equal(p.derivative(t), slope)
