"""The long-record memory pass: the event stage's alignment and passage windows are computed in
bounded blocks, without zero-padded copies of the record, and give the numbers of the whole-array
forms they replace bit for bit."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest


def _pulse_windows(n_pass, size, seed):
    """Passage-like rows: a decaying ringing burst at a jittered position over white noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(size)
    rows = 0.3 * rng.standard_normal((n_pass, size))
    for k, c in enumerate(size // 2 + rng.integers(-6, 7, n_pass)):
        tail = np.clip(t - c, 0, None)
        rows[k] += np.where(t >= c, np.exp(-tail / 12.0) * np.sin(2 * np.pi * tail / 9.0), 0.0)
    return rows


def _xcorr_lags_whole(windows, ref, max_lag, envelope):
    """``passages._xcorr_lags`` as it was: every row transformed (the envelope passes) and centred
    at once, then the blocked products."""
    from diagnostics.envelope import analytic_signal
    from diagnostics.events import passages

    if envelope:
        windows = np.abs(analytic_signal(windows))
    w = windows - windows.mean(axis=1, keepdims=True)
    r = ref - ref.mean()
    size = w.shape[1]
    r_pad = np.zeros(size + 2 * max_lag)
    r_pad[max_lag:max_lag + size] = r
    shifted = np.ascontiguousarray(passages._window_view(r_pad, size)[::-1]).T
    step = max(1, passages.XCORR_BLOCK // (size * shifted.shape[1]))
    c = np.concatenate([w[a:a + step] @ shifted for a in range(0, max(w.shape[0], 1), step)])
    return passages.peak_lags(c, max_lag)


@pytest.mark.parametrize("envelope", [True, False])
@pytest.mark.parametrize("block", [None, 20000, 1])
def test_alignment_lags_in_row_blocks_are_the_whole_arrays_lags(monkeypatch, envelope, block):
    from diagnostics.events import passages

    windows = _pulse_windows(1500, 97, seed=3)
    ref = windows.mean(axis=0)
    ref_env = passages._envelopes(ref)
    want = _xcorr_lags_whole(windows, ref_env if envelope else ref, 7, envelope)
    if block is not None:
        monkeypatch.setattr(passages, "XCORR_TRANSFORM_BLOCK", block)
    got = passages._xcorr_lags(windows, ref_env if envelope else ref, 7,
                               transform=passages._envelopes if envelope else None)
    assert np.array_equal(got, want)


@pytest.mark.parametrize("block", [1 << 16, 5000, 1])
def test_alignment_transforms_rows_in_blocks_of_the_bound(monkeypatch, block):
    from diagnostics.events import passages

    monkeypatch.setattr(passages, "XCORR_TRANSFORM_BLOCK", block)
    windows = _pulse_windows(2000, 97, seed=4)
    shapes = []

    def spy(rows):
        shapes.append(rows.shape)
        return passages._envelopes(rows)

    max_lag = 7
    passages._xcorr_lags(windows, passages._envelopes(windows.mean(axis=0)), max_lag, transform=spy)
    # one product block is the smallest unit (it must stay whole: the products are the same ones)
    step = max(1, passages.XCORR_BLOCK // (97 * (2 * max_lag + 1)))
    assert sum(s[0] for s in shapes) == windows.shape[0]
    assert all(s[1] == 97 for s in shapes)
    assert max(s[0] for s in shapes) * 97 <= max(block, step * 97)
    assert len(shapes) == -(-windows.shape[0] // max(step, step * (block // (step * 97))))


def _traced_peak(fn):
    """(result, peak traced bytes above the start) of ``fn()``."""
    tracemalloc.start()
    try:
        start = tracemalloc.get_traced_memory()[0]
        tracemalloc.reset_peak()
        out = fn()
        return out, tracemalloc.get_traced_memory()[1] - start
    finally:
        tracemalloc.stop()


def test_envelope_alignment_temporaries_stay_within_the_block(monkeypatch):
    # the whole-array form held the complex analytic signals (2 x the windows), their real
    # transforms (1 x), the envelopes and their centred copy (1 x each)
    from diagnostics.events import passages

    monkeypatch.setattr(passages, "XCORR_TRANSFORM_BLOCK", 1 << 15)
    windows = _pulse_windows(6000, 200, seed=5)
    ref_env = passages._envelopes(windows.mean(axis=0))
    lags, peak = _traced_peak(lambda: passages._xcorr_lags(windows, ref_env, 7,
                                                           transform=passages._envelopes))
    assert lags.shape == (6000,)
    assert peak < 0.25 * windows.nbytes, peak / windows.nbytes


def test_passage_windows_make_no_padded_copy_of_the_records(monkeypatch):
    # a long record (compact windows): beyond the two window matrices themselves, only a block
    # (the padded copies were a record's size each)
    from diagnostics.events import passages

    monkeypatch.setattr(passages, "WINDOW_BLOCK", 1 << 12)
    rng = np.random.default_rng(6)
    n, length = 600_000, 300
    y, x = rng.standard_normal(n), rng.standard_normal(n)
    starts = np.arange(100.0, n - 400, 300.0)
    starts += rng.uniform(0, 1, starts.size)
    (a, b), peak = _traced_peak(lambda: passages._windows_of((y, x), starts, length))
    assert a.shape == b.shape == (starts.size, length)
    assert peak - a.nbytes - b.nbytes < 0.25 * y.nbytes, (peak - a.nbytes - b.nbytes) / y.nbytes


@pytest.mark.parametrize("compact", [False, True])
@pytest.mark.parametrize("lo, hi", [(-400.0, 5200.0), (-60.0, 4990.0)])
def test_rows_past_the_record_ends_read_zeros(monkeypatch, lo, hi, compact):
    from test_speed_events import _plain_windows  # the windows from np.pad's padded copy

    from diagnostics.events import passages

    if compact:
        monkeypatch.setattr(passages, "COMPACT_WINDOWS_MIN_SAMPLES", 1000)
    rng = np.random.default_rng(7)
    y = rng.standard_normal(5000)
    starts = np.sort(rng.uniform(lo, hi, 40))
    assert np.array_equal(passages._windows(y, starts, 97), _plain_windows(y, starts, 97))


def _long_record(n, seed):
    """A rig record of ``n`` samples: a noise-free 2 mm spall simulation tiled over whole fault
    periods (the joints keep the impact train periodic), plus white noise at 10 dB SNR."""
    from simulator import simulate_record

    base = simulate_record(2e-3, n_samples=32768, snr_db=None, seed=seed)
    x = np.asarray(base.signal, float)
    k = int(x.size // (base.fs_hz / base.bpfo_hz))
    x = x[: round(k * base.fs_hz / base.bpfo_hz)]
    x = np.tile(x, -(-n // x.size))[:n]
    rng = np.random.default_rng(seed)
    return x + rng.normal(0.0, np.sqrt(np.mean(x**2)) / 10 ** 0.5, n), base.fs_hz, base.bpfo_hz


def test_event_stage_in_blocks_and_uncached_is_the_event_stage(monkeypatch):
    # a record long enough for the compact windows and the tabled phasors; the alignment's
    # envelopes in many blocks and the timing responses recomputed give the same analysis
    import dataclasses

    from diagnostics.events import locate_events, passages, timing

    x, fs, bpfo = _long_record(300_000, seed=0)
    ref = locate_events(x, fs, fault_frequency_hz=bpfo)
    monkeypatch.setattr(passages, "XCORR_TRANSFORM_BLOCK", 3000)
    monkeypatch.setattr(timing, "RESPONSE_CACHE_MAX", 0)
    timing._response_cached.cache_clear()
    got = locate_events(x, fs, fault_frequency_hz=bpfo)
    assert timing._response_cached.cache_info().currsize == 0
    for f in dataclasses.fields(ref):
        a, b = getattr(ref, f.name), getattr(got, f.name)
        if isinstance(a, np.ndarray):
            assert np.array_equal(a, b, equal_nan=True), f.name
        else:
            assert a == b or (a != a and b != b), f.name
    assert ref.n_passages > 100 and np.isfinite(ref.template_t_ab_s)
