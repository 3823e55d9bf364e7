"""The fifth speed pass (the event stage of an 8192-point record) gives the numbers of the forms it
replaces: only the kept reading is finished, ..."""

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
    padded = [passages._zero_pad(y, 97 + 2 * passages.WINDOW_PAD)]
    assert np.array_equal(passages._padded_windows(padded, y.size, starts, 97)[0], ref)
    assert np.array_equal(passages._windows(y, starts[:0], 97), ref[:0])
