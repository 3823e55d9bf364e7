"""spall generate: end to end, byte reproducibility, resume after kill, verify, Dask, refusals."""

from __future__ import annotations

import csv
import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from simulator import simulate_record
from spall.cli import main
from spall.dataset import (
    MANIFEST_COLUMNS,
    generate_dataset,
    load_recipe,
    parse_recipe,
    read_manifest,
    simulate_kwargs_from_row,
    verify_dataset,
)
from spall_core.bearing import width_to_t_ab
from spall_core.errors import OutputError, ParameterError
from spall_io.records import write_record

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "datasets" / "smoke.toml"

# 4096 points at 8 × 15,360 Hz: ~10 ms per record
TINY = """
[dataset]
name = "tiny"
master_seed = 11
seeds_per_cell = {seeds}

[parameters]
width_mm = [1.5, 3.0]
snr_db = [inf, 5]
n_samples = 4096
oversample = 8
slip = 0.01
cage_angle0_deg = {{ uniform = [0, 360] }}
"""


def tiny(seeds=1, **kw):
    return parse_recipe(TINY.format(seeds=seeds), **kw)


def sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def tree(root: Path) -> dict[str, str]:
    """sha256 of every file under root by relative name; the journal is excluded (completion order)."""
    return {
        str(p.relative_to(root)): sha(p)
        for p in sorted(root.rglob("*"))
        if p.is_file() and "journal" not in p.name
    }


# -- end to end --------------------------------------------------------------------------------
def test_smoke_recipe_end_to_end(tmp_path, capsys):
    out = tmp_path / "smoke"
    assert main(["generate", str(SMOKE), "--out", str(out), "--workers", "1"]) == 0
    err = capsys.readouterr().err
    assert "6/6 records" in err and "rec/s" in err
    rows = read_manifest(out)
    recipe = load_recipe(SMOKE)
    assert len(rows) == recipe.n_records == 6
    assert [r["id"] for r in rows] == [f"r{i:05d}" for i in range(6)]
    # manifest.json describes exactly the manifest's columns
    schema = json.loads((out / "manifest.json").read_text())
    with open(out / "manifest.csv", newline="") as fh:
        header = next(csv.reader(fh))
    assert header == [c["name"] for c in schema["columns"]] == [c[0] for c in MANIFEST_COLUMNS]
    assert schema["complete"] is True and schema["master_seed"] == 20160101
    assert {c["name"]: c["units"] for c in schema["columns"]}["t_ab_s"] == "s"
    for row in rows:
        assert sha(out / row["file"]) == row["sha256"]
        side = json.loads((out / row["sidecar"]).read_text())
        assert side["signal"]["file"] == Path(row["file"]).name
        assert side["seed"] == int(row["seed"])
        assert side["width_m"] == pytest.approx(float(row["width_m"]))
        assert float(row["t_ab_s"]) == pytest.approx(side["t_ab_s"])
        assert int(row["n_passages"]) == len(side["entries_s"])
        with np.load(out / row["file"]) as z:
            assert z["acceleration_m_s2"].shape == (4096,)
    # truth: T_AB = Δφd/ωc of 2 mm at 1500 rpm (Cui et al. Eq. 13): 2·asin(2/71.5)/59.417 = 941.67 µs
    two = [r for r in rows if float(r["width_mm"]) == 2.0]
    assert float(two[0]["t_ab_s"]) == pytest.approx(float(width_to_t_ab(2e-3, "6307", 25.0)), rel=1e-12)
    assert float(two[0]["t_ab_s"]) == pytest.approx(941.67e-6, abs=0.01e-6)
    healthy = [r for r in rows if float(r["width_mm"]) == 0.0]
    assert {r["fault_type"] for r in healthy} == {"none"} and {r["n_passages"] for r in healthy} == {"0"}
    assert {r["snr_db"] for r in rows} == {"inf", "10.0"}
    card = (out / "README.md").read_text()
    assert "master seed 20160101" in card and "6 of 6 records (complete)" in card
    assert (out / "recipe.toml").read_text() == SMOKE.read_text()
    # the same command again: nothing to do, nothing duplicated
    before = tree(out)
    assert main(["generate", str(SMOKE), "--out", str(out)]) == 0
    assert "6 already present" in capsys.readouterr().err
    assert tree(out) == before
    assert main(["generate", str(SMOKE), "--out", str(out), "--verify"]) == 0


def test_one_record_regenerates_alone_from_its_manifest_row(tmp_path):
    out = tmp_path / "d"
    generate_dataset(tiny(), out, workers=1)
    row = read_manifest(out)[3]
    rec = simulate_record(**simulate_kwargs_from_row(row, dataset_dir=out))
    data, _ = write_record(rec, tmp_path / "again" / Path(row["file"]).name)
    assert sha(data) == row["sha256"]
    # and the bearing name alone suffices for catalogue bearings
    assert simulate_kwargs_from_row(row)["bearing"] == "6307"


def test_identical_bytes_with_one_and_two_workers(tmp_path):
    r = tiny(seeds=2)
    a = generate_dataset(r, tmp_path / "w1", workers=1)
    b = generate_dataset(r, tmp_path / "w2", workers=2)
    assert (a.backend, b.backend) == ("serial", "pool")
    ta, tb = tree(tmp_path / "w1"), tree(tmp_path / "w2")
    assert len(ta) == 2 * 8 + 6  # records + sidecars, manifest.csv/json, README, recipe, run.json, lock
    assert ta == tb


@pytest.mark.parametrize("fmt", ["csv", "wav"])
def test_format_override(tmp_path, fmt):
    r = parse_recipe(
        "[dataset]\nmaster_seed = 1\n[parameters]\nwidth_mm = 2\nn_samples = 4096\noversample = 8\n"
    )
    s = generate_dataset(r, tmp_path / fmt, workers=1, fmt=fmt)
    row = read_manifest(tmp_path / fmt)[0]
    assert s.n_done == 1 and row["file"] == f"records/r00000.{fmt}" and row["format"] == fmt
    head = (tmp_path / fmt / row["file"]).read_bytes()[:24]
    assert head.startswith(b"time_s,acceleration_m_s2") if fmt == "csv" else head[:4] == b"RIFF"
    with pytest.raises(OutputError, match="different recipe or format"):
        generate_dataset(r, tmp_path / fmt, workers=1)  # same recipe, other format


def test_progress_callback_counts_to_total(tmp_path):
    seen = []
    generate_dataset(tiny(), tmp_path / "p", workers=1, progress=lambda d, t: seen.append((d, t)))
    assert seen[0] == (0, 4) and seen[-1] == (4, 4)
    assert [d for d, _ in seen] == sorted(d for d, _ in seen)


# -- interruption and resume -------------------------------------------------------------------
RESUME = """
[dataset]
name = "resume"
master_seed = 5
seeds_per_cell = 60

[parameters]
width_mm = [1.0, 2.5]
snr_db = 10
n_samples = 8192
oversample = 16
"""


def _journal_lines(out: Path) -> int:
    j = out / ".spall" / "journal.jsonl"
    return j.read_text().count("\n") if j.exists() else 0


def _start(recipe: Path, out: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "spall", "generate", str(recipe), "--out", str(out), "--workers", "2"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,  # its own process group: a kill reaches the workers too
    )


def _wait_for_records(proc, out: Path, n: int, timeout_s: float = 60.0) -> None:
    t0 = time.monotonic()
    while _journal_lines(out) < n:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - t0 < timeout_s, "generation did not start"
        time.sleep(0.02)
    assert proc.poll() is None, "the run finished before it could be interrupted"


def test_interrupted_run_resumes_to_a_complete_duplicate_free_manifest(tmp_path):
    recipe = tmp_path / "resume.toml"
    recipe.write_text(RESUME)
    out = tmp_path / "d"
    # 1) Ctrl-C: the run stops cleanly (exit 130), the manifest lists only finished records
    proc = _start(recipe, out)
    _wait_for_records(proc, out, 3)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err.decode()
    assert b"re-run the same command to finish" in err
    listed = read_manifest(out)
    assert 3 <= len(listed) < 120
    assert verify_dataset(out).ok
    # 2) kill -9 of the whole process group part-way through the resumed run
    proc = _start(recipe, out)
    _wait_for_records(proc, out, len(listed) + 3)
    os.killpg(proc.pid, signal.SIGKILL)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGKILL, err.decode()
    # a torn journal line (killed mid-write) must not break the resume
    with open(out / ".spall" / "journal.jsonl", "a") as fh:
        fh.write('{"id": "r00059", "sha2')
    # 3) the same command again finishes the job
    s = generate_dataset(load_recipe(recipe), out, workers=2)
    assert s.complete and s.n_resumed >= len(listed) + 3 and s.n_generated == 120 - s.n_resumed
    rows = read_manifest(out)
    ids = [r["id"] for r in rows]
    assert ids == [f"r{i:05d}" for i in range(120)]  # complete, ordered, no duplicates
    rep = verify_dataset(out, recipe=load_recipe(recipe))
    assert rep.ok and rep.n_ok == 120
    # and it is byte-identical to an uninterrupted run
    fresh = tmp_path / "fresh"
    generate_dataset(load_recipe(recipe), fresh, workers=2)
    assert (fresh / "manifest.csv").read_bytes() == (out / "manifest.csv").read_bytes()
    assert not list((out / "records").glob(".*.part"))  # no temporary files left


# -- verify ------------------------------------------------------------------------------------
def test_verify_finds_corrupt_and_missing_records_and_a_rerun_repairs_them(tmp_path, capsys):
    recipe = tmp_path / "tiny.toml"
    recipe.write_text(TINY.format(seeds=1))
    out = tmp_path / "d"
    assert main(["generate", str(recipe), "--out", str(out), "--workers", "1", "--quiet"]) == 0
    rows = read_manifest(out)
    data = out / rows[1]["file"]
    blob = bytearray(data.read_bytes())
    blob[len(blob) // 2] ^= 0x01  # one flipped bit, same size
    data.write_bytes(bytes(blob))
    (out / rows[2]["sidecar"]).unlink()
    capsys.readouterr()
    assert main(["generate", str(recipe), "--out", str(out), "--verify"]) == 1
    err = capsys.readouterr().err
    assert "corrupt (sha256 mismatch): r00001" in err
    assert "missing: r00002" in err
    assert "2 of 4 listed records verified" in err and "FAILED" in err
    rep = verify_dataset(out)
    assert rep.corrupt == ("r00001",) and rep.missing == ("r00002",) and not rep.ok
    # re-running the generation regenerates exactly those two
    s = generate_dataset(load_recipe(recipe), out, workers=1)
    assert (s.n_repaired, s.n_generated, s.n_resumed) == (2, 2, 2)
    assert verify_dataset(out).ok
    assert sha(data) == rows[1]["sha256"]


def test_verify_reports_records_not_generated_and_duplicated_rows(tmp_path):
    out = tmp_path / "d"
    r = tiny()
    generate_dataset(r, out, workers=1)
    text = (out / "manifest.csv").read_text().splitlines()
    (out / "manifest.csv").write_text("\n".join([text[0], text[1], text[1], text[2]]) + "\n")
    rep = verify_dataset(out, recipe=r)
    assert rep.duplicates == ("r00000",)
    assert rep.not_generated == ("r00002", "r00003")
    assert not rep.ok


# -- refusals ----------------------------------------------------------------------------------
def test_a_different_recipe_into_a_dataset_folder_is_refused_unless_forced(tmp_path, capsys):
    out = tmp_path / "d"
    generate_dataset(tiny(), out, workers=1)
    other = tiny(seeds=2)
    with pytest.raises(
        OutputError, match=r"holds dataset 'tiny' from a different recipe or format .*--force"
    ):
        generate_dataset(other, out, workers=1)
    (out / "notes.txt").write_text("mine")
    s = generate_dataset(other, out, workers=1, force=True)
    assert s.n_done == 8 and s.n_resumed == 0
    assert (out / "notes.txt").read_text() == "mine"  # --force removes only what spall generate wrote
    assert verify_dataset(out, recipe=other).ok
    # CLI: one line, exit 1
    recipe = tmp_path / "r.toml"
    recipe.write_text(TINY.format(seeds=3))
    assert main(["generate", str(recipe), "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("spall generate: error: --out") and err.count("\n") == 1


def test_a_rerun_removes_the_temporary_files_of_a_killed_run(tmp_path):
    out = tmp_path / "d"
    generate_dataset(tiny(), out, workers=1)
    stale = [
        out / "records" / ".r00001.k2j4h1.npz.part",
        out / ".manifest.x8a9.csv.part",
        out / ".spall" / ".journal.a1b2.jsonl.part",
    ]
    for p in stale:
        p.write_bytes(b"half")
    (out / "records" / "notes.part").write_text("not ours")
    assert generate_dataset(tiny(), out, workers=1).n_resumed == 4
    assert not any(p.exists() for p in stale)
    assert (out / "records" / "notes.part").exists()


def test_a_second_concurrent_run_into_the_same_folder_is_refused(tmp_path):
    import fcntl

    out = tmp_path / "d"
    generate_dataset(tiny(), out, workers=1)
    with open(out / ".spall" / "lock", "a+") as fh:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX)  # as a running spall generate holds it
        with pytest.raises(OutputError, match="is being written by another spall generate"):
            generate_dataset(tiny(), out, workers=1)
    assert generate_dataset(tiny(), out, workers=1).n_resumed == 4


def test_a_non_dataset_folder_is_refused(tmp_path):
    (tmp_path / "x.txt").write_text("x")
    with pytest.raises(OutputError, match="is not empty and is not a dataset written by spall generate"):
        generate_dataset(tiny(), tmp_path, workers=1)
    with pytest.raises(OutputError, match="is a file"):
        generate_dataset(tiny(), tmp_path / "x.txt", workers=1)


def test_bad_workers_and_missing_dask(tmp_path, monkeypatch):
    with pytest.raises(ParameterError, match="workers=0 must be an integer >= 1"):
        generate_dataset(tiny(), tmp_path / "a", workers=0)
    monkeypatch.setitem(sys.modules, "distributed", None)  # import fails as if not installed
    with pytest.raises(ParameterError, match=r"pip install 'spall\[dask\]'"):
        generate_dataset(tiny(), tmp_path / "b", dask_address="tcp://127.0.0.1:1")


def test_recipe_error_via_cli_happens_before_any_output(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[dataset]\nmaster_seed = 1\n[parameters]\nwidth_mm = 20\n")
    out = tmp_path / "out"
    assert main(["generate", str(bad), "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "parameters.width_mm = 20: must be smaller than the ball diameter 14 mm" in err
    assert not out.exists()


# -- Dask --------------------------------------------------------------------------------------
def test_dask_local_cluster_matches_the_pool_run(tmp_path, capsys):
    distributed = pytest.importorskip("distributed")
    recipe = tmp_path / "tiny.toml"
    recipe.write_text(TINY.format(seeds=1))
    generate_dataset(load_recipe(recipe), tmp_path / "pool", workers=2)
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None
    ) as cluster:
        argv = ["generate", str(recipe), "--out", str(tmp_path / "dask"), "--dask", cluster.scheduler_address]
        assert main(argv) == 0
    err = capsys.readouterr().err
    assert "4/4 records" in err and "rec/s, dask)" in err
    assert tree(tmp_path / "dask") == tree(tmp_path / "pool")


def test_manifest_rows_from_an_older_journal_get_the_new_parameters_defaults():
    # a dataset journalled before the realistic-path keys existed resumes (it raised KeyError once)
    from spall.dataset import _COLUMN_NAMES, _manifest_csv
    from spall.recipe import PARAMETERS

    row = {c: 1 for c in _COLUMN_NAMES if c not in ("realistic", "n_modes")}
    text = _manifest_csv([row])
    header, values = (line.split(",") for line in text.strip().splitlines())
    got = dict(zip(header, values, strict=True))
    assert got["realistic"] == str(PARAMETERS["realistic"].default)
    assert got["n_modes"] == str(PARAMETERS["n_modes"].default)


def test_a_dataset_of_another_spall_version_is_refused_and_the_report_uses_a_versioned_folder(tmp_path):
    # 0.2.0 changed the simulator's contact law: records of another version must not be resumed into
    from spall.report_sections import ensure_dataset
    from spall_core import __version__

    out = tmp_path / "tiny"
    generate_dataset(tiny(), out, workers=1)
    run = out / ".spall" / "run.json"
    meta = json.loads(run.read_text())
    run.write_text(json.dumps({**meta, "spall_version": "0.1.0"}))
    with pytest.raises(OutputError, match=r"generated by spall 0\.1\.0 and this is"):
        generate_dataset(tiny(), out, workers=1)
    folder, gen = ensure_dataset(tiny(), tmp_path, workers=1)
    assert folder.name == f"tiny-{tiny().fingerprint()[:10]}-{__version__}" and gen.n_done == 4
    again, gen2 = ensure_dataset(tiny(), tmp_path, workers=1)  # the versioned folder is reused
    assert again == folder and gen2.n_resumed == 4
