"""Diagnosis of the real recordings (CWRU, MFPT) read from SPALL_DATA_DIR."""

from __future__ import annotations

import pytest

from diagnostics.pipeline import DiagnosisPipeline
from diagnostics.results import UNNAMED_COMB_VERDICT
from spall_io.reading import load_recording

pytestmark = pytest.mark.realdata
PIPE = DiagnosisPipeline()


def _cwru(real_data_dir, name, rpm=1797):
    rec = load_recording(real_data_dir / "cwru" / "npz" / name, column="DE", shaft_speed_hz=rpm / 60,
                         bearing="6205")
    return PIPE.run(rec.signal, rec.fs_hz, shaft_speed_hz=rec.shaft_speed_hz, bearing=rec.bearing, warn=False)


def _mfpt(real_data_dir, name):
    rec = load_recording(real_data_dir / "mfpt" / name, bearing="mfpt")
    return PIPE.run(rec.signal, rec.fs_hz, shaft_speed_hz=rec.shaft_speed_hz, bearing=rec.bearing, warn=False)


@pytest.mark.parametrize("name", ["1797_OR@6_7_DE12.npz", "1797_OR@6_21_DE12.npz"])
def test_cwru_outer_race_bpfo_and_below_resolution_at_12k(real_data_dir, name):
    d = _cwru(real_data_dir, name)
    assert d.fault_type == "outer_race"
    assert d.fault_frequency_hz == pytest.approx(3.5848 * 1797 / 60, rel=0.01)
    # 1.2-3.6 samples at 12 kHz: the honest answer is "below resolution", never a width
    assert d.width_mm is None and not d.resolvable


def test_cwru_healthy_is_not_outer_race(real_data_dir):
    assert _cwru(real_data_dir, "1797_Normal.npz").fault_type != "outer_race"


@pytest.mark.parametrize("load", [1, 2, 5, 6, 7, pytest.param(4, marks=pytest.mark.xfail(
    strict=True, reason="issue 10 detection: MFPT vload 3/4 carry 10.5 % of their power above 15·BPFO in "
    "the modulated band, below the 14.7 % that Gaussian noise + shaft/mesh lines reach at 1 % (Z_tot part); "
    "reported as none"))])
def test_mfpt_outer_race_at_81_hz(real_data_dir, load):
    d = _mfpt(real_data_dir, f"OuterRaceFault_vload_{load}.mat")
    assert d.fault_type == "outer_race"
    assert d.fault_frequency_hz == pytest.approx(81.1, rel=0.02)


def test_mfpt_inner_race_is_not_outer_race(real_data_dir):
    d = _mfpt(real_data_dir, "InnerRaceFault_vload_1.mat")
    assert d.fault_type != "outer_race" and d.width_mm is None


def _hit(real_data_dir, name):
    rpm = float(name.split("_")[1].split(".")[0])
    rec = load_recording(real_data_dir / "hit_sm_mfs" / name, fs=51200.0, shaft_speed_hz=rpm / 60,
                         bearing="6205")
    return PIPE.run(rec.signal, rec.fs_hz, shaft_speed_hz=rec.shaft_speed_hz, bearing=rec.bearing, warn=False)


@pytest.mark.parametrize("name", ["Normal_600.mat", "Normal_900.mat", "Normal_1200.mat"])
def test_hit_healthy_is_none_with_a_p_value(real_data_dir, name):
    d = _hit(real_data_dir, name)
    assert d.fault_type == "none" and d.fault_statistic < 1.0 and d.fault_p_value > 0.01


@pytest.mark.parametrize("name", ["OR2_600.mat", "OR2_1200.mat", "OR5_900.mat", "OR8_1200.mat"])
def test_hit_outer_race_is_detected(real_data_dir, name):
    d = _hit(real_data_dir, name)
    assert d.fault_type == "outer_race" and d.fault_statistic > 1.0


def test_hit_inner_race_is_not_outer_race(real_data_dir):
    assert _hit(real_data_dir, "IR8_1200.mat").fault_type != "outer_race"


def test_a_comb_the_test_passes_but_nobody_named_is_said(real_data_dir):
    """The first 1.28 s of HIT-SM OR5_1200: the band analysis names the outer race, which misses the
    1 % level (p = 0.011), while the test passes the inner-race comb (whose every second line is
    every third of the 6205's BPFO). No type is reported, and the answer says a comb is significant
    rather than "no bearing fault found"; the notes name both."""
    rec = load_recording(real_data_dir / "hit_sm_mfs" / "OR5_1200.mat", fs=51200.0, shaft_speed_hz=20.0,
                         bearing="6205")
    d = PIPE.run(rec.signal[: rec.signal.size // 4], rec.fs_hz, shaft_speed_hz=20.0, bearing="6205",
                 warn=False)
    assert d.fault_type == "none" and d.verdict_code == "no_fault" and d.width_mm is None
    assert d.verdict == UNNAMED_COMB_VERDICT
    assert d.headline().startswith("no bearing fault type confirmed")
    assert any(n.startswith("strongest candidate: outer race") for n in d.notes)
    assert any(n.startswith("the detection test does find an inner race comb") for n in d.notes)
    # the healthy files keep the plain answer
    assert _hit(real_data_dir, "Normal_1200.mat").headline() == "no bearing fault found"


def test_cwru_healthy_is_none(real_data_dir):
    d = _cwru(real_data_dir, "1797_Normal.npz")
    assert d.fault_type == "none" and d.fault_p_value > 0.01
