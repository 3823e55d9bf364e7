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
