"""``spall diagnose``: human summary, --json, --out, several files with a bad one, exit codes."""

from __future__ import annotations

import json
import subprocess
import sys
from functools import lru_cache

import pytest

from spall.cli import main


@lru_cache(maxsize=2)
def _rec():
    from simulator import simulate_record

    return simulate_record(2e-3, snr_db=10, seed=1)


@pytest.fixture
def rig_csv(tmp_path):
    from spall_io.records import write_record

    path = tmp_path / "rig.csv"
    write_record(_rec(), path)
    return path


def test_human_summary(rig_csv, capsys):
    assert main(["diagnose", str(rig_csv), "--bearing", "6307", "--rpm", "1500"]) == 0
    out = capsys.readouterr().out
    assert "outer race" in out and "rig.csv" in out


def test_json_one_object_per_file(rig_csv, capsys):
    assert (
        main(
            [
                "diagnose",
                str(rig_csv),
                str(rig_csv),
                "--json",
                "--bearing",
                "6307",
                "--shaft-hz",
                "25",
            ]
        )
        == 0
    )
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 2
    d = json.loads(lines[0])
    assert d["fault_type"] == "outer_race" and d["fs_hz"] == 15360.0 and d["n_samples"] == 8192


def test_bad_file_does_not_stop_the_others(rig_csv, tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,acceleration_m_s2\n")
    rc = main(["diagnose", str(bad), str(rig_csv), "--json", "--bearing", "6307", "--rpm", "1500"])
    cap = capsys.readouterr()
    assert rc == 1
    assert len(cap.out.strip().splitlines()) == 1
    err = cap.err.strip().splitlines()
    assert len(err) == 1 and "bad.csv" in err[0] and "Traceback" not in cap.err


def test_out_writes_json_and_figures_and_refuses_to_overwrite(rig_csv, tmp_path, capsys):
    out = tmp_path / "res"
    args = ["diagnose", str(rig_csv), "--bearing", "6307", "--rpm", "1500", "--out", str(out)]
    assert main(args) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == [
        "rig.json",
        "rig_envelope.png",
        "rig_kurtogram.png",
        "rig_passage.png",
        "rig_t_ab.png",
    ]
    assert json.loads((out / "rig.json").read_text())["fault_type"] == "outer_race"
    capsys.readouterr()
    assert main(args) == 1
    assert "exists" in capsys.readouterr().err
    assert main([*args, "--force"]) == 0


def test_usage_errors_exit_2(rig_csv):
    assert main(["diagnose", str(rig_csv), "--rpm", "1500", "--shaft-hz", "25"]) == 2
    assert main(["diagnose"]) == 2


def test_missing_speed_is_a_user_error(rig_csv, tmp_path, capsys):
    # the CSV sidecar carries the speed; without the sidecar the speed is missing
    (tmp_path / "rig.json").unlink()
    assert main(["diagnose", str(rig_csv), "--bearing", "6307"]) == 1
    assert capsys.readouterr().err.count("\n") == 1


def test_subprocess_run(rig_csv):
    r = subprocess.run(
        [sys.executable, "-m", "spall", "diagnose", str(rig_csv), "--json"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["fault_type"] == "outer_race"
