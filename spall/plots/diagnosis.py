"""Figures of one diagnosis: a passage with A and B, the squared-envelope spectrum, the kurtogram and
the per-passage T_AB distribution (matplotlib ``Figure`` objects, no pyplot state)."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

__all__ = ["envelope_figure", "kurtogram_figure", "passage_figure", "render_figures", "t_ab_figure"]


def passage_figure(diag, x) -> Figure:
    fig = Figure(figsize=(9, 5))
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
    ax[0].plot(t, np.asarray(x)[i0:i1], ".-", lw=0.8, ms=3)
    ax[0].set_ylabel("raw")
    ax[1].plot(t, ev.timing[i0:i1], ".-", lw=0.8, ms=3)
    ax[1].set_ylabel("timing signal")
    for a in ax:
        a.axvline(p.t_entry_s * 1e3, color="tab:red", label="A (entry)")
        a.axvline(p.t_exit_s * 1e3, color="tab:green", label="B (exit)")
    ax[0].legend(loc="upper right")
    ax[1].set_xlabel("time, ms")
    fig.suptitle(diag.verdict[:100])
    return fig


def envelope_figure(diag, x) -> Figure:
    fig = Figure(figsize=(9, 4))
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
    ax.plot(f[m], ses[m], lw=0.8)
    for h in range(1, 6):
        if ff:
            ax.axvline(h * ff, color="tab:red", ls=":", lw=0.8)
    ax.set_xlabel("frequency, Hz")
    ax.set_ylabel("squared envelope spectrum")
    ax.set_title(f"{diag.fault_type}; band {diag.band_hz}")
    return fig


def kurtogram_figure(diag) -> Figure:
    fig = Figure(figsize=(7, 4))
    ax = fig.subplots()
    band = diag.stages.band
    kg = getattr(band, "kurtogram", None)
    km = getattr(kg, "kurtosis_map", None)
    if km is None:
        ax.text(0.5, 0.5, "no kurtogram", ha="center", transform=ax.transAxes)
        return fig
    im = ax.imshow(np.asarray(km), aspect="auto", origin="upper", extent=(0, diag.fs_hz / 2, km.shape[0], 0))
    fig.colorbar(im, ax=ax, label="spectral kurtosis")
    ax.set_xlabel("frequency, Hz")
    ax.set_ylabel("level")
    return fig


def t_ab_figure(diag) -> Figure:
    fig = Figure(figsize=(6, 4))
    ax = fig.subplots()
    t = np.array([p.t_ab_s for p in diag.passages]) * 1e6
    if t.size:
        ax.hist(t, bins=max(5, t.size // 3))
        if diag.t_ab_s is not None:
            ax.axvline(diag.t_ab_s * 1e6, color="k")
            ax.axvspan(diag.t_ab_ci_s[0] * 1e6, diag.t_ab_ci_s[1] * 1e6, color="0.8", alpha=0.5)
    ax.set_xlabel("T_AB per passage, µs")
    return fig


def render_figures(diag, x, *, dpi: int = 90) -> dict[str, bytes]:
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
