"""write_record: formats, the sidecar schema of the contract, atomic and non-clobbering output."""

from __future__ import annotations

import json
import logging

import numpy as np
import pytest
from scipy.io import wavfile

from simulator import simulate_record
from spall_core.errors import OutputError
from spall_io.records import write_record

# the sidecar keys every consumer relies on (contracts.md / issue 2)
SIDECAR_KEYS = {
    "schema_version", "spall_version", "fs_hz", "n_samples", "rpm", "shaft_speed_hz", "bearing",
    "width_mm", "width_m", "depth_m", "defect_position_rad", "defect_angle_rad", "t_ab_s", "bpfo_hz",
    "cage_speed_rad_s", "entries_s", "exits_s", "ball_index", "snr_db", "slip", "speed_drift", "seed",
    "resonance_hz", "load_n", "oversample", "model", "signal",
}  # fmt: skip


@pytest.fixture(scope="module")
def rec():
    return simulate_record(2e-3, n_samples=1024, snr_db=10.0, slip=0.01, seed=5)


@pytest.mark.parametrize("fmt", ["csv", "wav", "npz"])
def test_write_record_formats_and_sidecar(tmp_path, rec, fmt):
    data, side = write_record(rec, tmp_path / f"r.{fmt}")
    assert data == tmp_path / f"r.{fmt}" and side == tmp_path / "r.json"
    labels = json.loads(side.read_text(encoding="utf-8"))
    assert SIDECAR_KEYS <= set(labels)
    assert labels["signal"] == {
        "file": f"r.{fmt}",
        "format": fmt,
        "column": "acceleration_m_s2",
        "units": "m/s^2",
    }
    assert labels["bearing"]["name"] == "6307" and labels["bearing"]["n_balls"] == 8
    assert labels["entries_s"] == rec.entries_s.tolist() and labels["seed"] == 5
    assert labels["model"]["kb_n_m1_5"] == 1.8978e10
    if fmt == "csv":
        with open(data, encoding="utf-8") as fh:
            assert fh.readline().strip() == "time_s,acceleration_m_s2"
        table = np.loadtxt(data, delimiter=",", skiprows=1)
        np.testing.assert_array_equal(table[:, 1], rec.signal)  # %.17g is lossless
        np.testing.assert_allclose(table[:, 0], np.arange(rec.n_samples) / rec.fs_hz, rtol=0, atol=1e-15)
    elif fmt == "wav":
        rate, x = wavfile.read(data)
        assert rate == 15360 and x.dtype == np.float32
        np.testing.assert_array_equal(x, rec.signal.astype(np.float32))
    else:
        with np.load(data) as z:
            assert set(z.files) == {"acceleration_m_s2", "fs_hz"}
            np.testing.assert_array_equal(z["acceleration_m_s2"], rec.signal)
            assert float(z["fs_hz"]) == 15360.0
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([data.name, side.name])  # no temp files


def test_write_record_refuses_to_clobber(tmp_path, rec):
    write_record(rec, tmp_path / "r.npz")
    with pytest.raises(OutputError, match="exists; use force=True"):
        write_record(rec, tmp_path / "r.npz")
    (tmp_path / "r.npz").unlink()
    with pytest.raises(OutputError, match=r"r\.json exists"):  # the sidecar alone also blocks
        write_record(rec, tmp_path / "r.npz")
    assert not (tmp_path / "r.npz").exists()
    write_record(rec, tmp_path / "r.npz", force=True)


def test_write_record_unknown_extension(tmp_path, rec):
    with pytest.raises(OutputError, match=r"use a \.csv, \.wav or \.npz file name \(got '\.txt'\)"):
        write_record(rec, tmp_path / "r.txt")
    assert list(tmp_path.iterdir()) == []


def test_wav_rounds_a_non_integer_rate(tmp_path, caplog):
    rec = simulate_record(2e-3, fs_hz=15360.5, n_samples=256)
    with caplog.at_level(logging.WARNING, logger="spall_io.records"):
        data, side = write_record(rec, tmp_path / "r.wav")
    assert "written as 15360 Hz" in caplog.text
    assert wavfile.read(data)[0] == 15360
    assert json.loads(side.read_text())["fs_hz"] == 15360.5
