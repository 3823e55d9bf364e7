"""Property tests (issue 6): random arrays and random bytes thrown at the pipeline and the command.

Whatever the input, :func:`diagnostics.diagnose` returns a Diagnosis or raises a documented
:class:`~spall_core.errors.SpallError`; ``spall diagnose`` on random bytes exits 0 or 1 with no traceback.
No raw ValueError/IndexError/LinAlgError and no RuntimeWarning (overflow, divide by zero) from inside
a stage: pytest runs with ``filterwarnings = error``, so a numeric warning fails here too.
(The loaders alone are fuzzed in test_io_properties.py.)
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from diagnostics import Diagnosis, diagnose
from spall.cli import main
from spall_core.bearing import get_bearing
from spall_core.errors import SpallError

SETTINGS = settings(max_examples=50, deadline=None, database=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
# clipping is a warning, not a bug
pytestmark = pytest.mark.filterwarnings("ignore::spall_core.errors.SpallWarning")


@st.composite
def records(draw):
    """(x, fs, speed, bearing): plausible operating data, hostile samples."""
    fs = draw(st.sampled_from([12000.0, 15360.0, 48000.0]) | st.floats(8000.0, 3e4))
    speed = draw(st.floats(10.0, 60.0))
    bearing = draw(st.sampled_from(["6307", "6205", "mfpt"]))
    n = draw(st.sampled_from([0, 1, 5, 300]) | st.integers(6000, 9000))  # mostly >= 3 fault periods
    kind = draw(st.sampled_from(["normal", "impulses", "elements", "counts", "sparse", "nonfinite", "step"]))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    scale = 10.0 ** draw(st.sampled_from([-320, -300, -150, -30, 0, 30, 49, 60, 300]))
    if kind == "normal":
        x = rng.standard_normal(n)
    elif kind == "impulses":  # an impact train at the bearing's BPFO: reaches the event stage
        x = 0.01 * rng.standard_normal(n)
        x[:: max(1, round(fs / get_bearing(bearing).bpfo_hz(speed)))] += 1.0
    elif kind == "elements":
        scale = 1.0
        x = draw(hnp.arrays(np.float64, n, elements=st.floats(), fill=st.floats(-1.0, 1.0)))
    elif kind == "counts":
        scale = 1.0
        x = rng.integers(-3, 4, n).astype(float)
    elif kind == "sparse":
        x = np.zeros(n)
        if n:
            x[rng.integers(0, n, size=3)] = 1.0
    elif kind == "nonfinite":
        x = rng.standard_normal(n)
        if n:
            x[rng.integers(0, n)] = draw(st.sampled_from([np.nan, np.inf, -np.inf]))
    else:
        x = np.r_[np.zeros(n // 2), np.ones(n - n // 2)]
    with np.errstate(over="ignore", under="ignore"):
        x = x * scale
    return x, fs, speed, bearing, kind


@SETTINGS
@given(r=records())
def test_pipeline_raises_only_documented_errors(r):
    x, fs, speed, bearing, kind = r
    before = x.copy()
    try:
        d = diagnose(x, fs, shaft_speed_hz=speed, bearing=bearing)
    except SpallError as exc:
        assert str(exc) and "\n" not in str(exc)
        event(type(exc).__name__)
        return
    finally:
        np.testing.assert_array_equal(x, before)  # the input is never modified
    event(f"{kind}: {d.fault_type}")
    assert isinstance(d, Diagnosis) and d.fault_type in {"outer_race", "inner_race", "ball", "cage", "none"}
    out = d.to_dict()
    json.dumps(out, allow_nan=False)  # the JSON line is valid JSON
    if out["width_mm"] is not None:  # a width only with its interval, for an outer-race fault
        assert d.fault_type == "outer_race" and d.resolvable
        lo, hi = out["width_ci_mm"]
        assert 0 <= lo <= out["width_mm"] <= hi
    assert d.summary()


@SETTINGS
@given(x=hnp.arrays(np.float64, st.integers(0, 5000), elements=st.floats(-1e3, 1e3)),
       fs=st.one_of(st.none(), st.floats(allow_nan=True, allow_infinity=True), st.floats(-1e6, 1e6)),
       speed=st.one_of(st.none(), st.floats(allow_nan=True, allow_infinity=True), st.floats(-1e4, 1e4)),
       bearing=st.one_of(st.none(), st.text(max_size=8), st.sampled_from(["6307", "6205", "mfpt"])))
def test_pipeline_hostile_operating_data(x, fs, speed, bearing):
    try:
        d = diagnose(x, fs, shaft_speed_hz=speed, bearing=bearing)
    except SpallError as exc:
        event(type(exc).__name__)
        assert str(exc)
        return
    event("ran")
    json.dumps(d.to_dict(), allow_nan=False)


PREFIXES = {
    "csv": [b"", b"time_s,acceleration_m_s2\n", b"acc\n0.1\n-0.2\n", b"\xef\xbb\xbf0,1\n"],
    "wav": [b"", b"RIFF\x24\x00\x00\x00WAVEfmt \x10\x00\x00\x00\x03\x00\x01\x00\x00\x3c\x00\x00"],
    "mat": [b"", b"MATLAB 5.0 MAT-file".ljust(116, b" ") + bytes(8) + b"\x00\x01IM"],
    "npz": [b"", b"PK\x03\x04"],
    "json": [b"", b'{"schema_version": 1, "signal": {"file": "x.csv"}}'],
}


@pytest.mark.parametrize("ext", sorted(PREFIXES))
@SETTINGS
@given(data=st.data())
def test_cli_on_random_bytes_exits_0_or_1_with_one_line(tmp_path, capsys, ext, data):
    blob = data.draw(st.sampled_from(PREFIXES[ext])) + data.draw(st.binary(max_size=600))
    path = tmp_path / f"r.{ext}"
    path.write_bytes(blob)
    rc = main(["diagnose", str(path), "--fs", "15360", "--rpm", "1500", "--bearing", "6307", "--json"])
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    if rc == 1:
        event(f"{ext}: error")
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("spall diagnose: error: ") and out == ""
    else:
        assert rc == 0, err
        event(f"{ext}: ran")
        json.loads(out)


GEOMETRY_KEYS = ["name", "n_balls", "ball_diameter_m", "pitch_diameter_m", "contact_angle_rad",
                 "ball_diameter_mm", "pitch_diameter_mm", "contact_angle_deg", "other"]
GEOMETRY_VALUES = st.one_of(st.integers(-5, 50), st.floats(), st.text(max_size=4), st.none())


@SETTINGS
@given(blob=st.binary(max_size=300) | st.builds(
    lambda d: json.dumps(d).encode(),
    st.dictionaries(st.sampled_from(GEOMETRY_KEYS), GEOMETRY_VALUES)))
def test_random_bearing_json_is_read_or_refused(tmp_path, blob):
    p = tmp_path / "g.json"
    p.write_bytes(blob)
    try:
        g = get_bearing(p)
    except SpallError as exc:
        event(type(exc).__name__)
        assert str(exc).startswith(str(p))
        return
    event("geometry")
    assert 0 < g.ball_diameter_m < g.pitch_diameter_m <= 0.5 and 0 <= g.contact_angle_rad < np.pi / 2
