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
5. Real data — :func:`spall.benchmark.run_real_benchmark` (CWRU, MFPT).
6. Provenance — version, git commit, a hash of the source tree, recipes, seeds, timings.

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

import contextlib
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
import warnings
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from spall.report_paper import (
    PAPER_FAULT_PERIOD_S,
    PAPER_IMPLIED_RPM,
    PAPER_TABLE2,
    PAPER_TABLE3,
    RIG_FS_HZ,
    RIG_N_SAMPLES,
    RIG_RPM,
    paper_implied_rpm,
    reproduce_table2,
)
from spall.report_render import Figure, Heading, Notice, Para, Table, render_html, render_markdown
from spall_core import __version__
from spall_core.errors import OutputError, ParameterError, SpallError
from spall_io.fileio import write_text_atomic

__all__ = [
    "QUICK_ACCURACY_RECIPE",
    "REPORT_KIND",
    "ReportSummary",
    "build_report",
    "fmt_num",
    "fmt_pct",
    "fmt_s",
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
# Formatting: the tables and the tests use the same functions
# --------------------------------------------------------------------------------------------
def fmt_s(x) -> str:
    """A time in seconds as the paper prints it: positional, 7 significant digits (``—`` for none)."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—"
    return np.format_float_positional(float(x), precision=7, unique=False, fractional=False, trim="-")


def fmt_paper(x) -> str:
    """A value of the paper's tables exactly as printed (``—`` for an empty cell)."""
    if x is None:
        return "—"
    return np.format_float_positional(float(x), trim="-")


def fmt_pct(x, *, digits: int = 3) -> str:
    """A percentage with ``digits`` decimals (signed), ``—`` for none."""
    if x is None or not math.isfinite(float(x)):
        return "—"
    return f"{float(x):+.{digits}f}"


def fmt_num(x, *, digits: int = 3) -> str:
    """A plain number with ``digits`` decimals, ``—`` for none."""
    if x is None or not math.isfinite(float(x)):
        return "—"
    return f"{float(x):.{digits}f}"


def _fmt_interval(ci, fmt) -> str:
    if not ci or ci[0] is None or ci[1] is None:
        return "—"
    return f"[{fmt(ci[0])}, {fmt(ci[1])}]"


def _snr_label(snr_db) -> str:
    return "noise-free" if snr_db is None or math.isinf(float(snr_db)) else f"{float(snr_db):g} dB"


def _condition(snr_db, slip) -> str:
    return f"{_snr_label(snr_db)}, slip {100 * float(slip):g} %"


def _clean(obj):
    """JSON-ready copy: NaN/inf floats -> None (inf SNR is written as the string "inf")."""
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_clean(v) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


# --------------------------------------------------------------------------------------------
# Provenance
# --------------------------------------------------------------------------------------------
def project_root() -> Path:
    """The repository root in a source checkout (the folder holding the ``spall`` package)."""
    return Path(__file__).resolve().parents[1]


#: What :func:`source_tree_hash` covers, relative to the project root.
SOURCE_GLOBS = ("spall/**/*.py", "simulator/**/*.py", "diagnostics/**/*.py", "datasets/*.toml",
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
        h.update(hashlib.sha256((root / rel).read_bytes()).hexdigest().encode() + b"\n")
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


class _Section:
    """Blocks, figures and results of one report section (a small mutable builder)."""

    def __init__(self, sid: str, title: str):
        self.sid = sid
        self.title = title
        self.blocks: list = [Heading(text=title, level=2, anchor=sid)]
        self.results: dict = {"status": "complete"}
        self.elapsed_s = 0.0

    def missing(self, reason: str) -> None:
        self.results["status"] = "not_available"
        self.results["reason"] = reason
        self.blocks.append(Notice(text=reason, kind="missing"))

    @property
    def status(self) -> str:
        s = self.results["status"]
        return s if s == "complete" else f"{s}: {self.results.get('reason', '')}"


@contextlib.contextmanager
def _timed(section: _Section):
    t0 = time.perf_counter()
    try:
        yield
    finally:
        section.elapsed_s += time.perf_counter() - t0


def _figure(section: _Section, folder: Path, name: str, fig, caption: str, *, dpi: int) -> None:
    from spall.plots.paper import save_png

    save_png(fig, folder / name, dpi=dpi)
    section.blocks.append(Figure(file=name, caption=caption))
    section.results.setdefault("figures", []).append(name)


def _unavailable_reason(exc: BaseException, what: str) -> str:
    logger.debug("%s: not available", what, exc_info=exc)
    if isinstance(exc, ImportError):
        return (f"{what} could not run: the code it needs is not in this build ({type(exc).__name__}: "
                f"{exc}). This section has no numbers rather than made-up ones.")
    return (f"{what} failed: {type(exc).__name__}: {exc}. This section has no numbers rather than "
            "made-up ones (`spall report --debug` logs the traceback).")


# --------------------------------------------------------------------------------------------
# Section 1: Table 2
# --------------------------------------------------------------------------------------------
def _table2_block(rows, *, rpm: float, table_id: str) -> Table:
    headers = ("L (mm)", "theory, paper (s)", "theory 2L/(D·ωc), ours (s)", "Δφd/ωc exact, ours (s)",
               "AB, paper (s)", "AB found, ours (s)", "AB error, paper (%)", "AB error, ours (%)",
               "BC, paper (s)", "BC, ours (s)", "BC error, paper (%)", "BC error, ours (%)")
    body, ids = [], []
    for r in rows:
        p = r.paper
        body.append((
            f"{r.width_mm:g}", fmt_paper(p.get("theory_s")), fmt_s(r.theory_small_angle_s),
            fmt_s(r.theory_exact_s), fmt_paper(p.get("ab_s")), fmt_s(r.ab_s),
            fmt_paper(p.get("ab_error_pct")), fmt_pct(r.ab_error_pct), fmt_paper(p.get("bc_s")),
            fmt_s(r.bc_s), fmt_paper(p.get("bc_error_pct")), fmt_pct(r.bc_error_pct, digits=1),
        ))
        ids.append(f"{table_id}-{r.width_mm:g}")
    return Table(headers=headers, rows=tuple(body), table_id=table_id, row_ids=tuple(ids),
                 caption=f"Table 2 at {rpm:g} rpm (ωc = {rows[0].theory_exact_s and _wc(rpm):.3f} rad/s)")


def _wc(rpm: float) -> float:
    from spall_core.bearing import get_bearing

    return get_bearing("6307").cage_speed_rad_s(rpm / 60.0)


def section_table2(folder: Path, *, dpi: int) -> tuple[_Section, dict]:
    """Table 2 at the paper-implied speed and at 1500 rpm; also returns the records for Fig. 3–6."""
    sec = _Section("table2", "1. Table 2 reproduced: A–B found in the noise-free simulation")
    with _timed(sec):
        implied = paper_implied_rpm()
        rows_p, extra_p = reproduce_table2(rpm=PAPER_IMPLIED_RPM, keep_signals=True)
        rows_r, _ = reproduce_table2(rpm=RIG_RPM)
        max_ab = max(abs(r.ab_error_pct) for r in rows_p + rows_r)
        sec.blocks += [
            Para(text=(
                "Each row simulates the 5-DOF model of the paper without noise at a raw rate of "
                "983,040 Hz (`oversample=1`, 30 ms, 2–3 passages), and finds entry **A** and exit **B** "
                "*in the simulated signal* yb'' as kinks (slope discontinuities, sub-sample least-squares "
                "fit of two cubics joined at a free knot; `simulator.verify.detect_passages`). **C** is the "
                "first maximum of yb'' after A. Errors are signed, against the exact Δφd/ωc with "
                "Δφd = 2·asin(L/D), D = Dp + Db = 71.5 mm (Eq. 11, 13); the paper prints unsigned errors."
            )),
            Para(text=(
                f"**Speed.** The paper's theory column is the small-angle 2L/(D·ωc) at the speed its fault "
                f"period To = {PAPER_FAULT_PERIOD_S * 1e3:.3f} ms (Eq. 12) implies: {implied:.2f} rpm, "
                f"ωc = {_wc(implied):.3f} rad/s — not the rig's 1500 rpm (ωc = {_wc(RIG_RPM):.3f} rad/s, "
                f"To = {1e3 / _bpfo(RIG_RPM):.3f} ms), 0.27 % faster. Our small-angle theory at "
                f"{PAPER_IMPLIED_RPM:g} rpm agrees with every printed theory value to its last digit; at "
                "1500 rpm every interval is 0.27 % shorter. The two speeds are never mixed below."
            )),
            _table2_block(rows_p, rpm=PAPER_IMPLIED_RPM, table_id="table2-paper-rpm"),
            _table2_block(rows_r, rpm=RIG_RPM, table_id="table2-1500rpm"),
            Para(text=(
                f"**A–B.** The largest |A–B error| over both tables is {max_ab:.3f} % (the simulator's own "
                "acceptance bar is 0.3 %; the paper reports 0.17–0.53 %). The exact and small-angle "
                "theories differ by at most 0.08 % (at 5 mm)."
            )),
            Notice(text=(
                "**B–C.** Measuring from B to C instead of from A to B is the mistake the paper warns "
                "against, and our column confirms it: |B−C| is nowhere near Δφd/ωc (errors from "
                f"{min(abs(r.bc_error_pct) for r in rows_p):.1f} % to "
                f"{max(abs(r.bc_error_pct) for r in rows_p):.1f} %). Our C (the first maximum of yb'' "
                "after A) falls about one period of the 15 kHz resonator after A, so |B−C| ≈ T_AB − 64 µs. "
                "The paper's printed B–C values (0.82–1.86 ms, not monotonic in L, longer than T_AB for "
                "small widths) cannot be reproduced by this definition or by the global maximum of the "
                "passage, of the outer-race acceleration or of the low-passed response: the paper does "
                "not define its C precisely enough. Whatever C is, B–C is not the defect's passage time."
            )),
        ]
        from spall.plots.paper import plot_table2

        _figure(sec, folder, "table2_errors.png", plot_table2(rows_p),
                f"Table 2 at {PAPER_IMPLIED_RPM:g} rpm: |A–B| and |B–C| errors, ours and the paper's "
                "(log scale).", dpi=dpi)
        sec.results.update({
            "paper_implied_rpm": implied,
            "paper_fault_period_s": PAPER_FAULT_PERIOD_S,
            "raw_rate_hz": 983040.0,
            "rows_paper_rpm": [r.to_dict() for r in rows_p],
            "rows_1500rpm": [r.to_dict() for r in rows_r],
            "max_abs_ab_error_pct": max_ab,
            "paper": list(PAPER_TABLE2),
        })
    return sec, extra_p["records"]


def _bpfo(rpm: float) -> float:
    from spall_core.bearing import get_bearing

    return get_bearing("6307").bpfo_hz(rpm / 60.0)


def section_paper_figures(folder: Path, records: dict, *, dpi: int) -> _Section:
    """Fig. 3 and Fig. 4–6 from the Table 2 records (0.5, 2, 3.5, 5 mm)."""
    from spall.plots.paper import plot_passages, plot_responses

    sec = _Section("figures", "3. Figures like the paper's")
    with _timed(sec):
        sel = [(w, *records[w]) for w in (0.5, 2.0, 3.5, 5.0) if w in records]
        sec.blocks.append(Para(text=(
            f"Noise-free raw model output (983,040 Hz, {PAPER_IMPLIED_RPM:g} rpm, 15 kHz resonator, 1 kN) — "
            "the simulations of Table 2. The rig-rate records (Fig. 8–9) and the diagnosis stages "
            "(squared-envelope spectrum, kurtogram) follow in section 2, where they belong."
        )))
        _figure(sec, folder, "fig3_responses.png", plot_responses(sel),
                "Fig. 3: response yb'' for L = 0.5, 2, 3.5 and 5 mm; green/red lines: A and B found in the "
                "signal.", dpi=dpi)
        _figure(sec, folder, "fig4_6_passages.png", plot_passages(sel),
                "Fig. 4–6: one passage magnified. A (entry) is a kink where the slope drops, B (exit) one "
                "where it rises; C is the first maximum after A. Grey: kinematic truth.", dpi=dpi)
    return sec


# --------------------------------------------------------------------------------------------
# Datasets (generated or reused)
# --------------------------------------------------------------------------------------------
def ensure_dataset(recipe, data_root: Path, *, workers: int | None):
    """The folder of ``recipe``'s dataset under ``data_root`` — generated, finished or reused.

    ``data_root/<name>`` is used when it is new or holds the same recipe (then nothing is redone);
    when it holds a different dataset, ``data_root/<name>-<fingerprint[:10]>`` instead.

    Returns
    -------
    (Path, GenerateSummary)
    """
    from spall.dataset import generate_dataset

    target = Path(data_root) / recipe.name
    try:
        summary = generate_dataset(recipe, target, workers=workers)
    except OutputError as exc:
        alt = Path(data_root) / f"{recipe.name}-{recipe.fingerprint()[:10]}"
        logger.info("%s holds another dataset (%s); using %s", target, exc, alt)
        target = alt
        summary = generate_dataset(recipe, target, workers=workers)
    return target, summary


def _recipe_info(recipe, folder: Path, gen) -> dict:
    return {
        "name": recipe.name,
        "path": recipe.path,
        "fingerprint": recipe.fingerprint(),
        "master_seed": recipe.master_seed,
        "seeds_per_cell": recipe.seeds_per_cell,
        "n_records": recipe.n_records,
        "dataset_dir": str(folder),
        "generated_now": gen.n_generated,
        "reused": gen.n_resumed,
        "generate_s": gen.elapsed_s,
        "source": recipe.source,
    }


# --------------------------------------------------------------------------------------------
# Section 2: Table 3
# --------------------------------------------------------------------------------------------
def _diagnose_record(path: Path):
    """Load a dataset record from its file and sidecar and diagnose it (the stages are kept in
    ``Diagnosis.stages``)."""
    from diagnostics.pipeline import diagnose
    from spall_io.reading import load_recording

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rec = load_recording(path)
        diag = diagnose(rec.signal, rec.fs_hz, shaft_speed_hz=rec.shaft_speed_hz, bearing=rec.bearing)
    return rec, diag, sorted({str(w.message) for w in caught})


def _table3_row(m: dict, d: dict, *, fs_hz: float) -> dict:
    """One of our Table 3 rows from a manifest row ``m`` and a ``Diagnosis.to_dict()`` ``d``."""
    width_mm = float(m["width_mm"])
    truth = float(m["t_ab_s"])
    t_ab = d.get("t_ab_s")
    width = d.get("width_mm")
    paper = next((dict(p) for p in PAPER_TABLE3 if p["width_mm"] == width_mm), {})
    row = {
        "id": m["id"],
        "width_mm": width_mm,
        "snr_db": float(m["snr_db"]),
        "slip": float(m["slip"]),
        "condition": _condition(float(m["snr_db"]), float(m["slip"])),
        "seed": int(m["seed"]),
        "rpm": float(m["rpm"]),
        "fs_hz": fs_hz,
        "truth_t_ab_s": truth,
        "truth_t_ab_samples": truth * fs_hz,
        "fault_type": d.get("fault_type"),
        "fault_frequency_hz": d.get("fault_frequency_hz"),
        "n_passages": d.get("n_passages"),
        "resolvable": d.get("resolvable"),
        "t_ab_s": t_ab,
        "t_ab_ci_s": d.get("t_ab_ci_s"),
        "t_ab_error_pct": None if t_ab is None else 100.0 * (t_ab - truth) / truth,
        "t_ab_error_samples": None if t_ab is None else (t_ab - truth) * fs_hz,
        "width_est_mm": width,
        "width_ci_mm": d.get("width_ci_mm"),
        "width_error_pct": None if width is None else 100.0 * (width - width_mm) / width_mm,
        "min_resolvable_width_mm": d.get("min_resolvable_width_mm"),
        "width_upper_bound_mm": d.get("width_upper_bound_mm"),
        "paper": paper,
    }
    if paper.get("simulation_s") is not None:
        row["paper_simulation_vs_truth_pct"] = 100.0 * (paper["simulation_s"] - truth) / truth
    return row


def _paper_table3_block(fs_hz: float) -> Table:
    body, ids = [], []
    for p in PAPER_TABLE3:
        e, s = p["experiment_s"], p["simulation_s"]
        err_samples = None if e is None else (e - s) * fs_hz
        body.append((f"{p['width_mm']:g}", fmt_paper(s), fmt_paper(e), fmt_paper(p["error_pct"]),
                     "—" if e is None else f"{e * fs_hz:.2f}", fmt_num(err_samples, digits=2)))
        ids.append(f"table3-paper-{p['width_mm']:g}")
    return Table(
        headers=("L (mm)", "simulation (s)", "experiment (s)", "error (%)", "experiment (samples)",
                 "experiment − simulation (samples)"),
        rows=tuple(body), table_id="table3-paper", row_ids=tuple(ids),
        caption=f"The paper's Table 3 as printed (6307, 1500 rpm, {fs_hz:g} Hz, 8192 points)",
    )


def _ours_table3_block(rows: list[dict]) -> Table:
    body, ids = [], []
    for r in rows:
        p = r["paper"]
        body.append((
            f"{r['width_mm']:g}", r["condition"], fmt_paper(p.get("simulation_s")),
            fmt_paper(p.get("experiment_s")), fmt_paper(p.get("error_pct")), fmt_s(r["truth_t_ab_s"]),
            fmt_s(r["t_ab_s"]), _fmt_interval(r["t_ab_ci_s"], fmt_s), fmt_pct(r["t_ab_error_pct"], digits=2),
            fmt_pct(r["t_ab_error_samples"], digits=2),
            fmt_num(r["width_est_mm"], digits=3) if r["width_est_mm"] is not None
            else (f"< {fmt_num(r['width_upper_bound_mm'], digits=2)} (below resolution)"
                  if r.get("width_upper_bound_mm") is not None else "— (not separable)"),
            _fmt_interval(r["width_ci_mm"], lambda v: fmt_num(v, digits=3)),
            fmt_pct(r["width_error_pct"], digits=2),
        ))
        ids.append(f"table3-{r['id']}")
    return Table(
        headers=("L (mm)", "condition", "paper simulation (s)", "paper experiment (s)", "paper error (%)",
                 "true T_AB (s)", "our T_AB (s)", "95 % interval (s)", "T_AB error (%)",
                 "T_AB error (samples)", "our width (mm)", "95 % interval (mm)", "width error (%)"),
        rows=tuple(body), table_id="table3-ours", row_ids=tuple(ids),
        caption="Our estimates from rig-like records beside the paper's columns",
    )


def section_table3(folder: Path, *, recipe, data_root: Path, workers, dpi: int, figures: _Section):
    """Table 3 on the dataset of ``recipe`` (a :class:`spall.dataset.Recipe`); adds Fig. 8–9, the SES
    and the kurtogram to ``figures``."""
    from spall.dataset import read_manifest

    sec = _Section("table3", "2. Table 3 reproduced: T_AB and width from rig-like records")
    fs = RIG_FS_HZ
    res = 1.0 / fs
    with _timed(sec):
        sec.blocks += [
            Para(text=(
                f"The rig of the paper: bearing 6307 at {RIG_RPM:g} rpm, {fs:,.0f} Hz, {RIG_N_SAMPLES} "
                "points "
                f"(0.533 s, 40 passages). **Resolution: 1 sample = {res * 1e6:.1f} µs** — the paper's "
                "experimental values are whole samples (15, 27 and 32), so its errors of 3.6 / 6.5 / 11 % "
                "are "
                "0.5 / 1.7 / 4.2 samples."
            )),
            _paper_table3_block(fs),
            Notice(text=(
                "**The 0.5 mm misprint.** The paper's simulation value for 0.5 mm, 0.00029452 s, is 1.25× "
                "its own column's law (L·3π/20000 s/mm gives 0.00023562 s) and contradicts its Table 2 "
                "(0.000235 s at 0.5 mm). It is almost certainly a misprint; it is shown as printed and "
                "compared with nothing."
            )),
            Notice(text=(
                "**1496 vs 1500 rpm.** The rig's motor runs at 1500 rpm (BPFO = "
                f"{_bpfo(RIG_RPM):.3f} Hz, To = {1e3 / _bpfo(RIG_RPM):.3f} ms), but the paper's Table 2 and "
                f"its To = 13.254 ms correspond to {PAPER_IMPLIED_RPM:g} rpm, 0.27 % slower; Table 3's "
                "simulation column (L·3π/20000 s/mm) matches neither exactly (0.18 % below Table 2's "
                "slope). Our records are simulated at 1500 rpm and compared with their own truth at "
                "1500 rpm. The difference between the speeds is 0.1 sample at 5 mm — below the paper's "
                "resolution, not below ours. The diagnosis takes ωc from the measured BPFO, so a speed "
                "error does not enter the width."
            )),
        ]
        try:
            ds, gen = ensure_dataset(recipe, data_root, workers=workers)
            sec.results["recipe"] = _recipe_info(recipe, ds, gen)
            manifest = read_manifest(ds)
        except SpallError as exc:
            sec.missing(_unavailable_reason(exc, f"Generating the Table 3 dataset of {recipe.path}"))
            return sec
        rows, kept, records = [], None, {}
        try:
            for m in manifest:
                fs_m = float(m["fs_hz"])
                # the figure record: the measured-like condition at 2 mm (stage outputs kept)
                keep = kept is None and float(m["width_mm"]) == 2.0 and float(m["snr_db"]) != math.inf
                rec, diag, caught = _diagnose_record(ds / m["file"])
                d = diag.to_dict()
                rows.append({**_table3_row(m, d, fs_hz=fs_m), "verdict": d.get("verdict"),
                             "warnings": [*d.get("warnings", []), *caught]})
                records[m["id"]] = (m, rec, d)
                if keep:
                    kept = (m, rec, diag)
        except Exception as exc:  # another part's code: say so in the report, do not abort it
            sec.missing(_unavailable_reason(exc, "The diagnosis of the Table 3 records"))
            return sec
        rows.sort(key=lambda r: (r["width_mm"], -r["snr_db"] if math.isfinite(r["snr_db"]) else -1e9,
                                 r["slip"], r["seed"]))
        sec.blocks.append(Para(text=(
            f"Records: recipe `{recipe.name}` ({len(rows)} records; "
            f"{'generated now' if gen.n_generated else 'reused from'} `{ds}`), each diagnosed by "
            "`diagnostics.pipeline.diagnose` from the file alone (rate, speed and bearing from its "
            "sidecar; the truth is used only for scoring). Errors are against the record's own truth."
        )))
        sec.blocks.append(_ours_table3_block(rows))
        with_width = [r for r in rows
                      if r["width_est_mm"] is not None and r["t_ab_error_samples"] is not None]
        n_none = len(rows) - len(with_width)
        if with_width:
            worst = max(abs(r["t_ab_error_samples"]) for r in with_width)
            worst_w = max(abs(r["width_error_pct"]) for r in with_width)
            sec.blocks.append(Para(text=(
                f"**Result.** Over the {len(with_width)} rows with a width, the largest |T_AB error| is "
                f"{worst:.2f} samples ({worst * res * 1e6:.1f} µs) and the largest |width error| "
                f"{worst_w:.2f} %; the paper's experiment erred by 0.5 / 1.7 / 4.2 samples "
                "(3.6 / 6.5 / 11 %). "
                f"{n_none} row(s) got no width (judged below resolution or not separable); their T_AB, when "
                "the pipeline gave one, is shown but is not a result."
            )))
            sec.results["max_abs_t_ab_error_samples"] = worst
            sec.results["max_abs_width_error_pct"] = worst_w
        sec.results["n_rows_without_width"] = n_none
        sec.results.update({"fs_hz": fs, "resolution_s": res, "rows": rows, "paper": list(PAPER_TABLE3)})
        from spall.plots.paper import plot_table3

        _figure(sec, folder, "table3_errors.png", plot_table3(rows, fs_hz=fs),
                "Table 3: T_AB error in samples with its 95 % interval, per width and condition; crosses: "
                "the paper's experiment against its simulation.", dpi=dpi)
        _rig_figures(figures, folder, records, kept, dpi=dpi)
    return sec


def _rig_figures(sec: _Section, folder: Path, records: dict, kept, *, dpi: int) -> None:
    """Fig. 8–9 (rig-rate records) and the pipeline's stages of one record."""
    from simulator import simulate_record
    from spall.dataset import simulate_kwargs_from_row
    from spall.plots.paper import plot_rig

    # one record per width > 1 mm, the measured-like condition first (noisy, with slip)
    by_width: dict[float, tuple] = {}
    for v in sorted(records.values(), key=lambda v: (float(v[0]["snr_db"]) == math.inf,
                                                      -float(v[0]["slip"]), int(v[0]["index"]))):
        if float(v[0]["width_mm"]) > 1:
            by_width.setdefault(float(v[0]["width_mm"]), v)
    items = []
    for _w, (m, rec, d) in sorted(by_width.items())[:3]:
        clean = simulate_record(**{**simulate_kwargs_from_row(m), "snr_db": None}).clean_signal
        truth = rec.truth or {}
        items.append({
            "label": f"L = {float(m['width_mm']):g} mm, {_condition(float(m['snr_db']), float(m['slip']))}, "
                     f"{float(m['fs_hz']):g} Hz",
            "signal": rec.signal, "clean": clean, "fs_hz": rec.fs_hz,
            "entries_s": truth.get("entries_s", []), "exits_s": truth.get("exits_s", []),
            "est_entries_s": [p["t_entry_s"] for p in d.get("passages", [])],
            "est_exits_s": [p["t_exit_s"] for p in d.get("passages", [])],
        })
    if items:
        _figure(sec, folder, "fig8_9_rig.png", plot_rig(items),
                "Fig. 8–9: rig-rate records (15,360 Hz, 8192 points) and one passage magnified: the record, "
                "its noise-free version, the true A and B (wide) and the diagnosis' A and B (dashed).",
                dpi=dpi)
    if kept is None:
        sec.blocks.append(Notice(text="No noisy 2 mm record in the Table 3 recipe: no stage figures.",
                                 kind="note"))
        return
    _stage_figures(sec, folder, kept, dpi=dpi)


def _stage_figures(sec: _Section, folder: Path, kept, *, dpi: int) -> None:
    """Kurtogram and squared-envelope spectrum from the stages the pipeline kept for one record."""
    from spall.plots.paper import plot_kurtogram, plot_ses

    m, _rec, diag = kept
    d = diag.to_dict()
    label = f"L = {float(m['width_mm']):g} mm, {_condition(float(m['snr_db']), float(m['slip']))}"
    band_sel = diag.stages.band
    if band_sel is None:
        sec.blocks.append(Notice(text="The pipeline kept no band-selection stage: no kurtogram figure."))
        return
    band = tuple(band_sel.band_hz)
    _figure(sec, folder, "kurtogram.png",
            plot_kurtogram(band_sel.kurtogram, band_hz=band, title=f"Fast kurtogram, {label}"),
            f"The fast kurtogram of the pre-whitened {label} record (Antoni 2007). Dotted: the band of "
            f"maximum kurtosis; red: the band the pipeline selected by the prominence of the fault "
            f"harmonics ({band_sel.method}, {band[0]:.0f}–{band[1]:.0f} Hz).", dpi=dpi)
    # the SES fault identification analysed (pre-whitened signal, selected band), as it kept it
    f_hz, ses = diag.stages.fault.ses_frequencies_hz, diag.stages.fault.ses
    _figure(sec, folder, "ses.png",
            plot_ses(f_hz, ses, fault_frequency_hz=d.get("fault_frequency_hz"),
                     expected_frequency_hz=d.get("expected_frequency_hz"),
                     title=f"Squared-envelope spectrum, {label}"),
            f"Squared-envelope spectrum of the pre-whitened signal in the selected band, {label}: found "
            f"{(d.get('fault_type') or 'none').replace('_', ' ')} at "
            f"{fmt_num(d.get('fault_frequency_hz'), digits=3)} Hz (triangles: its harmonics) against "
            f"the nominal BPFO {fmt_num(d.get('expected_frequency_hz'), digits=3)} Hz (dotted).", dpi=dpi)


# --------------------------------------------------------------------------------------------
# Section 4: accuracy
# --------------------------------------------------------------------------------------------
def section_accuracy(folder: Path, scratch: Path, *, recipe, embedded: bool, data_root: Path, workers,
                     dpi: int) -> _Section:
    """Accuracy over the dataset of ``recipe`` (``embedded``: the quick grid of this module)."""
    sec = _Section("accuracy", "4. Accuracy: width error against width and SNR")
    with _timed(sec):
        try:
            ds, gen = ensure_dataset(recipe, data_root, workers=workers)
            sec.results["recipe"] = _recipe_info(recipe, ds, gen)
        except SpallError as exc:
            sec.missing(_unavailable_reason(exc, "Generating the accuracy dataset"))
            return sec
        try:
            from spall.benchmark import run_benchmark

            bench = run_benchmark(ds, out_dir=scratch / "benchmark", workers=workers, force=True)
        except Exception as exc:  # another part's code: say so in the report, do not abort it
            sec.missing(_unavailable_reason(exc, "The benchmark (spall.benchmark.run_benchmark)"))
            return sec
        s = bench.summary
        if not s.get("n_diagnosed"):
            sec.missing("The benchmark ran but diagnosed none of its records: "
                        + "; ".join(s.get("failures", [])[:3]))
            return sec
        _accuracy_blocks(sec, s, recipe=recipe, ds=ds, quick=embedded)
        sec.results.update({"summary": _clean(s), "benchmark_s": bench.elapsed_s})
        from spall.plots.paper import plot_accuracy

        _figure(sec, folder, "accuracy.png", plot_accuracy(s.get("by_width_snr", [])),
                "Median |width error| against width (per SNR) and against SNR (per width); records judged "
                "below resolution have no error and are not drawn.", dpi=dpi)
    return sec


def _accuracy_blocks(sec: _Section, s: dict, *, recipe, ds, quick: bool) -> None:
    size = "a small embedded grid (`--quick`)" if quick else f"recipe `{recipe.name}`"
    sec.blocks.append(Para(text=(
        f"{s.get('n_records')} records from {size} in `{ds}`, diagnosed with `spall.benchmark.run_benchmark` "
        f"({s.get('n_failed', 0)} failed). Error = 100·(L̂ − L)/L; an interval covers when it contains L; "
        "“unresolvable” = reported as below resolution (no width, no error)."
    )))
    body = []
    for c in s.get("by_width_snr", []):
        body.append((f"{c['width_mm_true']:g}", _snr_label(c["snr_db"]), str(c["n"]), str(c["n_with_width"]),
                     fmt_num(c["median_abs_error_pct"], digits=2), fmt_num(c["p90_abs_error_pct"], digits=2),
                     fmt_pct(c["bias_pct"], digits=2), fmt_num(100 * c["coverage"], digits=0)
                     if c.get("coverage") is not None and math.isfinite(c["coverage"]) else "—",
                     fmt_num(100 * c["share_unresolvable"], digits=0)
                     if c.get("share_unresolvable") is not None and math.isfinite(c["share_unresolvable"])
                     else "—",
                     fmt_num(c.get("ml_median_abs_error_pct", math.nan), digits=2)))
    sec.blocks.append(Table(
        headers=("L (mm)", "SNR", "records", "with width", "median |err| (%)", "p90 |err| (%)", "bias (%)",
                 "coverage (%)", "unresolvable (%)", "learned baseline median |err| (%)"),
        rows=tuple(body), table_id="accuracy-width-snr",
        caption="By width and SNR (all speeds, slips, resonances)",
    ))
    res_rows = [(f"{c['resonance_hz']:g}", _snr_label(c["snr_db"]), str(c["n"]), str(c["n_with_width"]),
                 fmt_num(c["median_abs_error_pct"], digits=2), fmt_num(c["p90_abs_error_pct"], digits=2),
                 fmt_pct(c["bias_pct"], digits=2), _pct_or_dash(c.get("coverage")),
                 _pct_or_dash(c.get("share_unresolvable")),
                 fmt_num(c.get("ml_median_abs_error_pct", math.nan), digits=2))
                for c in s.get("by_resonance_snr", [])]
    if res_rows:
        sec.blocks.append(Table(
            headers=("resonance (Hz)", "SNR", "records", "with width", "median |err| (%)", "p90 |err| (%)",
                     "bias (%)", "coverage (%)", "unresolvable (%)", "learned baseline median |err| (%)"),
            rows=tuple(res_rows), table_id="accuracy-resonance-snr",
            caption="By resonance and SNR: the paper's out-of-band 15 kHz resonator against an in-band "
                    "3.5 kHz one (ringing bursts, as on real rigs)",
        ))
    ml = s.get("learned_baseline") or {}
    if ml.get("skipped"):
        sec.blocks.append(Para(text=f"Learned baseline not trained: {ml['skipped']}."))
    else:
        sec.blocks.append(Para(text=(
            f"The learned baseline (last column) is the literature's data-driven approach: "
            f"{ml.get('model', 'a regressor')} of {ml.get('target', 'the width')} from standard condition "
            f"indicators, scored out of fold ({ml.get('split', '')}, {ml.get('n_splits', '?')} folds) — it "
            "never sees a condition it is tested on."
        )))
    targets = s.get("targets", [])
    if targets:
        sec.blocks.append(Table(
            headers=("target (issue 3)", "resonance", "records", "value", "limit", "met"),
            rows=tuple((t["target"], "all" if t["resonance_hz"] is None else f"{t['resonance_hz']:g} Hz",
                        str(t["n"]), fmt_num(t["value"] * _scale(t), digits=2),
                        fmt_num(t["limit"] * _scale(t), digits=2),
                        "yes" if t["met"] else "**no**") for t in targets),
            table_id="accuracy-targets", caption="Targets (coverage in %)",
        ))
    if quick:
        sec.blocks.append(Notice(text=(
            "Quick report: one seed per cell of a small grid. The full report (`spall report` without "
            "`--quick`) uses datasets/benchmark.toml (~1,000 records)."
        )))


def _pct_or_dash(share) -> str:
    return "—" if share is None or not math.isfinite(share) else f"{100 * share:.0f}"


def _scale(target: dict) -> float:
    return 100.0 if target["statistic"] == "coverage" else 1.0


# --------------------------------------------------------------------------------------------
# Section 5: real data
# --------------------------------------------------------------------------------------------
def section_real(folder: Path, scratch: Path, *, real_data_dir, workers) -> _Section:
    sec = _Section("real", "5. Real data: CWRU and MFPT")
    with _timed(sec):
        try:
            from spall.benchmark import run_real_benchmark

            res = run_real_benchmark(data_dir=real_data_dir, out_dir=scratch / "real", workers=workers,
                                     force=True)
        except Exception as exc:  # another part's code: say so in the report, do not abort it
            sec.missing(_unavailable_reason(
                exc, "The real-data benchmark (spall.benchmark.run_real_benchmark)"))
            return sec
        failed = [e for e in res["files"] if e["status"] != "ok"]
        if len(failed) == len(res["files"]):
            sec.missing("The real-data benchmark ran but diagnosed none of the recordings: "
                        + "; ".join(sorted({e["message"] for e in failed})[:3]))
            return sec
        _real_blocks(sec, res)
        sec.results.update(_clean(res))
    return sec


def _real_blocks(sec: _Section, res: dict) -> None:
    sec.blocks.append(Para(text=(
        f"{res['n_files']} recordings from `{res['data_dir']}` (CWRU: SKF 6205-2RS with EDM outer-race pits, "
        "12 and 48 kHz, and the healthy baseline; MFPT: outer race at 7 loads, one inner-race control), "
        "diagnosed with `spall.benchmark.run_real_benchmark` using each file's documented rate and speed."
    )))
    body = []
    for e in res["files"]:
        body.append((e["name"], e["load"], f"{e['fs_hz']:g}", e["fault_type_true"],
                     fmt_num(e["width_mm_nominal"], digits=3) if e["width_mm_nominal"] else "—",
                     e.get("fault_type") or "—", fmt_num(e.get("expected_bpfo_hz"), digits=2),
                     fmt_num(e.get("fault_frequency_hz"), digits=2),
                     fmt_pct(e.get("bpfo_error_pct"), digits=2),
                     e.get("verdict", "—")))
    sec.blocks.append(Table(
        headers=("file", "load", "fs (Hz)", "true fault", "nominal size (mm)", "found", "BPFO expected (Hz)",
                 "measured (Hz)", "BPFO error (%)", "verdict"),
        rows=tuple(body), table_id="real-files", caption="Per recording",
    ))
    rows = []
    for name, b in res.get("by_dataset", {}).items():
        rows.append((name, str(b["n_files"]),
                     fmt_num(100 * b["detection_rate"], digits=0) if b["detection_rate"] is not None else "—",
                     fmt_num(100 * b["type_accuracy"], digits=0) if b["type_accuracy"] is not None else "—",
                     str(b["false_alarms"]), fmt_num(b["median_abs_bpfo_error_pct"], digits=3),
                     fmt_num(b["max_abs_bpfo_error_pct"], digits=3)))
    sec.blocks.append(Table(
        headers=("data set", "files", "detection (%)", "type correct (%)", "false alarms",
                 "median |BPFO error| (%)", "max |BPFO error| (%)"),
        rows=tuple(rows), table_id="real-summary", caption="By data set",
    ))
    sp = res.get("mfpt_width_spread", {})
    if sp.get("n_with_width"):
        sec.blocks.append(Para(text=(
            f"**MFPT width across the loads** (size undocumented, so only consistency can be judged): "
            f"{sp['n_with_width']} of {sp['n_files']} files give a width; median {sp['median_mm']:.3f} mm, "
            f"range {sp['min_mm']:.3f}–{sp['max_mm']:.3f} mm "
            f"({sp['range_pct_of_median']:.1f} % of the median)."
        )))
    else:
        sec.blocks.append(Para(text=f"**MFPT width across the loads**: no file gave a width ({sp})."))


# --------------------------------------------------------------------------------------------
# Section 6: provenance, and the whole report
# --------------------------------------------------------------------------------------------
def _provenance_section(prov: dict, timings: dict) -> _Section:
    sec = _Section("provenance", "6. Provenance")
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
        rows.append((f"recipe: {name}", f"`{r['name']}` ({r['path']}), master_seed {r['master_seed']}, "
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
    dpi: int = 80,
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
        Resolution of the PNG figures.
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
            rd = section_real(tmp, scratch, real_data_dir=real_data_dir, workers=workers)
        else:
            rd = _Section("real", "5. Real data: CWRU and MFPT")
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
        results = _clean({
            "kind": REPORT_KIND,
            "schema_version": SCHEMA_VERSION,
            "provenance": prov,
            **{s.sid: s.results for s in sections},
            "figures": sorted(p.name for p in tmp.glob("*.png")),
        })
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
        parts = []
        for name, b in (real.get("by_dataset") or {}).items():
            det, typ = b.get("detection_rate"), b.get("type_accuracy")
            det_txt = "—" if det is None else f"{100 * det:.0f} %"
            typ_txt = "—" if typ is None else f"{100 * typ:.0f} %"
            parts.append(f"{name.upper()}: {b['n_files']} files, faults detected {det_txt}, type correct "
                         f"{typ_txt}, {b['false_alarms']} false alarm(s)")
        head.append(Para(text="**Real data**: " + "; ".join(parts) + "."))
    head += [Notice(text=line, kind="missing") for line in lines]
    return head
