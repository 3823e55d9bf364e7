"""Figure of a simulated record: the whole record with entry/exit marks and one passage magnified."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from spall_io.fileio import atomic_path

__all__ = ["plot_record", "save_record_plot"]


def plot_record(rec, *, passage: int | None = None) -> Figure:
    """Plot a :class:`simulator.SimulatedRecord`.

    Top: the whole record with the labelled entries (A, green) and exits (B, red). Bottom: one
    passage magnified (measured and, if noisy, clean signal), with A, B and T_AB annotated.

    Parameters
    ----------
    rec : SimulatedRecord
    passage : int or None
        Index of the passage to magnify; None = the one nearest the middle of the record.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = Figure(figsize=(10, 6.5), layout="constrained")
    ax_full, ax_zoom = fig.subplots(2, 1, height_ratios=[1, 1.2])
    t = rec.time_s
    noisy = rec.snr_db is not None
    ax_full.plot(t, rec.signal, lw=0.5, color="0.25", label="measured" if noisy else "signal")
    for i, (a, b) in enumerate(zip(rec.entries_s, rec.exits_s, strict=True)):
        ax_full.axvline(a, color="tab:green", lw=0.6, alpha=0.8, label="entry A" if i == 0 else None)
        ax_full.axvline(b, color="tab:red", lw=0.6, alpha=0.8, label="exit B" if i == 0 else None)
    snr = "no noise" if not noisy else f"SNR {rec.snr_db:g} dB"
    ax_full.set_title(
        f"{rec.bearing.name}, L = {rec.width_m * 1e3:g} mm, {rec.rpm:g} rpm, fs = {rec.fs_hz:g} Hz, {snr}, "
        f"slip {rec.slip * 100:g} %, resonator {rec.resonance_hz / 1e3:g} kHz",
        fontsize=9,
    )
    ax_full.set_xlabel("time (s)")
    ax_full.set_ylabel("acceleration (m/s²)")
    ax_full.set_xlim(t[0], t[-1])
    ax_full.legend(loc="upper right", fontsize=8)

    n = rec.entries_s.size
    if n == 0:
        ax_zoom.text(
            0.5,
            0.5,
            "no complete passage in the record",
            ha="center",
            va="center",
            transform=ax_zoom.transAxes,
        )
        ax_zoom.set_axis_off()
        return fig
    if passage is None:
        passage = int(np.argmin(np.abs(rec.entries_s - 0.5 * rec.duration_s)))
    a, b = float(rec.entries_s[passage]), float(rec.exits_s[passage])
    span = b - a
    lo, hi = a - max(1.0 * span, 10 / rec.fs_hz), b + max(1.5 * span, 15 / rec.fs_hz)
    m = (t >= lo) & (t <= hi)
    ax_zoom.plot(
        t[m] * 1e3, rec.signal[m], ".-", lw=0.8, ms=3, color="0.25", label="measured" if noisy else "signal"
    )
    if noisy:
        ax_zoom.plot(t[m] * 1e3, rec.clean_signal[m], lw=1.0, color="tab:blue", alpha=0.8, label="clean")
    ax_zoom.axvline(a * 1e3, color="tab:green", lw=1, label="A (entry)")
    ax_zoom.axvline(b * 1e3, color="tab:red", lw=1, label="B (exit)")
    ymax = float(np.max(rec.signal[m])) if np.any(m) else 1.0
    ax_zoom.annotate(
        "", xy=(b * 1e3, ymax), xytext=(a * 1e3, ymax), arrowprops={"arrowstyle": "<->", "color": "k"}
    )
    ax_zoom.text(
        0.5 * (a + b) * 1e3,
        ymax,
        f" T_AB = {span * 1e6:.1f} µs ({span * rec.fs_hz:.2f} samples)",
        ha="center",
        va="bottom",
        fontsize=8,
    )
    ax_zoom.set_title(f"passage {passage + 1} of {n} (ball {int(rec.ball_index[passage])})", fontsize=9)
    ax_zoom.set_xlabel("time (ms)")
    ax_zoom.set_ylabel("acceleration (m/s²)")
    ax_zoom.legend(loc="lower right", fontsize=8)
    return fig


def save_record_plot(rec, path, *, passage: int | None = None, dpi: int = 110):
    """Write :func:`plot_record` to ``path`` (PNG), atomically."""
    fig = plot_record(rec, passage=passage)
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        fig.savefig(fh, format="png", dpi=dpi)
    return path
