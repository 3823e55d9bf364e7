"""Every example in every ``--help`` runs end to end (issue 13, item 6).

The examples are parsed from the ``examples`` block of each parser's epilog (the lines a user would
copy), then run in order in a scratch folder — simulate first, so that diagnose finds the files the
simulate examples write. Inputs that stand for big data (datasets/benchmark.toml, the real-data
folder) are small stand-ins under the same names; the commands are run exactly as printed.
"""

from __future__ import annotations

import json
import os
import re
import shlex
import shutil
from pathlib import Path

import pytest

from spall.cli import COMMANDS, EPILOG, _build_parser
from spall.realdata import RECORDINGS, data_dir

ROOT = Path(__file__).resolve().parents[1]
ORDER = ("simulate", "diagnose", "generate", "benchmark", "report")
_ENV = re.compile(r"^([A-Z_][A-Z0-9_]*)=(\S+)$")
#: a command line: optional VAR=value assignments, then `spall ...` (prose lines are not commands)
_COMMAND = re.compile(r"^(?:[A-Z_][A-Z0-9_]*=\S+\s+)*spall(?:\s|$)")


def examples_of(epilog: str) -> list[str]:
    """The command lines of the ``examples`` block of an epilog (comments stripped)."""
    out, inside = [], False
    for line in epilog.splitlines():
        if line.startswith("examples"):
            inside = True
            continue
        if inside and not line.strip():
            break
        cmd = line.split("  #", 1)[0].strip()
        if inside and _COMMAND.match(cmd):
            out.append(cmd)
    return out


def _epilogs() -> dict[str, str]:
    parser = _build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    return {name: sub.choices[name].epilog for name in COMMANDS}


def all_examples() -> list[tuple[str, str]]:
    """(where, command) in run order; a command shown in two helps is run once."""
    eps = _epilogs()
    pairs = [("spall", c) for c in examples_of(EPILOG)] + [
        (name, c) for name in ORDER for c in examples_of(eps[name])]
    seen: set[str] = set()
    return [(w, c) for w, c in pairs if not (c in seen or seen.add(c))]


def test_every_sub_command_has_examples_and_they_parse():
    eps = _epilogs()
    for name in COMMANDS:
        assert examples_of(eps[name]), f"spall {name} --help shows no example"
    parser = _build_parser()
    for _, cmd in all_examples():
        words = [w for w in shlex.split(cmd) if not _ENV.match(w)]
        parser.parse_args(words[1:])  # SystemExit (a usage error) fails the test


def _stage(tmp_path: Path) -> Path:
    """A working folder with the inputs the examples name, and ../shared/data beside it."""
    work = tmp_path / "work"
    (work / "datasets").mkdir(parents=True)
    smoke = (ROOT / "datasets" / "smoke.toml").read_text(encoding="utf-8")
    (work / "datasets" / "smoke.toml").write_text(smoke, encoding="utf-8")
    # small stand-ins for the big recipes, under their names (the commands stay as printed)
    for name in ("benchmark", "table3"):
        text = smoke.replace('name = "smoke"', f'name = "{name}-standin"')
        (work / "datasets" / f"{name}.toml").write_text(text, encoding="utf-8")
    # a geometry JSON: the paper's 6307 in the documented mm keys
    from spall_core.bearing import get_bearing

    g = get_bearing("6307")
    (work / "my_bearing.json").write_text(json.dumps({
        "n_balls": g.n_balls, "ball_diameter_mm": g.ball_diameter_m * 1e3,
        "pitch_diameter_mm": g.pitch_diameter_m * 1e3}), encoding="utf-8")
    # ../shared/data: two real recordings (symlinks), enough for `benchmark --real` and `report`
    src = data_dir()
    shared = tmp_path / "shared" / "data"
    for r in RECORDINGS:
        if r.name in ("cwru-234", "mfpt-ir-1") and (src / r.path).is_file():
            (shared / r.path).parent.mkdir(parents=True, exist_ok=True)
            os.symlink((src / r.path).resolve(), shared / r.path)
            if r.name == "cwru-234":
                os.symlink((src / r.path).resolve(), work / Path(r.path).name)
    return work


def _run(cmd: str, work: Path, monkeypatch, capsys) -> tuple[int, str]:
    from spall.cli import main

    words = shlex.split(cmd)
    with monkeypatch.context() as m:
        m.chdir(work)
        m.setenv("SPALL_DATA_DIR", str(work.parent / "shared" / "data"))
        while _ENV.match(words[0]):
            key, value = _ENV.match(words[0]).groups()
            m.setenv(key, value)
            words = words[1:]
        code = main(words[1:])
    out = capsys.readouterr()
    return code, out.out + out.err


@pytest.mark.slow
@pytest.mark.realdata
def test_every_help_example_runs(tmp_path, monkeypatch, capsys):
    if not (data_dir() / "cwru").is_dir():
        pytest.skip("real recordings not available (SPALL_DATA_DIR)")
    work = _stage(tmp_path)
    ran = []
    for where, cmd in all_examples():
        if where == "report" or cmd.startswith("spall report"):
            continue  # the report examples run in test_report_help_examples_run (slower)
        code, text = _run(cmd, work, monkeypatch, capsys)
        assert code == 0, f"`{cmd}` (spall {where} --help) exited {code}:\n{text[-2000:]}"
        assert "Traceback" not in text
        ran.append(cmd)
    assert any("--oversample 1" in c for c in ran)
    assert (work / "raw.npz").is_file() and (work / "results").is_dir()
    # the record of the --oversample 1 example is one that diagnose accepts (the issue-13 failure)
    code, text = _run("spall diagnose raw.npz --json", work, monkeypatch, capsys)
    assert code == 0 and json.loads(text.splitlines()[0])["fault_type"] == "outer_race"
    assert not (work / "benchmark-real").exists()  # --real writes under reports/, never the root
    assert (work / "reports" / "benchmark-real" / "real_results.json").is_file()


@pytest.mark.slow
@pytest.mark.realdata
def test_report_help_examples_run(tmp_path, monkeypatch, capsys):
    if not (data_dir() / "cwru").is_dir():
        pytest.skip("real recordings not available (SPALL_DATA_DIR)")
    work = _stage(tmp_path)
    cmds = examples_of(_epilogs()["report"])
    assert cmds
    for cmd in cmds:
        code, text = _run(cmd + " --workers 2", work, monkeypatch, capsys)
        assert code == 0, f"`{cmd}` exited {code}:\n{text[-2000:]}"
        status = dict(line.split(None, 1) for line in text.splitlines() if line.startswith("  "))
        expected = {"table2", "table3", "figures", "accuracy", "real"}
        assert set(status) == expected, text
        off = {"real"} if "--no-real" in cmd else set()
        assert all(status[k] == "complete" for k in expected - off), text
        assert all(status[k].startswith("not_available") for k in off), text
        out = work / shlex.split(cmd)[shlex.split(cmd).index("--out") + 1] if "--out" in cmd else (
            work / "reports" / "latest")
        assert (out / "report.html").is_file() and (out / "results.json").is_file()
    shutil.rmtree(work / "reports", ignore_errors=True)
