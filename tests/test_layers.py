"""The direction of imports: arrows only point down the layers (issue 9).

    spall        application: cli, dataset, benchmark, report, plots      rank 3
    spall_io     file formats and the sidecar schema                       rank 2
    simulator    the 5-DOF model  |  diagnostics  the signal processing    rank 1 (never each other)
    spall_core   errors, bearing geometry and kinematics, version          rank 0 (numpy only)

Every ``import`` of every module is read with :mod:`ast` (including the lazy ones inside
functions), so a cycle cannot hide behind a deferred import. matplotlib belongs to the plotting
and report layer only.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RANK = {"spall_core": 0, "simulator": 1, "diagnostics": 1, "spall_io": 2, "spall": 3}
#: Third-party packages a layer may use (the leaf: numpy only, so both engines can sit on it).
THIRD_PARTY = {
    "spall_core": {"numpy"},
    "simulator": {"numpy", "scipy", "numba"},
    "diagnostics": {"numpy", "scipy", "pywt"},
    "spall_io": {"numpy", "scipy"},
    "spall": None,  # the application may use any declared dependency
}


def _may_use_matplotlib(module: str) -> bool:
    return module.startswith(("spall.plots", "spall.report"))


def _modules():
    for pkg in RANK:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            rel = path.relative_to(ROOT).with_suffix("")
            parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
            yield ".".join(parts), path


def imported_names(source: str, module: str, *, is_package: bool = False) -> list[tuple[str, int]]:
    """Absolute names imported by ``source`` (module ``module``), with their line numbers."""
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out += [(alias.name, node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: resolve against the importing module's package
                base = module.split(".")
                base = base if is_package else base[:-1]
                base = base[: len(base) - (node.level - 1)]
                name = ".".join([*base, node.module] if node.module else base)
            else:
                name = node.module or ""
            out.append((name, node.lineno))
    return out


def violations(source: str, module: str, *, is_package: bool = False) -> list[str]:
    """Every import of ``module`` that breaks the layering, as 'module:line imports name (why)'."""
    top = module.split(".")[0]
    found = []
    for name, line in imported_names(source, module, is_package=is_package):
        root = name.split(".")[0]
        where = f"{module}:{line} imports {name}"
        if root == "matplotlib" and not _may_use_matplotlib(module):
            found.append(f"{where} (matplotlib outside spall.plots / spall.report*)")
            continue
        if root in RANK and root != top:
            if RANK[root] > RANK[top]:
                found.append(f"{where} (upward: {top} is below {root})")
            elif RANK[root] == RANK[top]:
                found.append(f"{where} (sideways: {top} and {root} are on the same layer)")
        elif root not in RANK and root not in sys.stdlib_module_names and root != "__future__":
            allowed = THIRD_PARTY[top]
            if allowed is not None and root not in allowed:
                found.append(f"{where} (third-party {root} not allowed in {top}: {sorted(allowed)})")
    return found


def test_every_import_points_down():
    found = []
    for module, path in _modules():
        found += violations(path.read_text(encoding="utf-8"), module, is_package=path.name == "__init__.py")
    assert not found, "imports against the layering:\n" + "\n".join(found)


def test_every_package_is_scanned():
    names = {m for m, _ in _modules()}
    assert {"spall_core.errors", "spall_core.bearing", "spall_io.reading", "simulator.model",
            "diagnostics.pipeline", "spall.cli"} <= names


@pytest.mark.parametrize(
    ("source", "module", "why"),
    [
        ("from spall_core.errors import ParameterError", "spall_core.bearing", None),
        ("import numpy as np\nfrom scipy import signal", "diagnostics.filters", None),
        ("from spall.errors import SignalError", "diagnostics.events", "upward"),
        ("def f():\n    from spall_io.reading import load_recording", "simulator.model", "upward"),
        ("from simulator.model import simulate_record", "diagnostics.width", "sideways"),
        ("from diagnostics import diagnose", "simulator.verify", "sideways"),
        ("from ..spall_io import reading", "simulator.model", "upward"),
        ("from . import acquisition", "simulator.model", None),
        ("import scipy", "spall_core.bearing", "third-party"),
        ("from matplotlib.figure import Figure", "spall.benchmark", "matplotlib"),
        ("from matplotlib.figure import Figure", "spall.plots.diagnosis", None),
        ("import matplotlib.pyplot as plt", "diagnostics.kurtogram", "matplotlib"),
        ("from simulator import simulate_record", "spall.dataset", None),
    ],
)
def test_the_checker_itself(source, module, why):
    found = violations(source, module)
    if why is None:
        assert found == []
    else:
        assert len(found) == 1 and why in found[0], found
