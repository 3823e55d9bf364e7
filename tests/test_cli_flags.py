"""Library messages speak in parameter names; the CLI shows its flags instead (spall.cli._flags)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from spall.cli._flags import to_flags

ROOT = Path(__file__).resolve().parents[1]
FLAGS = ("--fs", "--rpm", "--shaft-hz", "--bearing", "--column", "--channel", "--force", "--out")


@pytest.mark.parametrize(
    ("library", "cli"),
    [
        ("no sampling rate: pass fs=HZ", "no sampling rate: pass --fs HZ"),
        ("no shaft speed: the file does not state it; pass shaft_speed_hz=HZ",
         "no shaft speed: the file does not state it; pass --rpm RPM or --shaft-hz HZ"),
        ("no bearing: pass bearing=6307|6205|mfpt|PATH.json",
         "no bearing: pass --bearing 6307|6205|mfpt|PATH.json"),
        ("too high — check shaft_speed_hz and fs", "too high — check --rpm/--shaft-hz and --fs"),
        ("no sampling rate: pass fs=HZ", "no sampling rate: pass --fs HZ"),
        ("differs by 3.0% (> 1%); drop fs or fix it", "differs by 3.0% (> 1%); drop --fs or fix it"),
        ("(> 1%); drop shaft_speed_hz or fix it", "(> 1%); drop --rpm/--shaft-hz or fix it"),
        ("WAV has 2 channels; choose one with channel=0..1",
         "WAV has 2 channels; choose one with --channel 0..1"),
        ("chosen by index (channel=N)", "chosen by index (--channel N)"),
        ("pick one with column=NAME|INDEX", "pick one with --column NAME|INDEX"),
        ("pick one with column=PATH or its name", "pick one with --column PATH or its name"),
        ("x.csv exists; use force=True to overwrite it or choose another path",
         "x.csv exists; use --force to overwrite it or choose another --out"),
        # a parameter given with its value is the user's value, not an instruction: left alone
        ("fs_hz=15360.5 must be a positive finite number", "fs_hz=15360.5 must be a positive finite number"),
        ("column='speed' is not in the file", "column='speed' is not in the file"),
    ],
)
def test_library_wording_becomes_flags(library, cli):
    assert to_flags(library) == cli


def test_no_library_message_names_a_flag():
    found = []
    for pkg in ("spall_core", "simulator", "diagnostics", "spall_io"):
        for path in sorted((ROOT / pkg).rglob("*.py")):
            tree = ast.parse(path.read_text(encoding="utf-8"))
            docstrings = {id(n.body[0].value) for n in ast.walk(tree)
                          if isinstance(n, ast.Module | ast.FunctionDef | ast.ClassDef) and n.body
                          and isinstance(n.body[0], ast.Expr) and isinstance(n.body[0].value, ast.Constant)}
            for node in ast.walk(tree):
                if (isinstance(node, ast.Constant) and isinstance(node.value, str)
                        and id(node) not in docstrings and any(f in node.value for f in FLAGS)):
                    found.append(f"{path.relative_to(ROOT)}:{node.lineno}: {node.value!r}")
    assert not found, "library messages naming CLI flags:\n" + "\n".join(found)
