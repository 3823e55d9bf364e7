"""Hard inputs and honest failures, library level (issue 6).

Every bad file, signal or operating value raises one of the toolkit's documented errors with a
message that names the problem and the fix; records that can still be analysed carry a warning
or a note; outputs are all-or-nothing. The CLI side of each case is in test_hard_inputs_cli.py,
which reuses the file builders below (``FILE_CASES``).
"""

from __future__ import annotations

import errno
import json
import math
import os
import warnings
from pathlib import Path

import numpy as np
import pytest
import scipy.io
from scipy.io import wavfile

from diagnostics.validation import check_clipping, integer_counts_note, remove_offset, validate_record
from spall_core.bearing import BearingGeometry, get_bearing
from spall_core.errors import (
    ClippingWarning,
    InputFileError,
    OutputError,
    ParameterError,
    SignalError,
    SpallError,
)
from spall_io.fileio import atomic_path, check_writable, write_text_atomic
from spall_io.reading import load_recording

FS = 15360.0
SHAFT_HZ = 25.0  # 1500 rpm: BPFO of the 6307 = 75.652 Hz


# --------------------------------------------------------------------------------------------
# signals
def rig_like(n: int = 8192, *, seed: int = 0) -> np.ndarray:
    """A cheap outer-race-like record: BPFO impacts ringing at 3 kHz plus a little noise."""
    rng = np.random.default_rng(seed)
    bpfo = get_bearing("6307").bpfo_hz(SHAFT_HZ)
    t = np.arange(n) / FS
    x = 0.05 * rng.standard_normal(n)
    for t0 in np.arange(0.004, n / FS, 1 / bpfo):
        dt = t - t0
        on = dt >= 0
        x[on] += np.exp(-dt[on] * 900.0) * np.sin(2 * np.pi * 3000.0 * dt[on])
    return x


@pytest.fixture(scope="module")
def spall_2mm():
    """The paper's rig, 2 mm spall, noise-free (the simulator's labels are the truth)."""
    from simulator import simulate_record

    return simulate_record(2e-3, shaft_speed_hz=SHAFT_HZ, bearing="6307", fs_hz=FS, n_samples=8192, seed=0)


@pytest.fixture(scope="module")
def spall_2mm_width(spall_2mm):
    from diagnostics import diagnose

    d = diagnose(spall_2mm.signal, FS, shaft_speed_hz=SHAFT_HZ, bearing="6307")
    assert d.fault_type == "outer_race" and d.resolvable
    return d.width_mm


# --------------------------------------------------------------------------------------------
# file builders: name -> (writer(folder) -> path, load kwargs, error class, message regex)
def _csv(folder: Path, name: str, text: str | bytes) -> Path:
    p = folder / name
    p.write_bytes(text if isinstance(text, bytes) else text.encode("utf-8"))
    return p


def _one_column(x) -> str:
    return "acc\n" + "\n".join(f"{v:.17g}" for v in x) + "\n"


def _with_time(x, fs=FS) -> str:
    return "time_s,acc\n" + "\n".join(f"{i / fs:.17g},{v:.17g}" for i, v in enumerate(x)) + "\n"


def _stereo_wav(folder):
    p = folder / "stereo.wav"
    x = rig_like(2048)
    wavfile.write(p, int(FS), np.column_stack([x, -x]).astype(np.float32))
    return p


def _truncated_wav(folder):
    p = folder / "cut.wav"
    wavfile.write(p, int(FS), rig_like(2048).astype(np.float32))
    data = p.read_bytes()
    p.write_bytes(data[: len(data) // 2])  # the header still promises every sample
    return p


def _mat_without_variables(folder):
    p = folder / "other.mat"
    scipy.io.savemat(p, {"foo": np.arange(3.0), "bar": np.arange(5.0), "label": "run 7"})
    return p


def _huge_sparse(folder):
    p = folder / "huge.csv"
    with open(p, "wb") as fh:  # sparse: 1.5 GiB on paper, nothing on disk
        fh.truncate(3 << 29)
    return p


FILE_CASES = {
    "missing": (lambda d: d / "nope.csv", {"fs_hz": FS}, InputFileError, r"nope\.csv: file not found"),
    "empty": (lambda d: _csv(d, "empty.csv", ""), {"fs_hz": FS}, InputFileError,
              r"file is empty \(0 bytes\)"),
    "header_only": (lambda d: _csv(d, "hdr.csv", "time_s,acceleration_m_s2\n"), {}, InputFileError,
                    r"hdr\.csv:1: header only: no data rows"),
    "utf16_without_bom": (lambda d: _csv(d, "u16.csv", "acc\n1.0\n2.0\n3.0\n".encode("utf-16-le")),
                          {"fs_hz": FS}, InputFileError, r"binary data, not a text CSV"),
    "binary_garbage": (lambda d: _csv(d, "bin.csv", bytes(range(1, 32)) * 40), {"fs_hz": FS}, InputFileError,
                       r"binary data, not a text CSV \(control bytes\)"),
    "wrong_delimiter": (lambda d: _csv(d, "pipe.csv", "t|a\n" + "".join(f"{i / FS}|{i % 7}\n"
                                                                       for i in range(50))),
                        {}, InputFileError, r"pipe\.csv:2: no numeric column .* wrong delimiter\?"),
    "text_in_numeric_column": (lambda d: _csv(d, "txt.csv", "acc\n1.0\n2.0\nabc\n3.0\n"), {"fs_hz": FS},
                               InputFileError, r"txt\.csv:4: text in numeric column 'acc': 'abc'"),
    "text_column_beside_time": (lambda d: _csv(d, "tt.csv", "time_s,acc\n0,high\n0.001,low\n"), {},
                                InputFileError, r"tt\.csv:2: text in numeric column 'acc': 'high'"),
    "ragged_rows": (lambda d: _csv(d, "rag.csv", "t,a\n0,1\n0.001,2\n0.002,3,4\n0.003,5\n"), {},
                    InputFileError, r"rag\.csv:4: ragged row: 3 field\(s\), expected 2"),
    "time_not_increasing": (lambda d: _csv(d, "back.csv", "time_s,a\n0,1\n0.001,2\n0.0005,3\n0.003,4\n"), {},
                            InputFileError, r"back\.csv:4: time column 'time_s' is not increasing"),
    "time_not_uniform": (lambda d: _csv(d, "gap.csv", "time_s,a\n0,1\n0.001,2\n0.005,3\n0.006,4\n"), {},
                         InputFileError, r"gap\.csv:4: time column 'time_s' is not uniform"),
    "time_disagrees_with_fs": (lambda d: _csv(d, "tfs.csv", _with_time(rig_like(512))), {"fs_hz": 12000.0},
                               InputFileError, r"given fs 12000 Hz disagrees with 15360 Hz from time column"),
    "wav_several_channels": (_stereo_wav, {}, InputFileError,
                             r"WAV has 2 channels; choose one with channel=0\.\.1"),
    "wav_truncated": (_truncated_wav, {}, InputFileError, r"truncated WAV: the header promises \d+ bytes"),
    "mat_without_variables": (_mat_without_variables, {"fs_hz": FS}, InputFileError,
                              r"no CWRU \(X###_DE_time\) or MFPT .* foo 1x3 double, bar 1x5 double"),
    "huge_file": (_huge_sparse, {"fs_hz": FS}, InputFileError, r"file is 1536 MiB, above the 1024 MiB limit"),
    "nan_in_file": (lambda d: _csv(d, "nan.csv", _one_column([0.1, 0.2, math.nan, 0.3])), {"fs_hz": FS},
                    SignalError, r"1 non-finite sample\(s\) \(NaN/Inf\), first at index 2"),
    "inf_in_file": (lambda d: _csv(d, "inf.csv", _one_column([0.1, math.inf, 0.2])), {"fs_hz": FS},
                    SignalError, r"first at index 1 \(value inf\)"),
    "no_rate": (lambda d: _csv(d, "norate.csv", _one_column(rig_like(64))), {}, InputFileError,
                r"does not state its sampling rate; pass fs_hz=HZ"),
    "zero_speed_given": (lambda d: _csv(d, "ok0.csv", _one_column(rig_like(64))),
                         {"fs_hz": FS, "shaft_speed_hz": 0.0}, ParameterError,
                         r"shaft_speed_hz=0\.0 must be a positive finite number: give the running "
                         r"shaft's speed"),
    "negative_speed_given": (lambda d: _csv(d, "okn.csv", _one_column(rig_like(64))),
                             {"fs_hz": FS, "shaft_speed_hz": -25.0}, ParameterError,
                             r"\(shaft_speed_hz=HZ\)"),
    "unknown_bearing_given": (lambda d: _csv(d, "okb.csv", _one_column(rig_like(64))),
                              {"fs_hz": FS, "bearing": "6308"}, ParameterError,
                              r"unknown bearing '6308'; choose"),
}


@pytest.mark.parametrize("case", sorted(FILE_CASES))
def test_bad_files_raise_documented_errors(tmp_path, case):
    make, kwargs, cls, match = FILE_CASES[case]
    path = make(tmp_path)
    with pytest.raises(cls, match=match) as info:
        load_recording(path, **kwargs)
    assert isinstance(info.value, SpallError)
    assert "\n" not in str(info.value)  # one line, for the CLI


def test_row_limit_streams_and_stops_with_the_limit(tmp_path):
    # a CSV longer than the sample limit is refused while streaming, naming the limit
    p = _csv(tmp_path, "long.csv", _one_column(rig_like(5000)))
    with pytest.raises(InputFileError, match=r"more than 1000 rows \(limit\); split the file"):
        load_recording(p, fs_hz=FS, max_samples=1000)


def test_wav_channel_given_is_read_and_out_of_range_is_a_parameter_error(tmp_path):
    p = _stereo_wav(tmp_path)
    rec = load_recording(p, channel=1)
    assert rec.channel == 1 and rec.fs_hz == FS
    np.testing.assert_allclose(rec.signal, -load_recording(p, channel=0).signal)
    with pytest.raises(ParameterError, match=r"channel=2 out of range: the WAV has 2 channel\(s\)"):
        load_recording(p, channel=2)


def test_mat_named_variable_is_read(tmp_path):
    p = _mat_without_variables(tmp_path)
    rec = load_recording(p, column="bar", fs_hz=1000.0)
    np.testing.assert_array_equal(rec.signal, np.arange(5.0))
    with pytest.raises(InputFileError, match=r"variable 'baz' not in the file"):
        load_recording(p, column="baz", fs_hz=1000.0)


# --------------------------------------------------------------------------------------------
# signals
def _validate(x, **kw):
    kw = {"shaft_speed_hz": SHAFT_HZ, "bearing": "6307", **kw}
    return validate_record(x, FS, **kw)


@pytest.mark.parametrize("where", [0, 4000, -1])
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_anywhere_is_a_signal_error(where, bad):
    x = rig_like()
    x[where] = bad
    index = where % x.size
    with pytest.raises(SignalError, match=rf"1 non-finite sample\(s\) \(NaN/Inf\), first at index {index}"):
        _validate(x)


@pytest.mark.parametrize(("x", "match"), [
    (np.full(8192, 3.25), r"constant \(all 8192 samples = 3\.25\)"),
    (np.zeros(8192), r"constant \(all 8192 samples = 0\)"),
    (np.array([1.5]), r"has a single sample; at least 2 are needed"),
    (rig_like(600), r"0\.03906 s = 2\.96 periods of BPFO \(75\.65 Hz\); at least 3 periods are needed "
                    r"\(0\.03966 s = 610 samples at 15360 Hz\)"),
    (np.full(8192, 1e60) * np.sign(rig_like()), r"values up to 1e\+60 \(limit 1e\+50\)"),
])
def test_unusable_signals(x, match):
    with pytest.raises(SignalError, match=match):
        _validate(x)


def test_clipped_record_warns_that_ab_timing_is_unreliable(spall_2mm):
    x = np.asarray(spall_2mm.signal)
    limit = 0.3 * np.max(np.abs(x))
    clipped = np.clip(x, -limit, limit)
    with pytest.warns(ClippingWarning, match=r"A/B timing near clipped samples is unreliable"):
        res = _validate(clipped)
    assert res.n_clipped > 100 and np.all(np.abs(clipped[res.clipped]) == limit)
    assert res.warnings and "lower the gain" in res.warnings[0]
    # the unclipped record raises no warning and has no clipped samples
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert _validate(x).n_clipped == 0
    mask, msg = check_clipping(clipped, warn=False)
    assert mask.sum() == res.n_clipped and "flat top" in msg


def test_clipping_reaches_the_diagnosis_warnings(spall_2mm):
    from diagnostics import diagnose

    x = np.asarray(spall_2mm.signal)
    limit = 0.3 * np.max(np.abs(x))
    with pytest.warns(ClippingWarning):
        d = diagnose(np.clip(x, -limit, limit), FS, shaft_speed_hz=SHAFT_HZ, bearing="6307")
    assert any("A/B timing near clipped samples is unreliable" in w for w in d.warnings)


def test_dc_offset_and_drift_are_removed_and_noted_without_moving_events(spall_2mm, spall_2mm_width):
    from diagnostics import diagnose

    x = np.asarray(spall_2mm.signal)
    sd = float(np.std(x))
    shifted = x + 1000 * sd + np.linspace(0.0, 100 * sd, x.size)
    res = remove_offset(shifted, FS)
    assert res.drift_removed and any("large DC offset" in n for n in res.notes)
    assert any("drift" in n for n in res.notes)
    d = diagnose(shifted, FS, shaft_speed_hz=SHAFT_HZ, bearing="6307")
    assert any("large DC offset" in n for n in d.notes) and any("drift" in n for n in d.notes)
    assert d.width_mm == pytest.approx(spall_2mm_width, rel=1e-6)  # subtracting a line moves no event


def test_integer_counts_note_says_timing_still_works(spall_2mm, spall_2mm_width):
    from diagnostics import diagnose

    x = np.asarray(spall_2mm.signal)
    counts = np.round(x / np.max(np.abs(x)) * 2**15)  # a 16-bit ADC, no scale given
    note = integer_counts_note(counts)
    assert note is not None and "timing (T_AB, width) still works" in note
    res = _validate(counts, scale_known=False)
    assert res.integer_counts and note in res.notes
    assert integer_counts_note(counts, scale_known=True) is None
    d = diagnose(counts, FS, shaft_speed_hz=SHAFT_HZ, bearing="6307")
    assert d.width_mm == pytest.approx(spall_2mm_width, rel=0.01)


def test_integer_counts_from_a_file_are_reported_by_the_loader(tmp_path):
    p = _csv(tmp_path, "counts.csv", _one_column(np.round(rig_like(256) * 1000)))
    rec = load_recording(p, fs_hz=FS)
    assert rec.integer_counts and not rec.scale_known
    assert any("integer counts with no scale" in line and "timing is unaffected" in line for line in rec.info)


@pytest.mark.parametrize("scale", [1e-30, 1e30])
def test_the_width_does_not_depend_on_the_amplitude_scale(spall_2mm, spall_2mm_width, scale):
    # tiny or huge units (nm/s², ADC counts × 1e9 ...) must not overflow a stage or change the timing
    from diagnostics import diagnose

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        d = diagnose(np.asarray(spall_2mm.signal) * scale, FS, shaft_speed_hz=SHAFT_HZ, bearing="6307")
    assert d.width_mm == pytest.approx(spall_2mm_width, rel=1e-6)


# --------------------------------------------------------------------------------------------
# operating data
@pytest.mark.parametrize(("kw", "cls", "match"), [
    ({"shaft_speed_hz": None}, ParameterError, r"no shaft speed: .* pass shaft_speed_hz=HZ"),
    ({"shaft_speed_hz": 0.0}, ParameterError, r"shaft speed 0 Hz must be > 0 \(a stopped or reversed shaft"),
    ({"shaft_speed_hz": -25.0}, ParameterError, r"shaft speed -25 Hz must be > 0"),
    ({"shaft_speed_hz": math.nan}, ParameterError, r"shaft_speed_hz=nan must be finite"),
    # 3000 Hz shaft (180,000 rpm: rpm typed as Hz): BPFO 9078 Hz > Nyquist 7680 Hz
    ({"shaft_speed_hz": 3000.0}, ParameterError,
     r"BPFO = 9078 Hz is at or above Nyquist fs/2 = 7680 Hz: .* \(rpm given as Hz\?\)"),
    ({"fs_hz": 1920.0}, ParameterError,
     r"fs = 1920 Hz cannot resolve the fault band: fs/2 = 960 Hz is below 2000 Hz; record at fs >= 4000 Hz"),
    ({"shaft_speed_hz": 1500.0}, ParameterError,
     r"fs/2 = 7680 Hz is below 10 × BPFO = 4\.539e\+04 Hz .* record at fs >= 90783 Hz"),
    ({"bearing": "6308"}, ParameterError, r"unknown bearing '6308'; choose one of 6205, 6307, mfpt"),
    ({"bearing": None}, ParameterError, r"no bearing: pass bearing=6307\|6205\|mfpt\|PATH\.json"),
    ({"fs_hz": None}, ParameterError, r"no sampling rate: pass fs_hz=HZ"),
])
def test_impossible_operating_data(kw, cls, match):
    fs = kw.pop("fs_hz", FS)
    kw = {"shaft_speed_hz": SHAFT_HZ, "bearing": "6307", **kw}
    with pytest.raises(cls, match=match.replace("; record", r" \(the resonance band must lie above the "
                                                          r"fault harmonics\); record")):
        validate_record(rig_like(), fs, **kw)


def _geometry_json(folder: Path, name: str, data: dict) -> Path:
    p = folder / name
    p.write_text(json.dumps(data))
    return p


GEOMETRY_CASES = {
    "millimetres_in_metre_keys": ({"name": "g", "n_balls": 8, "ball_diameter_m": 14.0,
                                   "pitch_diameter_m": 57.5},
                                  r"look like millimetres, not metres — use "
                                  r"BearingGeometry\.from_catalog_mm or divide by 1000"),
    "metres_in_millimetre_keys": ({"name": "g", "n_balls": 8, "ball_diameter_mm": 0.014,
                                   "pitch_diameter_mm": 0.0575},
                                  r"pitch_diameter_mm=0\.0575, .* look like metres, not millimetres — "
                                  r"multiply by 1000"),
    "contact_angle_degrees_in_radian_key": ({"name": "g", "n_balls": 8, "ball_diameter_m": 0.014,
                                             "pitch_diameter_m": 0.0575, "contact_angle_rad": 15},
                                            r"contact_angle_rad=15 must be in \[0, π/2\) rad — degrees\?"),
    "contact_angle_out_of_range_degrees": ({"name": "g", "n_balls": 8, "ball_diameter_mm": 14,
                                            "pitch_diameter_mm": 57.5, "contact_angle_deg": 95},
                                           r"contact_angle_deg=95 must be in \[0, 90\) degrees"),
    "negative_contact_angle": ({"name": "g", "n_balls": 8, "ball_diameter_m": 0.014,
                                "pitch_diameter_m": 0.0575, "contact_angle_rad": -0.1},
                               r"contact_angle_rad=-0\.1 must be in \[0, π/2\)"),
    "text_diameter": ({"name": "g", "n_balls": 8, "ball_diameter_mm": "14", "pitch_diameter_mm": 57.5},
                      r"ball_diameter_mm='14' must be a number"),
    "balls_do_not_fit": ({"name": "g", "n_balls": 20, "ball_diameter_mm": 14, "pitch_diameter_mm": 57.5},
                         r"20 balls of 14 mm do not fit on a pitch circle of 57\.5 mm"),
}


@pytest.mark.parametrize("case", sorted(GEOMETRY_CASES))
def test_bearing_geometry_json_in_wrong_units_is_detected(tmp_path, case):
    data, match = GEOMETRY_CASES[case]
    p = _geometry_json(tmp_path, f"{case}.json", data)
    with pytest.raises(InputFileError, match=match) as info:
        get_bearing(p)
    assert info.value.path == str(p)
    with pytest.raises(ParameterError, match=match):  # the same check for a mapping
        BearingGeometry.from_dict(data)
    with pytest.raises(InputFileError, match=match):  # and through the pipeline's gate
        validate_record(rig_like(), FS, shaft_speed_hz=SHAFT_HZ, bearing=str(p))


def test_good_geometry_json_in_either_unit_system_agrees(tmp_path):
    si = _geometry_json(tmp_path, "si.json", {"name": "g", "n_balls": 8, "ball_diameter_m": 0.014,
                                             "pitch_diameter_m": 0.0575, "contact_angle_rad": 0.0})
    mm = _geometry_json(tmp_path, "mm.json", {"name": "g", "n_balls": 8, "ball_diameter_mm": 14,
                                             "pitch_diameter_mm": 57.5, "contact_angle_deg": 0})
    assert get_bearing(si) == get_bearing(mm)
    assert get_bearing(si).bpfo_hz(SHAFT_HZ) == pytest.approx(75.652, abs=5e-4)


# --------------------------------------------------------------------------------------------
# no fault, another fault type: report what is found, and no outer-race width
def test_healthy_noise_reports_no_fault_and_no_width():
    from diagnostics import diagnose

    d = diagnose(np.random.default_rng(3).standard_normal(8192), FS, shaft_speed_hz=SHAFT_HZ, bearing="6307")
    assert d.fault_type == "none"
    assert d.width_mm is None and d.width_ci_mm is None and not d.resolvable and d.n_passages == 0
    assert d.to_dict()["width_mm"] is None


def test_healthy_simulated_bearing_gives_no_width():
    from diagnostics import diagnose
    from simulator import simulate_record

    rec = simulate_record(0.0, shaft_speed_hz=SHAFT_HZ, bearing="6307", fs_hz=FS, n_samples=8192, snr_db=20.0,
                          seed=1)
    d = diagnose(rec.signal, FS, shaft_speed_hz=SHAFT_HZ, bearing="6307")
    assert d.width_mm is None and not d.resolvable


def _inner_race_record(seed: int = 2) -> np.ndarray:
    """Impacts at BPFI, amplitude-modulated at the shaft speed, ringing at 3 kHz (an inner-race fault)."""
    from scipy.signal import lfilter

    n = 8192
    fr = SHAFT_HZ
    bpfi = get_bearing("6307").bpfi_hz(fr)
    t = np.arange(n) / FS
    idx = np.round(np.arange(0.005, n / FS, 1 / bpfi) * FS).astype(int)
    idx = idx[idx < n]
    x = np.zeros(n)
    x[idx] = 1 + 0.8 * np.cos(2 * np.pi * fr * t[idx])
    r = math.exp(-2 * math.pi * 3000 * 0.05 / FS)
    y = lfilter([1.0], [1.0, -2 * r * math.cos(2 * math.pi * 3000 / FS), r * r], x)
    return y + 0.05 * np.random.default_rng(seed).standard_normal(n)


def test_inner_race_fault_is_reported_without_a_width():
    from diagnostics import diagnose

    d = diagnose(_inner_race_record(), FS, shaft_speed_hz=SHAFT_HZ, bearing="6307")
    assert d.fault_type == "inner_race"
    assert d.fault_frequency_hz == pytest.approx(get_bearing("6307").bpfi_hz(SHAFT_HZ), rel=0.01)
    assert d.width_mm is None and d.width_ci_mm is None and not d.resolvable
    assert d.verdict_code == "not_outer_race" and d.reasons == ()


# --------------------------------------------------------------------------------------------
# outputs
def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def test_existing_output_is_refused_unless_forced(tmp_path):
    p = tmp_path / "out.csv"
    p.write_text("old")
    with pytest.raises(OutputError, match=r"out\.csv exists; use force=True to overwrite it"):
        check_writable(p)
    assert check_writable(p, force=True) == p
    with pytest.raises(OutputError, match=r"is a folder; give a file name"):
        check_writable(tmp_path, force=True)


def test_unwritable_output_folder(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(OutputError, match=r"cannot create folder .*file/sub"):
        check_writable(blocker / "sub" / "out.csv")
    with pytest.raises(OutputError, match=r"cannot write to folder"):
        with atomic_path(blocker / "out.csv"):
            pass


def _disk_full(*_args, **_kwargs):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def test_disk_full_mid_write_leaves_nothing_and_keeps_the_old_file(tmp_path):
    old = tmp_path / "result.json"
    old.write_text("previous result\n")
    with pytest.raises(OutputError, match=r"cannot write .*result\.json: No space left on device"):
        with atomic_path(old) as tmp:
            with open(tmp, "w") as fh:
                fh.write("half a resu")
            _disk_full()
    assert old.read_text() == "previous result\n"
    assert _leftovers(tmp_path) == ["result.json"]


def test_disk_full_at_flush_leaves_nothing(tmp_path, monkeypatch):
    monkeypatch.setattr(os, "fsync", _disk_full)  # the data reached the page cache, not the disk
    with pytest.raises(OutputError, match=r"No space left on device"):
        write_text_atomic(tmp_path / "a.txt", "text\n")
    assert _leftovers(tmp_path) == []


def test_interrupted_write_leaves_nothing(tmp_path):
    with pytest.raises(KeyboardInterrupt):
        with atomic_path(tmp_path / "a.npz") as tmp:
            tmp.write_bytes(b"PK\x03\x04 partial")
            raise KeyboardInterrupt
    assert _leftovers(tmp_path) == []


@pytest.mark.parametrize("ext", ["csv", "npz", "wav"])
@pytest.mark.parametrize("stage", ["data", "sidecar", "rename"])
def test_simulated_record_write_is_all_or_nothing(tmp_path, monkeypatch, spall_2mm, ext, stage):
    import spall_io.records as sio

    if stage == "data":
        real = sio._WRITERS[ext]

        def half_then_full(path, x, fs):
            real(path, x[: x.size // 2], fs)  # half the samples reached the disk
            _disk_full()

        monkeypatch.setitem(sio._WRITERS, ext, half_then_full)
    elif stage == "sidecar":
        real_write_text = Path.write_text
        monkeypatch.setattr(Path, "write_text", lambda self, *a, **k: (real_write_text(self, "{\"sche", **k),
                                                                       _disk_full()))
    else:
        real_replace = os.replace

        def replace(src, dst):  # the sidecar lands, then the data rename fails
            if str(dst).endswith(f".{ext}"):
                _disk_full()
            real_replace(src, dst)

        monkeypatch.setattr(os, "replace", replace)
    with pytest.raises(OutputError, match=r"No space left on device"):
        sio.write_record(spall_2mm, tmp_path / f"rec.{ext}")
    assert _leftovers(tmp_path) == []
