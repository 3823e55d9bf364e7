"""Figures of one diagnosis: a passage with A and B, the squared-envelope spectrum, the kurtogram and
the per-passage T_AB distribution (matplotlib ``Figure`` objects, no pyplot state)."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from spall.plots import palette
from spall.plots.labels import band_label, fault_label

__all__ = ["envelope_figure", "kurtogram_figure", "passage_figure", "render_figures", "t_ab_figure"]


def passage_figure(diag, x) -> Figure:
    fig = Figure(figsize=(9, 5), layout="constrained")
    ax = fig.subplots(2, 1, sharex=True)
    ev = diag.stages.events
    fs = diag.fs_hz
    if ev is None or not diag.passages:
        ax[0].text(0.5, 0.5, "no entry/exit events (not an outer-race spall)", ha="center",
                   transform=ax[0].transAxes)
        return fig
    p = diag.passages[len(diag.passages) // 2]
    pad = max(0.6 * (p.t_exit_s - p.t_entry_s), 1.5e-3)
    i0, i1 = max(int((p.t_entry_s - pad) * fs), 0), min(int((p.t_exit_s + pad) * fs) + 1, len(x))
    t = np.arange(i0, i1) / fs * 1e3
    ax[0].plot(t, np.asarray(x)[i0:i1], ".-", lw=0.8, ms=3, color=palette.SIGNAL, label="recorded")
    ax[0].set_ylabel("vibration (file units)")
    ax[1].plot(t, ev.timing[i0:i1], ".-", lw=0.8, ms=3, color=palette.CLEAN, label="timing signal")
    ax[1].set_ylabel("timing signal (a.u.)")
    for a in ax:
        a.axvline(p.t_entry_s * 1e3, color=palette.A, lw=1.5, label="A (entry)")
        a.axvline(p.t_exit_s * 1e3, color=palette.B, lw=1.5, label="B (exit)")
        a.legend(loc="upper right", fontsize=palette.LEGEND_FONTSIZE)
    ax[1].set_xlabel("time from the start of the record (ms)")
    k = diag.passages.index(p) + 1
    fig.suptitle(f"Passage {k} of {len(diag.passages)}: T_AB = {p.t_ab_s * 1e6:.1f} µs "
                 f"(analysis band {band_label(diag.band_hz)})", fontsize=palette.TITLE_FONTSIZE)
    return fig


def envelope_figure(diag, x) -> Figure:
    fig = Figure(figsize=(9, 4), layout="constrained")
    ax = fig.subplots()
    fault = diag.stages.fault
    if fault is None or fault.ses is None:
        ax.text(0.5, 0.5, "no squared-envelope spectrum", ha="center", transform=ax.transAxes)
        return fig
    # the spectrum fault identification analysed (not a recomputation)
    f, ses = fault.ses_frequencies_hz, fault.ses
    ff = diag.fault_frequency_hz or diag.expected_frequency_hz or 0
    fmax = 6 * ff if ff else f[-1]
    m = f <= fmax
    ax.plot(f[m], ses[m], lw=0.8, color=palette.SIGNAL, label="squared-envelope spectrum")
    for h in range(1, 6):
        if ff:
            ax.axvline(h * ff, color=palette.MEASURED, ls=":", lw=1.0,
                       label=f"fault frequency × 1…5 ({ff:.2f} Hz)" if h == 1 else None)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("squared envelope ((file units)²)")
    where = "" if diag.fault_frequency_hz is None else f" at {diag.fault_frequency_hz:.2f} Hz"
    ax.set_title(f"Squared-envelope spectrum: {fault_label(diag.fault_type)}{where}; "
                 f"analysis band {band_label(diag.band_hz)}", fontsize=palette.TITLE_FONTSIZE)
    ax.legend(loc="upper right", fontsize=palette.LEGEND_FONTSIZE)
    return fig


def kurtogram_figure(diag) -> Figure:
    fig = Figure(figsize=(7, 4), layout="constrained")
    ax = fig.subplots()
    ax.set_title(f"Fast kurtogram; selected analysis band {band_label(diag.band_hz)}",
                 fontsize=palette.TITLE_FONTSIZE)
    band = diag.stages.band
    kg = getattr(band, "kurtogram", None)
    km = getattr(kg, "kurtosis_map", None)
    if km is None:
        ax.text(0.5, 0.5, "no kurtogram", ha="center", transform=ax.transAxes)
        return fig
    im = ax.imshow(np.asarray(km), aspect="auto", origin="upper", extent=(0, diag.fs_hz / 2, km.shape[0], 0))
    fig.colorbar(im, ax=ax, label="spectral kurtosis")
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("decomposition level")
    return fig


def t_ab_figure(diag) -> Figure:
    fig = Figure(figsize=(6, 4), layout="constrained")
    ax = fig.subplots()
    t = np.array([p.t_ab_s for p in diag.passages]) * 1e6
    if t.size:
        ax.hist(t, bins=max(5, t.size // 3), color=palette.CLEAN, alpha=0.8,
                label=f"{t.size} passages")
        if diag.t_ab_s is not None:
            ax.axvline(diag.t_ab_s * 1e6, color="k", label=f"estimate {diag.t_ab_s * 1e6:.1f} µs")
            ax.axvspan(diag.t_ab_ci_s[0] * 1e6, diag.t_ab_ci_s[1] * 1e6, color="0.8", alpha=0.5,
                       label="95 % interval")
        ax.legend(fontsize=palette.LEGEND_FONTSIZE)
    else:
        ax.text(0.5, 0.5, "no passages", ha="center", transform=ax.transAxes)
    ax.set_xlabel("T_AB per passage (µs)")
    ax.set_ylabel("number of passages")
    ax.set_title("Entry-to-exit time T_AB of each passage", fontsize=palette.TITLE_FONTSIZE)
    return fig


def render_figures(diag, x, *, dpi: int = palette.FIGURE_DPI) -> dict[str, bytes]:
    """The four figures as PNG bytes: ``{'passage'|'envelope'|'kurtogram'|'t_ab': png}``."""
    import io

    figs = {"passage": passage_figure(diag, x), "envelope": envelope_figure(diag, x),
            "kurtogram": kurtogram_figure(diag), "t_ab": t_ab_figure(diag)}
    out = {}
    for key, fig in figs.items():
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=dpi)
        out[key] = buf.getvalue()
    return out
