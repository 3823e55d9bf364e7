"""Sections 1–3 of the comparison report: Table 2 and Table 3 of Cui et al. (2016) reproduced, and the
figures drawn like the paper's (:mod:`spall.report` assembles them)."""

from __future__ import annotations

import logging
import math
import warnings
from pathlib import Path

from spall.report_base import (
    Section,
    condition_label,
    display_path,
    fault_label,
    figure,
    fmt_interval,
    fmt_num,
    fmt_paper,
    fmt_paper_us,
    fmt_pct,
    fmt_us,
    timed,
    unavailable_reason,
)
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
from spall.report_render import Notice, Para, Table
from spall_core import __version__
from spall_core.errors import OutputError, SpallError

__all__ = ["ensure_dataset", "recipe_info", "section_paper_figures", "section_table2", "section_table3"]

logger = logging.getLogger("spall.report")


# --------------------------------------------------------------------------------------------
# Section 1: Table 2
# --------------------------------------------------------------------------------------------
def _table2_block(rows, *, rpm: float, table_id: str) -> Table:
    headers = ("L (mm)", "theory, paper (µs)", "theory 2L/(D·ωc), ours (µs)", "Δφd/ωc exact, ours (µs)",
               "A–B, paper (µs)", "A–B found, ours (µs)", "A–B error, paper (%)", "A–B error, ours (%)",
               "B–C, paper (µs)", "B–C, ours (µs)", "B–C error, paper (%)", "B–C error, ours (%)")
    body, ids = [], []
    for r in rows:
        p = r.paper
        body.append((
            f"{r.width_mm:g}", fmt_paper_us(p.get("theory_s")), fmt_us(r.theory_small_angle_s),
            fmt_us(r.theory_exact_s), fmt_paper_us(p.get("ab_s")), fmt_us(r.ab_s),
            fmt_paper(p.get("ab_error_pct")), fmt_pct(r.ab_error_pct), fmt_paper_us(p.get("bc_s")),
            fmt_us(r.bc_s), fmt_paper(p.get("bc_error_pct")), fmt_pct(r.bc_error_pct, digits=1),
        ))
        ids.append(f"{table_id}-{r.width_mm:g}")
    return Table(headers=headers, rows=tuple(body), table_id=table_id, row_ids=tuple(ids),
                 caption=f"Table 2 at {rpm:g} rpm (ωc = {rows[0].theory_exact_s and _wc(rpm):.3f} rad/s)")


def _wc(rpm: float) -> float:
    from spall_core.bearing import get_bearing

    return get_bearing("6307").cage_speed_rad_s(rpm / 60.0)


def section_table2(folder: Path, *, dpi: int) -> tuple[Section, dict]:
    """Table 2 at the paper-implied speed and at 1500 rpm; also returns the records for Fig. 3–6."""
    sec = Section("table2", "1. Table 2 reproduced: A–B found in the noise-free simulation")
    with timed(sec):
        implied = paper_implied_rpm()
        rows_p, extra_p = reproduce_table2(rpm=PAPER_IMPLIED_RPM, keep_signals=True)
        rows_r, _ = reproduce_table2(rpm=RIG_RPM)
        max_ab = max(abs(r.ab_error_pct) for r in rows_p + rows_r)
        sec.blocks += [
            Para(text=(
                "Each row simulates the 5-DOF model of the paper without noise at a raw rate of "
                "983,040 Hz (`oversample=1`, 30 ms, 2–3 passages), and finds entry **A** and exit **B** "
                "in the simulated signal yb'' itself, as kinks (slope discontinuities, sub-sample "
                "least-squares "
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

        figure(sec, folder, "table2_errors.png", plot_table2(rows_p),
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


def section_paper_figures(folder: Path, records: dict, *, dpi: int) -> Section:
    """Fig. 3 and Fig. 4–6 from the Table 2 records (0.5, 2, 3.5, 5 mm)."""
    from spall.plots.paper import plot_passages, plot_responses

    sec = Section("figures", "3. Figures like the paper's")
    with timed(sec):
        sel = [(w, *records[w]) for w in (0.5, 2.0, 3.5, 5.0) if w in records]
        sec.blocks.append(Para(text=(
            f"Noise-free raw model output (983,040 Hz, {PAPER_IMPLIED_RPM:g} rpm, 15 kHz resonator, 1 kN) — "
            "the simulations of Table 2 (section 1). Below them, the rig-rate records (Fig. 8–9) of the "
            "Table 3 "
            "dataset (section 2) and two stages of its diagnosis (the kurtogram and the squared-envelope "
            "spectrum)."
        )))
        figure(sec, folder, "fig3_responses.png", plot_responses(sel),
                "Fig. 3: response yb'' for L = 0.5, 2, 3.5 and 5 mm; green and orange-red lines: A and B "
                "found "
                "in the signal.", dpi=dpi)
        figure(sec, folder, "fig4_6_passages.png", plot_passages(sel),
                "Fig. 4–6: one passage magnified. A (entry) is a kink where the slope drops, B (exit) one "
                "where it rises; C is the first maximum after A. Grey: kinematic truth.", dpi=dpi)
    return sec


# --------------------------------------------------------------------------------------------
# Datasets (generated or reused)
# --------------------------------------------------------------------------------------------
def ensure_dataset(recipe, data_root: Path, *, workers: int | None):
    """The folder of ``recipe``'s dataset under ``data_root`` — generated, finished or reused.

    ``data_root/<name>`` is used when it is new or holds the same recipe from this spall version
    (then nothing is redone); when it holds another dataset, or one of another version (whose records
    would differ: 0.2.0 changed the simulator's contact law), ``data_root/<name>-<fingerprint[:10]>-
    <version>`` instead.

    Returns
    -------
    (Path, GenerateSummary)
    """
    from spall.dataset import generate_dataset

    target = Path(data_root) / recipe.name
    try:
        summary = generate_dataset(recipe, target, workers=workers)
    except OutputError as exc:
        alt = Path(data_root) / f"{recipe.name}-{recipe.fingerprint()[:10]}-{__version__}"
        logger.info("%s holds another dataset (%s); using %s", target, exc, alt)
        target = alt
        summary = generate_dataset(recipe, target, workers=workers)
    return target, summary


def recipe_info(recipe, folder: Path, gen) -> dict:
    return {
        "name": recipe.name,
        "path": display_path(recipe.path) if recipe.path else recipe.path,
        "fingerprint": recipe.fingerprint(),
        "master_seed": recipe.master_seed,
        "seeds_per_cell": recipe.seeds_per_cell,
        "n_records": recipe.n_records,
        "dataset_dir": display_path(folder),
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
        "condition": condition_label(float(m["snr_db"]), float(m["slip"])),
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
        "t_ab_error_pct": None if t_ab is None or truth <= 0 else 100.0 * (t_ab - truth) / truth,
        "t_ab_error_samples": None if t_ab is None else (t_ab - truth) * fs_hz,
        "width_est_mm": width,
        "width_ci_mm": d.get("width_ci_mm"),
        "width_error_pct": None if width is None or width_mm <= 0 else 100.0 * (width - width_mm) / width_mm,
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
        body.append((f"{p['width_mm']:g}", fmt_paper_us(s), fmt_paper_us(e), fmt_paper(p["error_pct"]),
                     "—" if e is None else f"{e * fs_hz:.2f}", fmt_num(err_samples, digits=2)))
        ids.append(f"table3-paper-{p['width_mm']:g}")
    return Table(
        headers=("L (mm)", "simulation (µs)", "experiment (µs)", "error (%)", "experiment (samples)",
                 "experiment − simulation (samples)"),
        rows=tuple(body), table_id="table3-paper", row_ids=tuple(ids),
        caption=f"The paper's Table 3 as printed (6307, 1500 rpm, {fs_hz:g} Hz, 8192 points)",
    )


def _ours_table3_block(rows: list[dict]) -> Table:
    body, ids = [], []
    for r in rows:
        p = r["paper"]
        body.append((
            f"{r['width_mm']:g}", r["condition"], fmt_paper_us(p.get("simulation_s")),
            fmt_paper_us(p.get("experiment_s")), fmt_paper(p.get("error_pct")),
            fmt_us(r["truth_t_ab_s"], digits=1),
            fmt_us(r["t_ab_s"], digits=1), fmt_interval(r["t_ab_ci_s"], lambda v: fmt_us(v, digits=1)),
            fmt_pct(r["t_ab_error_pct"], digits=2),
            fmt_pct(r["t_ab_error_samples"], digits=2),
            fmt_num(r["width_est_mm"], digits=3) if r["width_est_mm"] is not None
            else (f"< {fmt_num(r['width_upper_bound_mm'], digits=2)} (below resolution)"
                  if r.get("width_upper_bound_mm") is not None else "— (not separable)"),
            fmt_interval(r["width_ci_mm"], lambda v: fmt_num(v, digits=3)),
            fmt_pct(r["width_error_pct"], digits=2),
        ))
        ids.append(f"table3-{r['id']}")
    return Table(
        headers=("L (mm)", "condition", "paper simulation (µs)", "paper experiment (µs)", "paper error (%)",
                 "true T_AB (µs)", "our T_AB (µs)", "95 % interval (µs)", "T_AB error (%)",
                 "T_AB error (samples)", "our width (mm)", "95 % interval (mm)", "width error (%)"),
        rows=tuple(body), table_id="table3-ours", row_ids=tuple(ids),
        caption="Our estimates from rig-like records beside the paper's columns",
    )


def section_table3(folder: Path, *, recipe, data_root: Path, workers, dpi: int, figures: Section):
    """Table 3 on the dataset of ``recipe`` (a :class:`spall.dataset.Recipe`); adds Fig. 8–9, the SES
    and the kurtogram to ``figures``."""
    from spall.dataset import read_manifest

    sec = Section("table3", "2. Table 3 reproduced: T_AB and width from rig-like records")
    fs = RIG_FS_HZ
    res = 1.0 / fs
    with timed(sec):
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
                "**The 0.5 mm misprint.** The paper's simulation value for 0.5 mm, 294.52 µs (printed "
                "0.00029452 s), is 1.25× "
                "its own column's law (L·3π/20000 s/mm gives 235.62 µs) and contradicts its Table 2 "
                "(235 µs at 0.5 mm). It is almost certainly a misprint; it is shown as printed and "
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
            sec.results["recipe"] = recipe_info(recipe, ds, gen)
            manifest = read_manifest(ds)
        except SpallError as exc:
            sec.missing(unavailable_reason(exc, f"Generating the Table 3 dataset of {recipe.path}"))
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
            sec.missing(unavailable_reason(exc, "The diagnosis of the Table 3 records"))
            return sec
        rows.sort(key=lambda r: (r["width_mm"], -r["snr_db"] if math.isfinite(r["snr_db"]) else -1e9,
                                 r["slip"], r["seed"]))
        sec.blocks.append(Para(text=(
            f"Records: recipe `{recipe.name}` ({len(rows)} records; "
            f"{'generated now in' if gen.n_generated else 'reused from'} `{display_path(ds)}`), "
            "each diagnosed by "
            "`diagnostics.pipeline.diagnose` from the file alone (rate, speed and bearing from its "
            "sidecar; the truth is used only for scoring). Errors are against the record's own truth."
        )))
        sec.blocks.append(_ours_table3_block(rows))
        # a healthy record (L = 0) in the recipe has no error to score; it is shown, not counted
        with_width = [r for r in rows if r["width_est_mm"] is not None
                      and r["t_ab_error_samples"] is not None and r["width_error_pct"] is not None]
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

        figure(sec, folder, "table3_errors.png", plot_table3(rows, fs_hz=fs),
                "Table 3: T_AB error in samples with its 95 % interval, per width and condition; crosses: "
                "the paper's experiment against its simulation.", dpi=dpi)
        _rig_figures(figures, folder, records, kept, dpi=dpi)
    return sec


def _rig_figures(sec: Section, folder: Path, records: dict, kept, *, dpi: int) -> None:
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
            "label": f"L = {float(m['width_mm']):g} mm, "
                     f"{condition_label(float(m['snr_db']), float(m['slip']))}, "
                     f"{float(m['fs_hz']):g} Hz",
            "signal": rec.signal, "clean": clean, "fs_hz": rec.fs_hz,
            "entries_s": truth.get("entries_s", []), "exits_s": truth.get("exits_s", []),
            "est_entries_s": [p["t_entry_s"] for p in d.get("passages", [])],
            "est_exits_s": [p["t_exit_s"] for p in d.get("passages", [])],
        })
    if items:
        figure(sec, folder, "fig8_9_rig.png", plot_rig(items),
                "Fig. 8–9: rig-rate records (15,360 Hz, 8192 points) and one passage magnified: the record, "
                "its noise-free version, the true A and B (wide) and the diagnosis' A and B (dashed).",
                dpi=dpi)
    if kept is None:
        sec.blocks.append(Notice(text="No noisy 2 mm record in the Table 3 recipe: no stage figures.",
                                 kind="note"))
        return
    _stage_figures(sec, folder, kept, dpi=dpi)


def _stage_figures(sec: Section, folder: Path, kept, *, dpi: int) -> None:
    """Kurtogram and squared-envelope spectrum from the stages the pipeline kept for one record."""
    from spall.plots.paper import plot_kurtogram, plot_ses

    m, _rec, diag = kept
    d = diag.to_dict()
    label = f"L = {float(m['width_mm']):g} mm, {condition_label(float(m['snr_db']), float(m['slip']))}"
    band_sel = diag.stages.band
    if band_sel is None:
        sec.blocks.append(Notice(text="The pipeline kept no band-selection stage: no kurtogram figure."))
        return
    band = tuple(band_sel.band_hz)
    figure(sec, folder, "kurtogram.png",
            plot_kurtogram(band_sel.kurtogram, band_hz=band, title=f"Fast kurtogram, {label}"),
            f"The fast kurtogram of the pre-whitened {label} record (Antoni 2007). Dotted: the band of "
            f"maximum kurtosis; red: the band the pipeline selected by the prominence of the fault "
            f"harmonics ({band_sel.method}, {band[0]:.0f}–{band[1]:.0f} Hz).", dpi=dpi)
    # the SES fault identification analysed (pre-whitened signal, selected band), as it kept it
    f_hz, ses = diag.stages.fault.ses_frequencies_hz, diag.stages.fault.ses
    figure(sec, folder, "ses.png",
            plot_ses(f_hz, ses, fault_frequency_hz=d.get("fault_frequency_hz"),
                     expected_frequency_hz=d.get("expected_frequency_hz"),
                     title=f"Squared-envelope spectrum, {label}"),
            f"Squared-envelope spectrum of the pre-whitened signal in the selected band, {label}: found "
            f"{fault_label(d.get('fault_type') or 'none')} at "
            f"{fmt_num(d.get('fault_frequency_hz'), digits=3)} Hz (triangles: its harmonics) against "
            f"the nominal BPFO {fmt_num(d.get('expected_frequency_hz'), digits=3)} Hz (dotted).", dpi=dpi)
