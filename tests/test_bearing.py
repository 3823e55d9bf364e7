"""Kinematics against published values (Cui et al. 2016; CWRU bearing page; MFPT files)."""

import math

import numpy as np
import pytest

from spall_core.bearing import (
    CATALOG,
    BearingGeometry,
    angle_to_width,
    cage_speed_from_bpfo,
    get_bearing,
    t_ab_to_width,
    width_to_angle,
    width_to_t_ab,
)
from spall_core.errors import InputFileError, ParameterError


def test_6307_bpfo_at_1500_rpm():
    # Cui et al. (2016) set-up: 1500 rpm -> BPFO 75.652 Hz, To = 13.218 ms, ωc = 59.417 rad/s
    g = get_bearing("6307")
    assert g.bpfo_hz(25.0) == pytest.approx(75.652, abs=5e-4)
    assert 1 / g.bpfo_hz(25.0) == pytest.approx(13.218e-3, abs=5e-7)
    assert g.cage_speed_rad_s(25.0) == pytest.approx(59.417, abs=5e-4)
    assert g.outer_race_diameter_m == pytest.approx(71.5e-3)


@pytest.mark.parametrize(
    ("kind", "multiple"),
    # CWRU bearing page, SKF 6205-2RS; printed to 5 significant figures, and the
    # geometry itself is given to 4 figures (0.3126 in / 1.537 in) -> rel. tol 1e-4.
    [("outer_race", 3.5848), ("inner_race", 5.4152), ("cage", 0.39828), ("ball", 4.7135)],
)
def test_cwru_6205_multiples(kind, multiple):
    freqs = get_bearing("6205").fault_frequencies_hz(1.0)
    assert freqs[kind] == pytest.approx(multiple, rel=1e-4)


def test_mfpt_stored_frequencies():
    # Values stored in the MFPT .mat files at 25 Hz: BPFO 81.125, BPFI 118.875, BSF 63.91 (two
    # decimals); the stored FTF does not match the geometry (SOURCE.md), so it is not tested.
    g = get_bearing("mfpt")
    assert g.bpfo_hz(25) == pytest.approx(81.125, abs=0.01)
    assert g.bpfi_hz(25) == pytest.approx(118.875, abs=0.01)
    # stored BSF 63.91 is 0.07 % above the textbook formula: the file's authors rounded differently
    assert g.bsf_hz(25) == pytest.approx(63.91, rel=1e-3)


# Cui et al. (2016) Table 2 "theory" column: small-angle 2L/D at the paper-implied speed.
TABLE2_THEORY = [(0.2, 0.0000944), (0.4, 0.000189), (0.5, 0.000236), (2, 0.000944),
                 (3.5, 0.001652), (5, 0.002360)]


@pytest.mark.parametrize(("width_mm", "theory_s"), TABLE2_THEORY)
def test_table2_theory_column(width_mm, theory_s):
    g = get_bearing("6307")
    omega_c = g.cage_speed_rad_s(1495.97 / 60)
    assert omega_c == pytest.approx(59.257, abs=1e-3)
    small_angle = 2 * width_mm * 1e-3 / g.outer_race_diameter_m / omega_c
    # tolerance: half a unit in the last printed digit (values printed with 7 or 6 decimals)
    half_unit = 5e-8 if theory_s < 1e-4 else 5e-7
    assert small_angle == pytest.approx(theory_s, abs=half_unit), "Cui et al. 2016 Table 2"
    exact = width_to_t_ab(width_mm * 1e-3, g, 1495.97 / 60)
    assert exact == pytest.approx(small_angle, rel=1e-3)  # 0.08 % at 5 mm


def test_width_angle_time_round_trip():
    g = get_bearing("6307")
    widths = np.linspace(0, 10e-3, 11)
    ang = width_to_angle(widths, g)
    np.testing.assert_allclose(angle_to_width(ang, g), widths, atol=1e-15)
    t = width_to_t_ab(widths, g, 25.0)
    np.testing.assert_allclose(t_ab_to_width(t, g, g.cage_speed_rad_s(25.0)), widths, atol=1e-15)
    assert cage_speed_from_bpfo(g.bpfo_hz(25.0), g) == pytest.approx(g.cage_speed_rad_s(25.0))


def test_catalog_names_and_aliases():
    assert get_bearing("CWRU") is CATALOG["6205"]
    assert get_bearing("nice") is CATALOG["mfpt"]
    with pytest.raises(ParameterError, match="unknown bearing 'foo'; choose one of"):
        get_bearing("foo")


def test_geometry_json(tmp_path):
    p = tmp_path / "b.json"
    p.write_text('{"name": "x", "n_balls": 9, "ball_diameter_mm": 7.94, "pitch_diameter_mm": 39.04}')
    g = get_bearing(str(p))
    assert g.ball_diameter_m == pytest.approx(7.94e-3)
    p.write_text('{"n_balls": 9, "ball_diameter_m": 7.94, "pitch_diameter_m": 39.04}')
    with pytest.raises(InputFileError, match="look like millimetres"):
        get_bearing(str(p))
    p.write_text("{")
    with pytest.raises(InputFileError, match="not a readable JSON"):
        get_bearing(str(p))
    with pytest.raises(InputFileError, match="not found"):
        get_bearing(str(tmp_path / "missing.json"))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"n_balls": 2}, "n_balls=2 must be an integer >= 3"),
        ({"ball_diameter_m": -1e-3}, "ball_diameter_m=-0.001 must be a positive"),
        ({"ball_diameter_m": 0.06}, "must be < pitch_diameter_m"),
        ({"n_balls": 20}, "do not fit"),
        ({"contact_angle_rad": 40.0}, r"must be in \[0, π/2\) rad — degrees\?"),
    ],
)
def test_geometry_validation(kwargs, match):
    base = {"name": "t", "n_balls": 8, "ball_diameter_m": 14e-3, "pitch_diameter_m": 57.5e-3}
    with pytest.raises(ParameterError, match=match):
        BearingGeometry(**{**base, **kwargs})


def test_width_validation():
    with pytest.raises(ParameterError, match="must be finite and >= 0"):
        width_to_angle(-1e-3, "6307")
    with pytest.raises(ParameterError, match="smaller than the ball diameter"):
        width_to_angle(14e-3, "6307")
    assert math.isclose(width_to_angle(0.0, "6307"), 0.0)
