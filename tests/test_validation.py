"""diagnostics.validation: one test per branch (pytest.raises(match=...)) plus reference values."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from diagnostics.validation import (
    check_band_resolution,
    check_bearing,
    check_clipping,
    check_duration,
    check_finite,
    check_fs,
    check_length,
    check_not_constant,
    check_nyquist,
    check_speed,
    clipped_mask,
    integer_counts_note,
    is_integer_counts,
    remove_offset,
    remove_wander,
    validate_record,
    validate_recording,
)
from spall_core.bearing import CATALOG
from spall_core.errors import ClippingWarning, InputFileError, ParameterError, SignalError
from spall_io.reading import load_recording

FS = 15360.0
B6307 = CATALOG["6307"]


def _record(n=8192, fs=FS, f=3000.0, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / fs
    return np.sin(2 * np.pi * f * t) + 0.1 * rng.standard_normal(n)


# ---- samples --------------------------------------------------------------------------------
def test_check_finite_counts_and_first_index():
    x = np.ones(10)
    x[[3, 7]] = [np.nan, -np.inf]
    with pytest.raises(SignalError, match=r"holds 2 non-finite sample\(s\) \(NaN/Inf\), first at index 3"):
        check_finite(x)
    with pytest.raises(SignalError, match=r"must be 1-D \(one channel\); got shape \(2, 5\)"):
        check_finite(np.ones((2, 5)))
    with pytest.raises(SignalError, match=r"signal is empty"):
        check_finite([])
    with pytest.raises(SignalError, match=r"not an array of numbers"):
        check_finite(["a", "b"])
    out = check_finite([1, 2, 3])
    assert out.dtype == np.float64


def test_single_sample():
    with pytest.raises(SignalError, match=r"signal has a single sample; at least 2 are needed"):
        check_length(np.array([1.0]))
    with pytest.raises(SignalError, match=r"has a single sample"):
        validate_record([0.5], FS, shaft_speed_hz=25.0, bearing="6307")


def test_constant():
    with pytest.raises(SignalError, match=r"signal is constant \(all 100 samples = 3\.5\)"):
        check_not_constant(np.full(100, 3.5))
    with pytest.raises(SignalError, match=r"is constant"):
        validate_record(np.zeros(8192), FS, shaft_speed_hz=25.0, bearing="6307")
    check_not_constant(np.r_[np.zeros(99), 1e-9])  # tiny but real variation passes


def test_too_short_for_three_fault_periods():
    # 6307 at 25 Hz: BPFO = 75.652 Hz -> 3 periods = 39.66 ms = 610 samples at 15360 Hz
    bpfo = B6307.bpfo_hz(25.0)
    assert bpfo == pytest.approx(75.652, abs=1e-3)
    with pytest.raises(SignalError, match=r"the record is 0\.03333 s = 2\.52 periods of BPFO "
                                          r"\(75\.65 Hz\); at least 3 periods are needed "
                                          r"\(0\.03966 s = 610 samples at 15360 Hz\)"):
        validate_record(_record(512), FS, shaft_speed_hz=25.0, bearing="6307")
    assert check_duration(610, FS, fault_frequency_hz=bpfo) == pytest.approx(3.0, abs=0.01)
    with pytest.raises(ParameterError, match=r"fault_frequency_hz=0 must be positive"):
        check_duration(610, FS, fault_frequency_hz=0)


# ---- operating data --------------------------------------------------------------------------
@pytest.mark.parametrize(("speed", "match"), [
    (None, r"no shaft speed: the file does not state it; pass shaft_speed_hz=HZ"),
    (0.0, r"shaft speed 0 Hz must be > 0"),
    (-25.0, r"shaft speed -25 Hz must be > 0"),
    (float("inf"), r"shaft_speed_hz=inf must be finite"),
    ("fast", r"shaft_speed_hz='fast' must be a number"),
])
def test_speed_branches(speed, match):
    with pytest.raises(ParameterError, match=match):
        check_speed(speed)
    with pytest.raises(ParameterError, match=match):
        validate_record(_record(), FS, shaft_speed_hz=speed, bearing="6307")


@pytest.mark.parametrize(("fs", "match"), [(None, r"no sampling rate: pass fs=HZ"),
                                           (0, r"fs=0 Hz must be positive"),
                                           ("x", r"fs='x' must be a real number")])
def test_fs_branches(fs, match):
    with pytest.raises(ParameterError, match=match):
        check_fs(fs)
    with pytest.raises(ParameterError, match=match):
        validate_record(_record(), fs, shaft_speed_hz=25.0, bearing="6307")


def test_fault_frequency_above_nyquist():
    # rpm typed where Hz was expected: 1500 "Hz" -> BPFO = 4539 Hz > fs/2 = 3000 Hz at 6 kHz
    with pytest.raises(ParameterError, match=r"BPFO = 4539 Hz is at or above Nyquist "
                                             r"fs/2 = 3000 Hz.*rpm given as Hz\?"):
        validate_record(_record(fs=6000.0), 6000.0, shaft_speed_hz=1500.0, bearing="6307")
    freqs = B6307.fault_frequencies_hz(25.0)
    notes = check_nyquist(200.0, freqs)  # fs/2 = 100 Hz: BPFO 75.7 and 2·BSF 96.6 below, BPFI 124.3 above
    assert notes == ("BPFI = 124.3 Hz is above Nyquist (100 Hz): inner race faults cannot be identified "
                     "in this record",)


def test_rate_cannot_resolve_fault_band():
    with pytest.raises(ParameterError, match=r"fs = 3000 Hz cannot resolve the fault band: "
                                             r"fs/2 = 1500 Hz is below 2000 Hz .*record at fs >= 4000 Hz"):
        check_band_resolution(3000.0, fault_frequency_hz=75.0)
    with pytest.raises(ParameterError, match=r"fs/2 = 5000 Hz is below 10 × BPFO = 6000 Hz "
                                             r".*record at fs >= 12000 Hz"):
        check_band_resolution(10000.0, fault_frequency_hz=600.0)
    check_band_resolution(12000.0, fault_frequency_hz=107.3)  # CWRU 12 kHz is fine
    with pytest.raises(ParameterError, match=r"cannot resolve the fault band"):
        validate_record(_record(fs=3000.0), 3000.0, shaft_speed_hz=25.0, bearing="6307")


def test_bearing_branches(tmp_path):
    assert check_bearing("6205") is CATALOG["6205"]
    assert check_bearing(B6307) is B6307
    with pytest.raises(ParameterError, match=r"no bearing: pass bearing=6307\|6205\|mfpt\|PATH\.json"):
        check_bearing(None)
    with pytest.raises(ParameterError, match=r"unknown bearing '6999'; choose one of"):
        check_bearing("6999")
    with pytest.raises(ParameterError, match=r"bearing geometry 'angled': "
                                             r"contact_angle_rad=15 must be in \[0, π/2\) rad — degrees\?"):
        check_bearing({"name": "angled", "n_balls": 8, "ball_diameter_m": 0.014, "pitch_diameter_m": 0.0575,
                       "contact_angle_rad": 15})
    with pytest.raises(ParameterError, match=r"bearing geometry 'custom': .*look like millimetres"):
        check_bearing({"n_balls": 8, "ball_diameter_m": 14.0, "pitch_diameter_m": 57.5})
    with pytest.raises(ParameterError, match=r"bearing geometry 'custom': .*keys .* not understood"):
        check_bearing({"balls": 8})
    bad = tmp_path / "mm.json"
    bad.write_text('{"n_balls": 8, "ball_diameter_m": 14, "pitch_diameter_m": 57.5}', encoding="utf-8")
    with pytest.raises(InputFileError, match=r"mm\.json: .*look like millimetres"):
        check_bearing(str(bad))
    with pytest.raises(ParameterError, match=r"bearing=3 must be a catalogue name"):
        check_bearing(3)
    with pytest.raises(ParameterError, match=r"fault='spall' must be one of"):
        validate_record(_record(), FS, shaft_speed_hz=25.0, bearing="6307", fault="spall")


# ---- clipping --------------------------------------------------------------------------------
def test_clipping_mask_and_warning():
    t = np.arange(4000) / FS
    x = np.sin(2 * np.pi * 100 * t)  # 153.6 samples per period
    y = np.clip(x, -0.9, 0.9)
    mask = clipped_mask(y)
    np.testing.assert_array_equal(mask, np.abs(x) >= 0.9)
    widened = clipped_mask(y, margin_samples=2)
    assert widened.sum() > mask.sum() and np.all(widened[mask])
    # 4000 samples = 26 periods of 100 Hz: 26 flat tops at +0.9 and 26 at -0.9
    with pytest.warns(ClippingWarning, match=r"clipped: \d+ samples .* in 52 flat top\(s\) at the extremes "
                                             r"\(max 0\.9, min -0\.9\); A/B timing near clipped samples "
                                             r"is unreliable"):
        m2, msg = check_clipping(y)
    assert m2.sum() == mask.sum() and "unreliable" in msg
    with pytest.warns(ClippingWarning, match="A/B timing near clipped samples is unreliable"):
        res = validate_record(np.clip(_record(f=300.0), -0.8, 0.8), FS, shaft_speed_hz=25.0, bearing="6307")
    assert res.n_clipped > 0 and res.warnings and not res.clipped.flags.writeable
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = validate_record(np.clip(_record(f=300.0), -0.8, 0.8), FS, shaft_speed_hz=25.0, bearing="6307",
                              warn=False)
    assert "unreliable" in res.warnings[0]


def test_no_clipping_on_clean_signal_and_short_runs():
    x = _record()
    assert not clipped_mask(x).any()
    mask, msg = check_clipping(x)
    assert msg is None and not mask.any()
    y = x.copy()
    y[100:102] = y.max() + 1  # two samples at the max: not a flat top with min_run=3
    assert not clipped_mask(y).any()
    with pytest.raises(ParameterError, match=r"min_run=1 must be >= 2"):
        clipped_mask(x, min_run=1)
    with pytest.raises(ParameterError, match=r"margin_samples=-1 must be >= 0"):
        clipped_mask(x, margin_samples=-1)


# ---- offset, drift, counts -------------------------------------------------------------------
def test_dc_offset_removed_and_noted():
    x = _record() + 50.0
    res = remove_offset(x, FS)
    assert res.offset == pytest.approx(50.0, abs=0.02) and not res.drift_removed
    assert abs(res.signal.mean()) < 1e-12 and not res.signal.flags.writeable
    assert res.notes and res.notes[0].startswith("large DC offset 50")
    assert remove_offset(_record(), FS).notes == ()


def test_drift_removed_and_noted():
    n = 8192
    x = _record(n) + 3.0 * np.arange(n) / FS  # 3 units/s, 1.6 over the record, rms 0.71
    res = remove_offset(x, FS)
    assert res.drift_removed and res.drift_per_s == pytest.approx(3.0, rel=0.02)
    assert any(note.startswith("drift of 3") for note in res.notes)
    np.testing.assert_allclose(res.signal, _record(n) - _record(n).mean(), atol=0.02)


def test_integer_counts_note():
    counts = np.round(_record() * 2000)
    assert is_integer_counts(counts) and is_integer_counts(counts.astype(np.int16))
    assert not is_integer_counts(_record())
    assert not is_integer_counts(np.array([0.0, 1.0, -1.0]))  # a ±1 record is not counts
    assert integer_counts_note(counts, scale_known=False) == (
        "samples are integer counts with no scale: timing (T_AB, width) still works, "
        "amplitudes are in counts")
    assert integer_counts_note(counts, scale_known=True) is None
    res = validate_record(counts, FS, shaft_speed_hz=25.0, bearing="6307", scale_known=False)
    assert res.integer_counts and any("integer counts" in note for note in res.notes)


# ---- together --------------------------------------------------------------------------------
def test_validate_record_reference_values():
    x = _record()
    res = validate_record(x, FS, shaft_speed_hz=25.0, bearing="6307")
    assert res.fault_frequencies_hz == B6307.fault_frequencies_hz(25.0)
    assert res.n_fault_periods == pytest.approx(8192 / FS * 75.652, rel=1e-4)
    assert res.notes == () and res.warnings == () and res.n_clipped == 0
    d = res.to_dict()
    assert d["n_samples"] == 8192 and d["bearing"]["name"] == "6307"
    x_ro = x.copy()
    x_ro.setflags(write=False)
    validate_record(x_ro, FS, shaft_speed_hz=25.0, bearing="6307")  # read-only input is fine
    np.testing.assert_array_equal(x_ro, x)


def test_validate_recording_uses_file_values(tmp_path):
    p = tmp_path / "1797_OR@6_21_DE12.npz"
    np.savez(p, DE=np.round(_record(24000, fs=12000.0) * 1000)[:, None], FE=np.zeros((24000, 1)))
    rec = load_recording(p)
    res = validate_recording(rec)
    assert res.fs_hz == 12000.0 and res.bearing == CATALOG["6205"]
    assert res.shaft_speed_hz == pytest.approx(1797 / 60)
    assert any("integer counts" in note for note in res.notes)
    with pytest.raises(ParameterError, match="shaft speed -1 Hz must be > 0"):
        validate_recording(rec, shaft_speed_hz=-1.0)


def test_remove_wander_takes_out_large_content_below_the_cutoff_only():
    rng = np.random.default_rng(20261225)
    fs, n = 15360.0, 32768
    t = np.arange(n) / fs
    vib = rng.standard_normal(n)
    # a record without such content comes back as it was: its numbers do not move
    same, note = remove_wander(vib, fs, 4.0)
    assert note is None and np.array_equal(same, vib)
    # a 1 Hz wander 10 × the vibration: removed (zero phase: the vibration is left in place)
    y, note = remove_wander(vib + 10.0 * np.sin(2 * np.pi * 1.0 * t), fs, 4.0)
    assert note is not None and note.startswith("content below 4 Hz") and "zero-phase" in note
    inner = slice(n // 8, -n // 8)  # the filter's edges aside
    assert np.corrcoef(y[inner], vib[inner])[0, 1] > 0.99
    assert np.std(y[inner]) == pytest.approx(np.std(vib[inner]), rel=0.02)
    # a cutoff outside (0, fs/2) or a record too short for the filter: returned unchanged
    assert remove_wander(vib, fs, 0.0)[1] is None and remove_wander(vib, fs, fs)[1] is None
    assert remove_wander(vib[:12] + 100.0, fs, 4.0)[1] is None


def test_a_settling_transient_does_not_move_the_width():
    # an ICP sensor settling from 100 × the vibration's rms: validate_record removes what lies below
    # half the cage frequency, so the spall is sized as without it (before: no width)
    from diagnostics.pipeline import DiagnosisPipeline
    from simulator import simulate_record

    rec = simulate_record(2e-3, shaft_speed_hz=25.0, snr_db=10.0, slip=0.01, seed=3)
    x = np.asarray(rec.signal)
    t = np.arange(x.size) / FS
    pipe = DiagnosisPipeline()
    clean = pipe.run(x, FS, shaft_speed_hz=25.0, bearing="6307", warn=False)
    settling = pipe.run(x + 100.0 * x.std() * np.exp(-t / 0.2), FS, shaft_speed_hz=25.0, bearing="6307",
                        warn=False)
    assert clean.width_mm is not None
    assert settling.width_mm == pytest.approx(clean.width_mm, rel=1e-6)
    assert any(n.startswith("content below") for n in settling.notes)
