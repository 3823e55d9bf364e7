"""Property tests: random bytes, random text, random JSON and random arrays thrown at load_recording.

Whatever the input, the loader returns a Recording or raises one of the toolkit's documented
errors (InputFileError, SignalError, ParameterError) — never a raw ValueError, KeyError,
UnicodeDecodeError, struct.error or zipfile error from inside.
"""

from __future__ import annotations

import json
import struct
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from spall_core.errors import InputFileError, ParameterError, SignalError
from spall_io.reading import Recording, load_recording

DOCUMENTED = (InputFileError, SignalError, ParameterError)
SETTINGS = settings(max_examples=60, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")


def _load(path, **kwargs):
    """Load and check the outcome is a Recording or a documented error."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a stray warning from inside counts as a failure too
        try:
            rec = load_recording(path, **kwargs)
        except DOCUMENTED as exc:
            assert str(exc)  # every error says something
            event(type(exc).__name__)
            return None
    event("loaded")
    assert isinstance(rec, Recording)
    assert rec.signal.dtype == np.float64 and rec.signal.ndim == 1 and rec.n_samples == rec.signal.size > 0
    assert np.all(np.isfinite(rec.signal)) and not rec.signal.flags.writeable
    assert rec.fs_hz > 0 and np.isfinite(rec.fs_hz)
    return rec


PREFIXES = {
    "csv": [b"", b"time_s,acceleration_m_s2\n", b"0,1\n0.001,2\n", b"\xef\xbb\xbf", b"\xff\xfe"],
    "wav": [b"", b"RIFF\x00\x00\x00\x00WAVE", b"RIFF\x24\x00\x00\x00WAVEfmt \x10\x00\x00\x00"],
    "mat": [b"", b"MATLAB 5.0 MAT-file".ljust(116, b" ") + bytes(8) + b"\x00\x01IM", b"MATLAB 7.3 MAT-file"],
    "npz": [b"", b"PK\x03\x04", b"\x93NUMPY\x01\x00"],
    "json": [b"", b'{"schema_version": 1, "signal": {"file": "', b"{"],
}


@pytest.mark.parametrize("ext", sorted(PREFIXES))
@SETTINGS
@given(data=st.data())
def test_random_bytes_raise_only_documented_errors(folder, ext, data):
    prefix = data.draw(st.sampled_from(PREFIXES[ext]))
    body = data.draw(st.binary(max_size=600))
    path = folder / f"bytes_{ext}.{ext}"
    path.write_bytes(prefix + body)
    kwargs = data.draw(st.fixed_dictionaries({}, optional={
        "fs": st.floats(1.0, 1e6), "column": st.sampled_from([0, 1, -1, "x", "DE", "time_s"]),
        "channel": st.integers(-2, 3)}))
    _load(path, **kwargs)


_TEXT = st.text(alphabet=st.sampled_from(list("0123456789.,;\t -+eEnaifx\n\r#\"'\u00e9")), max_size=400)


@SETTINGS
@given(text=_TEXT, fs=st.one_of(st.none(), st.floats(1.0, 1e5)),
       column=st.one_of(st.none(), st.integers(-3, 3)))
def test_random_csv_text(folder, text, fs, column):
    path = folder / "text.csv"
    path.write_text(text, encoding="utf-8")
    _load(path, fs=fs, column=column)


@SETTINGS
@given(values=hnp.arrays(np.float64, st.tuples(st.integers(1, 40), st.integers(1, 3)),
                         elements=st.floats(-1e6, 1e6, allow_subnormal=False)),
       delim=st.sampled_from([",", ";", "\t", " "]), header=st.booleans(), decimal_comma=st.booleans(),
       corrupt=st.one_of(st.none(), st.tuples(st.integers(0, 39), st.integers(0, 2),
                                              st.sampled_from(["", "abc", "1.2.3", "nan", "--1"]))))
def test_structured_csv_round_trip_or_documented_error(folder, values, delim, header, decimal_comma, corrupt):
    n_rows, n_cols = values.shape
    cells = [[repr(float(v)) for v in row] for row in values]
    if decimal_comma and delim != ",":
        cells = [[c.replace(".", ",") for c in row] for row in cells]
    if corrupt is not None:
        r, c, text = corrupt
        cells[r % n_rows][c % n_cols] = text
    lines = [delim.join(f"ch{j}" for j in range(n_cols))] if header else []
    lines += [delim.join(row) for row in cells]
    path = folder / "struct.csv"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    rec = _load(path, fs=1000.0, column=n_cols - 1)
    # one headerless decimal-comma column ("1,5") reads as two comma-separated integer columns unless a
    # fraction's leading zero or a "-0" shows the decimal comma: ambiguous
    ambiguous = n_cols == 1 and decimal_comma and delim != "," and not header
    if rec is not None and corrupt is None and not ambiguous:
        np.testing.assert_allclose(rec.signal, values[:, -1], rtol=1e-15)


_JSON = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(max_size=12),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=12)


@SETTINGS
@given(fields=st.dictionaries(st.sampled_from(["fs_hz", "shaft_speed_hz", "rpm", "bearing", "n_samples",
                                               "signal"]), _JSON, max_size=6),
       bearing=st.one_of(st.none(), st.fixed_dictionaries(
           {"n_balls": st.integers(-2, 30) | st.floats(), "ball_diameter_m": st.floats(),
            "pitch_diameter_m": st.floats(), "contact_angle_rad": st.floats()})))
def test_random_sidecars(folder, fields, bearing):
    np.savez(folder / "side.npz", acceleration_m_s2=np.sin(np.arange(64.0)), fs_hz=np.float64(1000.0))
    doc = {"schema_version": 1, "signal": {"file": "side.npz", "format": "npz"}, **fields}
    if bearing is not None:
        doc["bearing"] = bearing
    side = folder / "side.json"
    side.write_text(json.dumps(doc), encoding="utf-8")
    _load(side)
    _load(folder / "side.npz")


@SETTINGS
@given(arr=hnp.arrays(dtype=st.sampled_from([np.float64, np.float32, np.int16, np.uint8, np.complex64,
                                             np.bool_]),
                      shape=hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=6)),
       channel=st.one_of(st.none(), st.integers(-3, 3)))
def test_random_arrays_in_npz_mat_csv(folder, arr, channel):
    import scipy.io

    npz = folder / "arr.npz"
    np.savez(npz, x=arr)
    _load(npz, fs=1000.0, channel=channel)
    mat = folder / "arr.mat"
    try:
        scipy.io.savemat(mat, {"x": arr})
    except (ValueError, TypeError):  # savemat itself refuses some shapes; not what is under test
        pass
    else:
        _load(mat, fs=1000.0, channel=channel)
    if arr.dtype.kind in "fiu" and arr.ndim == 2 and arr.size:
        csv = folder / "arr.csv"
        np.savetxt(csv, arr, delimiter=",")
        rec = _load(csv, fs=1000.0, column=None if channel is None else channel)
        if rec is not None and arr.shape[1] == 1:
            np.testing.assert_allclose(rec.signal, arr[:, 0].astype(np.float64), rtol=1e-15)


@SETTINGS
@given(data=st.data(), kind=st.sampled_from([(1, 8), (1, 16), (1, 24), (1, 32), (3, 32), (3, 64)]),
       n_ch=st.integers(1, 3), n_frames=st.integers(0, 20), cut=st.one_of(st.just(0), st.integers(1, 40)),
       channel=st.one_of(st.none(), st.integers(0, 3)))
def test_random_wav_and_truncation(folder, data, kind, n_ch, n_frames, cut, channel):
    tag, width = kind
    block = n_ch * width // 8
    payload = data.draw(st.binary(min_size=n_frames * block, max_size=n_frames * block))
    fmt = struct.pack("<HHIIHH", tag, n_ch, 8000, 8000 * block, block, width)
    body = b"WAVEfmt " + struct.pack("<I", len(fmt)) + fmt
    body += b"data" + struct.pack("<I", len(payload)) + payload
    raw = b"RIFF" + struct.pack("<I", len(body)) + body
    path = folder / "rand.wav"
    path.write_bytes(raw[: len(raw) - cut])
    rec = _load(path, channel=channel)
    if rec is not None:
        assert cut == 0, "a truncated WAV loaded without an error"
        assert rec.n_samples == n_frames and rec.fs_hz == 8000.0
        if tag == 1:
            assert np.all(np.abs(rec.signal) <= 1.0)  # PCM is normalised to full scale
