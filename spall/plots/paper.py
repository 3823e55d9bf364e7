"""Figures of the comparison report, drawn like Cui et al. (2016)'s.

Every function takes plain arrays or the toolkit's result objects and returns a
:class:`matplotlib.figure.Figure` (never pyplot state); :func:`save_png` writes one atomically.

======================  ====================================================================
:func:`plot_responses`   Fig. 3: noise-free responses yb'' for several widths
:func:`plot_passages`    Fig. 4–6: one passage magnified, A, B and C marked
:func:`plot_table2`      A–B against B–C errors (why C is the wrong reference)
:func:`plot_rig`         Fig. 8–9: rig-rate records and a magnified passage, truth and estimate
:func:`plot_table3`      T_AB estimates with 95 % intervals beside the paper's columns
:func:`plot_kurtogram`   the fast kurtogram with the selected band
:func:`plot_ses`         squared-envelope spectrum with the fault harmonics marked
:func:`plot_accuracy`    |error| against width (per SNR) and against SNR
======================  ====================================================================
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure

from spall_io.fileio import atomic_path

__all__ = [
    "plot_accuracy",
    "plot_kurtogram",
    "plot_passages",
    "plot_responses",
    "plot_rig",
    "plot_ses",
    "plot_table2",
    "plot_table3",
    "save_png",
]

_A, _B, _C = "tab:green", "tab:red", "tab:purple"


def save_png(fig: Figure, path, *, dpi: int = 90):
    """Write ``fig`` to ``path`` as PNG, atomically; returns the path."""
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        fig.savefig(fh, format="png", dpi=dpi, metadata={"Software": None})
    return path


def plot_responses(records, *, n_periods: float = 2.2) -> Figure:
    """Fig. 3 of Cui et al. (2016): the noise-free response yb'' for each width.

    Parameters
    ----------
    records : sequence of (width_mm, SimulatedRecord, PassageTiming)
        Raw high-rate records (``oversample=1``) and the kinks found in them.
    n_periods : float
        Length shown, in fault periods To.
    """
    fig = Figure(figsize=(9, 1.9 * len(records) + 0.6), layout="constrained")
    axes = fig.subplots(len(records), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (w, rec, timing) in zip(axes, records, strict=True):
        t = rec.time_s
        m = t <= n_periods / rec.bpfo_hz
        ax.plot(t[m] * 1e3, rec.clean_signal[m], lw=0.5, color="0.2")
        for a, b in zip(timing.entries_s, timing.exits_s, strict=True):
            if a <= t[m][-1]:
                ax.axvline(a * 1e3, color=_A, lw=0.7)
                ax.axvline(b * 1e3, color=_B, lw=0.7)
        ax.set_xlim(0.0, t[m][-1] * 1e3)
        ax.set_ylabel("yb'' (m/s²)", fontsize=8)
        ax.set_title(f"L = {w:g} mm", fontsize=9, loc="left")
    axes[-1].set_xlabel("time (ms)")
    r0 = records[0][1]
    fig.suptitle(
        f"Noise-free response (resonator {r0.resonance_hz / 1e3:g} kHz, {r0.rpm:.2f} rpm, raw rate "
        f"{r0.fs_hz / 1e3:g} kHz); green = A found, red = B found",
        fontsize=9,
    )
    return fig


def plot_passages(records, *, before_s: float = 0.25e-3, after_s: float = 0.6e-3) -> Figure:
    """Fig. 4–6 of Cui et al. (2016): one passage magnified, A, B and C marked.

    Parameters
    ----------
    records : sequence of (width_mm, SimulatedRecord, PassageTiming)
    before_s, after_s : float
        Margins before A and after B, s.
    """
    n = len(records)
    ncol = 2 if n > 1 else 1
    nrow = math.ceil(n / ncol)
    fig = Figure(figsize=(10, 2.8 * nrow + 0.4), layout="constrained")
    axes = np.atleast_1d(fig.subplots(nrow, ncol, squeeze=False)).ravel()
    for ax in axes[n:]:
        ax.set_axis_off()
    for ax, (w, rec, timing) in zip(axes, records, strict=False):
        if timing.entries_s.size == 0:
            ax.text(0.5, 0.5, "no passage found", ha="center", transform=ax.transAxes)
            continue
        a, b, c = float(timing.entries_s[0]), float(timing.exits_s[0]), float(timing.c_s[0])
        t = rec.time_s
        m = (t >= a - before_s) & (t <= b + after_s)
        ax.plot(t[m] * 1e3, rec.clean_signal[m], lw=0.7, color="0.2")
        ax.axvline(rec.entries_s[0] * 1e3, color="0.6", lw=3, alpha=0.5, label="kinematic A, B")
        ax.axvline(rec.exits_s[0] * 1e3, color="0.6", lw=3, alpha=0.5)
        ax.axvline(a * 1e3, color=_A, lw=1, label=f"A found: {a * 1e3:.4f} ms")
        ax.axvline(b * 1e3, color=_B, lw=1, label=f"B found: T_AB = {(b - a) * 1e6:.2f} µs")
        if math.isfinite(c):
            ax.axvline(c * 1e3, color=_C, lw=1, ls="--", label=f"C (1st max after A): |B−C| = "
                       f"{abs(b - c) * 1e6:.1f} µs")
        ax.set_title(f"L = {w:g} mm, true T_AB = {rec.t_ab_s * 1e6:.2f} µs", fontsize=9, loc="left")
        ax.set_xlabel("time (ms)", fontsize=8)
        ax.set_ylabel("yb'' (m/s²)", fontsize=8)
        ax.legend(fontsize=6.5, loc="upper left")
    return fig


def plot_table2(rows) -> Figure:
    """A–B and B–C errors of Table 2, ours against the paper's (log scale).

    Parameters
    ----------
    rows : sequence of Table2Row
    """
    fig = Figure(figsize=(8, 3.4), layout="constrained")
    ax = fig.subplots()
    w = np.array([r.width_mm for r in rows])
    x = np.arange(w.size)
    series = [
        ("A–B, ours", [abs(r.ab_error_pct) for r in rows], _A, 0.0),
        ("A–B, paper", [r.paper.get("ab_error_pct", math.nan) for r in rows], "tab:olive", 0.2),
        ("B–C, ours", [abs(r.bc_error_pct) for r in rows], _C, 0.4),
        ("B–C, paper", [r.paper.get("bc_error_pct", math.nan) for r in rows], "tab:pink", 0.6),
    ]
    for label, values, color, dx in series:
        v = np.maximum(np.array(values, dtype=float), 1e-4)  # log axis: show exact zeros at the floor
        ax.bar(x - 0.3 + dx, v, width=0.2, color=color, label=label)
    ax.set_yscale("log")
    ax.set_ylim(1e-4, 3e4)  # room for the legend above the paper's largest B–C error
    ax.set_xticks(x, [f"{v:g}" for v in w])
    ax.set_xlabel("L (mm)")
    ax.set_ylabel("|error| against Δφd/ωc (%)")
    ax.set_title(f"Table 2: entry–exit (A–B) against exit–first-maximum (B–C), {rows[0].rpm:.2f} rpm",
                 fontsize=9)
    ax.legend(fontsize=7, ncol=4, loc="upper right")
    ax.grid(axis="y", which="major", alpha=0.3)
    return fig


def plot_rig(items, *, margin_samples: int = 12) -> Figure:
    """Fig. 8–9 of Cui et al. (2016): rig-rate records and one passage magnified.

    Parameters
    ----------
    items : sequence of dict
        Each with ``label`` (str), ``signal`` (array), ``clean`` (array or None), ``fs_hz``,
        ``entries_s``/``exits_s`` (truth), and optionally ``est_entries_s``/``est_exits_s``
        (the diagnosis' passages).
    margin_samples : int
        Samples shown before A and after B in the magnified view.
    """
    n = len(items)
    fig = Figure(figsize=(11, 2.3 * n + 0.5), layout="constrained")
    axes = fig.subplots(n, 2, squeeze=False, width_ratios=[1.6, 1])
    for (ax_full, ax_zoom), it in zip(axes, items, strict=True):
        x, fs = np.asarray(it["signal"]), float(it["fs_hz"])
        t = np.arange(x.size) / fs
        ax_full.plot(t, x, lw=0.4, color="0.25")
        ax_full.set_xlim(t[0], t[-1])
        ax_full.set_title(it["label"], fontsize=8.5, loc="left")
        ax_full.set_ylabel("m/s²", fontsize=8)
        truth_a, truth_b = np.asarray(it["entries_s"]), np.asarray(it["exits_s"])
        est_a = np.asarray(it.get("est_entries_s", ()), dtype=float)
        est_b = np.asarray(it.get("est_exits_s", ()), dtype=float)
        for a in truth_a:
            ax_full.axvline(a, color=_A, lw=0.4, alpha=0.6)
        if truth_a.size == 0:
            continue
        k = int(np.argmin(np.abs(truth_a - 0.5 * t[-1])))
        a, b = float(truth_a[k]), float(truth_b[k])
        m = (t >= a - margin_samples / fs) & (t <= b + 1.5 * margin_samples / fs)
        ax_zoom.plot(t[m] * 1e3, x[m], ".-", lw=0.8, ms=3, color="0.25", label="record")
        if it.get("clean") is not None:
            ax_zoom.plot(t[m] * 1e3, np.asarray(it["clean"])[m], lw=0.9, color="tab:blue", alpha=0.7,
                         label="noise-free")
        ax_zoom.axvline(a * 1e3, color=_A, lw=3, alpha=0.35, label="true A, B")
        ax_zoom.axvline(b * 1e3, color=_B, lw=3, alpha=0.35)
        if est_a.size:
            j = int(np.argmin(np.abs(est_a - a)))
            if abs(est_a[j] - a) < (b - a) + margin_samples / fs:
                ax_zoom.axvline(est_a[j] * 1e3, color=_A, lw=1, ls="--", label="estimated A, B")
                ax_zoom.axvline(est_b[j] * 1e3, color=_B, lw=1, ls="--")
        ax_zoom.set_title(f"passage {k + 1}: true T_AB = {(b - a) * 1e6:.1f} µs = {(b - a) * fs:.2f} samples",
                          fontsize=8.5, loc="left")
        ax_zoom.legend(fontsize=6.5, loc="lower right")
    axes[-1, 0].set_xlabel("time (s)")
    axes[-1, 1].set_xlabel("time (ms)")
    return fig


def plot_table3(rows, *, fs_hz: float) -> Figure:
    """T_AB estimates (95 % interval) per width and condition beside the paper's columns.

    Parameters
    ----------
    rows : sequence of dict
        Table 3 rows as written to results.json: ``width_mm``, ``condition``, ``truth_t_ab_s``,
        ``t_ab_s``, ``t_ab_ci_s`` and ``paper`` ({simulation_s, experiment_s}).
    fs_hz : float
        Sampling rate (for the right-hand axis in samples).
    """
    fig = Figure(figsize=(8.5, 3.8), layout="constrained")
    ax = fig.subplots()
    conds = list(dict.fromkeys(r["condition"] for r in rows))
    widths = sorted({r["width_mm"] for r in rows})
    xi = {w: i for i, w in enumerate(widths)}
    span = 0.6
    for j, cond in enumerate(conds):
        dx = -span / 2 + span * (j + 0.5) / max(len(conds), 1)
        sel = [r for r in rows if r["condition"] == cond and r.get("t_ab_s") is not None]
        if not sel:
            continue
        x = np.array([xi[r["width_mm"]] + dx for r in sel])
        y = np.array([(r["t_ab_s"] - r["truth_t_ab_s"]) * fs_hz for r in sel])
        lo = np.array([(r["t_ab_ci_s"][0] - r["truth_t_ab_s"]) * fs_hz for r in sel])
        hi = np.array([(r["t_ab_ci_s"][1] - r["truth_t_ab_s"]) * fs_hz for r in sel])
        has_w = np.array([r.get("width_est_mm") is not None for r in sel])
        color = f"C{j}"
        ax.errorbar(x, y, yerr=[y - lo, hi - y], fmt="none", capsize=3, color=color)
        ax.plot(x[has_w], y[has_w], "o", ms=4, color=color, label=f"ours, {cond}")
        ax.plot(x[~has_w], y[~has_w], "o", ms=5, mfc="none", color=color)
    # the paper's experiment against its own simulation column, in samples
    first = {}
    for r in rows:
        first.setdefault(r["width_mm"], r)
    px, py = [], []
    for w, r in first.items():
        p = r["paper"]
        if p.get("experiment_s") is not None:
            px.append(xi[w])
            py.append((p["experiment_s"] - p["simulation_s"]) * fs_hz)
    ax.plot(px, py, "kx", ms=9, mew=2, label="paper: experiment − simulation")
    ax.axhline(0, color="0.5", lw=0.8)
    ax.axhspan(-0.5, 0.5, color="0.9", zorder=0, label="± ½ sample")
    ax.plot([], [], "o", ms=5, mfc="none", color="0.3", label="no width reported (open)")
    ax.set_xticks(range(len(widths)), [f"{w:g}" for w in widths])
    ax.set_xlabel("L (mm)")
    ax.set_ylabel(f"T_AB error (samples at {fs_hz:g} Hz)")
    ax.set_title("Table 3: T_AB error, ours (95 % interval) and the paper's experiment", fontsize=9)
    ax.legend(fontsize=7, loc="best")
    return fig


def plot_kurtogram(kurtogram, *, band_hz=None, title: str = "") -> Figure:
    """The fast kurtogram (Antoni 2007) with the selected band outlined.

    Parameters
    ----------
    kurtogram : diagnostics.kurtogram.Kurtogram
    band_hz : (float, float), optional
        The band the pipeline selected (may differ from the kurtogram maximum).
    """
    fig = Figure(figsize=(8, 3.6), layout="constrained")
    ax = fig.subplots()
    km = np.asarray(kurtogram.kurtosis_map)
    levels = np.asarray(kurtogram.levels)
    nyq = kurtogram.fs_hz / 2
    im = ax.imshow(
        km, aspect="auto", origin="upper", cmap="viridis", interpolation="nearest",
        extent=(0.0, nyq, levels.size - 0.5, -0.5),
    )
    ax.set_yticks(range(levels.size), [f"{v:.1f}" for v in levels], fontsize=7)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("level")
    fig.colorbar(im, ax=ax, label="spectral kurtosis")
    lo, hi = kurtogram.best_band_hz
    ax.axvspan(lo, hi, ymin=0, ymax=1, fill=False, ec="w", ls=":", lw=1.2, label="kurtosis maximum")
    if band_hz is not None:
        ax.axvspan(band_hz[0], band_hz[1], fill=False, ec="tab:red", lw=1.8, label="selected band")
    ax.legend(fontsize=7, loc="lower right")
    ax.set_title(title or "Fast kurtogram", fontsize=9)
    return fig


def plot_ses(f_hz, ses, *, fault_frequency_hz: float | None, expected_frequency_hz: float | None,
             n_harmonics: int = 5, f_max_hz: float | None = None, title: str = "") -> Figure:
    """Squared-envelope spectrum with the fault harmonics marked.

    Parameters
    ----------
    f_hz, ses : arrays
        From :func:`diagnostics.envelope.squared_envelope_spectrum`.
    fault_frequency_hz : float or None
        Measured fault frequency (solid markers at its harmonics).
    expected_frequency_hz : float or None
        Nominal BPFO (dotted lines).
    """
    f, s = np.asarray(f_hz), np.asarray(ses)
    base = fault_frequency_hz or expected_frequency_hz
    f_max = f_max_hz or (base * (n_harmonics + 1.5) if base else f[-1])
    m = f <= f_max
    fig = Figure(figsize=(8, 3.2), layout="constrained")
    ax = fig.subplots()
    ax.plot(f[m], s[m], lw=0.7, color="0.2")
    top = float(s[m].max()) if np.any(m) else 1.0
    if expected_frequency_hz:
        for k in range(1, n_harmonics + 1):
            ax.axvline(k * expected_frequency_hz, color="tab:blue", ls=":", lw=0.9,
                       label="nominal BPFO × k" if k == 1 else None)
    if fault_frequency_hz:
        ks = np.arange(1, n_harmonics + 1)
        ax.plot(ks * fault_frequency_hz, np.full(ks.size, 1.04 * top), "v", color="tab:red", ms=6,
                label=f"measured {fault_frequency_hz:.3f} Hz × k")
    ax.set_xlim(0, f_max)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("SES ((m/s²)²)")
    ax.legend(fontsize=7, loc="upper right")
    ax.set_title(title or "Squared-envelope spectrum", fontsize=9)
    return fig


def plot_accuracy(cells) -> Figure:
    """Median |width error| against width (one line per SNR) and against SNR (one line per width).

    Parameters
    ----------
    cells : sequence of dict
        Width × SNR summaries of :func:`spall.benchmark.run_benchmark` (``by_width_snr``):
        ``width_mm_true``, ``snr_db`` (inf = noise-free), ``median_abs_error_pct`` and, when the
        learned baseline ran, ``ml_median_abs_error_pct`` (drawn dashed).
    """
    fig = Figure(figsize=(10, 3.6), layout="constrained")
    ax_w, ax_s = fig.subplots(1, 2)
    get = {(float(c["width_mm_true"]), float(c["snr_db"])): c for c in cells}
    snrs = sorted({k[1] for k in get}, key=lambda v: -v)
    widths = sorted({k[0] for k in get})

    def value(w, s, key):
        v = get.get((w, s), {}).get(key)
        return math.nan if v is None else float(v)

    colors = {}
    for s in snrs:
        line, = ax_w.plot(widths, [value(w, s, "median_abs_error_pct") for w in widths], "o-", ms=4,
                          label="noise-free" if math.isinf(s) else f"{s:g} dB")
        colors[s] = line.get_color()
        ml = [value(w, s, "ml_median_abs_error_pct") for w in widths]
        if np.any(np.isfinite(ml)):
            ax_w.plot(widths, ml, "--", color=colors[s], lw=0.9, alpha=0.7)
    ax_w.set_xlabel("L (mm)")
    ax_w.set_ylabel("median |width error| (%)")
    positive = any(value(w, s, "median_abs_error_pct") > 0 for w in widths for s in snrs)
    if positive:  # a log axis without a positive value warns and shows nothing
        ax_w.set_yscale("log")
    ax_w.legend(fontsize=7, title="SNR (dashed: learned baseline)", title_fontsize=7)
    ax_w.grid(alpha=0.3, which="both")
    xs = np.arange(len(snrs))
    for w in widths:
        ax_s.plot(xs, [value(w, s, "median_abs_error_pct") for s in snrs], "o-", ms=4, label=f"{w:g} mm")
    ax_s.set_xticks(xs, ["∞" if math.isinf(s) else f"{s:g}" for s in snrs])
    ax_s.set_xlabel("SNR (dB)")
    if positive:
        ax_s.set_yscale("log")
    else:
        for ax in (ax_w, ax_s):
            ax.text(0.5, 0.5, "no record got a width", ha="center", transform=ax.transAxes)
    ax_s.legend(fontsize=7, ncol=2)
    ax_s.grid(alpha=0.3, which="both")
    fig.suptitle("Accuracy of the width (median over the records with a width reported)", fontsize=9)
    return fig
