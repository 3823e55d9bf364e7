"""spall_io.reading.load_recording: every format path and every error branch, on files made in tmp_path."""

from __future__ import annotations

import json
import math
import struct
import zipfile

import numpy as np
import pytest
import scipy.io

from spall_core.bearing import CATALOG, BearingGeometry
from spall_core.errors import InputFileError, ParameterError, SignalError
from spall_io.reading import AGREEMENT_RTOL, Recording, load_recording

FS = 15360.0


def _sine(n=2000, fs=FS, f=700.0, amp=1.5):
    return amp * np.sin(2 * np.pi * f * np.arange(n) / fs)


def _write_csv(path, rows, header=None, delim=","):
    lines = [] if header is None else [delim.join(header)]
    lines += [delim.join(str(v) for v in row) for row in rows]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _wav_bytes(samples, *, rate, bits, tag=1, n_ch=1, extensible=False, data_size=None, extra_chunk=b""):
    """A RIFF/WAVE file built by hand (PCM 8/16/24/32 or float 32/64)."""
    samples = np.asarray(samples)
    if samples.ndim == 1:
        samples = samples[:, None]
    if tag == 3:
        payload = samples.astype("<f4" if bits == 32 else "<f8").tobytes()
    elif bits == 8:
        payload = samples.astype(np.uint8).tobytes()
    elif bits == 24:
        v = samples.astype(np.int32).reshape(-1)
        b = np.stack([v & 0xFF, (v >> 8) & 0xFF, (v >> 16) & 0xFF], axis=1).astype(np.uint8)
        payload = b.tobytes()
    else:
        payload = samples.astype({16: "<i2", 32: "<i4"}[bits]).tobytes()
    block = n_ch * bits // 8
    if extensible:
        guid = (b"\x01" if tag == 1 else b"\x03") + bytes.fromhex("00000000001000800000aa00389b71")
        fmt = struct.pack("<HHIIHH", 0xFFFE, n_ch, rate, rate * block, block, bits)
        fmt += struct.pack("<HHI", 22, bits, 0) + guid
    else:
        fmt = struct.pack("<HHIIHH", tag, n_ch, rate, rate * block, block, bits)
    size = len(payload) if data_size is None else data_size
    body = b"WAVE" + b"fmt " + struct.pack("<I", len(fmt)) + fmt + extra_chunk
    body += b"data" + struct.pack("<I", size) + payload
    return b"RIFF" + struct.pack("<I", len(body)) + body


# --------------------------------------------------------------------------------------------
# CSV
def test_csv_time_column_by_name_gives_fs_and_units(tmp_path):
    x = _sine()
    t = np.arange(x.size) / FS
    p = _write_csv(tmp_path / "a.csv", [(f"{a:.9f}", f"{b:.9f}") for a, b in zip(t, x, strict=True)],
                   header=["time_s", "acceleration_m_s2"])
    rec = load_recording(p)
    assert isinstance(rec, Recording)
    assert rec.fs_hz == pytest.approx(FS, rel=1e-6)
    assert rec.fs_source == "time column 'time_s'"
    assert rec.time_column == "time_s"
    assert rec.channel == "acceleration_m_s2"
    assert rec.units == "m/s^2" and rec.scale_known
    assert rec.n_samples == x.size and rec.format == "csv"
    np.testing.assert_allclose(rec.signal, x, atol=1e-9)
    assert rec.signal.dtype == np.float64 and not rec.signal.flags.writeable
    assert any("fs = 15360 Hz from time column" in line for line in rec.info)
    assert rec.shaft_speed_hz is None and rec.bearing is None
    assert rec.to_dict()["n_samples"] == x.size


def test_csv_time_in_milliseconds(tmp_path):
    t_ms = np.arange(500) / 10.0  # 0.1 ms step -> 10 kHz
    rows = [(f"{a:.1f}", f"{b:.5f}") for a, b in zip(t_ms, _sine(500), strict=True)]
    p = _write_csv(tmp_path / "ms.csv", rows, header=["Time [ms]", "acc [g]"])
    rec = load_recording(p)
    assert rec.fs_hz == pytest.approx(10000.0, rel=1e-9)
    assert rec.units == "g"


@pytest.mark.parametrize("delim", [",", ";", "\t", " "])
def test_csv_delimiters_without_header_detect_time_by_values(tmp_path, delim):
    x = _sine(300)
    t = np.arange(300) / 12000.0
    rows = [(f"{a:.8f}", f"{b:.6f}") for a, b in zip(t, x, strict=True)]
    p = _write_csv(tmp_path / "d.csv", rows, delim=delim)
    rec = load_recording(p)
    assert rec.fs_hz == pytest.approx(12000.0, rel=1e-6)
    assert rec.time_column == 0 and rec.channel == 1
    np.testing.assert_allclose(rec.signal, x, atol=1e-6)
    assert any("recognised by its uniform increasing values" in line for line in rec.info)


def test_csv_decimal_comma_with_semicolons(tmp_path):
    x = _sine(200)
    rows = [(f"{i / 8000:.6f}".replace(".", ","), f"{v:.6f}".replace(".", ",")) for i, v in enumerate(x)]
    p = _write_csv(tmp_path / "eu.csv", rows, header=["Zeit", "Beschleunigung"], delim=";")
    rec = load_recording(p, fs=8000.0)
    np.testing.assert_allclose(rec.signal[:5], x[:5], atol=1e-6)
    assert any("decimal commas" in line for line in rec.info)


def test_csv_single_column_needs_fs(tmp_path):
    p = _write_csv(tmp_path / "one.csv", [(f"{v:.6f}",) for v in _sine(100)])
    with pytest.raises(InputFileError, match=r"does not state its sampling rate; pass fs"):
        load_recording(p)
    rec = load_recording(p, fs=5000)
    assert rec.fs_hz == 5000.0 and rec.fs_source == "given" and rec.channel == 0


def test_csv_column_by_name_and_index_and_ambiguity(tmp_path):
    x = _sine(100)
    rows = [(f"{i / 1e4:.5f}", f"{v:.6f}", f"{-2 * v:.6f}") for i, v in enumerate(x)]
    p = _write_csv(tmp_path / "m.csv", rows, header=["t", "de", "fe"])
    with pytest.raises(InputFileError, match=r"several signal columns \['de', 'fe'\]; pick one"):
        load_recording(p)
    np.testing.assert_allclose(load_recording(p, column="fe").signal, -2 * x, atol=1e-6)
    np.testing.assert_allclose(load_recording(p, column="FE").signal, -2 * x, atol=1e-6)
    np.testing.assert_allclose(load_recording(p, column=1).signal, x, atol=1e-6)
    np.testing.assert_allclose(load_recording(p, column=-1).signal, -2 * x, atol=1e-6)
    np.testing.assert_allclose(load_recording(p, channel=2).signal, -2 * x, atol=1e-6)
    with pytest.raises(ParameterError, match=r"column 'nope' not found; the columns are \['t', 'de', 'fe'\]"):
        load_recording(p, column="nope")
    with pytest.raises(ParameterError, match=r"column index 7 out of range: the file has 3 columns"):
        load_recording(p, column=7)
    with pytest.raises(ParameterError, match=r"is the time column"):
        load_recording(p, column="t")


def test_csv_column_given_as_text_index_or_numeric_name(tmp_path):
    p = tmp_path / "names.csv"
    p.write_text("time_s,2,1\n0,10,20\n0.001,11,21\n0.002,12,22\n", encoding="utf-8")
    np.testing.assert_array_equal(load_recording(p, column="1").signal, [20, 21, 22])  # the name "1"
    np.testing.assert_array_equal(load_recording(p, column=1).signal, [10, 11, 12])  # index 1
    np.testing.assert_array_equal(load_recording(p, column="-1").signal, [20, 21, 22])


def test_csv_index_column_is_not_time(tmp_path):
    rows = [(i, f"{v:.6f}") for i, v in enumerate(_sine(100))]
    p = _write_csv(tmp_path / "idx.csv", rows, header=["sample", "value"])
    with pytest.raises(InputFileError, match="pass fs"):
        load_recording(p)
    assert load_recording(p, fs=1000).channel == "value"


def test_csv_headerless_integer_first_column_is_not_time(tmp_path):
    rows = [(i, f"{v:.6f}") for i, v in enumerate(_sine(100))]
    p = _write_csv(tmp_path / "idx2.csv", rows)
    with pytest.raises(InputFileError, match=r"not a time column: it has a step of 1 s"):
        load_recording(p, fs=1000)
    assert load_recording(p, fs=1000, column=1).time_column is None


def test_csv_given_fs_must_agree_with_time_column(tmp_path):
    t = np.arange(400) / 10000.0
    p = _write_csv(tmp_path / "t.csv", [(f"{a:.7f}", f"{b:.5f}") for a, b in zip(t, _sine(400), strict=True)],
                   header=["time", "x"])
    rec = load_recording(p, fs=10000 * (1 + AGREEMENT_RTOL / 2))
    assert rec.fs_source == "given"
    with pytest.raises(InputFileError, match=r"given fs 10200 Hz disagrees with 10000 Hz from "
                                             r"time column 'time' by 2\.0% \(> 1%\)"):
        load_recording(p, fs=10200)


def test_csv_time_not_increasing_names_line(tmp_path):
    rows = [(f"{i / 1000:.3f}", "0.5") for i in range(10)]
    rows[6] = ("0.004", "0.5")
    p = _write_csv(tmp_path / "dec.csv", rows, header=["time_s", "x"])
    with pytest.raises(InputFileError, match=r"dec\.csv:8: time column 'time_s' is not increasing"):
        load_recording(p)


def test_csv_time_not_uniform_names_line(tmp_path):
    times = [i / 1000 for i in range(20)]
    times[10:] = [t + 0.003 for t in times[10:]]  # a 3-sample gap
    rows = [(f"{t:.4f}", f"{v:.4f}") for t, v in zip(times, _sine(20), strict=True)]
    p = _write_csv(tmp_path / "gap.csv", rows, header=["t", "x"])
    with pytest.raises(InputFileError, match=r"gap\.csv:12: time column 't' is not uniform"):
        load_recording(p)


def test_csv_time_drift_is_not_uniform(tmp_path):
    # a clock 40 % slow in the second half: local steps change by < 50 % but drift by many samples
    steps = np.r_[np.full(100, 1e-3), np.full(100, 1.4e-3)]
    t = np.r_[0.0, np.cumsum(steps)]
    p = _write_csv(tmp_path / "drift.csv", [(f"{a:.6f}", "1") for a in t], header=["time_s", "x"])
    with pytest.raises(InputFileError, match=r"is not uniform: drifts"):
        load_recording(p)


def test_csv_ragged_row_names_line(tmp_path):
    p = tmp_path / "rag.csv"
    p.write_text("time_s,x\n0,1\n0.001,2\n0.002\n0.003,4\n", encoding="utf-8")
    with pytest.raises(InputFileError, match=r"rag\.csv:4: ragged row: 1 field\(s\), expected 2"):
        load_recording(p)


def test_csv_ragged_row_after_first_chunk(tmp_path):
    lines = ["a;b"] + [f"{v:.4f};{-v:.4f}" for v in _sine(70000)]
    lines[66000] = "0.1;0.2;0.3"
    p = tmp_path / "rag2.csv"
    p.write_text("\n".join(lines) + "\n", encoding="utf-8")
    with pytest.raises(InputFileError, match=r"rag2\.csv:66001: ragged row: 3 field\(s\), expected 2"):
        load_recording(p, fs=1000, column="b")
    lines[66000] = "0.1"
    p.write_text("\n".join(lines) + "\n", encoding="utf-8")
    with pytest.raises(InputFileError, match=r"rag2\.csv:66001: ragged row: 1 field\(s\), expected 2"):
        load_recording(p, fs=1000, column="b")
    lines[66000] = "0.1;x"
    p.write_text("\n".join(lines) + "\n", encoding="utf-8")
    with pytest.raises(InputFileError, match=r"rag2\.csv:66001: text in numeric column 'b': 'x'"):
        load_recording(p, fs=1000, column="b")


def test_csv_text_in_numeric_column_names_line(tmp_path):
    p = tmp_path / "txt.csv"
    p.write_text("time_s,x\n0,1\n0.001,2\n0.002,oops\n0.003,4\n", encoding="utf-8")
    with pytest.raises(InputFileError, match=r"txt\.csv:4: text in numeric column 'x': 'oops'"):
        load_recording(p)


def test_csv_empty_field_names_line(tmp_path):
    p = tmp_path / "hole.csv"
    p.write_text("a;b\n1;2\n3;\n", encoding="utf-8")
    with pytest.raises(InputFileError, match=r"hole\.csv:3: text in numeric column 'b': '\(empty field\)'"):
        load_recording(p, fs=10, column="b")
    p.write_text("a;b;\n1;2;\n3;4;\n", encoding="utf-8")  # trailing delimiters make no column
    np.testing.assert_array_equal(load_recording(p, fs=10, column="b").signal, [2, 4])
    p.write_text("a;b;c\n1;2;3\n3;;5\n", encoding="utf-8")
    with pytest.raises(InputFileError, match=r"hole\.csv:3: text in numeric column 'b': '\(empty field\)'"):
        load_recording(p, fs=10, column="b")


def test_csv_second_header_line_is_text_error(tmp_path):
    p = tmp_path / "two.csv"
    p.write_text("time,acc\ns,g\n0,1\n0.001,2\n", encoding="utf-8")
    with pytest.raises(InputFileError, match=r"two\.csv:2: text where numbers are expected: "
                                             r"'s,g' \(spall reads one header line"):
        load_recording(p)


def test_csv_empty_header_only_and_comments(tmp_path):
    p = tmp_path / "empty.csv"
    p.write_bytes(b"")
    with pytest.raises(InputFileError, match=r"empty\.csv: file is empty \(0 bytes\)"):
        load_recording(p)
    p.write_text("\n\n# just a comment\n", encoding="utf-8")
    with pytest.raises(InputFileError, match="only blank or comment lines"):
        load_recording(p)
    p.write_text("time_s,acceleration_m_s2\n", encoding="utf-8")
    with pytest.raises(InputFileError, match=r"empty\.csv:1: header only: no data rows"):
        load_recording(p)


def test_csv_wrong_delimiter(tmp_path):
    p = tmp_path / "pipe.csv"
    p.write_text("time|x\n0|1\n0.001|2\n", encoding="utf-8")
    with pytest.raises(InputFileError, match=r"pipe\.csv:2: no numeric column .*wrong delimiter\?"):
        load_recording(p, fs=1000)
    p.write_text("time,x\n0;1\n0.001;2\n", encoding="utf-8")
    with pytest.raises(InputFileError, match=r"header has 1 field\(s\) but the first data row has 2 "
                                             r"\(delimiter semicolon\)"):
        load_recording(p)


def test_csv_encodings(tmp_path):
    body = "time_s,Beschl\u00fcnigung\n0,1.5\n0.001,2.5\n0.002,-1\n"
    for enc, label in (("utf-8", None), ("utf-8-sig", None), ("latin-1", "latin-1"), ("utf-16", "utf-16")):
        p = tmp_path / f"{enc}.csv"
        p.write_bytes(body.encode(enc))
        rec = load_recording(p)
        assert rec.channel == "Beschl\u00fcnigung"
        np.testing.assert_array_equal(rec.signal, [1.5, 2.5, -1.0])
        assert rec.fs_hz == pytest.approx(1000.0)
        assert (label is None) or any(label in line for line in rec.info)


def test_csv_late_latin1_bytes_fall_back(tmp_path):
    p = tmp_path / "late.csv"
    body = "x\n" + "0.5\n-0.5\n" * 20000 + "# Messung gepr\u00fcft\n1.0\n"
    p.write_bytes(body.encode("latin-1"))
    assert len(body) > 65536
    rec = load_recording(p, fs=1000)
    assert rec.n_samples == 40001 and rec.signal[-1] == 1.0
    assert any("read as latin-1" in line for line in rec.info)


def test_csv_single_decimal_comma_column_with_header(tmp_path):
    p = tmp_path / "dc1.csv"
    p.write_text("Beschleunigung\n1,5\n-2,25\n3,0\n", encoding="utf-8")
    np.testing.assert_array_equal(load_recording(p, fs=100).signal, [1.5, -2.25, 3.0])


def test_csv_binary_garbage(tmp_path):
    p = tmp_path / "bin.csv"
    p.write_bytes(bytes(range(256)) * 4)
    with pytest.raises(InputFileError, match=r"binary data, not a text CSV"):
        load_recording(p)
    p.write_bytes(bytes([1, 2, 3, 4, 5, 6, 7, 8, 14, 15]) * 100)
    with pytest.raises(InputFileError, match=r"binary data, not a text CSV \(control bytes\)"):
        load_recording(p)


def test_csv_nan_and_inf_are_signal_errors(tmp_path):
    p = tmp_path / "nan.csv"
    p.write_text("x\n1\n2\nnan\n4\ninf\n", encoding="utf-8")
    with pytest.raises(SignalError, match=r"2 non-finite sample\(s\) \(NaN/Inf\), first at index 2"):
        load_recording(p, fs=100)


def test_csv_integer_counts_are_reported(tmp_path):
    p = _write_csv(tmp_path / "counts.csv", [(v,) for v in (np.round(_sine(50) * 1000)).astype(int)])
    rec = load_recording(p, fs=1000)
    assert rec.integer_counts and not rec.scale_known and rec.units is None
    assert any("integer counts with no scale" in line for line in rec.info)


def test_csv_row_limit(tmp_path):
    p = _write_csv(tmp_path / "long.csv", [(f"{v:.3f}",) for v in _sine(500)])
    with pytest.raises(InputFileError, match=r"more than 100 rows \(limit\); split the file"):
        load_recording(p, fs=1000, max_samples=100)


def test_huge_file_is_refused_before_reading(tmp_path):
    p = tmp_path / "huge.csv"
    with open(p, "wb") as fh:  # sparse: no disk space used
        fh.truncate((1 << 30) + 1)
    with pytest.raises(InputFileError, match=r"file is 1024 MiB, above the 1024 MiB limit; split it"):
        load_recording(p, fs=1000)
    small = _write_csv(tmp_path / "small.csv", [(1,), (2,)])
    with pytest.raises(InputFileError, match=r"above the 0 MiB limit"):
        load_recording(small, fs=1000, max_bytes=3)


# --------------------------------------------------------------------------------------------
# generic file errors and parameters
def test_missing_file_and_folder_and_unknown_extension(tmp_path):
    with pytest.raises(InputFileError, match=r"nope\.csv: file not found"):
        load_recording(tmp_path / "nope.csv")
    (tmp_path / "dir.csv").mkdir()
    with pytest.raises(InputFileError, match="not a regular file"):
        load_recording(tmp_path / "dir.csv")
    (tmp_path / "x.xlsx").write_bytes(b"PK")
    with pytest.raises(InputFileError, match=r"unknown file type '\.xlsx'; spall reads"):
        load_recording(tmp_path / "x.xlsx")


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"fs": 0}, r"fs=0 must be a positive finite number"),
    ({"fs": -5.0}, r"fs=-5.0 must be a positive"),
    ({"fs": float("nan")}, r"fs=nan must be a positive"),
    ({"fs": "fast"}, r"fs='fast' must be a positive number"),
    ({"shaft_speed_hz": 0}, r"shaft_speed_hz=0 must be a positive"),
    ({"channel": 1.5}, r"channel=1.5 must be a 0-based integer"),
    ({"column": 2.0}, r"column=2.0 must be a name or a 0-based integer"),
    ({"bearing": "6999"}, r"unknown bearing '6999'"),
])
def test_bad_parameters(tmp_path, kwargs, match):
    p = _write_csv(tmp_path / "ok.csv", [(1,), (2,)])
    with pytest.raises(ParameterError, match=match):
        load_recording(p, **kwargs)


def test_given_bearing_overrides_file_bearing(tmp_path):
    p = tmp_path / "1797_OR@6_21_DE12.npz"
    np.savez(p, DE=_sine(100)[:, None], FE=_sine(100)[:, None])
    rec = load_recording(p, bearing="6307")
    assert rec.bearing == CATALOG["6307"] and rec.bearing_source == "given"
    assert any("the file implies bearing 6205" in line for line in rec.info)


# --------------------------------------------------------------------------------------------
# WAV
@pytest.mark.parametrize(("bits", "scale"), [(8, 128), (16, 32768), (24, 1 << 23), (32, 1 << 31)])
@pytest.mark.parametrize("extensible", [False, True])
def test_wav_pcm_is_normalised_full_scale(tmp_path, bits, scale, extensible):
    ints = np.array([0, 1, -1, scale - 1, -scale, scale // 2, -(scale // 3)], dtype=np.int64)
    stored = ints + 128 if bits == 8 else ints
    p = tmp_path / f"pcm{bits}.wav"
    p.write_bytes(_wav_bytes(stored, rate=11025, bits=bits, extensible=extensible))
    rec = load_recording(p)
    np.testing.assert_array_equal(rec.signal, ints / scale)
    assert rec.fs_hz == 11025.0 and rec.fs_source == "WAV header"
    assert rec.full_scale == 1.0 and rec.units is None and not rec.scale_known
    assert rec.sample_format == f"pcm{bits}"
    assert any("normalised to full scale" in line for line in rec.info)


@pytest.mark.parametrize("bits", [32, 64])
def test_wav_float(tmp_path, bits):
    x = _sine(300).astype(np.float32 if bits == 32 else np.float64)
    p = tmp_path / "f.wav"
    p.write_bytes(_wav_bytes(x, rate=48000, bits=bits, tag=3, extra_chunk=b"LIST\x04\x00\x00\x00abcd"))
    rec = load_recording(p)
    np.testing.assert_array_equal(rec.signal, x.astype(np.float64))
    assert rec.full_scale is None and rec.sample_format == f"float{bits}"


def test_wav_scipy_written_float_and_given_fs(tmp_path):
    p = tmp_path / "s.wav"
    x = _sine(1000).astype(np.float32)
    scipy.io.wavfile.write(p, 15360, x)
    rec = load_recording(p, fs=15360.0 * 1.005)
    np.testing.assert_array_equal(rec.signal, x)
    with pytest.raises(InputFileError, match=r"given fs 16000 Hz disagrees with 15360 Hz from WAV header"):
        load_recording(p, fs=16000)


def test_wav_several_channels_needs_channel(tmp_path):
    data = np.stack([np.arange(10), -np.arange(10)], axis=1) * 100
    p = tmp_path / "st.wav"
    p.write_bytes(_wav_bytes(data, rate=8000, bits=16, n_ch=2))
    with pytest.raises(InputFileError, match=r"WAV has 2 channels; choose one with channel=0\.\.1"):
        load_recording(p)
    np.testing.assert_array_equal(load_recording(p, channel=1).signal, -np.arange(10) * 100 / 32768)
    np.testing.assert_array_equal(load_recording(p, column="0").signal, np.arange(10) * 100 / 32768)
    with pytest.raises(ParameterError, match=r"channel=2 out of range: the WAV has 2 channel"):
        load_recording(p, channel=2)
    with pytest.raises(ParameterError, match=r"WAV channels are chosen by index"):
        load_recording(p, column="left")


def test_wav_truncated(tmp_path):
    full = _wav_bytes(np.arange(100), rate=8000, bits=16)
    p = tmp_path / "cut.wav"
    p.write_bytes(full[:-50])
    with pytest.raises(InputFileError, match=r"truncated WAV: the header promises 200 bytes "
                                             r"of samples but only 150 follow"):
        load_recording(p)
    p.write_bytes(full[:30])
    with pytest.raises(InputFileError, match=r"truncated WAV: the 'fmt ' chunk is cut off"):
        load_recording(p)
    p.write_bytes(full[:44 - 8])
    with pytest.raises(InputFileError, match=r"truncated WAV: no 'data' chunk"):
        load_recording(p)
    p.write_bytes(_wav_bytes(np.arange(100), rate=8000, bits=16, data_size=199)[:-1])
    with pytest.raises(InputFileError, match=r"not a whole number of 2-byte frames"):
        load_recording(p)
    p.write_bytes(full[:12])
    with pytest.raises(InputFileError, match=r"no 'fmt ' chunk before the end"):
        load_recording(p)


def test_wav_bad_headers(tmp_path):
    p = tmp_path / "bad.wav"
    p.write_bytes(b"OggS" + bytes(60))
    with pytest.raises(InputFileError, match=r"not a RIFF/WAVE file"):
        load_recording(p)
    p.write_bytes(_wav_bytes(np.arange(4), rate=8000, bits=16, tag=2))
    with pytest.raises(InputFileError, match=r"unsupported WAV encoding \(format tag 2, 16 bits\)"):
        load_recording(p)
    p.write_bytes(_wav_bytes(np.arange(4), rate=0, bits=16))
    with pytest.raises(InputFileError, match=r"sampling rate 0 Hz"):
        load_recording(p)
    p.write_bytes(_wav_bytes(np.array([], dtype=np.int16), rate=8000, bits=16))
    with pytest.raises(InputFileError, match=r"empty 'data' chunk"):
        load_recording(p)
    p.write_bytes(_wav_bytes(np.arange(100), rate=8000, bits=16))
    with pytest.raises(InputFileError, match=r"100 samples per channel, above the 10 limit"):
        load_recording(p, max_samples=10)


def test_wav_float_nan_is_signal_error(tmp_path):
    x = np.array([0.0, 1.0, np.nan, np.inf, 2.0], dtype=np.float32)
    p = tmp_path / "nan.wav"
    p.write_bytes(_wav_bytes(x, rate=1000, bits=32, tag=3))
    with pytest.raises(SignalError, match=r"2 non-finite sample\(s\).*first at index 2"):
        load_recording(p)


# --------------------------------------------------------------------------------------------
# NPZ
def test_npz_single_array_and_fs_key(tmp_path):
    p = tmp_path / "s.npz"
    np.savez(p, acceleration_m_s2=_sine(100), fs_hz=np.float64(20000.0))
    rec = load_recording(p)
    assert rec.fs_hz == 20000.0 and rec.fs_source == "npz key 'fs_hz'"
    assert rec.channel == "acceleration_m_s2" and rec.units == "m/s^2"


def test_npz_key_choice_and_errors(tmp_path):
    p = tmp_path / "k.npz"
    np.savez(p, a=np.arange(10.0), b=np.arange(5.0), rpm=np.float64(1500.0))
    with pytest.raises(InputFileError, match=r"cannot tell which array is the signal; "
                                             r"it has: a \(10,\) float64, b \(5,\) float64"):
        load_recording(p, fs=100)
    rec = load_recording(p, fs=100, column="b")
    np.testing.assert_array_equal(rec.signal, np.arange(5.0))
    assert rec.shaft_speed_hz == 25.0 and rec.speed_source == "npz key 'rpm' = 1500 rpm"
    with pytest.raises(InputFileError, match=r"key 'c' not in the file; it has: a "):
        load_recording(p, fs=100, column="c")
    with pytest.raises(InputFileError, match=r"does not state its sampling rate; pass fs"):
        load_recording(p, column="a")


def test_npz_two_d_needs_channel(tmp_path):
    p = tmp_path / "2d.npz"
    data = np.stack([np.arange(20.0), -np.arange(20.0), np.ones(20)], axis=1)
    np.savez(p, data=data)
    with pytest.raises(InputFileError, match=r"array 'data' has 3 channels "
                                             r"\(shape \(20, 3\)\); pass channel=0\.\.2"):
        load_recording(p, fs=100)
    rec = load_recording(p, fs=100, channel=1)
    np.testing.assert_array_equal(rec.signal, -np.arange(20.0))
    assert rec.channel == "data[1]"
    with pytest.raises(ParameterError, match=r"channel=5 out of range"):
        load_recording(p, fs=100, channel=5)
    np.savez(p, data=np.zeros((2, 3, 4)))
    with pytest.raises(InputFileError, match=r"shape \(2, 3, 4\); expected a vector"):
        load_recording(p, fs=100)


def test_npz_non_numeric_and_pickled_and_corrupt(tmp_path):
    p = tmp_path / "c.npz"
    np.savez(p, x=np.array([1 + 2j, 3j]))
    with pytest.raises(InputFileError, match=r"'x' holds complex numbers"):
        load_recording(p, fs=100, column="x")
    np.savez(p, x=np.array([True, False]))
    with pytest.raises(InputFileError, match=r"'x' holds booleans"):
        load_recording(p, fs=100, column="x")
    np.savez(p, x=np.array([{"a": 1}, None], dtype=object))
    with pytest.raises(InputFileError, match=r"cannot read array 'x'"):
        load_recording(p, fs=100, column="x")
    p.write_bytes(b"PK\x03\x04" + bytes(100))
    with pytest.raises(InputFileError, match=r"not a readable \.npz file"):
        load_recording(p, fs=100)
    with zipfile.ZipFile(p, "w") as zf:
        zf.writestr("readme.txt", "no arrays")
    with pytest.raises(InputFileError, match=r"the \.npz file holds no arrays"):
        load_recording(p, fs=100)


def test_npz_sample_limit_read_from_header(tmp_path):
    p = tmp_path / "big.npz"
    np.savez_compressed(p, x=np.zeros(5000))
    with pytest.raises(InputFileError, match=r"array 'x' has shape \(5000,\), above the 1000-sample limit"):
        load_recording(p, fs=100, max_samples=1000)


def test_npz_int_counts(tmp_path):
    p = tmp_path / "i.npz"
    np.savez(p, x=np.array([0, 5, -3, 100], dtype=np.int16))
    rec = load_recording(p, fs=100)
    assert rec.integer_counts and rec.sample_format == "int16"
    np.testing.assert_array_equal(rec.signal, [0, 5, -3, 100])


@pytest.mark.parametrize(("name", "fs", "rpm"), [("1797_OR@6_21_DE12.npz", 12000.0, 1797),
                                                 ("1730_OR@6_7_DE48.npz", 48000.0, 1730),
                                                 ("1797_Normal.npz", 48000.0, 1797)])
def test_npz_cwru_name_gives_rate_speed_bearing(tmp_path, name, fs, rpm):
    p = tmp_path / name
    np.savez(p, DE=_sine(100)[:, None], FE=_sine(100)[:, None], BA=_sine(100)[:, None])
    rec = load_recording(p)
    assert rec.fs_hz == fs and rec.shaft_speed_hz == pytest.approx(rpm / 60)
    assert rec.channel == "DE" and rec.bearing == CATALOG["6205"]
    assert any("taken from the file name" in line for line in rec.info)
    with pytest.raises(InputFileError, match=rf"given fs 15000 Hz disagrees with {fs:g} Hz "
                                             r"from CWRU file name"):
        load_recording(p, fs=15000)
    with pytest.raises(InputFileError, match=r"given shaft speed 20 Hz \(1200 rpm\) disagrees"):
        load_recording(p, shaft_speed_hz=20)
    assert load_recording(p, column="FE").channel == "FE"


def test_npz_cwru_name_needs_cwru_keys(tmp_path):
    p = tmp_path / "1797_OR@6_21_DE12.npz"
    np.savez(p, signal=np.arange(10.0))
    with pytest.raises(InputFileError, match="pass fs"):
        load_recording(p)


# --------------------------------------------------------------------------------------------
# MAT
def test_mat_cwru_layout(tmp_path):
    (tmp_path / "12k").mkdir()
    p = tmp_path / "12k" / "x.mat"
    x = _sine(300)
    scipy.io.savemat(p, {"X105_DE_time": x[:, None], "X105_FE_time": -x[:, None],
                         "X105RPM": np.array([[1797.0]])})
    rec = load_recording(p)
    assert rec.channel == "X105_DE_time" and rec.fs_hz == 12000.0
    assert rec.shaft_speed_hz == pytest.approx(1797 / 60) and rec.speed_source == "X105RPM = 1797 rpm"
    assert rec.bearing == CATALOG["6205"]
    np.testing.assert_array_equal(rec.signal, x)
    np.testing.assert_array_equal(load_recording(p, column="FE").signal, -x)
    np.testing.assert_array_equal(load_recording(p, column="X105_FE_time").signal, -x)
    with pytest.raises(InputFileError, match=r"no CWRU BA channel \(X###_BA_time\); "
                                             r"the file has: X105_DE_time"):
        load_recording(p, column="BA")
    with pytest.raises(InputFileError, match=r"given shaft speed 25 Hz \(1500 rpm\) "
                                             r"disagrees with 29\.95 Hz"):
        load_recording(p, shaft_speed_hz=25)


def test_mat_cwru_without_rate_needs_fs(tmp_path):
    p = tmp_path / "x.mat"
    scipy.io.savemat(p, {"X105_DE_time": _sine(30)[:, None]})
    with pytest.raises(InputFileError, match="does not state its sampling rate; pass fs"):
        load_recording(p)
    rec = load_recording(p, fs=12000)
    assert rec.shaft_speed_hz is None


def test_mat_mfpt_layout(tmp_path):
    p = tmp_path / "m.mat"
    gs = _sine(400)
    bearing = {"gs": gs[:, None], "sr": np.array([[48828]]), "rate": np.array([[25]]), "load": "25"}
    scipy.io.savemat(p, {"bearing": bearing, "BPFO": 81.125})
    rec = load_recording(p)
    assert rec.fs_hz == 48828.0 and rec.shaft_speed_hz == 25.0 and rec.units == "g"
    assert rec.bearing == CATALOG["mfpt"] and rec.channel == "bearing.gs"
    assert any("MFPT load 25 lb" in line for line in rec.info)
    with pytest.raises(InputFileError, match=r"given fs 50000 Hz disagrees with 48828 Hz "
                                             r"from MFPT bearing\.sr"):
        load_recording(p, fs=50000)
    scipy.io.savemat(p, {"bearing": {"sr": 10}})
    with pytest.raises(InputFileError, match=r"struct 'bearing' has no 'gs' signal"):
        load_recording(p)


def _paderborn_like(path, vib, current):
    """A record laid out as the Paderborn bearing data set's: one struct whose ``Y`` is a struct array
    of measured channels, each with a ``Name``, its ``Data`` (1, n) and a ``Raster`` label."""
    y = np.zeros((1, 3), dtype=[("Name", "O"), ("Data", "O"), ("Raster", "O")])
    y[0, 0] = ("force", np.ones((1, 100)), "Mech_4kHz")
    y[0, 1] = ("phase_current_1", current[None, :], "HostService")
    y[0, 2] = ("vibration_1", vib[None, :], "HostService")
    rec = np.zeros((1, 1), dtype=[("Y", "O"), ("Info", "O")])
    rec[0, 0] = (y, "info")
    scipy.io.savemat(path, {"N15_M07_F10_KA01_1": rec})


def test_mat_signal_inside_structs_by_name_or_path(tmp_path):
    p = tmp_path / "KA01_1.mat"
    vib, current = _sine(640), -_sine(640)
    _paderborn_like(p, vib, current)
    # several signals: the message lists them by path, with their names and shapes
    with pytest.raises(InputFileError, match=r"several signals inside structs: "
                                             r"N15_M07_F10_KA01_1\.Y\(1\)\.Data \('force'\) 1x100; "
                                             r".*Y\(3\)\.Data \('vibration_1'\) 1x640; pick one"):
        load_recording(p, fs=64000)
    for column in ("vibration_1", "N15_M07_F10_KA01_1.Y(3).Data", "Y(3).Data"):
        rec = load_recording(p, fs=64000, column=column)
        np.testing.assert_array_equal(rec.signal, vib)
        assert rec.channel == "N15_M07_F10_KA01_1.Y(3).Data"
        assert any("vibration_1" in line for line in rec.info)
    np.testing.assert_array_equal(load_recording(p, fs=64000, column="phase_current_1").signal, current)
    with pytest.raises(InputFileError, match=r"no signal 'vibration_2' in the file; inside its structs: "):
        load_recording(p, fs=64000, column="vibration_2")
    with pytest.raises(InputFileError, match="does not state its sampling rate"):
        load_recording(p, column="vibration_1")


def test_mat_single_signal_in_a_struct_with_its_rate(tmp_path):
    p = tmp_path / "s.mat"
    x = _sine(300)
    scipy.io.savemat(p, {"rec": {"signal": x, "fs": 25600.0, "label": "DE accelerometer"}})
    rec = load_recording(p)
    np.testing.assert_array_equal(rec.signal, x)
    assert rec.fs_hz == 25600.0 and rec.fs_source == "field rec.fs"
    with pytest.raises(InputFileError, match=r"disagrees with 25600 Hz from field rec\.fs"):
        load_recording(p, fs=20000)
    scipy.io.savemat(p, {"rec": {"note": "empty", "n": 3.0}})
    with pytest.raises(InputFileError, match="no numeric signal inside the file's structs"):
        load_recording(p, fs=1000)


def test_mat_generic_and_missing_variables(tmp_path):
    p = tmp_path / "g.mat"
    scipy.io.savemat(p, {"vib": _sine(50), "fs": 2000.0})
    rec = load_recording(p)
    assert rec.fs_hz == 2000.0 and rec.fs_source == "variable 'fs'" and rec.channel == "vib"
    scipy.io.savemat(p, {"a": np.arange(5.0), "b": np.arange(7.0), "note": "hello"})
    with pytest.raises(InputFileError, match=r"no CWRU \(X###_DE_time\) or MFPT "
                                             r"\(struct 'bearing'\) variables.*the file has: "
                                             r"a 1x5 double, b 1x7 double, note 1 char"):
        load_recording(p, fs=100)
    assert load_recording(p, fs=100, column="b").n_samples == 7
    with pytest.raises(InputFileError, match=r"variable 'zz' not in the file; it has: a "):
        load_recording(p, fs=100, column="zz")
    with pytest.raises(InputFileError, match=r"variable 'note' is not a numeric array"):
        load_recording(p, fs=100, column="note")


def test_mat_v73_and_garbage(tmp_path):
    p = tmp_path / "h.mat"
    header = b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: Mon Jan  1 00:00:00 2024 HDF5 schema 1.00"
    p.write_bytes(header.ljust(512, b" ") + b"\x89HDF\r\n\x1a\n" + bytes(100))
    with pytest.raises(InputFileError, match=r"MATLAB v7\.3 \(HDF5\) \.mat is not supported; re-save it"):
        load_recording(p)
    p.write_bytes(b"not a mat file at all" * 10)
    with pytest.raises(InputFileError, match=r"not a readable MATLAB file"):
        load_recording(p)


# --------------------------------------------------------------------------------------------
# sidecar
def _sidecar(name, fmt, *, fs=FS, speed=25.0, n=None, **extra):
    data = {"schema_version": 1, "spall_version": "0.1.0", "fs_hz": fs, "rpm": speed * 60,
            "shaft_speed_hz": speed, "bearing": CATALOG["6307"].to_dict(), "width_m": 2e-3,
            "signal": {"file": name, "format": fmt, "column": "acceleration_m_s2", "units": "m/s^2"}}
    if n is not None:
        data["n_samples"] = n
    data.update(extra)
    return data


def test_sidecar_beside_csv_and_passed_directly(tmp_path):
    x = _sine(256)
    t = np.arange(x.size) / FS
    p = _write_csv(tmp_path / "rec.csv", [(f"{a:.17g}", f"{b:.17g}") for a, b in zip(t, x, strict=True)],
                   header=["time_s", "acceleration_m_s2"])
    (tmp_path / "rec.json").write_text(json.dumps(_sidecar("rec.csv", "csv", n=256)), encoding="utf-8")
    for path in (p, tmp_path / "rec.json"):
        rec = load_recording(path)
        assert rec.fs_hz == FS and rec.fs_source == "sidecar rec.json"
        assert rec.shaft_speed_hz == 25.0 and rec.bearing == CATALOG["6307"]
        assert rec.truth["width_m"] == 2e-3 and rec.path == str(p)
        np.testing.assert_array_equal(rec.signal, x)
    with pytest.raises(InputFileError, match=r"given shaft speed 30 Hz \(1800 rpm\) disagrees with 25 Hz"):
        load_recording(p, shaft_speed_hz=30)


def test_sidecar_errors(tmp_path):
    p = tmp_path / "r.npz"
    np.savez(p, acceleration_m_s2=_sine(100), fs_hz=np.float64(FS))
    side = tmp_path / "r.json"
    side.write_text(json.dumps(_sidecar("r.npz", "npz", fs=FS * 1.2)), encoding="utf-8")
    with pytest.raises(InputFileError, match=r"the file's rates disagree: "
                                             r"18432 Hz \(sidecar r\.json\) vs 15360 Hz"):
        load_recording(p)
    side.write_text(json.dumps(_sidecar("r.npz", "npz", n=99)), encoding="utf-8")
    with pytest.raises(InputFileError, match=r"says n_samples=99 but the data file holds 100"):
        load_recording(p)
    bad = _sidecar("r.npz", "npz")
    bad["bearing"] = {"n_balls": 8, "ball_diameter_m": 14.0, "pitch_diameter_m": 57.5}
    side.write_text(json.dumps(bad), encoding="utf-8")
    with pytest.raises(InputFileError, match=r"sidecar bearing: .*look like millimetres"):
        load_recording(p)
    side.write_text(json.dumps(_sidecar("r.npz", "npz", fs="fast")), encoding="utf-8")
    with pytest.raises(InputFileError, match=r"sidecar fs_hz='fast' is not a usable number"):
        load_recording(p)
    side.write_text(json.dumps(_sidecar("r.npz", "npz", schema_version=7)), encoding="utf-8")
    with pytest.raises(InputFileError, match=r"schema_version 7 is not supported"):
        load_recording(p)
    # a JSON beside the data that is not a sidecar is ignored (with a note)
    side.write_text("{not json", encoding="utf-8")
    rec = load_recording(p)
    assert rec.truth is None and any("not a spall sidecar; ignored" in line for line in rec.info)
    # ... but passed directly it is an error
    with pytest.raises(InputFileError, match=r"not a readable JSON sidecar"):
        load_recording(side)
    side.write_text(json.dumps({"hello": 1}), encoding="utf-8")
    with pytest.raises(InputFileError, match=r"not a spall sidecar"):
        load_recording(side)
    side.write_text(json.dumps({"schema_version": 1}), encoding="utf-8")
    with pytest.raises(InputFileError, match=r"sidecar has no 'signal'"):
        load_recording(side)
    side.write_text(json.dumps(_sidecar("gone.npz", "npz")), encoding="utf-8")
    with pytest.raises(InputFileError, match=r"gone\.npz: file not found"):
        load_recording(side)
    side.write_text(json.dumps(_sidecar("r.json", "npz")), encoding="utf-8")
    with pytest.raises(InputFileError, match=r"must be a data file, not another \.json"):
        load_recording(side)


@pytest.mark.parametrize("ext", ["csv", "wav", "npz"])
def test_simulator_files_round_trip(tmp_path, ext):
    from simulator import simulate_record
    from spall_io.records import write_record

    sim = simulate_record(2e-3, shaft_speed_hz=25.0, bearing="6307", fs=FS, n_samples=1024, seed=3)
    data_path, side_path = write_record(sim, tmp_path / f"sim.{ext}")
    for path in (data_path, side_path):
        rec = load_recording(path)
        assert rec.fs_hz == FS and rec.shaft_speed_hz == 25.0
        assert rec.bearing == sim.bearing and rec.units == "m/s^2"
        assert rec.truth["width_m"] == pytest.approx(2e-3)
        assert rec.truth["t_ab_s"] == pytest.approx(sim.t_ab_s)
        tol = 1e-6 * np.max(np.abs(sim.signal)) if ext == "wav" else 0.0  # WAV stores float32
        np.testing.assert_allclose(rec.signal, sim.signal, rtol=0, atol=tol)


def test_recording_is_frozen(tmp_path):
    p = _write_csv(tmp_path / "f.csv", [(1,), (2,)])
    rec = load_recording(p, fs=10)
    with pytest.raises(AttributeError):
        rec.fs_hz = 5  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        rec.signal[0] = 1.0
    assert math.isclose(rec.duration_s, 0.2)
    assert isinstance(BearingGeometry, type)


def test_csv_single_decimal_comma_column_without_header(tmp_path):
    # "0,0123" and "-0,5" are decimal-comma numbers: two integer columns write neither
    p = tmp_path / "dc0.csv"
    p.write_text("0,125730\n-0,640423\n1,005000\n", encoding="utf-8")
    rec = load_recording(p, fs=100)
    np.testing.assert_array_equal(rec.signal, [0.12573, -0.640423, 1.005])
    assert any("decimal-comma" in line for line in rec.info)


def test_csv_two_integer_columns_stay_two_columns(tmp_path):
    p = tmp_path / "ints.csv"
    p.write_text("1,5\n2,7\n3,9\n4,1\n", encoding="utf-8")
    with pytest.raises(InputFileError, match=r"several signal columns.*decimal commas, add a header line"):
        load_recording(p, fs=100)
