"""The diagnosis on the real CWRU and MFPT recordings (``spall benchmark --real``).

Each file of the built-in manifest (:mod:`spall.realdata`) is checked against its sha256, diagnosed
with its documented rate, speed and bearing, and compared with its documented fault; the MFPT
outer-race files also give the spread of the width across their loads.
"""

from __future__ import annotations

import json
import logging
import math
import time
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np

from spall.benchmark import _check_outputs, _f, _num, _run
from spall.parallel import default_workers
from spall_core import __version__
from spall_core.errors import InputFileError
from spall_core.jsonsafe import json_safe
from spall_io.fileio import sha256_file, write_text_atomic

__all__ = ["run_real_benchmark"]

logger = logging.getLogger(__name__)

_REAL_OUTPUTS = ("real_results.json", "real_summary.md")


def run_real_benchmark(
    *,
    data_dir=None,
    out_dir,
    workers: int | None = None,
    force: bool = False,
    progress: Callable[[int, int], None] | None = None,
    names: Iterable[str] | None = None,
) -> dict:
    """Diagnose the CWRU and MFPT recordings of :mod:`spall.realdata` and write
    ``real_results.json`` and ``real_summary.md`` in ``out_dir``. Returns the results dict.

    ``names`` restricts the run to those recordings (:attr:`RealRecording.name`)."""
    from spall.realdata import data_dir as resolve_data_dir
    from spall.realdata import find_recordings

    t0 = time.perf_counter()
    root = resolve_data_dir(data_dir)
    found = find_recordings(root)
    if names is not None:
        wanted = set(names)
        unknown = wanted - {r.name for r, _ in found}
        if unknown:
            raise InputFileError(f"recordings {sorted(unknown)} are not in the built-in manifest", path=root)
        found = [(r, p) for r, p in found if r.name in wanted]
    out = Path(out_dir)
    _check_outputs(out, _REAL_OUTPUTS, force=force)
    tasks = []
    for r, path in found:
        kw = {"fs": r.fs_hz, "shaft_speed_hz": r.shaft_speed_hz, "bearing": r.bearing}
        if r.column is not None:
            kw["column"] = r.column
        tasks.append(
            {
                "id": r.name,
                "path": str(path),
                "load_kwargs": kw,
                "bearing": r.bearing,
                "shaft_speed_hz": r.shaft_speed_hz,
                "features": False,
            }
        )
    diag = _run(tasks, workers=workers or default_workers(), progress=progress)
    files = []
    for r, path in found:
        d = diag.get(r.name, {})
        dd = d.get("diagnosis") or {}
        fault = dd.get("fault_type")
        ff = _num(dd.get("fault_frequency_hz"))
        width = _num(dd.get("width_mm"))
        entry = {
            "name": r.name,
            "file": r.path,
            "dataset": r.dataset,
            "load": r.load,
            "fs_hz": r.fs_hz,
            "shaft_speed_hz": r.shaft_speed_hz,
            "shaft_speed_source": r.speed_source,
            "fs_source": r.fs_source,
            "extent_deg": r.extent_deg,
            "fault_type_true": r.fault_type,
            "width_mm_nominal": None if r.width_m is None else r.width_m * 1e3,
            "sha256_ok": sha256_file(path) == r.sha256,
            "status": d.get("status", "missing"),
            "message": d.get("message", ""),
            "warnings": d.get("warnings", ""),
            "fault_type": fault,
            "detected": fault not in (None, "none"),
            "type_correct": fault == r.fault_type,
            "fault_frequency_hz": ff,
            "expected_bpfo_hz": r.expected_bpfo_hz,
            "bpfo_error_pct": (100 * (ff - r.expected_bpfo_hz) / r.expected_bpfo_hz)
            if r.expected_bpfo_hz and fault == "outer_race" and math.isfinite(ff)
            else None,
            "resolvable": dd.get("resolvable"),
            "width_mm": width,
            "width_ci_mm": dd.get("width_ci_mm"),
            "min_resolvable_width_mm": dd.get("min_resolvable_width_mm"),
            "width_upper_bound_mm": dd.get("width_upper_bound_mm"),
            "t_ab_s": dd.get("t_ab_s"),
            "n_passages": dd.get("n_passages"),
            "band_hz": dd.get("band_hz"),
            "time_s": d.get("time_s"),
        }
        if entry["width_mm_nominal"] and math.isfinite(width):
            entry["width_error_pct"] = 100 * (width - entry["width_mm_nominal"]) / entry["width_mm_nominal"]
        if fault == "outer_race" and not math.isfinite(width):
            entry["verdict"] = f"outer race, {dd.get('verdict', 'no width')}"
        elif fault == "outer_race":
            entry["verdict"] = f"outer race, L = {width:.3g} mm"
        elif entry["status"] != "ok":
            entry["verdict"] = f"error: {entry['message']}"
        else:
            entry["verdict"] = (
                "no fault found"
                if fault in (None, "none")
                else f"{fault.replace('_', ' ')} fault, no outer-race width"
            )
        files.append(entry)
    mfpt = [e for e in files if e["dataset"] == "mfpt" and e["fault_type_true"] == "outer_race"]
    widths = np.array(
        [e["width_mm"] for e in mfpt if e["width_mm"] is not None and math.isfinite(e["width_mm"])]
    )
    spread = {"n_files": len(mfpt), "n_with_width": int(widths.size)}
    if widths.size:
        med = float(np.median(widths))
        spread.update(
            {
                "median_mm": med,
                "min_mm": float(widths.min()),
                "max_mm": float(widths.max()),
                "range_pct_of_median": 100 * float(widths.max() - widths.min()) / med,
                "cv_pct": 100 * float(widths.std(ddof=1)) / float(widths.mean()) if widths.size > 1 else None,
            }
        )
    by_set = {}
    for name in dict.fromkeys(e["dataset"] for e in files):
        sel = [e for e in files if e["dataset"] == name]
        faulty = [e for e in sel if e["fault_type_true"] != "none"]
        healthy = [e for e in sel if e["fault_type_true"] == "none"]
        bpfo = [abs(e["bpfo_error_pct"]) for e in sel if e["bpfo_error_pct"] is not None]
        by_set[name] = {
            "n_files": len(sel),
            "detection_rate": sum(e["detected"] for e in faulty) / len(faulty) if faulty else None,
            "type_accuracy": sum(e["type_correct"] for e in sel) / len(sel) if sel else None,
            "false_alarms": sum(e["detected"] for e in healthy),
            "median_abs_bpfo_error_pct": float(np.median(bpfo)) if bpfo else None,
            "max_abs_bpfo_error_pct": float(np.max(bpfo)) if bpfo else None,
        }
    result = {
        "spall_version": __version__,
        "data_dir": str(root),
        "n_files": len(files),
        "files": files,
        "by_dataset": by_set,
        "mfpt_width_spread": spread,
        "elapsed_s": time.perf_counter() - t0,
    }
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / "real_results.json", json.dumps(json_safe(result), indent=2) + "\n")
    write_text_atomic(out / "real_summary.md", _real_markdown(result))
    return result


def _real_markdown(res: dict) -> str:
    lines = [
        "# Diagnosis on the real recordings",
        "",
        f"spall {res['spall_version']}, data from `{res['data_dir']}`.",
        "",
        "| file | load | true fault | found | fault Hz | BPFO err % | verdict | sha256 |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for e in res["files"]:
        lines.append(
            f"| {e['file']} | {e['load']} | {e['fault_type_true']} | {e['fault_type'] or '–'} | "
            f"{_f(e['fault_frequency_hz'])} | {_f(e['bpfo_error_pct'])} | {e['verdict']} | "
            f"{'ok' if e['sha256_ok'] else 'MISMATCH'} |"
        )
    lines += [
        "",
        "| dataset | files | detection rate | type accuracy | false alarms | median abs BPFO err % |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for name, b in res["by_dataset"].items():
        lines.append(
            f"| {name} | {b['n_files']} | {_f(b['detection_rate'])} | {_f(b['type_accuracy'])} | "
            f"{b['false_alarms']} | {_f(b['median_abs_bpfo_error_pct'])} |"
        )
    sp = res["mfpt_width_spread"]
    lines += ["", "## MFPT: width across the 7 loads (size undocumented: consistency only)", ""]
    if sp.get("n_with_width"):
        lines.append(
            f"{sp['n_with_width']} of {sp['n_files']} files gave a width: median {sp['median_mm']:.3g} mm, "
            f"range {sp['min_mm']:.3g}–{sp['max_mm']:.3g} mm ({sp['range_pct_of_median']:.1f} % of the "
            f"median), CV {_f(sp.get('cv_pct'), '{:.1f}')} %."
        )
    else:
        lines.append(f"No width reported for any of the {sp['n_files']} outer-race files.")
    lines.append("")
    return "\n".join(lines)
