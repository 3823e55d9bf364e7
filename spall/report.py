"""The comparison report: the toolkit against Cui et al. (2016) Tables 2 and 3 and real rig data.

:func:`build_report` runs everything the report shows and writes, atomically (built in a hidden
temporary folder beside the destination, then renamed into place)::

    OUT/report.md      the report (GitHub-flavoured Markdown; figures linked)
    OUT/report.html    the same, self-contained (CSS inline, figures as base64 PNG data URIs)
    OUT/*.png          the figures
    OUT/results.json   every number the tables show, plus provenance

Sections
--------
1. Table 2 — noise-free high-rate simulation: theory (Eq. 13) vs the A–B interval found in yb'' by
   the kink detector of :mod:`simulator.verify`, and the B–C column (C = first maximum after A),
   at the paper-implied 1495.97 rpm and at the rig's 1500 rpm (:mod:`spall.report_paper`).
2. Table 3 — rig-like records (15,360 Hz, 8192 points) of a dataset recipe
   (``datasets/table3.toml``; generated with :func:`spall.dataset.generate_dataset` or reused),
   diagnosed by :func:`diagnostics.pipeline.diagnose`, beside the paper's columns.
3. Figures like the paper's (Fig. 3, 4–6, 8–9), the squared-envelope spectrum and the kurtogram.
4. Accuracy — :func:`spall.benchmark.run_benchmark` over a benchmark dataset (``--quick``: a
   small embedded recipe).
5. Real data — :func:`spall.benchmark_real.run_real_benchmark` (CWRU, MFPT, HIT-SM MFS): detection per
   file, and for HIT-SM the measured width beside the documented one (:mod:`spall.report_data`).
6. Provenance — version, git commit, a hash of the source tree, recipes, seeds, timings.

Sections 1–3 are built in :mod:`spall.report_sections`, 4–5 in :mod:`spall.report_data`, from the
blocks of :mod:`spall.report_base`; :mod:`spall.report_render` writes Markdown and HTML.

No absolute path of the machine that made a report appears in it: paths are shown relative to the
repository, as ``$SPALL_DATA_DIR/...`` for the real recordings, or by name (:class:`PathScrubber`).

A section whose machinery is missing or fails says so explicitly in the report (and in
results.json, ``status = "not_available"`` with the reason); no number is ever made up.

Provenance and the committed reference report
---------------------------------------------
A report records ``spall_version``, ``git_commit`` (``git rev-parse HEAD`` when available) with
``git_dirty``, and ``source_sha256``: a hash of the files that determine its content (every
``*.py`` of ``spall``, ``simulator`` and ``diagnostics``, ``datasets/*.toml`` and
``pyproject.toml``; see :func:`source_tree_hash`). A report committed in the same commit as the
code cannot name that commit, but the source hash identifies the code exactly, on any clone.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import os
import platform
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

from spall.plots.palette import FIGURE_DPI
from spall.report_base import (
    PathScrubber,
    Section,
    display_path,
    fmt_num,
    fmt_paper,
    fmt_paper_us,
    fmt_pct,
    fmt_s,
    fmt_us,
    project_root,
)
from spall.report_data import REAL_TITLE, real_data_summary, section_accuracy, section_real
from spall.report_render import Heading, Notice, Para, Table, render_html, render_markdown
from spall.report_sections import section_paper_figures, section_table2, section_table3
from spall_core import __version__
from spall_core.errors import OutputError, ParameterError
from spall_core.jsonsafe import json_safe
from spall_io.fileio import sha256_file, write_text_atomic

__all__ = [
    "QUICK_ACCURACY_RECIPE",
    "REPORT_KIND",
    "ReportSummary",
    "build_report",
    "fmt_num",
    "fmt_paper",
    "fmt_paper_us",
    "fmt_pct",
    "fmt_s",
    "fmt_us",
    "project_root",
    "source_tree_hash",
]

logger = logging.getLogger(__name__)

REPORT_KIND = "spall-comparison-report"
SCHEMA_VERSION = 1
TITLE = "spall comparison report: Cui et al. (2016) Tables 2 and 3, accuracy and real rig data"

#: Small accuracy grid for ``--quick`` (the full report uses datasets/benchmark.toml): 5 widths ×
#: 4 SNR at 1 % slip, 1500 rpm, both resonators, one seed — 40 rig records, a few seconds.
QUICK_ACCURACY_RECIPE = """\
# Quick accuracy grid of `spall report --quick` (embedded in spall/report.py): a small subset of
# datasets/benchmark.toml. 5 widths x 4 SNR x 2 resonances at 1 % slip, 1500 rpm, one seed each.
[dataset]
name = "report-quick-accuracy"
description = "Quick accuracy grid of spall report --quick: a small subset of datasets/benchmark.toml."
master_seed = 5
seeds_per_cell = 1
format = "npz"

[parameters]
bearing = "6307"
width_mm = [0.5, 1.0, 2.0, 3.5, 5.0]
snr_db = [inf, 10, 0, -5]
slip = 0.01
rpm = 1500
resonance_hz = [15000, 3500]
load_n = 1000
fs_hz = 15360
n_samples = 8192
oversample = 32
cage_angle0_deg = { uniform = [0, 360] }
"""


# --------------------------------------------------------------------------------------------
# Provenance
# --------------------------------------------------------------------------------------------
#: What :func:`source_tree_hash` covers, relative to the project root.
SOURCE_GLOBS = ("spall/**/*.py", "spall_core/**/*.py", "spall_io/**/*.py", "simulator/**/*.py",
                "diagnostics/**/*.py", "datasets/*.toml",
                "pyproject.toml")


def source_files(root=None) -> list[Path]:
    """The files whose content determines a report, sorted by their path relative to ``root``."""
    root = Path(root) if root is not None else project_root()
    files = set()
    for pattern in SOURCE_GLOBS:
        for p in root.glob(pattern):
            rel = p.relative_to(root)
            if p.is_file() and not any(part.startswith(".") or part == "__pycache__" for part in rel.parts):
                files.add(rel)
    return sorted(files, key=lambda r: r.as_posix())


def source_tree_hash(root=None) -> str:
    """sha256 over (relative path, sha256 of content) of :func:`source_files`, hex.

    Independent of git, timestamps and checkout location: the same code gives the same hash on
    any clone, before and after it is committed.
    """
    root = Path(root) if root is not None else project_root()
    h = hashlib.sha256()
    for rel in source_files(root):
        h.update(rel.as_posix().encode() + b"\0")
        h.update(sha256_file(root / rel).encode() + b"\n")
    return h.hexdigest()


def _git(*args, root) -> str | None:
    try:
        res = subprocess.run(["git", *args], cwd=root, capture_output=True, text=True, timeout=10,
                             check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return res.stdout.strip() if res.returncode == 0 else None


def git_state(root=None) -> dict:
    """``{"git_commit": sha or None, "git_dirty": bool or None}`` of the checkout at ``root``."""
    root = Path(root) if root is not None else project_root()
    commit = _git("rev-parse", "HEAD", root=root)
    if commit is None:
        return {"git_commit": None, "git_dirty": None}
    status = _git("status", "--porcelain", "--", "spall", "simulator", "diagnostics", "datasets",
                  "pyproject.toml", root=root)
    return {"git_commit": commit, "git_dirty": bool(status) if status is not None else None}


def _versions() -> dict:
    out = {"python": platform.python_version()}
    for name in ("numpy", "scipy", "matplotlib", "numba", "pywt", "sklearn"):
        try:
            mod = __import__(name)
            out[name] = getattr(mod, "__version__", "?")
        except ImportError:
            out[name] = None
    out["platform"] = platform.platform()
    return out


# --------------------------------------------------------------------------------------------
# Options and summary
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class ReportSummary:
    """What :func:`build_report` wrote.

    Attributes
    ----------
    out_dir : str
    files : tuple of str
        File names inside ``out_dir``.
    sections : dict
        Section id -> ``"complete"`` or ``"not_available: <reason>"``.
    elapsed_s : float
    """

    out_dir: str
    files: tuple
    sections: dict
    elapsed_s: float

    def to_dict(self) -> dict:
        return {"out_dir": self.out_dir, "files": list(self.files), "sections": dict(self.sections),
                "elapsed_s": self.elapsed_s}


# --------------------------------------------------------------------------------------------
# Section 6: provenance, and the whole report
# --------------------------------------------------------------------------------------------
def _provenance_section(prov: dict, timings: dict) -> Section:
    sec = Section("provenance", "6. Provenance")
    rows = [
        ("spall version", prov["spall_version"]),
        ("git commit", f"`{prov['git_commit']}`" + (" (uncommitted changes)" if prov["git_dirty"] else "")
         if prov["git_commit"] else "not a git checkout"),
        ("source tree sha256", f"`{prov['source_sha256']}` ({prov['n_source_files']} files)"),
        ("command", f"`{prov['command']}`"),
        ("mode", "quick" if prov["quick"] else "full"),
        ("created (UTC)", prov["created_utc"]),
        *((k, str(v)) for k, v in prov["versions"].items()),
    ]
    for name, r in prov["recipes"].items():
        rows.append((f"recipe: {name}", f"`{r['name']}` ({display_path(r['path'])}), "
                     f"master_seed {r['master_seed']}, "
                     f"{r['n_records']} records, fingerprint `{r['fingerprint'][:16]}`"))
    rows.append(("Table 2 simulations", "noise-free (no seed): 983,040 Hz raw, 30 ms per width, "
                 "Table 1 parameters, 1 kN, cd 50 µm, φd = π/2, φ0 = π"))
    rows += [(f"time: {k}", f"{v:.1f} s") for k, v in timings.items()]
    sec.blocks.append(Table(headers=("item", "value"), rows=tuple(rows), table_id="provenance"))
    sec.blocks.append(Para(text=(
        "The source tree sha256 covers every `*.py` of spall, simulator and diagnostics, datasets/*.toml and "
        "pyproject.toml (`spall.report.source_tree_hash`). It identifies the code that made this report on "
        "any clone, also when the report is committed together with that code (a commit cannot name "
        "itself); tests/test_report.py checks it for the committed reference report."
    )))
    return sec


def _path_scrubber(*, root: Path, data_root: Path, real_data_dir, out: Path, tmp: Path,
                   scratch: Path) -> PathScrubber:
    from spall.realdata import data_dir as resolve_real

    real = resolve_real(real_data_dir)
    return PathScrubber([
        (tmp, out.name), (scratch, "(scratch)"), (out, display_path(out, root=root)),
        (real, "$SPALL_DATA_DIR"), (data_root, display_path(data_root, root=root)),
        (root, ""), (Path.home(), "~"), (tempfile.gettempdir(), "$TMPDIR"),
    ])


def _check_out(out: Path, *, force: bool) -> None:
    if out.exists() and not out.is_dir():
        raise OutputError(f"--out {out} is a file; give a folder")
    if out.is_dir() and any(out.iterdir()) and not force:
        try:
            kind = json.loads((out / "results.json").read_text(encoding="utf-8")).get("kind")
        except (OSError, ValueError, AttributeError):
            kind = None
        if kind != REPORT_KIND:
            raise OutputError(f"--out {out} is not empty and holds no spall report; choose another folder "
                              "or use --force to replace it")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create folder {out.parent}: {exc.strerror or exc}") from None
    if not os.access(out.parent, os.W_OK | os.X_OK):
        raise OutputError(f"cannot write to folder {out.parent}: permission denied")


def _umask() -> int:
    mask = os.umask(0o022)  # can only be read by setting it; restore at once
    os.umask(mask)
    return mask


def _swap_into_place(tmp: Path, out: Path) -> None:
    """Rename the finished folder ``tmp`` to ``out``; an old ``out`` is moved aside, then removed."""
    old = None
    if out.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old.", dir=out.parent))
        os.rename(out, old / out.name)
    try:
        os.rename(tmp, out)
    except OSError:
        if old is not None:
            os.rename(old / out.name, out)  # put the old report back
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def build_report(
    *,
    out_dir="reports/latest",
    recipe=None,
    quick: bool = False,
    accuracy_recipe=None,
    data_dir=None,
    real_data_dir=None,
    real: bool = True,
    workers: int | None = None,
    dpi: int = FIGURE_DPI,
    force: bool = False,
    command: str | None = None,
) -> ReportSummary:
    """Run everything the comparison report shows and write it to ``out_dir`` atomically.

    Parameters
    ----------
    out_dir : path
        Destination folder; replaced as a whole when it holds a previous report (else refused
        unless ``force``).
    recipe : path, optional
        Table 3 dataset recipe (default ``datasets/table3.toml`` of the project).
    quick : bool
        Small accuracy dataset (:data:`QUICK_ACCURACY_RECIPE`) instead of datasets/benchmark.toml.
    accuracy_recipe : path, optional
        Accuracy dataset recipe (overrides the ``quick``/full default).
    data_dir : path, optional
        Where datasets are generated or reused (default ``datasets/`` of the project).
    real_data_dir : path, optional
        Real recordings (default ``$SPALL_DATA_DIR`` or ``../shared/data``).
    real : bool
        Include the real-data section (False writes an explicit "not run" notice).
    workers : int, optional
        Processes for generation and benchmarks (default: all CPUs).
    dpi : int
        Resolution of the PNG figures (default 120; ≥ 110 keeps 8-point legends legible).
    force : bool
        Replace a non-empty ``out_dir`` that holds no spall report.
    command : str, optional
        The command line, for the provenance.

    Returns
    -------
    ReportSummary
    """
    t0 = time.perf_counter()
    root = project_root()
    out = Path(out_dir)
    recipe_path = Path(recipe) if recipe is not None else root / "datasets" / "table3.toml"
    data_root = Path(data_dir) if data_dir is not None else root / "datasets"
    if workers is not None and (not isinstance(workers, int) or workers < 1):
        raise ParameterError(f"workers={workers!r} must be an integer >= 1")
    if not (isinstance(dpi, int) and 30 <= dpi <= 300):
        raise ParameterError(f"dpi={dpi!r} must be an integer in [30, 300]")
    _check_out(out, force=force)
    # recipes are checked completely before any work (a bad one is a user error, exit 1)
    from spall.dataset import load_recipe, parse_recipe

    t3_recipe = load_recipe(recipe_path)
    if accuracy_recipe is not None:
        acc_recipe = load_recipe(accuracy_recipe)
    elif quick:
        acc_recipe = parse_recipe(QUICK_ACCURACY_RECIPE, path="spall/report.py:QUICK_ACCURACY_RECIPE")
    else:
        acc_recipe = load_recipe(root / "datasets" / "benchmark.toml")
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.building.", dir=out.parent))
    os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes 0700; the report gets a plain folder's mode
    scratch = Path(tempfile.mkdtemp(prefix=".spall-report-scratch."))
    try:
        sec2, records = section_table2(tmp, dpi=dpi)
        figs = section_paper_figures(tmp, records, dpi=dpi)
        sec3 = section_table3(tmp, recipe=t3_recipe, data_root=data_root, workers=workers, dpi=dpi,
                              figures=figs)
        acc = section_accuracy(tmp, scratch, recipe=acc_recipe, embedded=quick and accuracy_recipe is None,
                               data_root=data_root, workers=workers, dpi=dpi)
        if real:
            rd = section_real(tmp, scratch, real_data_dir=real_data_dir, workers=workers, dpi=dpi)
        else:
            rd = Section("real", REAL_TITLE)
            rd.missing("The real-data section was switched off for this run (--no-real).")
        sections = [sec2, sec3, figs, acc, rd]
        timings = {s.sid: s.elapsed_s for s in sections}
        timings["total"] = time.perf_counter() - t0
        src = source_files(root)
        prov = {
            "spall_version": __version__,
            **git_state(root),
            "source_sha256": source_tree_hash(root),
            "n_source_files": len(src),
            "command": command or "spall.report.build_report(...)",
            "quick": bool(quick),
            "created_utc": datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
            "versions": _versions(),
            "recipes": {s.sid: s.results["recipe"] for s in sections if "recipe" in s.results},
            "timings_s": timings,
        }
        prov_sec = _provenance_section(prov, timings)
        blocks = _summary_blocks(sections, prov)
        for s in sections:
            blocks += s.blocks
        blocks += prov_sec.blocks
        results = json_safe({
            "kind": REPORT_KIND,
            "schema_version": SCHEMA_VERSION,
            "provenance": prov,
            **{s.sid: s.results for s in sections},
            "figures": sorted(p.name for p in tmp.glob("*.png")),
        })
        # no absolute path of this machine in the report: the repository, the data folders and
        # the temporary folders are shown relative or by name (the command line included)
        scrub = _path_scrubber(root=root, data_root=data_root, real_data_dir=real_data_dir, out=out,
                               tmp=tmp, scratch=scratch)
        results = scrub(results)
        blocks = scrub(blocks)
        write_text_atomic(tmp / "results.json", json.dumps(results, indent=2, allow_nan=False) + "\n")
        write_text_atomic(tmp / "report.md", render_markdown(TITLE, blocks))
        write_text_atomic(tmp / "report.html", render_html(TITLE, blocks, folder=tmp))
        files = tuple(sorted(p.name for p in tmp.iterdir()))
        _swap_into_place(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    return ReportSummary(out_dir=str(out), files=files, sections={s.sid: s.status for s in sections},
                         elapsed_s=time.perf_counter() - t0)


def _summary_blocks(sections, prov) -> list:
    lines = []
    for s in sections:
        if s.results["status"] != "complete":
            lines.append(f"**{s.title}** — not available: {s.results.get('reason', '')}")
    head = [
        Heading(text="Summary", level=2, anchor="summary"),
        Para(text=(
            f"spall {prov['spall_version']}"
            + (f", commit `{prov['git_commit'][:12]}`" if prov["git_commit"] else "")
            + f", {'quick' if prov['quick'] else 'full'} report, {prov['created_utc']}. The method: find the "
            "entry (A) and exit (B) of each ball in the vibration and size the spall from T_AB = Δφd/ωc "
            "(Cui et al., J. Sound Vib. 364 (2016) 67–76)."
        )),
    ]
    t2 = next(s for s in sections if s.sid == "table2").results
    if t2.get("status") == "complete":
        head.append(Para(text=(
            "**Table 2**: A–B found in the noise-free simulation within "
            f"{t2['max_abs_ab_error_pct']:.3f} % of "
            "Δφd/ωc for every width (paper: 0.17–0.53 %); B–C is far off, as the paper says."
        )))
    t3 = next(s for s in sections if s.sid == "table3").results
    if t3.get("status") == "complete" and "max_abs_t_ab_error_samples" in t3:
        head.append(Para(text=(
            f"**Table 3**: from rig-like records, the largest T_AB error is "
            f"{t3['max_abs_t_ab_error_samples']:.2f} samples over the "
            f"{len(t3['rows']) - t3['n_rows_without_width']} of {len(t3['rows'])} records given a width "
            "(paper's experiment: up to 4.2 samples)."
        )))
    acc = next(s for s in sections if s.sid == "accuracy").results
    ov = (acc.get("summary") or {}).get("overall") or {}
    if acc.get("status") == "complete" and ov:
        head.append(Para(text=(
            f"**Accuracy** ({ov.get('n')} faulty records): median |width error| "
            f"{fmt_num(ov.get('median_abs_error_pct'), digits=2)} %, 90th percentile "
            f"{fmt_num(ov.get('p90_abs_error_pct'), digits=2)} %, 95 % interval coverage "
            f"{fmt_num(100 * (ov.get('coverage') or math.nan), digits=0)} %, reported below resolution "
            f"{fmt_num(100 * (ov.get('share_unresolvable') or math.nan), digits=0)} %."
        )))
    real = next(s for s in sections if s.sid == "real").results
    if real.get("status") == "complete":
        head.append(Para(text="**Real data**: " + real_data_summary(real)))
    head += [Notice(text=line, kind="missing") for line in lines]
    return head
