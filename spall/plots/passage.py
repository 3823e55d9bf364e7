"""The averaged passage of a real recording: its level over one ball passage, the located entry (A)
and exit (B), and the documented extent of the defect beside them."""

from __future__ import annotations

import math

import numpy as np

from spall.plots import palette

__all__ = ["plot_averaged_passage"]


def plot_averaged_passage(ax, t_s, level, *, t_entry_s, t_exit_s, t_documented_s=None, t_echo_entry_s=None,
                          exit_from_hz: float | None = None, title: str = "",
                          level_label: str = "averaged level (a.u.)", legend: bool = True,
                          sized: bool = True, echo_carries: bool = False):
    """Draw an averaged passage on ``ax``, with A, B and the documented entry-to-exit time.

    A real spall shows as a weak entry event followed by a strong exit impact; averaging the
    squared envelope over the hundreds of passages of a record brings both out of the noise. The
    measured T_AB = B − A is drawn beside the time Δφ/ωc that the documented angular extent Δφ implies
    (Cui et al. 2016, Eq. 13), started at A, so that the reader sees at once whether they agree.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    t_s, level : (n,) arrays
        Time (s, any origin) and the averaged level at those times.
    t_entry_s, t_exit_s : float or None
        Located A and B, on the same time axis as ``t_s`` (None: not located, not drawn).
    t_documented_s : float, optional
        Entry-to-exit time implied by the documented defect size, s (drawn from A, or from the
        start of the axis when A is not located).
    t_echo_entry_s : float, optional
        The echo estimator's entry: one echo delay before B (dashed; None: no accepted echo).
    exit_from_hz : float, optional
        B was timed in faster bands, from this frequency up (said in its label: the drawn level is a
        slower band's, whose mode keeps swelling after the strike, so its peak comes after B).
    title : str
    level_label : str
        Y-axis label (the level's units).
    legend : bool
    sized : bool
        Whether the diagnosis gave a width from these events. When it did not (the entry was refused:
        not separable, the estimators disagree, ...), A and B are drawn dotted and grey as the refused
        reading they are, without the measured-T_AB arrow.
    echo_carries : bool
        The width came from the echo delay while the entry-onset reading was refused: A is drawn as
        the refused onset reading and the measured T_AB runs from the echo entry to B.

    Returns
    -------
    matplotlib.axes.Axes
    """
    t = np.asarray(t_s, dtype=float)
    y = np.asarray(level, dtype=float)
    if t.shape != y.shape or t.ndim != 1 or t.size < 2:
        raise ValueError(f"t_s and level must be 1-D arrays of the same length >= 2 "
                         f"(got {t.shape}, {y.shape})")
    ms = 1e3
    ax.plot(t * ms, y, lw=0.9, color=palette.SIGNAL, label="averaged passage")
    def finite(v):
        return v is not None and math.isfinite(v)

    echo_carries = echo_carries and sized and finite(t_echo_entry_s)
    refused = "" if sized else ", refused"
    style = dict(lw=1.6) if sized else dict(lw=1.2, ls=":", color=palette.REFUSED)
    if finite(t_entry_s):
        # where the echo carries the width, the onset reading's A is the refused one
        a_style, a_label = ((dict(lw=1.2, ls=":", color=palette.REFUSED), "A (entry onset, refused)")
                            if echo_carries else ({"color": palette.A, **style}, f"A (entry{refused})"))
        ax.axvline(t_entry_s * ms, **a_style, label=f"{a_label} {t_entry_s * ms:.3f} ms")
    if finite(t_exit_s):
        timed = "" if exit_from_hz is None else f", bands ≥ {exit_from_hz / 1e3:.1f} kHz"
        ax.axvline(t_exit_s * ms, **{"color": palette.B, **style},
                   label=f"B (exit{timed}) {t_exit_s * ms:.3f} ms")
    if finite(t_echo_entry_s):
        ax.axvline(t_echo_entry_s * ms, color=palette.A, lw=1.6 if echo_carries else 1.2, ls="--",
                   label=f"echo entry{' (carries the width)' if echo_carries else ''} "
                         f"{t_echo_entry_s * ms:.3f} ms")
    if echo_carries:
        t_entry_s = t_echo_entry_s
    located = [v for v in (t_entry_s, t_exit_s) if finite(v)]
    if len(located) == 2 and sized:
        top = float(np.nanmax(y))
        ax.annotate("", xy=(t_exit_s * ms, top), xytext=(t_entry_s * ms, top),
                    arrowprops={"arrowstyle": "<->", "color": "k", "lw": 0.9})
        ax.text(0.5 * (t_entry_s + t_exit_s) * ms, top, f"measured T_AB {(t_exit_s - t_entry_s) * ms:.3f} ms",
                ha="center", va="bottom", fontsize=palette.LEGEND_FONTSIZE)
    if t_documented_s is not None and math.isfinite(t_documented_s) and t_documented_s > 0:
        start = t_entry_s if t_entry_s is not None and math.isfinite(t_entry_s) else float(t[0])
        ax.axvspan(start * ms, (start + t_documented_s) * ms, color=palette.NOMINAL, alpha=0.18, lw=0,
                   label=f"documented extent Δφ/ωc = {t_documented_s * ms:.3f} ms")
    ax.set_xlim(t[0] * ms, t[-1] * ms)
    ax.set_xlabel("time in the passage (ms)")
    ax.set_ylabel(level_label)
    if title:
        ax.set_title(title, fontsize=palette.TITLE_FONTSIZE, loc="left")
    if legend:
        # headroom above the passage for the legend, so it hides none of the events
        top = float(np.nanmax(y))
        ax.set_ylim(top=top + 1.1 * (top - min(float(np.nanmin(y)), 0.0)))
        ax.legend(fontsize=palette.LEGEND_FONTSIZE - 1, loc="upper left", framealpha=0.9)
    return ax
