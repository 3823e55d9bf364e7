"""``spall diagnose`` on many files: folders and globs, a worker pool, input order, --jsonl resume."""

from __future__ import annotations

import json
from functools import lru_cache

import pytest

from spall.cli import main
from spall.cli.diagnose import expand_inputs

RIG = ["--bearing", "6307", "--rpm", "1500"]


@lru_cache(maxsize=8)
def _rec(width_mm: float, seed: int):
    from simulator import simulate_record

    return simulate_record(width_mm * 1e-3, snr_db=10, seed=seed)


@pytest.fixture
def folder(tmp_path):
    """Four small simulated records a..d (npz + sidecar) and a corrupt CSV between b and c."""
    from spall_io.records import write_record

    d = tmp_path / "recs"
    d.mkdir()
    for i, name in enumerate("abcd"):
        write_record(_rec(1.5 + 0.5 * i, i), d / f"{name}.npz")
    (d / "b_corrupt.csv").write_text("time_s,acceleration_m_s2\n0.0,1.0\n0.1,oops\n")
    (d / "notes.md").write_text("not a record\n")
    return d


def _json_lines(out: str) -> list[dict]:
    return [json.loads(s) for s in out.strip().splitlines()]


def test_expand_inputs_folder_glob_and_sidecars(tmp_path):
    for name in ("b.npz", "b.json", "a.csv", "lonely.json", "readme.md"):
        (tmp_path / name).write_text("x")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "c.wav").write_text("x")
    files, errors = expand_inputs([tmp_path, str(tmp_path / "**" / "*.wav"), "missing.csv",
                                   str(tmp_path / "*.nothing")])
    names = [p.replace(str(tmp_path), "") for p in files]
    # the folder gives its readable files sorted, without the sidecar of b.npz; a plain missing file is
    # kept for the reader to report; an empty glob is one error
    assert names == ["/a.csv", "/b.npz", "/lonely.json", "/sub/c.wav", "missing.csv"]
    assert len(errors) == 1 and "*.nothing" in errors[0]


def test_pool_keeps_input_order_and_a_corrupt_file_does_not_stop_the_batch(folder, capsys):
    rc = main(["diagnose", str(folder), "--workers", "2", "--json", *RIG])
    cap = capsys.readouterr()
    assert rc == 1
    got = [d["file"] for d in _json_lines(cap.out)]
    assert got == [str(folder / f"{n}.npz") for n in "abcd"]
    errs = cap.err.strip().splitlines()
    assert len(errs) == 1 and "b_corrupt.csv" in errs[0] and "Traceback" not in cap.err
    # the same numbers as one file at a time in this process
    assert main(["diagnose", str(folder / "c.npz"), "--workers", "1", "--json", *RIG]) == 0
    alone = _json_lines(capsys.readouterr().out)[0]
    assert _json_lines(cap.out)[2] == alone


def test_jsonl_is_resumed_and_an_interrupted_last_line_is_dropped(folder, tmp_path, capsys):
    log = tmp_path / "results.jsonl"
    first = [str(folder / "a.npz"), str(folder / "b.npz")]
    assert main(["diagnose", *first, "--workers", "1", "--jsonl", str(log), *RIG]) == 0
    capsys.readouterr()
    assert [d["file"] for d in _json_lines(log.read_text())] == first
    with log.open("a") as f:  # a run killed in the middle of a line
        f.write('{"file": "' + str(folder / "c.npz") + '", "fault_')
    rc = main(["diagnose", str(folder / "*.npz"), "--workers", "1", "--json", "--jsonl", str(log), *RIG])
    cap = capsys.readouterr()
    assert rc == 0
    # a and b were done: only c and d are diagnosed and printed, and appended as whole lines
    assert [d["file"] for d in _json_lines(cap.out)] == [str(folder / "c.npz"), str(folder / "d.npz")]
    assert "2 of 4 files already in" in cap.err and "incomplete last line" in cap.err
    lines = log.read_text().splitlines()
    assert [json.loads(s)["file"] for s in lines] == [*first, str(folder / "c.npz"), str(folder / "d.npz")]
    # nothing left to do: nothing printed, the file unchanged
    assert main(["diagnose", str(folder / "*.npz"), "--jsonl", str(log), *RIG]) == 0
    assert capsys.readouterr().out == "" and log.read_text().splitlines() == lines


def test_jsonl_keeps_failed_files_out_so_that_they_are_retried(folder, tmp_path, capsys):
    log = tmp_path / "r.jsonl"
    bad = str(folder / "b_corrupt.csv")
    assert main(["diagnose", bad, str(folder / "a.npz"), "--workers", "1", "--jsonl", str(log), *RIG]) == 1
    capsys.readouterr()
    assert [d["file"] for d in _json_lines(log.read_text())] == [str(folder / "a.npz")]
    assert main(["diagnose", bad, "--jsonl", str(log), *RIG]) == 1
    assert "b_corrupt.csv" in capsys.readouterr().err


def test_jsonl_that_is_not_a_diagnosis_log_is_refused(tmp_path, folder, capsys):
    log = tmp_path / "other.jsonl"
    log.write_text("hello\n")
    assert main(["diagnose", str(folder / "a.npz"), "--jsonl", str(log), *RIG]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "other.jsonl:1" in err[0]
    assert log.read_text() == "hello\n"


def test_batch_usage_errors(folder, capsys):
    assert main(["diagnose", str(folder), "--workers", "0"]) == 2
    capsys.readouterr()
    assert main(["diagnose", str(folder / "*.nothing"), *RIG]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no readable data file matches" in err[0]


def test_pool_reads_relative_paths_from_the_commands_folder(folder, monkeypatch, capsys):
    # the pool's workers fork from a server that may have started in another folder (an earlier run
    # in this process): relative names are still read from where the command runs
    first = [str(folder / "a.npz"), str(folder / "b.npz")]
    assert main(["diagnose", *first, "--workers", "2", "--json", *RIG]) == 0
    capsys.readouterr()
    monkeypatch.chdir(folder)
    assert main(["diagnose", "c.npz", "d.npz", "--workers", "2", "--json", *RIG]) == 0
    assert [d["file"] for d in _json_lines(capsys.readouterr().out)] == ["c.npz", "d.npz"]
