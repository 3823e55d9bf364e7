"""`spall simulate`: round trip per format, --plot, --force, every error path (exit 2, nothing written)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from scipy.io import wavfile

from simulator import simulate_record
from spall.cli import main

ARGS = ["--width-mm", "2", "--samples", "1024", "--snr-db", "10", "--slip", "0.01", "--seed", "3"]


@pytest.fixture(scope="module")
def expected():
    return simulate_record(2e-3, n_samples=1024, snr_db=10.0, slip=0.01, seed=3)


@pytest.mark.parametrize("fmt", ["csv", "wav", "npz"])
def test_round_trip(tmp_path, capsys, expected, fmt):
    out = tmp_path / f"rec.{fmt}"
    assert main(["simulate", *ARGS, "--out", str(out)]) == 0
    summary = capsys.readouterr().out
    assert (
        f"wrote {out}" in summary and "1024 samples at 15360 Hz" in summary and "T_AB = 941.67 µs" in summary
    )
    if fmt == "csv":
        x = np.loadtxt(out, delimiter=",", skiprows=1)[:, 1]
    elif fmt == "wav":
        rate, x = wavfile.read(out)
        assert rate == 15360 and x.dtype == np.float32
    else:
        with np.load(out) as z:
            x = z["acceleration_m_s2"]
            assert float(z["fs_hz"]) == 15360.0
    np.testing.assert_allclose(
        x, expected.signal, rtol=1e-6 if fmt == "wav" else 0, atol=1e-5 if fmt == "wav" else 0
    )
    labels = json.loads((tmp_path / "rec.json").read_text(encoding="utf-8"))
    assert labels["rpm"] == 1500.0 and labels["width_mm"] == 2.0 and labels["snr_db"] == 10.0
    assert labels["slip"] == 0.01 and labels["seed"] == 3 and labels["signal"]["format"] == fmt
    np.testing.assert_allclose(labels["entries_s"], expected.entries_s, rtol=0, atol=0)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([out.name, "rec.json"])


def test_flags_reach_the_model(tmp_path, capsys):
    out = tmp_path / "r.npz"
    argv = ["simulate", "--width-mm", "3.5", "--rpm", "1800", "--fs", "20000", "--samples", "512",
            "--resonance-hz", "3500", "--load-n", "500", "--depth-um", "30", "--bearing", "6205",
            "--oversample", "8", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    labels = json.loads((tmp_path / "r.json").read_text())
    assert labels["shaft_speed_hz"] == 30.0 and labels["fs_hz"] == 20000.0 and labels["n_samples"] == 512
    assert labels["resonance_hz"] == 3500.0 and labels["load_n"] == 500.0
    assert labels["depth_m"] == pytest.approx(30e-6) and labels["bearing"]["name"] == "6205"
    assert labels["oversample"] == 8 and labels["snr_db"] is None and labels["internal_rate_hz"] == 160000.0
    assert labels["bpfo_hz"] == pytest.approx(3.5848 * 30.0, rel=1e-4)  # CWRU 6205 multiple
    assert labels["contact_film_m"] > 0  # the EHL film's onset by default


def test_dry_contact_flag_keeps_the_papers_law(tmp_path, capsys, expected):
    out = tmp_path / "dry.npz"
    assert main(["simulate", *ARGS, "--dry-contact", "--out", str(out)]) == 0
    labels = json.loads((tmp_path / "dry.json").read_text())
    assert labels["contact_film_m"] == 0.0
    dry = simulate_record(2e-3, n_samples=1024, snr_db=10.0, slip=0.01, seed=3, film_m=0.0)
    with np.load(out) as z:
        np.testing.assert_array_equal(z["acceleration_m_s2"], dry.signal)
        # the film moves the waveform a little (the static load sharing, the onsets), not the timing
        assert not np.array_equal(z["acceleration_m_s2"], expected.signal)
    np.testing.assert_array_equal(labels["entries_s"], expected.entries_s)


def test_plot_and_force(tmp_path, capsys):
    out = tmp_path / "demo" / "rig.csv"
    argv = ["simulate", "--width-mm", "2", "--samples", "2048", "--out", str(out), "--plot"]
    assert main(argv) == 0
    png = tmp_path / "demo" / "rig.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    capsys.readouterr()
    assert main(argv) == 2  # exists, no --force
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "exists; use --force" in err
    assert main([*argv, "--force"]) == 0


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--width-mm", "-1"], "--width-mm -1 must be >= 0"),
        (["--width-mm", "14"], "--width-mm 14 must be smaller than the ball diameter 14 mm of bearing 6307"),
        (["--width-mm", "nan"], "--width-mm nan must be a finite number"),
        (["--width-mm", "2", "--oversample", "2"], "rate cannot be reached: --oversample 2 × --fs 15360"),
        (["--width-mm", "2", "--fs", "1e7", "--oversample", "4"], "4e+07 Hz is above the 20 MHz"),
        (["--width-mm", "2", "--bearing", "6308"], "unknown bearing '6308'"),
        (["--width-mm", "2", "--slip", "0.5"], "slip=0.5 must be finite in [0, 0.1]"),
        (["--width-mm", "2", "--rpm", "0"], "--rpm 0 must be > 0"),
    ],
)
def test_bad_arguments_exit_2_and_write_nothing(tmp_path, capsys, extra, message):
    out = tmp_path / "r.csv"
    assert main(["simulate", *extra, "--samples", "256", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("spall simulate: error: ") and err.count("\n") == 1
    assert message in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("name", "message"), [("r.txt", "use a .csv, .wav or .npz"), ("f/r.csv", "cannot create folder")]
)
def test_bad_output_paths(tmp_path, capsys, name, message):
    (tmp_path / "f").write_text("a file, not a folder")
    assert main(["simulate", "--width-mm", "2", "--out", str(tmp_path / name)]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f"]


def test_usage_errors_and_help(capsys):
    assert main(["simulate", "--out", "x.csv"]) == 2  # --width-mm is required
    assert "--width-mm" in capsys.readouterr().err
    assert main(["simulate", "--help"]) == 0
    text = capsys.readouterr().out
    assert "examples:" in text and "spall simulate --width-mm 2 --out rig_2mm.csv" in text
    assert "7,680 Hz Nyquist" in text


def test_subprocess_run(tmp_path):
    out = tmp_path / "r.npz"
    argv = [
        sys.executable,
        "-m",
        "spall",
        "simulate",
        "--width-mm",
        "0.5",
        "--samples",
        "512",
        "--out",
        str(out),
    ]
    proc = subprocess.run(argv, capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith(f"wrote {out}") and "L = 0.5 mm" in proc.stdout
    assert (tmp_path / "r.json").exists()
