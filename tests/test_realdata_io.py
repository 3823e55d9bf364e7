"""load_recording on the real CWRU and MFPT files in SPALL_DATA_DIR (see their SOURCE.md)."""

from __future__ import annotations

import numpy as np
import pytest

from spall_core.bearing import CATALOG
from spall_core.errors import InputFileError
from spall_io.reading import load_recording

pytestmark = pytest.mark.realdata


# (file, fs Hz, nominal rpm, n samples) — SOURCE.md table "Files and expected BPFO"
CWRU_NPZ = [
    ("1797_OR@6_21_DE12.npz", 12000.0, 1797, 122426),
    ("1730_OR@6_7_DE12.npz", 12000.0, 1730, 122571),
    ("1797_OR@6_21_DE48.npz", 48000.0, 1797, 246342),
    ("1797_Normal.npz", 48000.0, 1797, 243938),
]


@pytest.mark.parametrize(("name", "fs", "rpm", "n"), CWRU_NPZ)
def test_cwru_npz_rate_and_speed_from_name(real_data_dir, name, fs, rpm, n):
    rec = load_recording(real_data_dir / "cwru" / "npz" / name)
    assert rec.fs_hz == fs and rec.n_samples == n
    assert rec.shaft_speed_hz == pytest.approx(rpm / 60.0)
    assert rec.channel == "DE" and rec.bearing == CATALOG["6205"]
    assert rec.fs_source.startswith("CWRU file name")
    # the BPFO the diagnosis will look for: 3.5848 x shaft speed (CWRU bearing page)
    assert rec.bearing.bpfo_hz(rec.shaft_speed_hz) == pytest.approx(3.5848 * rpm / 60.0, rel=1e-4)


def test_cwru_npz_other_channels_and_given_fs(real_data_dir):
    path = real_data_dir / "cwru" / "npz" / "1797_OR@6_21_DE12.npz"
    de = load_recording(path)
    fe = load_recording(path, column="FE")
    assert fe.n_samples == de.n_samples and not np.array_equal(fe.signal, de.signal)
    assert load_recording(path, fs_hz=12050.0).fs_hz == 12050.0  # within 1 %
    with pytest.raises(InputFileError, match=r"given fs 12500 Hz disagrees with 12000 Hz "
                                             r"from CWRU file name"):
        load_recording(path, fs_hz=12500.0)


def test_cwru_mat_mirror_12k(real_data_dir):
    path = real_data_dir / "cwru" / "mat_mirror_modified" / "12k" / "OR021@6_0.mat"
    rec = load_recording(path)
    assert rec.channel == "X234_DE_time" and rec.n_samples == 96000
    assert rec.shaft_speed_hz == pytest.approx(1796 / 60.0) and rec.speed_source == "X234RPM = 1796 rpm"
    assert rec.fs_hz == 12000.0 and rec.fs_source == "folder name '12k'"
    assert rec.bearing == CATALOG["6205"]
    # SOURCE.md: the mirror is the npz record from sample 3670 on, with the full record's mean removed
    npz = np.load(real_data_dir / "cwru" / "npz" / "1797_OR@6_21_DE12.npz")["DE"].ravel()
    np.testing.assert_allclose(rec.signal, npz[3670:3670 + 96000] - npz.mean(), atol=1e-12)
    ba = load_recording(path, column="BA")
    assert ba.channel == "X234_BA_time"
    with pytest.raises(InputFileError, match=r"given shaft speed 25 Hz \(1500 rpm\) "
                                             r"disagrees with 29\.9333 Hz"):
        load_recording(path, shaft_speed_hz=25.0)


def test_cwru_mat_mirror_48k(real_data_dir):
    rec = load_recording(real_data_dir / "cwru" / "mat_mirror_modified" / "48k" / "OR021@6_0.mat")
    assert rec.channel == "X238_DE_time" and rec.n_samples == 192000 and rec.fs_hz == 48000.0
    assert rec.shaft_speed_hz == pytest.approx(1796 / 60.0)


@pytest.mark.parametrize(("name", "load_lb"), [("OuterRaceFault_vload_1.mat", 25),
                                               ("OuterRaceFault_vload_7.mat", 300),
                                               ("InnerRaceFault_vload_1.mat", 0)])
def test_mfpt_struct(real_data_dir, name, load_lb):
    rec = load_recording(real_data_dir / "mfpt" / name)
    assert rec.fs_hz == 48828.0 and rec.fs_source == "MFPT bearing.sr"
    assert rec.shaft_speed_hz == 25.0 and rec.speed_source == "MFPT bearing.rate"
    assert rec.n_samples == 146484 and rec.units == "g" and rec.bearing == CATALOG["mfpt"]
    assert f"MFPT load {load_lb} lb" in rec.info
    # SOURCE.md: BPFO = 3.2450 x fr = 81.12 Hz at 25 Hz
    assert rec.bearing.bpfo_hz(rec.shaft_speed_hz) == pytest.approx(81.12, abs=0.01)


def test_mfpt_given_values_must_agree(real_data_dir):
    path = real_data_dir / "mfpt" / "OuterRaceFault_vload_1.mat"
    assert load_recording(path, fs_hz=48828.0 * 1.009).fs_source == "given"
    with pytest.raises(InputFileError, match=r"given fs 48000 Hz disagrees with 48828 Hz "
                                             r"from MFPT bearing\.sr by 1\.7% \(> 1%\)"):
        load_recording(path, fs_hz=48000.0)
    with pytest.raises(InputFileError, match=r"given shaft speed 29\.95 Hz \(1797 rpm\) "
                                             r"disagrees with 25 Hz"):
        load_recording(path, shaft_speed_hz=1797 / 60)
