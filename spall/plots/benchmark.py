"""Figures of ``spall benchmark``: width error against width (one line per SNR) and against SNR.

Figures are built on :class:`matplotlib.figure.Figure` (no pyplot state) and written atomically.
"""

from __future__ import annotations

import math
from collections import defaultdict
from pathlib import Path

from matplotlib.figure import Figure

from spall_io.fileio import atomic_path

__all__ = ["plot_error_vs_snr", "plot_error_vs_width", "save_figure"]


def _snr_label(snr) -> str:
    return "noise-free" if snr == math.inf else f"{snr:g} dB"


def _finite(v) -> bool:
    return v is not None and isinstance(v, int | float) and math.isfinite(v)


def plot_error_vs_width(
    by_width_snr: list[dict], *, statistic: str = "median_abs_error_pct", learned: str = "ml_unseen_"
) -> Figure:
    """|error| % against true width, one line per SNR; learned baseline dashed in the same colour.

    Parameters
    ----------
    by_width_snr : list of dict
        :func:`spall.benchmark.summarize` rows grouped by ``("width_mm_true", "snr_db")``.
    statistic : str
        Column to plot (``median_abs_error_pct`` or ``p90_abs_error_pct``).
    learned : str
        Column prefix of the learned baseline: ``ml_unseen_`` (each width held out of training, the
        fair sizing test) or ``ml_`` (cell split).
    """
    fig = Figure(figsize=(7.0, 4.5), layout="constrained")
    ax = fig.add_subplot()
    lines = defaultdict(list)
    for row in by_width_snr:
        lines[row["snr_db"]].append(row)
    for i, snr in enumerate(sorted(lines, key=lambda s: -s)):
        rows = sorted(lines[snr], key=lambda r: r["width_mm_true"])
        colour = f"C{i}"
        pts = [(r["width_mm_true"], r[statistic]) for r in rows if _finite(r.get(statistic))]
        if pts:
            ax.plot(*zip(*pts, strict=True), "o-", color=colour, label=f"physics, {_snr_label(snr)}")
        key = f"{learned}{statistic}"
        ml = [(r["width_mm_true"], r[key]) for r in rows if _finite(r.get(key))]
        if ml:
            ax.plot(
                *zip(*ml, strict=True), "s--", color=colour, alpha=0.6, label=f"learned, {_snr_label(snr)}"
            )
    ax.set_yscale("log")
    ax.set_xlabel("true width L (mm)")
    ax.set_ylabel(statistic.replace("_pct", " (%)").replace("_", " "))
    held = " (width held out of training)" if learned == "ml_unseen_" else ""
    ax.set_title(f"Width error: physics (resolvable records) vs learned{held}", fontsize="medium")
    ax.grid(True, which="both", alpha=0.3)
    if ax.lines:
        ax.legend(fontsize="small", ncol=2)
    return fig


def plot_error_vs_snr(by_resonance_snr: list[dict], *, statistic: str = "median_abs_error_pct") -> Figure:
    """|error| % against SNR (noise-free drawn at the right), per resonance, physics vs learned.

    Parameters
    ----------
    by_resonance_snr : list of dict
        :func:`spall.benchmark.summarize` rows grouped by ``("resonance_hz", "snr_db")``.
    """
    fig = Figure(figsize=(7.0, 4.5), layout="constrained")
    ax = fig.add_subplot()
    finite = sorted({r["snr_db"] for r in by_resonance_snr if r["snr_db"] != math.inf})
    inf_x = (max(finite) + 10.0) if finite else 0.0
    groups = defaultdict(list)
    for row in by_resonance_snr:
        groups[row["resonance_hz"]].append(row)
    ax2 = None  # second axis for the share of unresolvable records, made when needed
    for i, res in enumerate(sorted(groups)):
        rows = sorted(groups[res], key=lambda r: r["snr_db"])
        colour = f"C{i}"

        def x_of(r):
            return inf_x if r["snr_db"] == math.inf else r["snr_db"]

        pts = [(x_of(r), r[statistic]) for r in rows if _finite(r.get(statistic))]
        if pts:
            ax.plot(
                *zip(*pts, strict=True), "o-", color=colour, label=f"physics, resonance {res / 1e3:g} kHz"
            )
        for prefix, style, what in (("ml_", "s--", "cell split"), ("ml_unseen_", "^-.", "width held out")):
            key = f"{prefix}{statistic}"
            ml = [(x_of(r), r[key]) for r in rows if _finite(r.get(key))]
            if ml:
                label = f"learned ({what}), {res / 1e3:g} kHz"
                ax.plot(*zip(*ml, strict=True), style, color=colour, alpha=0.6, label=label)
        unres = [(x_of(r), r["share_unresolvable"]) for r in rows if _finite(r.get("share_unresolvable"))]
        if unres and any(u for _, u in unres):
            if ax2 is None:
                ax2 = ax.twinx()
                ax2.set_ylabel("share unresolvable (dotted)")
                ax2.set_ylim(0, 1)
            ax2.plot(*zip(*unres, strict=True), ":", color=colour, alpha=0.8)
    ticks = [*finite, inf_x] if finite else [inf_x]
    ax.set_xticks(ticks, [f"{t:g}" for t in finite] + ["∞"])
    ax.set_yscale("log")
    ax.set_xlabel("SNR (dB)")
    ax.set_ylabel(statistic.replace("_pct", " (%)").replace("_", " "))
    ax.set_title("Width error against SNR")
    ax.grid(True, which="both", alpha=0.3)
    if ax.lines:
        ax.legend(fontsize="small")
    return fig


def save_figure(fig: Figure, path, *, dpi: int = 120) -> Path:
    """Write ``fig`` as PNG to ``path`` atomically."""
    path = Path(path)
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        fig.savefig(fh, format="png", dpi=dpi)
    return path
