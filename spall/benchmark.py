"""Score the diagnosis on a generated dataset and on the real recordings.

:func:`run_benchmark` diagnoses every record of a dataset written by ``spall generate`` (in a
process pool), compares with the labels of its manifest and writes:

``results.csv``          one row per record: truth, diagnosis, errors, learned-baseline estimate
``summary_cells.csv``    one row per grid cell (all parameters except the seed)
``summary.json``         summaries by cell, by width × SNR, by SNR; issue-3 targets; the learned
                         baseline beside the physics-based estimate; timing
``summary.md``           the same for people
``error_vs_width.png``   |error| against width, one line per SNR (physics solid, learned dashed)
``error_vs_snr.png``     |error| against SNR, physics vs learned

Error of a width estimate: ``100·(L̂ − L)/L`` %. A record reported "below resolution" has no
error; it counts in ``share_unresolvable``. Coverage is the share of records with an interval whose
95 % interval contains the true width.

The learned baseline is the data-driven approach of the condition-monitoring literature: standard
condition indicators (RMS, kurtosis, crest/impulse/shape factors, skewness, band energies, envelope-
spectrum amplitudes at the first harmonics of BPFO) plus the known shaft speed, fed to a gradient-
boosting regressor of the width (scikit-learn ``HistGradientBoostingRegressor``). It is scored out of
fold with ``GroupKFold`` over grid cells, so no condition is ever seen in both training and test (all
seeds of a cell stay together; a record is never split into windows).

:func:`run_real_benchmark` does the diagnosis on the CWRU/MFPT recordings of
:mod:`spall.realdata`: detection and fault type per file, BPFO error, width or resolution
verdict, and the spread of the MFPT width across its 7 loads.
"""

from __future__ import annotations

import csv
import io
import json
import logging
import math
import time
import warnings
from collections import defaultdict
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from diagnostics.indicators import FEATURES, condition_indicators
from spall.benchmark_honesty import honesty_markdown, honesty_metrics
from spall.dataset import read_manifest
from spall.parallel import default_workers, run_pool
from spall_core import __version__
from spall_core.errors import InputFileError, SpallError
from spall_core.jsonsafe import json_safe
from spall_io.fileio import check_writable, write_text_atomic

__all__ = [
    "BenchmarkResult",
    "learned_baseline",
    "run_benchmark",
    "score_record",
    "summarize",
]

logger = logging.getLogger(__name__)

_DIAG_OUTPUTS = (
    "results.csv",
    "summary_cells.csv",
    "summary.json",
    "summary.md",
    "error_vs_width.png",
    "error_vs_snr.png",
)


# --------------------------------------------------------------------------------------------
# One record (runs in a worker)
# --------------------------------------------------------------------------------------------
def _diagnose_file(task: dict) -> dict:
    """Load one file, diagnose it, compute its indicators; never raises for a bad record."""
    from diagnostics.pipeline import diagnose
    from spall_core.bearing import get_bearing
    from spall_io.reading import load_recording

    row = {"id": task["id"], "status": "ok", "message": "", "warnings": ""}
    t0 = time.perf_counter()
    # the pipeline logs its decisions per record; keep them in the row (the "warnings" column) rather
    # than interleaving a thousand records' messages on stderr
    capture = _Capture()
    diag_logger = logging.getLogger("diagnostics")
    old_propagate = diag_logger.propagate
    diag_logger.addHandler(capture)
    diag_logger.propagate = False
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            rec = load_recording(task["path"], **task.get("load_kwargs", {}))
            bearing = rec.bearing if rec.bearing is not None else get_bearing(task["bearing"])
            speed = rec.shaft_speed_hz if rec.shaft_speed_hz is not None else task["shaft_speed_hz"]
            t1 = time.perf_counter()
            diag = diagnose(rec.signal, rec.fs_hz, shaft_speed_hz=speed, bearing=bearing)
            row["diagnose_s"] = time.perf_counter() - t1
            row["diagnosis"] = diag.to_dict()
            if task.get("features", True):
                row["features"] = condition_indicators(
                    rec.signal, rec.fs_hz, bpfo_hz=float(bearing.bpfo_hz(speed)), shaft_speed_hz=speed
                )
        row["warnings"] = "; ".join(sorted({str(w.message) for w in caught} | set(capture.messages)))
    except SpallError as exc:
        row.update(status="error", message=f"{type(exc).__name__}: {exc}")
    except Exception as exc:  # a bug in the pipeline: report it per record, keep the benchmark going
        row.update(status="crash", message=f"{type(exc).__name__}: {exc}")
        logger.debug("record %s crashed", task["id"], exc_info=True)
    finally:
        diag_logger.removeHandler(capture)
        diag_logger.propagate = old_propagate
    row["time_s"] = time.perf_counter() - t0
    return row


class _Capture(logging.Handler):
    """Collects the messages of WARNING and above."""

    def __init__(self):
        super().__init__(level=logging.WARNING)
        self.messages: list[str] = []

    def emit(self, record):
        self.messages.append(record.getMessage())


def _run(tasks: list[dict], *, workers: int, progress) -> dict[str, dict]:
    out = {}
    if progress is not None:
        progress(0, len(tasks))
    if workers == 1 or len(tasks) <= 1:
        batches = ([_diagnose_file(t)] for t in tasks)
    else:
        batches = run_pool(
            _diagnose_file,
            tasks,
            workers=min(workers, len(tasks)),
            preload=("diagnostics", "spall.benchmark"),
        )
    for batch in batches:
        for row in batch:
            out[row["id"]] = row
        if progress is not None:
            progress(len(out), len(tasks))
    return out


# --------------------------------------------------------------------------------------------
# Scoring
# --------------------------------------------------------------------------------------------
def _num(v) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def score_record(truth: Mapping, diag_row: Mapping) -> dict:
    """One results row: the record's truth (manifest columns) beside its diagnosis and errors."""
    width_true_mm = float(truth["width_mm"])
    out = {
        "id": truth["id"],
        "cell": int(truth["cell"]),
        "bearing": truth["bearing"],
        "width_mm_true": width_true_mm,
        "snr_db": float(truth["snr_db"]),
        "slip": float(truth["slip"]),
        "rpm": float(truth["rpm"]),
        "resonance_hz": float(truth["resonance_hz"]),
        "fs_hz": float(truth["fs_hz"]),
        "fault_type_true": truth["fault_type"],
        "t_ab_s_true": float(truth["t_ab_s"]),
        "t_ab_samples_true": float(truth["t_ab_samples"]),
        "bpfo_hz_true": float(truth["bpfo_hz"]),
        "status": diag_row.get("status", "missing"),
        "message": diag_row.get("message", ""),
        "warnings": diag_row.get("warnings", ""),
        "time_s": _num(diag_row.get("time_s")),
    }
    d = diag_row.get("diagnosis") or {}
    band = d.get("band_hz") or [None, None]
    t_ci = d.get("t_ab_ci_s") or [None, None]
    w_ci = d.get("width_ci_mm") or [None, None]
    width = _num(d.get("width_mm"))
    lo, hi = _num(w_ci[0]), _num(w_ci[1])
    resolvable = bool(d.get("resolvable")) if d else False
    fault = d.get("fault_type", "") if d else ""
    ff = _num(d.get("fault_frequency_hz"))
    out.update(
        {
            "fault_type": fault,
            "type_correct": (fault == truth["fault_type"]) if d else False,
            "fault_frequency_hz": ff,
            "bpfo_error_pct": 100 * (ff - out["bpfo_hz_true"]) / out["bpfo_hz_true"]
            if fault == "outer_race"
            else math.nan,
            "band_lo_hz": _num(band[0]),
            "band_hi_hz": _num(band[1]),
            "n_passages": _num(d.get("n_passages")),
            "t_ab_s": _num(d.get("t_ab_s")),
            "t_ab_lo_s": _num(t_ci[0]),
            "t_ab_hi_s": _num(t_ci[1]),
            "width_mm": width,
            "width_lo_mm": lo,
            "width_hi_mm": hi,
            "resolvable": resolvable,
            "min_resolvable_width_mm": _num(d.get("min_resolvable_width_mm")),
            "width_upper_bound_mm": _num(d.get("width_upper_bound_mm")),
            "fault_statistic": _num(d.get("fault_statistic")),
            "fault_p_value": _num(d.get("fault_p_value")),
        }
    )
    if width_true_mm > 0 and math.isfinite(width):
        err = 100.0 * (width - width_true_mm) / width_true_mm
        out["error_pct"], out["abs_error_pct"] = err, abs(err)
        out["covered"] = (lo <= width_true_mm <= hi) if math.isfinite(lo) and math.isfinite(hi) else math.nan
    else:
        out["error_pct"] = out["abs_error_pct"] = out["covered"] = math.nan
    return out


def _stats(rows: list[dict], prefix: str = "") -> dict:
    """Median / 90th-percentile |error| %, bias (median signed error), coverage, shares."""
    err = np.array([r[f"{prefix}error_pct"] for r in rows], dtype=float)
    err = err[np.isfinite(err)]
    out = {
        "n": len(rows),
        "n_with_width": int(err.size),
        "median_abs_error_pct": float(np.median(np.abs(err))) if err.size else math.nan,
        "p90_abs_error_pct": float(np.percentile(np.abs(err), 90)) if err.size else math.nan,
        "bias_pct": float(np.median(err)) if err.size else math.nan,
    }
    if not prefix:
        cov = np.array([r["covered"] for r in rows], dtype=float)
        cov = cov[np.isfinite(cov)]
        diagnosed = [r for r in rows if r["status"] == "ok"]
        out.update(
            {
                "coverage": float(cov.mean()) if cov.size else math.nan,
                "share_unresolvable": (sum(not r["resolvable"] for r in diagnosed) / len(diagnosed))
                if diagnosed
                else math.nan,
                "fault_type_accuracy": (sum(r["type_correct"] for r in rows) / len(rows))
                if rows
                else math.nan,
                "share_failed": sum(r["status"] != "ok" for r in rows) / len(rows) if rows else math.nan,
            }
        )
    return out


def summarize(rows: Iterable[dict], *, by: tuple[str, ...]) -> list[dict]:
    """Group results rows by the columns ``by`` and give :func:`_stats` of each group (physics and
    learned baseline), sorted by the group keys (SNR from noise-free down, the others ascending)."""
    groups: dict[tuple, list[dict]] = defaultdict(list)
    for r in rows:
        groups[tuple(r[k] for k in by)].append(r)
    out = []

    def order(key):
        return tuple(-v if name == "snr_db" else v for name, v in zip(by, key, strict=True))

    for key in sorted(groups, key=order):
        g = groups[key]
        entry = dict(zip(by, key, strict=True))
        entry.update(_stats(g))
        for prefix in ("ml_", "ml_unseen_"):
            if f"{prefix}error_pct" in g[0]:
                entry.update({f"{prefix}{k}": v for k, v in _stats(g, prefix).items() if k != "n"})
        out.append(entry)
    return out


# --------------------------------------------------------------------------------------------
# Learned baseline
# --------------------------------------------------------------------------------------------
def learned_baseline(
    features: np.ndarray,
    width_mm: np.ndarray,
    groups: np.ndarray,
    *,
    n_splits: int | None = 5,
    split_name: str = "GroupKFold by grid cell",
    seed: int = 0,
) -> tuple[np.ndarray, dict]:
    """Out-of-fold width predictions of a gradient-boosting regressor on condition indicators.

    Parameters
    ----------
    features : (n, k) array
        :func:`condition_indicators` per record (columns of :data:`FEATURES`).
    width_mm : (n,) array
        True widths (> 0).
    groups : (n,) array
        Record group (grid cell): a group is never split across training and test.
    n_splits : int or None
        Folds of ``GroupKFold`` (fewer if there are fewer groups); None = leave one group out.
    split_name : str
        How the groups were formed, for the report.

    Returns
    -------
    predictions : (n,) array of mm (NaN if the baseline could not be trained)
    info : dict
        model, folds, feature importances (permutation-free: impurity-free models have none, so the
        correlation of each feature with the width is given instead).
    """
    from sklearn.ensemble import HistGradientBoostingRegressor
    from sklearn.model_selection import GroupKFold
    from threadpoolctl import threadpool_limits  # a scikit-learn dependency

    n = len(width_mm)
    pred = np.full(n, math.nan)
    n_groups = len(set(groups.tolist()))
    info = {
        "model": "HistGradientBoostingRegressor(max_iter=200, learning_rate=0.1, min_samples_leaf=10)",
        "target": "log(width_mm)",
        "split": split_name,
        "n_records": int(n),
        "n_groups": n_groups,
        "features": list(FEATURES),
    }
    if n_groups < 2 or n < 10:
        info["skipped"] = f"needs >= 2 record groups and >= 10 records (got {n_groups} groups, {n} records)"
        return pred, info
    k = n_groups if n_splits is None else min(n_splits, n_groups)
    info["n_splits"] = k
    x = np.log1p(np.abs(features)) * np.sign(features)  # tame heavy-tailed amplitudes, keep signs
    y = np.log(width_mm)
    # one OpenMP thread: on a shared 2-core machine the default spin-waiting threads made one
    # 700-record fit take 30 s instead of 1 s
    with threadpool_limits(limits=1):
        for train, test in GroupKFold(n_splits=k).split(x, y, groups):
            model = HistGradientBoostingRegressor(
                max_iter=200, learning_rate=0.1, min_samples_leaf=10, random_state=seed
            )
            model.fit(x[train], y[train])
            pred[test] = np.exp(model.predict(x[test]))
    info["feature_correlation_with_log_width"] = {
        name: float(np.corrcoef(x[:, j], y)[0, 1]) if np.std(x[:, j]) > 0 else 0.0
        for j, name in enumerate(FEATURES)
    }
    return pred, info


# --------------------------------------------------------------------------------------------
# Benchmark on a generated dataset
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class BenchmarkResult:
    """Where the outputs went and the headline numbers."""

    out_dir: str
    n_records: int
    n_diagnosed: int
    elapsed_s: float
    records_per_s: float
    median_diagnose_s: float
    files: tuple[str, ...]
    summary: Mapping

    def to_dict(self) -> dict:
        return {
            "out_dir": self.out_dir,
            "n_records": self.n_records,
            "n_diagnosed": self.n_diagnosed,
            "elapsed_s": self.elapsed_s,
            "records_per_s": self.records_per_s,
            "median_diagnose_s": self.median_diagnose_s,
            "files": list(self.files),
        }


#: issue-3 accuracy targets: (label, selection, statistic, limit)
TARGETS = (
    (
        "noise-free, L >= 1 mm: median |error| <= 1 %",
        lambda r: r["snr_db"] == math.inf and r["width_mm_true"] >= 1,
        "median_abs_error_pct",
        1.0,
    ),
    (
        "SNR 0 dB, 1 % slip, L 2-5 mm: median |error| <= 2 %",
        lambda r: r["snr_db"] == 0 and r["slip"] == 0.01 and 2 <= r["width_mm_true"] <= 5,
        "median_abs_error_pct",
        2.0,
    ),
    ("L = 0.5 mm: median |error| <= 10 %", lambda r: r["width_mm_true"] == 0.5, "median_abs_error_pct", 10.0),
    ("95 % interval coverage >= 90 %", lambda r: r["width_mm_true"] > 0, "coverage", 0.90),
)


def _targets(rows: list[dict]) -> list[dict]:
    out = []
    resonances = sorted({r["resonance_hz"] for r in rows})
    for label, select, stat, limit in TARGETS:
        for res in [None, *resonances] if len(resonances) > 1 else [None]:
            sel = [r for r in rows if select(r) and (res is None or r["resonance_hz"] == res)]
            if not sel:
                continue
            st = _stats(sel)
            value = st[stat]
            ok = (value >= limit) if stat == "coverage" else (value <= limit)
            out.append(
                {
                    "target": label,
                    "resonance_hz": res,
                    "n": len(sel),
                    "n_with_width": st["n_with_width"],
                    "share_unresolvable": st["share_unresolvable"],
                    "statistic": stat,
                    "value": value,
                    "limit": limit,
                    "met": bool(ok) if math.isfinite(value) else False,
                }
            )
    return out


def _csv_text(rows: list[dict], columns: list[str]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in rows:
        w.writerow(
            [
                ""
                if (isinstance(v, float) and math.isnan(v))
                else ("inf" if v == math.inf else repr(v) if isinstance(v, float) else v)
                for v in (r.get(c, "") for c in columns)
            ]
        )
    return buf.getvalue()


def _check_outputs(out: Path, names, *, force: bool) -> None:
    for name in names:
        check_writable(out / name, force=force)


def run_benchmark(
    dataset_dir,
    *,
    out_dir=None,
    workers: int | None = None,
    force: bool = False,
    progress: Callable[[int, int], None] | None = None,
    baseline: bool = True,
) -> BenchmarkResult:
    """Diagnose every record of a generated dataset and score it against the labels.

    Parameters
    ----------
    dataset_dir : path
        A folder written by ``spall generate`` (manifest.csv, records/).
    out_dir : path, optional
        Where the outputs go (default ``dataset_dir/benchmark``); existing outputs are refused
        unless ``force``.
    workers : int >= 1, optional
        Processes (default: all CPUs).
    baseline : bool
        Also train and score the learned baseline.
    """
    t0 = time.perf_counter()
    ds = Path(dataset_dir)
    manifest = read_manifest(ds)
    if not manifest:
        raise InputFileError(
            "manifest.csv lists no records; generate the dataset first", path=ds / "manifest.csv"
        )
    out = Path(out_dir) if out_dir is not None else ds / "benchmark"
    _check_outputs(out, _DIAG_OUTPUTS, force=force)
    tasks = [
        {
            "id": m["id"],
            "path": str(ds / m["file"]),
            "bearing": m["bearing"],
            "shaft_speed_hz": float(m["shaft_speed_hz"]),
        }
        for m in manifest
    ]
    n_workers = workers or default_workers()
    t_diag = time.perf_counter()
    diag = _run(tasks, workers=n_workers, progress=progress)
    elapsed_diag = time.perf_counter() - t_diag
    rows = [score_record(m, diag.get(m["id"], {})) for m in manifest]
    feats = {i: diag[i]["features"] for i in diag if "features" in diag[i]}

    logger.info("diagnosed %d records in %.1f s", len(tasks), elapsed_diag)
    t_ml = time.perf_counter()
    ml_info = {"skipped": "disabled"}
    if baseline:
        faulty = [j for j, r in enumerate(rows) if r["width_mm_true"] > 0 and r["id"] in feats]
        x = np.array([[feats[rows[j]["id"]][f] for f in FEATURES] for j in faulty], dtype=float).reshape(
            -1, len(FEATURES)
        )
        y = np.array([rows[j]["width_mm_true"] for j in faulty], dtype=float)
        g = np.array([rows[j]["cell"] for j in faulty])
        pred, ml_info = learned_baseline(x, y, g)
        # the grid has few distinct widths, so every test width was also seen in training; the
        # honest sizing test holds each width out entirely (the model must interpolate)
        pred_unseen, unseen_info = learned_baseline(x, y, y, n_splits=None, split_name="leave one width out")
        ml_info["unseen_width"] = unseen_info
        for prefix, values in (("ml_", pred), ("ml_unseen_", pred_unseen)):
            for r in rows:
                r[f"{prefix}width_mm"] = r[f"{prefix}error_pct"] = r[f"{prefix}abs_error_pct"] = math.nan
            for j, p in zip(faulty, values, strict=True):
                r = rows[j]
                r[f"{prefix}width_mm"] = float(p)
                if math.isfinite(p):
                    r[f"{prefix}error_pct"] = 100.0 * (p - r["width_mm_true"]) / r["width_mm_true"]
                    r[f"{prefix}abs_error_pct"] = abs(r[f"{prefix}error_pct"])

    elapsed_ml = time.perf_counter() - t_ml
    logger.info("learned baseline in %.1f s", elapsed_ml)
    faulty_rows = [r for r in rows if r["width_mm_true"] > 0]
    by_cell = summarize(faulty_rows, by=("cell", "width_mm_true", "snr_db", "slip", "rpm", "resonance_hz"))
    by_ws = summarize(faulty_rows, by=("width_mm_true", "snr_db"))
    by_snr = summarize(faulty_rows, by=("snr_db",))
    by_res_snr = summarize(faulty_rows, by=("resonance_hz", "snr_db"))
    overall = summarize([dict(r, all="all") for r in faulty_rows], by=("all",))
    healthy = [r for r in rows if r["width_mm_true"] == 0]
    times = np.array([diag[i].get("diagnose_s", math.nan) for i in diag], dtype=float)
    times = times[np.isfinite(times)]
    comparison = _comparison(by_ws) if baseline and "skipped" not in ml_info else []
    summary = {
        "spall_version": __version__,
        "dataset": str(ds.resolve()),
        "n_records": len(rows),
        "n_diagnosed": sum(r["status"] == "ok" for r in rows),
        "n_failed": sum(r["status"] != "ok" for r in rows),
        "failures": sorted({r["message"] for r in rows if r["status"] != "ok"})[:20],
        "healthy": {
            "n": len(healthy),
            "false_alarm_rate": (sum(r["fault_type"] not in ("none", "") for r in healthy) / len(healthy))
            if healthy
            else None,
        },
        "overall": overall[0] if overall else {},
        "by_snr": by_snr,
        "by_resonance_snr": by_res_snr,
        "by_width_snr": by_ws,
        "targets": _targets(faulty_rows),
        "honesty": honesty_metrics(rows),
        "learned_baseline": ml_info,
        "comparison": comparison,
        "timing": {
            "workers": n_workers,
            "diagnosis_wall_s": elapsed_diag,
            "learned_baseline_s": elapsed_ml,
            "records_per_s": len(tasks) / elapsed_diag if elapsed_diag > 0 else None,
            "median_diagnose_s": float(np.median(times)) if times.size else None,
        },
    }

    out.mkdir(parents=True, exist_ok=True)
    columns = list(rows[0].keys())
    write_text_atomic(out / "results.csv", _csv_text(rows, columns))
    write_text_atomic(
        out / "summary_cells.csv", _csv_text(by_cell, list(by_cell[0].keys())) if by_cell else ""
    )
    write_text_atomic(out / "summary.json", json.dumps(json_safe(summary), indent=2) + "\n")
    write_text_atomic(out / "summary.md", _markdown(summary) + honesty_markdown(summary["honesty"]))
    from spall.plots.benchmark import plot_error_vs_snr, plot_error_vs_width, save_figure

    save_figure(plot_error_vs_width(by_ws), out / "error_vs_width.png")
    save_figure(plot_error_vs_snr(by_res_snr), out / "error_vs_snr.png")
    elapsed = time.perf_counter() - t0
    logger.info("benchmark of %s done in %.1f s", ds, elapsed)
    return BenchmarkResult(
        out_dir=str(out),
        n_records=len(rows),
        n_diagnosed=summary["n_diagnosed"],
        elapsed_s=elapsed,
        records_per_s=len(rows) / elapsed_diag if elapsed_diag else math.inf,
        median_diagnose_s=summary["timing"]["median_diagnose_s"] or math.nan,
        files=tuple(str(out / n) for n in _DIAG_OUTPUTS),
        summary=summary,
    )


def _comparison(by_ws: list[dict]) -> list[dict]:
    """Per width × SNR: which estimate has the smaller median |error| (physics only where resolvable)."""
    out = []
    for c in by_ws:
        p, m = c["median_abs_error_pct"], c.get("ml_median_abs_error_pct", math.nan)
        u = c.get("ml_unseen_median_abs_error_pct", math.nan)
        if math.isfinite(p) and math.isfinite(m):
            winner = "physics" if p < m else "learned"
        elif math.isfinite(m):
            winner = "learned (physics: no width)"
        elif math.isfinite(p):
            winner = "physics"
        else:
            winner = "none"
        out.append(
            {
                "width_mm_true": c["width_mm_true"],
                "snr_db": c["snr_db"],
                "physics_median_abs_error_pct": p,
                "physics_share_unresolvable": c["share_unresolvable"],
                "learned_median_abs_error_pct": m,
                "learned_unseen_width_median_abs_error_pct": u,
                "winner": winner,
                "winner_unseen_width": (
                    "physics" if not math.isfinite(u) or (math.isfinite(p) and p < u) else "learned"
                )
                if math.isfinite(p) or math.isfinite(u)
                else "none",
            }
        )
    return out


def _f(v, fmt="{:.2f}") -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "–"
    if v == math.inf or v == "inf":
        return "∞"
    return fmt.format(v)


def _markdown(s: dict) -> str:
    lines = [
        f"# Benchmark of the diagnosis — `{s['dataset']}`",
        "",
        f"spall {s['spall_version']}; {s['n_records']} records, {s['n_diagnosed']} diagnosed, "
        f"{s['n_failed']} failed.",
        "",
    ]
    if s["failures"]:
        lines += ["Failures (distinct messages):", *[f"- {m}" for m in s["failures"]], ""]
    o = s["overall"]
    if o:
        lines += [
            f"Overall (faulty records): median |error| {_f(o['median_abs_error_pct'])} %, p90 "
            f"{_f(o['p90_abs_error_pct'])} %, bias {_f(o['bias_pct'])} %, coverage {_f(o['coverage'])}, "
            f"unresolvable {_f(o['share_unresolvable'])}, "
            f"fault-type accuracy {_f(o['fault_type_accuracy'])}.",
            "",
        ]
    if s["healthy"]["n"]:
        lines += [
            f"Healthy records: {s['healthy']['n']}, false-alarm rate {_f(s['healthy']['false_alarm_rate'])}.",
            "",
        ]
    lines += [
        "## Targets (issue 3)",
        "",
        "| target | resonance | n | n with width | value | limit | met |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for t in s["targets"]:
        lines.append(
            f"| {t['target']} | {_f(t['resonance_hz'], '{:g} Hz') if t['resonance_hz'] else 'all'} | "
            f"{t['n']} | {t['n_with_width']} | {_f(t['value'], '{:.3g}')} | {t['limit']:g} | "
            f"{'yes' if t['met'] else 'NO'} |"
        )
    lines += [
        "",
        "## By SNR and resonance",
        "",
        "| resonance | SNR dB | n | median abs err % | p90 % | bias % | coverage | unresolvable | type acc. |"
        " learned (cell split) median % | learned (unseen width) median % |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for c in s["by_resonance_snr"]:
        lines.append(
            f"| {c['resonance_hz']:g} | {_f(c['snr_db'], '{:g}')} | {c['n']} | "
            f"{_f(c['median_abs_error_pct'])} | {_f(c['p90_abs_error_pct'])} | {_f(c['bias_pct'])} | "
            f"{_f(c['coverage'])} | {_f(c['share_unresolvable'])} | {_f(c['fault_type_accuracy'])} | "
            f"{_f(c.get('ml_median_abs_error_pct'))} | {_f(c.get('ml_unseen_median_abs_error_pct'))} |"
        )
    lines += [
        "",
        "## By width and SNR: physics-based vs learned baseline",
        "",
        "Learned (cell split): GroupKFold over grid cells — the test width was seen in training at other "
        "conditions. Learned (unseen width): that width held out entirely.",
        "",
        "| width mm | SNR dB | physics median abs err % | unresolvable | learned, cell split % | winner | "
        "learned, unseen width % | winner |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for c in s["comparison"]:
        lines.append(
            f"| {c['width_mm_true']:g} | {_f(c['snr_db'], '{:g}')} | {_f(c['physics_median_abs_error_pct'])}"
            f" | {_f(c['physics_share_unresolvable'])} | {_f(c['learned_median_abs_error_pct'])} | "
            f"{c['winner']} | {_f(c['learned_unseen_width_median_abs_error_pct'])} | "
            f"{c['winner_unseen_width']} |"
        )
    ml = s["learned_baseline"]
    lines += ["", "## Learned baseline", ""]
    if "skipped" in ml:
        lines.append(f"Not trained: {ml['skipped']}.")
    else:
        lines.append(
            f"{ml['model']} on {len(ml['features'])} condition indicators, target {ml['target']}, "
            f"{ml['split']} ({ml['n_splits']} folds, {ml['n_groups']} groups, {ml['n_records']} records); "
            "every estimate is out of fold. Also scored leaving each width out entirely "
            f"({ml['unseen_width'].get('n_splits', '–')} folds)."
        )
    t = s["timing"]
    lines += [
        "",
        "## Timing",
        "",
        f"{t['workers']} workers, diagnosis wall time {_f(t['diagnosis_wall_s'])} s "
        f"({_f(t['records_per_s'])} records/s), median in-process diagnosis "
        f"{_f(t['median_diagnose_s'], '{:.3f}')} s per record.",
        "",
    ]
    return "\n".join(lines)


def save_json_atomic(path, obj) -> Path:
    """Strict JSON (NaN -> null) written atomically."""
    return write_text_atomic(path, json.dumps(json_safe(obj), indent=2) + "\n")
