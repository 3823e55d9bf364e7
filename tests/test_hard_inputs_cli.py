"""Hard inputs and honest failures, CLI level (issue 6; exit codes of issues 2 and 3).

Every bad input: exactly one line on stderr (``spall <cmd>: error: ...``), no traceback, a
non-zero exit code (1; ``spall simulate``: 2), and no output file or temporary file left behind.
The library side of each case is in test_hard_inputs.py, whose file builders are reused here.
"""

from __future__ import annotations

import errno
import json
import logging
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from test_hard_inputs import (
    FILE_CASES,
    FS,
    GEOMETRY_CASES,
    _geometry_json,
    _inner_race_record,
    _one_column,
    rig_like,
)

from spall.cli import main
from spall_core.errors import SpallError

RIG = ["--rpm", "1500", "--bearing", "6307"]


def run(capsys, *argv):
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def assert_one_error_line(err: str, cmd: str = "diagnose", match: str = "") -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"spall {cmd}: error: "), err
    assert "Traceback" not in err
    assert match in lines[0], lines[0]
    return lines[0]


def files_in(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir()) if folder.exists() else []


@pytest.fixture(scope="module")
def rig_files(tmp_path_factory):
    """The simulator's 2 mm record as CSV + sidecar (fs, speed, bearing from the sidecar)."""
    from simulator import simulate_record
    from spall_io.records import write_record

    folder = tmp_path_factory.mktemp("rig")
    rec = simulate_record(2e-3, shaft_speed_hz=25.0, bearing="6307", fs_hz=FS, n_samples=8192, seed=0)
    data, side = write_record(rec, folder / "rig.csv")
    return {"csv": data, "sidecar": side, "signal": np.asarray(rec.signal), "folder": folder}


def _write_csv(folder: Path, name: str, x) -> Path:
    p = folder / name
    p.write_text(_one_column(x))
    return p


# --------------------------------------------------------------------------------------------
# files
def _argv_for(kwargs: dict) -> list[str]:
    argv = []
    if "fs_hz" in kwargs:
        argv += ["--fs", kwargs["fs_hz"]]
    if "shaft_speed_hz" in kwargs:
        argv += [f"--shaft-hz={kwargs['shaft_speed_hz']}"]
    else:
        argv += ["--rpm", "1500"]
    argv += ["--bearing", kwargs.get("bearing", "6307")]
    return argv


# the library names its parameters; the command line shows its flags instead (spall.cli._flags)
CLI_MATCH = {
    "negative_speed_given": r"\(--rpm RPM or --shaft-hz HZ\)",
    "no_rate": "does not state its sampling rate; pass --fs HZ",
    "wav_several_channels": r"WAV has 2 channels; choose one with --channel 0\.\.1",
}


@pytest.mark.parametrize("case", sorted(FILE_CASES))
def test_bad_file_gives_one_line_and_exit_1(tmp_path, capsys, case):
    make, kwargs, _cls, match = FILE_CASES[case]
    match = CLI_MATCH.get(case, match)
    path = make(tmp_path)
    before = files_in(tmp_path)
    rc, out, err = run(capsys, "diagnose", path, *_argv_for(kwargs))
    assert rc == 1
    line = assert_one_error_line(err)
    assert re.search(match, line), line
    assert out == ""
    assert files_in(tmp_path) == before  # nothing written beside the input


def test_several_wav_channels_with_channel_flag_runs(tmp_path, capsys):
    from scipy.io import wavfile

    x = rig_like()
    p = tmp_path / "two.wav"
    wavfile.write(p, int(FS), np.column_stack([x, np.zeros_like(x)]).astype(np.float32))
    rc, out, err = run(capsys, "diagnose", p, "--channel", "0", *RIG, "--json")
    assert rc == 0, err
    assert json.loads(out)["n_samples"] == x.size
    rc, _, err = run(capsys, "diagnose", p, "--channel", "1", *RIG)
    assert rc == 1 and "constant" in assert_one_error_line(err)  # the empty channel says so


def test_bad_file_does_not_stop_the_others(rig_files, tmp_path, capsys):
    const = _write_csv(tmp_path, "dead.csv", np.full(8192, 2.0))
    rc, out, err = run(capsys, "diagnose", rig_files["csv"], tmp_path / "nope.csv", const, "--fs", FS, *RIG,
                       "--json")
    assert rc == 1
    lines = err.strip().splitlines()
    assert len(lines) == 2 and "Traceback" not in err
    assert "nope.csv: file not found" in lines[0] and "dead.csv" in lines[1] and "constant" in lines[1]
    results = [json.loads(s) for s in out.strip().splitlines()]
    assert len(results) == 1 and results[0]["fault_type"] == "outer_race"


def test_debug_shows_the_traceback(tmp_path, capsys):
    with pytest.raises(SpallError, match="file not found"):
        main(["diagnose", str(tmp_path / "nope.csv"), "--fs", "1000", "--debug"])


@pytest.mark.parametrize("argv", [
    ["diagnose"],
    ["diagnose", "x.csv", "--rpm", "1500", "--shaft-hz", "25"],
    ["diagnose", "x.csv", "--channel", "left"],
    ["diagnose", "x.csv", "--fs", "fast"],
    ["simulate", "--out", "x.csv"],
    ["simulate", "--width-mm", "two", "--out", "x.csv"],
])
def test_usage_errors_exit_2(capsys, argv):
    rc, out, err = run(capsys, *argv)
    assert rc == 2 and out == ""
    assert "usage:" in err and "Traceback" not in err


def test_subprocess_bad_file_one_line(tmp_path):
    exe = Path(sys.executable).with_name("spall")
    proc = subprocess.run([str(exe), "diagnose", str(tmp_path / "nope.csv"), "--fs", "1000"],
                          capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 1
    assert proc.stderr.strip() == f"spall diagnose: error: {tmp_path / 'nope.csv'}: file not found"
    assert proc.stdout == ""


# --------------------------------------------------------------------------------------------
# signals
@pytest.mark.parametrize(("x", "match"), [
    (np.r_[rig_like(4000), np.nan, rig_like(4000)], "1 non-finite sample(s) (NaN/Inf), first at index 4000"),
    (np.r_[rig_like(100), -np.inf], "first at index 100 (value -inf)"),
    (np.full(8192, 0.5), "constant (all 8192 samples = 0.5)"),
    (np.array([1.5]), "has a single sample"),
    (rig_like(300), "at least 3 periods are needed"),
    (rig_like() * 1e60, "(limit 1e+50)"),
])
def test_unusable_signal_gives_one_line_and_exit_1(tmp_path, capsys, x, match):
    p = _write_csv(tmp_path, "sig.csv", x)
    rc, out, err = run(capsys, "diagnose", p, "--fs", FS, *RIG)
    assert rc == 1 and out == ""
    assert_one_error_line(err, match=match)


@pytest.mark.filterwarnings("default::spall_core.errors.ClippingWarning")
def test_clipped_record_runs_and_warns_once(rig_files, tmp_path, capsys, caplog):
    x = rig_files["signal"]
    limit = 0.3 * np.max(np.abs(x))
    p = _write_csv(tmp_path, "clipped.csv", np.clip(x, -limit, limit))
    with caplog.at_level(logging.WARNING):
        rc, out, err = run(capsys, "diagnose", p, "--fs", FS, *RIG, "--json")
    assert rc == 0, err
    got = json.loads(out)
    assert any("A/B timing near clipped samples is unreliable" in w for w in got["warnings"])
    warned = [r.getMessage() for r in caplog.records if "clipped" in r.getMessage()]
    assert len(warned) == 1 and warned[0].startswith("warning: clipped:") and "\n" not in warned[0]


def test_clipping_warning_is_one_line_on_stderr(rig_files, tmp_path):
    x = rig_files["signal"]
    limit = 0.3 * np.max(np.abs(x))
    p = _write_csv(tmp_path, "clipped.csv", np.clip(x, -limit, limit))
    exe = Path(sys.executable).with_name("spall")
    proc = subprocess.run([str(exe), "diagnose", str(p), "--fs", str(FS), *RIG], capture_output=True,
                          text=True, timeout=300, check=False)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert proc.stderr.startswith("spall: warning: clipped:")
    assert "A/B timing near clipped samples is unreliable" in proc.stderr


@pytest.mark.parametrize("kind", ["dc_drift", "counts"])
def test_offset_drift_and_counts_still_give_the_width(rig_files, tmp_path, capsys, kind):
    x = rig_files["signal"]
    rc, out, err = run(capsys, "diagnose", rig_files["csv"], "--json")
    assert rc == 0, err
    ref = json.loads(out)["width_mm"]
    assert ref is not None
    if kind == "dc_drift":
        y = x + 1000 * np.std(x) + np.linspace(0.0, 100 * np.std(x), x.size)
    else:
        y = np.round(x / np.max(np.abs(x)) * 2**15)
    p = _write_csv(tmp_path, f"{kind}.csv", y)
    rc, out, err = run(capsys, "diagnose", p, "--fs", FS, *RIG, "--json")
    assert rc == 0 and err == ""
    got = json.loads(out)
    assert got["width_mm"] == pytest.approx(ref, rel=0.01)
    if kind == "dc_drift":
        assert any("large DC offset" in n for n in got["notes"]) and any("drift" in n for n in got["notes"])


# --------------------------------------------------------------------------------------------
# operating data
@pytest.mark.parametrize(("flags", "match"), [
    (["--bearing", "6307"], "no shaft speed"),
    (["--rpm", "0", "--bearing", "6307"], "must be a positive finite number: give the running shaft's speed"),
    (["--rpm=-1500", "--bearing", "6307"], "a stopped or reversed shaft gives no fault frequency"),
    (["--shaft-hz", "3000", "--bearing", "6307"], "is at or above Nyquist fs/2 = 7680 Hz"),
    (["--rpm", "1500", "--bearing", "6308"], "unknown bearing '6308'"),
    (["--rpm", "1500"], "--bearing"),
])
def test_bad_operating_data_gives_one_line_and_exit_1(tmp_path, capsys, flags, match):
    p = _write_csv(tmp_path, "x.csv", rig_like())
    rc, out, err = run(capsys, "diagnose", p, "--fs", FS, *flags)
    assert rc == 1 and out == ""
    assert_one_error_line(err, match=match)


def test_rate_that_cannot_resolve_the_fault_band(tmp_path, capsys):
    p = _write_csv(tmp_path, "slow.csv", rig_like()[::8])
    rc, _, err = run(capsys, "diagnose", p, "--fs", "1920", *RIG)
    assert rc == 1
    assert_one_error_line(err, match="fs = 1920 Hz cannot resolve the fault band")


def test_given_fs_disagreeing_with_the_file(rig_files, capsys):
    rc, _, err = run(capsys, "diagnose", rig_files["csv"], "--fs", "12000")
    assert rc == 1
    assert_one_error_line(err, match="given fs 12000 Hz disagrees with 15360 Hz")


@pytest.mark.parametrize("case", sorted(GEOMETRY_CASES))
def test_bearing_json_in_wrong_units_gives_one_line(tmp_path, capsys, case):
    data, match = GEOMETRY_CASES[case]
    g = _geometry_json(tmp_path, "g.json", data)
    p = _write_csv(tmp_path, "x.csv", rig_like())
    rc, out, err = run(capsys, "diagnose", p, "--fs", FS, "--rpm", "1500", "--bearing", g)
    assert rc == 1 and out == ""
    assert re.search(match, assert_one_error_line(err))


# --------------------------------------------------------------------------------------------
# fault types: report what is found, no outer-race width
@pytest.mark.parametrize(("kind", "fault"), [("noise", "none"), ("inner", "inner_race")])
def test_no_fault_and_inner_race_exit_0_without_width(tmp_path, capsys, kind, fault):
    x = np.random.default_rng(3).standard_normal(8192) if kind == "noise" else _inner_race_record()
    p = _write_csv(tmp_path, f"{kind}.csv", x)
    rc, out, err = run(capsys, "diagnose", p, "--fs", FS, *RIG, "--json")
    assert rc == 0 and err == ""
    got = json.loads(out)
    assert got["fault_type"] == fault
    assert got["width_mm"] is None and got["width_ci_mm"] is None and got["resolvable"] is False
    rc, out, _ = run(capsys, "diagnose", p, "--fs", FS, *RIG)
    assert rc == 0 and "mm (95 %" not in out


# --------------------------------------------------------------------------------------------
# outputs: simulate (exit 2)
SIM = ["simulate", "--width-mm", "2", "--samples", "2048"]


def test_simulate_refuses_to_overwrite_without_force(tmp_path, capsys):
    out = tmp_path / "rec.csv"
    out.write_text("keep me\n")
    rc, stdout, err = run(capsys, *SIM, "--out", out)
    assert rc == 2 and stdout == ""
    assert_one_error_line(err, "simulate", "exists; use --force")
    assert out.read_text() == "keep me\n" and files_in(tmp_path) == ["rec.csv"]
    rc, _, err = run(capsys, *SIM, "--out", out, "--force")
    assert rc == 0, err
    assert out.read_text().startswith("time_s,acceleration_m_s2\n")
    assert files_in(tmp_path) == ["rec.csv", "rec.json"]


def test_simulate_refuses_when_only_the_sidecar_exists(tmp_path, capsys):
    (tmp_path / "rec.json").write_text("{}")
    rc, _, err = run(capsys, *SIM, "--out", tmp_path / "rec.npz")
    assert rc == 2
    assert_one_error_line(err, "simulate", "rec.json exists")
    assert files_in(tmp_path) == ["rec.json"]


@pytest.mark.parametrize("where", ["under_a_file", "folder"])
def test_simulate_unwritable_out(tmp_path, capsys, where):
    blocker = tmp_path / "blocker"
    blocker.write_text("x")
    target = blocker / "rec.csv" if where == "under_a_file" else tmp_path
    rc, _, err = run(capsys, *SIM, "--out", target)
    assert rc == 2
    assert_one_error_line(err, "simulate")
    assert files_in(tmp_path) == ["blocker"]


def _disk_full(*_args, **_kwargs):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


@pytest.mark.parametrize("ext", ["csv", "wav", "npz"])
def test_simulate_disk_full_leaves_nothing(tmp_path, capsys, monkeypatch, ext):
    import spall_io.records as sio

    real = sio._WRITERS[ext]

    def half_then_full(path, x, fs):
        real(path, x[: x.size // 2], fs)
        _disk_full()

    monkeypatch.setitem(sio._WRITERS, ext, half_then_full)
    rc, out, err = run(capsys, *SIM, "--out", tmp_path / f"rec.{ext}")
    assert rc == 2 and out == ""
    assert_one_error_line(err, "simulate", "No space left on device")
    assert files_in(tmp_path) == []


def test_simulate_interrupted_write_leaves_nothing(tmp_path, capsys, monkeypatch):
    import spall_io.records as sio

    real = sio._WRITERS["csv"]

    def interrupted(path, x, fs):
        real(path, x[:100], fs)
        raise KeyboardInterrupt

    monkeypatch.setitem(sio._WRITERS, "csv", interrupted)
    rc, _, err = run(capsys, *SIM, "--out", tmp_path / "rec.csv")
    assert rc == 130 and err.strip() == "spall simulate: interrupted"
    assert files_in(tmp_path) == []


# --------------------------------------------------------------------------------------------
# outputs: diagnose --out (exit 1)
def test_diagnose_out_refuses_to_overwrite_without_force(rig_files, tmp_path, capsys):
    out = tmp_path / "res"
    out.mkdir()
    (out / "rig.json").write_text("old\n")
    rc, stdout, err = run(capsys, "diagnose", rig_files["csv"], "--out", out)
    assert rc == 1 and stdout == ""
    assert_one_error_line(err, match="exists; use --force")
    assert files_in(out) == ["rig.json"] and (out / "rig.json").read_text() == "old\n"


def test_diagnose_out_unwritable(rig_files, tmp_path, capsys):
    blocker = tmp_path / "blocker"
    blocker.write_text("x")
    for target, match in ((blocker, "is a file; give a folder"), (blocker / "sub", "cannot create folder")):
        rc, _, err = run(capsys, "diagnose", rig_files["csv"], "--out", target)
        assert rc == 1
        assert_one_error_line(err, match=match)
    assert files_in(tmp_path) == ["blocker"]


def test_diagnose_out_disk_full_leaves_no_partial_file(rig_files, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(os, "fsync", _disk_full)
    out = tmp_path / "res"
    rc, _, err = run(capsys, "diagnose", rig_files["csv"], "--out", out)
    assert rc == 1
    assert_one_error_line(err, match="No space left on device")
    assert files_in(out) == []
