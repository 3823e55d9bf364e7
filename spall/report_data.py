"""Sections 4–5 of the comparison report: the accuracy of the width over a benchmark dataset, and the
real recordings (CWRU, MFPT, and HIT-SM MFS with its documented defect sizes)."""

from __future__ import annotations

import math
from pathlib import Path

from spall.report_base import (
    Section,
    display_path,
    fault_label,
    figure,
    fmt_num,
    fmt_pct,
    snr_label,
    timed,
    unavailable_reason,
)
from spall.report_render import Notice, Para, Table
from spall.report_sections import ensure_dataset, recipe_info
from spall_core.errors import SpallError
from spall_core.jsonsafe import json_safe

__all__ = ["section_accuracy", "section_real"]


# --------------------------------------------------------------------------------------------
# Section 4: accuracy
# --------------------------------------------------------------------------------------------
def section_accuracy(folder: Path, scratch: Path, *, recipe, embedded: bool, data_root: Path, workers,
                     dpi: int) -> Section:
    """Accuracy over the dataset of ``recipe`` (``embedded``: the quick grid of this module)."""
    sec = Section("accuracy", "4. Accuracy: width error against width and SNR")
    with timed(sec):
        try:
            ds, gen = ensure_dataset(recipe, data_root, workers=workers)
            sec.results["recipe"] = recipe_info(recipe, ds, gen)
        except SpallError as exc:
            sec.missing(unavailable_reason(exc, "Generating the accuracy dataset"))
            return sec
        try:
            from spall.benchmark import run_benchmark

            bench = run_benchmark(ds, out_dir=scratch / "benchmark", workers=workers, force=True)
        except Exception as exc:  # another part's code: say so in the report, do not abort it
            sec.missing(unavailable_reason(exc, "The benchmark (spall.benchmark.run_benchmark)"))
            return sec
        s = bench.summary
        if not s.get("n_diagnosed"):
            sec.missing("The benchmark ran but diagnosed none of its records: "
                        + "; ".join(s.get("failures", [])[:3]))
            return sec
        _accuracy_blocks(sec, s, recipe=recipe, ds=ds, quick=embedded)
        sec.results.update({"summary": json_safe(s), "benchmark_s": bench.elapsed_s})
        from spall.plots.paper import plot_accuracy

        figure(sec, folder, "accuracy.png", plot_accuracy(s.get("by_width_snr", [])),
                "Median |width error| against width (per SNR) and against SNR (per width); records judged "
               "below resolution have no error and are not drawn.", dpi=dpi)
    return sec


def _accuracy_blocks(sec: Section, s: dict, *, recipe, ds, quick: bool) -> None:
    size = "a small embedded grid (`--quick`)" if quick else f"recipe `{recipe.name}`"
    sec.blocks.append(Para(text=(
        f"{s.get('n_records')} records from {size} in `{display_path(ds)}`, diagnosed with "
        "`spall.benchmark.run_benchmark` "
        f"({s.get('n_failed', 0)} failed). Error = 100·(L̂ − L)/L; an interval covers when it contains L; "
        "“unresolvable” = reported as below resolution (no width, no error)."
    )))
    body = []
    for c in s.get("by_width_snr", []):
        body.append((f"{c['width_mm_true']:g}", snr_label(c["snr_db"]), str(c["n"]), str(c["n_with_width"]),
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
    res_rows = [(f"{c['resonance_hz'] / 1e3:g}", snr_label(c["snr_db"]), str(c["n"]), str(c["n_with_width"]),
                 fmt_num(c["median_abs_error_pct"], digits=2), fmt_num(c["p90_abs_error_pct"], digits=2),
                 fmt_pct(c["bias_pct"], digits=2), _pct_or_dash(c.get("coverage")),
                 _pct_or_dash(c.get("share_unresolvable")),
                 fmt_num(c.get("ml_median_abs_error_pct", math.nan), digits=2))
                for c in s.get("by_resonance_snr", [])]
    if res_rows:
        sec.blocks.append(Table(
            headers=("resonance (kHz)", "SNR", "records", "with width", "median |err| (%)", "p90 |err| (%)",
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
            headers=("target", "resonance", "records", "value", "limit", "met"),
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
REAL_TITLE = "5. Real data: CWRU, MFPT and HIT-SM MFS"

_WHAT = {
    "cwru": "SKF 6205-2RS with EDM outer-race pits of 0.18–0.53 mm, 12 and 48 kHz, and the healthy baseline",
    "mfpt": "NICE bearing, outer race at 7 loads (size not documented), one inner-race control",
    "hit_sm": "6205 on a SpectraQuest MFS, outer-race defects of documented extent 2°, 5° and 8° at 600, 900 "
              "and 1200 rpm, three healthy baselines and an 8° inner-race control",
}


def section_real(folder: Path, scratch: Path, *, real_data_dir, workers, dpi: int = 120) -> Section:
    sec = Section("real", REAL_TITLE)
    with timed(sec):
        try:
            from spall.benchmark_real import run_real_benchmark

            res = run_real_benchmark(data_dir=real_data_dir, out_dir=scratch / "real", workers=workers,
                                     force=True)
        except Exception as exc:  # another part's code: say so in the report, do not abort it
            sec.missing(unavailable_reason(
                exc, "The real-data benchmark (spall.benchmark_real.run_real_benchmark)"))
            return sec
        failed = [e for e in res["files"] if e["status"] != "ok"]
        if len(failed) == len(res["files"]):
            sec.missing("The real-data benchmark ran but diagnosed none of the recordings: "
                        + "; ".join(sorted({e["message"] for e in failed})[:3]))
            return sec
        res = {k: v for k, v in res.items() if k != "data_dir"}  # a machine's path: not in a report
        res["data_dir"] = "$SPALL_DATA_DIR"
        _real_blocks(sec, res)
        _hit_blocks(sec, folder, res, real_data_dir=real_data_dir, dpi=dpi)
        sec.results.update(json_safe(res))
    return sec


def _has_width(e: dict) -> bool:
    return e.get("width_mm") is not None and math.isfinite(e["width_mm"])


def _width_cell(e: dict) -> str:
    """The measured width with its interval, or in words why there is none."""
    if _has_width(e):
        ci = e.get("width_ci_mm")
        return f"{e['width_mm']:.3g}" + (f" ({ci[0]:.3g}–{ci[1]:.3g})" if ci else "")
    if e.get("status") != "ok":
        return "not diagnosed"
    if e.get("fault_type") in (None, "none"):
        return "none: no fault found"
    if e.get("fault_type") != "outer_race":
        return f"none: {fault_label(e['fault_type'])} fault"
    ub = e.get("width_upper_bound_mm")
    if ub is not None and math.isfinite(ub):
        return f"below resolution: L < {ub:.3g}"
    return "none: entry and exit not resolved"


def real_data_summary(res: dict) -> str:
    """One honest sentence per data set: detection, type, false alarms and widths given."""
    from spall.realdata import DATASET_TITLES

    parts = []
    for name, b in (res.get("by_dataset") or {}).items():
        files = [e for e in res.get("files", []) if e["dataset"] == name]
        outer = [e for e in files if e["fault_type_true"] == "outer_race"]
        widths = sum(1 for e in outer if e.get("width_mm") is not None and math.isfinite(e["width_mm"]))
        det, typ = b.get("detection_rate"), b.get("type_accuracy")
        det_txt = "—" if det is None else f"{100 * det:.0f} %"
        typ_txt = "—" if typ is None else f"{100 * typ:.0f} %"
        parts.append(f"{DATASET_TITLES.get(name, name)}: {b['n_files']} files, faults detected {det_txt}, "
                     f"type correct {typ_txt}, {b['false_alarms']} false alarm(s), widths given for "
                     f"{widths} of {len(outer)} outer-race recordings")
    n_outer = sum(1 for e in res.get("files", []) if e["fault_type_true"] == "outer_race")
    n_width = sum(1 for e in res.get("files", []) if e["fault_type_true"] == "outer_race"
                  and e.get("width_mm") is not None and math.isfinite(e["width_mm"]))
    return "; ".join(parts) + f". In all, a width for {n_width} of {n_outer} real outer-race recordings."


def _real_blocks(sec: Section, res: dict) -> None:
    from spall.realdata import DATASET_TITLES

    sets = "; ".join(f"{DATASET_TITLES.get(k, k)}: {_WHAT.get(k, '')}" for k in res.get("by_dataset", {}))
    sec.blocks.append(Para(text=(
        f"{res['n_files']} recordings from the shared data folder (`$SPALL_DATA_DIR`) — {sets} — diagnosed "
        "with `spall.benchmark_real.run_real_benchmark` at each file's documented rate and speed (CWRU: "
        "the RPM value stored in the original file; HIT-SM: the speed in the file name, the rate from its "
        "SOURCE.md). "
        "`spall diagnose` uses the same values for these files."
    )))
    sec.blocks.append(Para(text="**Summary.** " + real_data_summary(res)))
    body = []
    for e in res["files"]:
        if e["dataset"] == "hit_sm":
            continue  # its own table below, beside the documented sizes
        body.append((e["name"], e["load"], f"{e['fs_hz'] / 1e3:g}", f"{60 * e['shaft_speed_hz']:.0f}",
                     fault_label(e["fault_type_true"]),
                     fmt_num(e["width_mm_nominal"], digits=3) if e["width_mm_nominal"] else "—",
                     fault_label(e.get("fault_type")) if e.get("status") == "ok" else "error",
                     fmt_num(e.get("expected_bpfo_hz"), digits=2),
                     fmt_num(e.get("fault_frequency_hz"), digits=2),
                     fmt_pct(e.get("bpfo_error_pct"), digits=2), _width_cell(e)))
    sec.blocks.append(Table(
        headers=("file", "load", "fs (kHz)", "speed (rpm)", "true fault", "nominal size (mm)", "found",
                 "BPFO expected (Hz)", "measured (Hz)", "BPFO error (%)", "width (mm, 95 %)"),
        rows=tuple(body), table_id="real-files", caption="CWRU and MFPT, per recording",
    ))
    rows = []
    for name, b in res.get("by_dataset", {}).items():
        rows.append((DATASET_TITLES.get(name, name), str(b["n_files"]),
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
    elif sp.get("n_files"):
        sec.blocks.append(Para(text=(
            f"**MFPT width across the loads**: none of the {sp['n_files']} outer-race files gave a width, so "
            "the consistency of the width across loads cannot be judged."
        )))


def _documented_t_ab_s(e: dict) -> float | None:
    """Δφ/ωc: the entry-to-exit time the documented angular extent implies (Cui et al. 2016, Eq. 13)."""
    if e.get("extent_deg") is None or e.get("fault_type_true") != "outer_race":
        return None  # an inner-race defect is not passed at the cage speed
    from spall_core.bearing import get_bearing

    wc = get_bearing("6205").cage_speed_rad_s(e["shaft_speed_hz"])
    return math.radians(e["extent_deg"]) / wc


def _hit_blocks(sec: Section, folder: Path, res: dict, *, real_data_dir, dpi: int) -> None:
    files = [e for e in res["files"] if e["dataset"] == "hit_sm"]
    if not files:
        return
    from spall.report_render import Heading

    sec.blocks.append(Heading(text="5.1 HIT-SM MFS: measured widths beside the documented sizes", level=3,
                              anchor="hit-sm"))
    sec.blocks.append(Para(text=(
        "The HIT-SM files document each outer-race defect by its angular extent Δφ (2°, 5°, 8°), i.e. "
        "L = D·sin(Δφ/2) = 0.820 / 2.049 / 3.277 mm with D = 46.98 mm, and Δφ/ωc is the entry-to-exit "
        "time that extent implies at the file's speed. The rate, 51,200 Hz, is stated only by the data's "
        "SOURCE.md (the .mat files do not carry it); the speed is the one in the file name. The healthy "
        "files must get no fault and the inner-race file no outer-race width."
    )))
    body = []
    for e in files:
        doc_t = _documented_t_ab_s(e)
        body.append((
            e["file"].split("/")[-1], f"{60 * e['shaft_speed_hz']:.0f}", fault_label(e["fault_type_true"]),
            "—" if e.get("extent_deg") is None else f"{e['extent_deg']:g}",
            fmt_num(e["width_mm_nominal"], digits=3) if e["width_mm_nominal"] else "—",
            "—" if doc_t is None else f"{doc_t * 1e3:.3f}",
            fault_label(e.get("fault_type")) if e.get("status") == "ok" else "error",
            f"{e['t_ab_s'] * 1e3:.3f}" if _has_width(e) and e.get("t_ab_s") is not None else "—",
            _width_cell(e),
            fmt_pct(e.get("width_error_pct"), digits=1),
        ))
    sec.blocks.append(Table(
        headers=("file", "speed (rpm)", "true fault", "documented Δφ (°)", "documented L (mm)",
                 "documented Δφ/ωc (ms)", "found", "measured T_AB (ms)", "measured width (mm, 95 %)",
                 "width error (%)"),
        rows=tuple(body), table_id="real-hit-sm", caption="HIT-SM MFS, per recording",
    ))
    outer = [e for e in files if e["fault_type_true"] == "outer_race"]
    n_w = sum(1 for e in outer if e.get("width_mm") is not None and math.isfinite(e["width_mm"]))
    healthy = [e for e in files if e["fault_type_true"] == "none"]
    false = sum(1 for e in healthy if e.get("fault_type") not in (None, "none"))
    inner = [e for e in files if e["fault_type_true"] == "inner_race"]
    inner_w = sum(1 for e in inner if e.get("width_mm") is not None and math.isfinite(e["width_mm"]))
    reasons: dict[str, list[str]] = {}
    for e in files:
        if not _has_width(e) and e.get("fault_type") == "outer_race" and e.get("verdict"):
            reasons.setdefault(e["verdict"].removeprefix("outer race, "), []).append(
                e["file"].split("/")[-1].removesuffix(".mat"))
    if reasons:
        sec.blocks.append(Para(text="**Why no width (the diagnosis' technical reasons).** " + " ".join(
            f"{', '.join(names)}: {why.rstrip('.')}." for why, names in reasons.items())))
    sec.blocks.append(Para(text=(
        f"**HIT-SM.** A width for {n_w} of {len(outer)} outer-race recordings; {false} of {len(healthy)} "
        f"healthy recordings flagged as faulty; the inner-race control got "
        f"{'an outer-race width (wrong)' if inner_w else 'no outer-race width'}."
    )))
    _averaged_passages(sec, folder, files, real_data_dir=real_data_dir, dpi=dpi)


def averaged_passage_of(events) -> dict | None:
    """The averaged passage an event stage offers, as ``{t_s, level, t_entry_s, t_exit_s,
    t_echo_entry_s}``, or None.

    The contract: the events stage has an attribute ``averaged_passage`` (an object or a mapping)
    with ``t_s`` and ``level`` (1-D arrays of the same length: the passage's averaged level against
    time, s) and ``t_entry_s`` / ``t_exit_s`` (located A and B on that time axis, or None), and
    optionally ``t_echo_entry_s`` (the echo estimator's entry, or None) and ``exit_from_hz`` (the
    lowest edge of the faster bands that timed B, or None).
    """
    ap = getattr(events, "averaged_passage", None)
    if ap is None:
        return None

    def get(key):
        return ap.get(key) if isinstance(ap, dict) else getattr(ap, key, None)

    t, level = get("t_s"), get("level")
    if t is None or level is None:
        return None
    return {"t_s": t, "level": level, "t_entry_s": get("t_entry_s"), "t_exit_s": get("t_exit_s"),
            "t_echo_entry_s": get("t_echo_entry_s"), "exit_from_hz": get("exit_from_hz")}


def _averaged_passages(sec: Section, folder: Path, files, *, real_data_dir, dpi: int) -> None:
    """A figure of the averaged passage of every diagnosed HIT-SM outer-race file, when the event
    stage offers one (:func:`averaged_passage_of`); otherwise a note saying it is not there."""
    from spall.realdata import RECORDINGS
    from spall.realdata import data_dir as resolve

    wanted = [e for e in files
              if e["fault_type_true"] == "outer_race" and e.get("fault_type") == "outer_race"]
    if not wanted:
        return
    by_name = {r.name: r for r in RECORDINGS}
    panels = []
    try:
        from diagnostics.pipeline import diagnose
        from spall_io.reading import load_recording

        for e in wanted:
            r = by_name[e["name"]]
            rec = load_recording(resolve(real_data_dir) / r.path, fs=r.fs_hz,
                                 shaft_speed_hz=r.shaft_speed_hz, bearing=r.bearing)
            diag = diagnose(rec.signal, rec.fs_hz, shaft_speed_hz=rec.shaft_speed_hz, bearing=rec.bearing)
            ap = averaged_passage_of(diag.stages.impacts)
            if ap is None:
                sec.blocks.append(Notice(text=(
                    "The event stage of this build does not offer an averaged passage (`averaged_passage` "
                    "on the events stage), so the averaged-passage figures of the HIT-SM files are not drawn."
                )))
                return
            echo_carries = diag.event_method == "impact_echo" and not diag.stages.impacts.separable
            panels.append((e, ap, diag.width_mm is not None, echo_carries))
    except Exception as exc:  # another part's code: the figure is optional, the tables stand
        sec.blocks.append(Notice(text=unavailable_reason(exc, "The averaged-passage figures")))
        return
    from matplotlib.figure import Figure as MplFigure

    from spall.plots.passage import plot_averaged_passage

    ncol = 3
    nrow = math.ceil(len(panels) / ncol)
    fig = MplFigure(figsize=(12, 2.9 * nrow + 0.3), layout="constrained")
    axes = fig.subplots(nrow, ncol, squeeze=False).ravel()
    for ax in axes[len(panels):]:
        ax.set_axis_off()
    for ax, (e, ap, sized, echo_carries) in zip(axes, panels, strict=False):
        doc_t = _documented_t_ab_s(e)
        plot_averaged_passage(ax, ap["t_s"], ap["level"], t_entry_s=ap["t_entry_s"], t_exit_s=ap["t_exit_s"],
                              t_echo_entry_s=ap.get("t_echo_entry_s"), sized=sized,
                              echo_carries=echo_carries,
                              exit_from_hz=ap.get("exit_from_hz"),
                              t_documented_s=doc_t, title=e["file"].split("/")[-1])
        # the passage around its events: the quiet gap between passages says nothing more
        span = max([abs(v) for v in (doc_t, ap["t_entry_s"], ap.get("t_echo_entry_s")) if v] + [1e-3])
        t0, t1 = float(ap["t_s"][0]), float(ap["t_s"][-1])
        ax.set_xlim(max(t0, -2.5 * span) * 1e3, min(t1, 1.2 * span + 1e-3) * 1e3)
    figure(sec, folder, "hit_sm_passages.png", fig,
           "HIT-SM outer-race files: the averaged passage with the located entry A and exit B (dotted grey "
           "where the diagnosis refused that reading and gave no width), the echo estimator's entry one "
           "echo delay before B (dashed, where the echo carries or confirms; where it carries and the "
           "onset reading was refused, that A is dotted grey and the measured T_AB is the echo's), and "
           "the entry-to-exit time the documented extent implies (shaded, from the entry the width "
           "runs from).", dpi=dpi)
