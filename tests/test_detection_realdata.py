"""The calibrated detection test on every shared real recording (SPALL_DATA_DIR): the outer-race files
are detected as outer race, the healthy files as nothing at all, at the default 1 % false-alarm level."""

from __future__ import annotations

import pytest

from diagnostics.detection import detect_fault
from spall_core.bearing import get_bearing
from spall_io.reading import load_recording

pytestmark = pytest.mark.realdata

HIT_OR = [f"OR{s}_{r}.mat" for s in (2, 5, 8) for r in (600, 900, 1200)]
CWRU_OR = ["1730_OR@6_21_DE12.npz", "1730_OR@6_7_DE12.npz", "1750_OR@6_21_DE12.npz", "1772_OR@6_21_DE12.npz",
           "1797_OR@6_21_DE12.npz", "1797_OR@6_21_DE48.npz", "1797_OR@6_7_DE12.npz", "1797_OR@6_7_DE48.npz"]
MFPT_MISSED = pytest.mark.xfail(strict=True, reason=(
    "issue 10: MFPT vload 3/4 carry 10.5 % of their power above 15·BPFO in the modulated band, below the "
    "14.7 % that Gaussian noise + shaft/mesh lines reach at 1 % (the Z_tot part); S and Z_vc pass"))


def _detect(real_data_dir, folder, name):
    path = real_data_dir / folder / name
    if folder == "hit_sm_mfs":
        rpm = float(name.split("_")[1].split(".")[0])
        rec = load_recording(path, fs=51200.0, shaft_speed_hz=rpm / 60, bearing="6205")
    else:
        rec = load_recording(path)  # CWRU and MFPT files carry their speed and bearing
    ff = get_bearing(rec.bearing).fault_frequencies_hz(rec.shaft_speed_hz)
    return detect_fault(rec.signal, rec.fs_hz, fault_frequencies_hz=ff)


@pytest.mark.parametrize("folder, name", [("hit_sm_mfs", n) for n in HIT_OR]
                         + [("cwru/npz", n) for n in CWRU_OR]
                         + [("mfpt", f"OuterRaceFault_vload_{k}.mat") for k in (1, 2, 5, 6, 7)]
                         + [pytest.param("mfpt", f"OuterRaceFault_vload_{k}.mat", marks=MFPT_MISSED)
                            for k in (3, 4)])
def test_every_real_outer_race_file_is_detected(real_data_dir, folder, name):
    d = _detect(real_data_dir, folder, name)
    assert d.is_detected("outer_race") and d.p_values["outer_race"] <= 0.01
    assert d.statistics["outer_race"] > 1.0


@pytest.mark.parametrize("folder, name", [("cwru/npz", "1797_Normal.npz")]
                         + [("hit_sm_mfs", f"Normal_{r}.mat") for r in (600, 900, 1200)])
def test_every_real_healthy_file_is_nothing(real_data_dir, folder, name):
    d = _detect(real_data_dir, folder, name)
    assert d.detected == ()
    assert all(p > 0.01 for p in d.p_values.values())
