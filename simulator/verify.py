"""Verification: find entry (A) and exit (B) in the simulated yb'' itself (Cui et al. 2016, Table 2).

At entry the contact force of one ball drops to zero and at exit it comes back: the outer-race
acceleration yp'' steps (down at A, up at B), and the resonator, a 2nd-order filter of yp'', turns
each step into a **kink** of yb'': yb'' stays continuous, its slope jumps by (cr/mr)·Δyp''. Nothing
else in the model is that sharp (a ball leaving the load zone unloads smoothly, f ∝ δ^1.5), so the
kinks of a noise-free high-rate record are exactly the A and B events.

:func:`find_kinks` locates them with sub-sample precision: candidates are peaks of the third
difference (a kink is a 3rd-difference impulse, a smooth signal gives (ωh)³ of its amplitude), and
each is refined by a least-squares fit of two cubics joined continuously at a free knot τ (left and
right cubic share the value at τ, everything else is free) — the exact local form of a kink.

:func:`detect_passages` pairs a downward kink (A) with the next upward one (B) and also returns C,
the first maximum of yb'' after A, for the paper's B–C column (measuring B−C instead of B−A is the
mistake the paper warns against).

These are verification tools for noise-free, raw (``oversample=1``) simulator output at ≥ ~1 MHz
(983,040 Hz = 64× the rig rate or more): the fit window of ±8 samples must stay short against the
67 µs period of the 15 kHz resonator (at 491.52 kHz the smooth part is no longer cubic over the
window and the 0.2 mm exit is missed). The diagnostics package has its own estimators for
measured data.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize
from scipy import signal as sps

from spall_core.errors import ParameterError, SignalError

__all__ = [
    "TABLE2_WIDTHS_MM",
    "Kinks",
    "PassageTiming",
    "detect_passages",
    "find_kinks",
    "first_maximum_after",
    "reproduce_table2",
]


@dataclass(frozen=True, kw_only=True)
class Kinks:
    """Kinks found in a signal.

    Attributes
    ----------
    times_s : (n,) float64
        Kink instants, s from sample 0.
    slope_jumps : (n,) float64
        Change of slope at each kink, signal units per second (negative = the slope drops: A).
    """

    times_s: np.ndarray
    slope_jumps: np.ndarray

    def to_dict(self) -> dict:
        return {"times_s": self.times_s.tolist(), "slope_jumps": self.slope_jumps.tolist()}


@dataclass(frozen=True, kw_only=True)
class PassageTiming:
    """A, B and C of each ball passage found in the signal.

    Attributes
    ----------
    entries_s, exits_s : (n,) float64
        A and B, s from sample 0.
    c_s : (n,) float64
        C, the first maximum of the signal after A, s.
    entry_jumps, exit_jumps : (n,) float64
        Slope jumps at A (< 0) and B (> 0), signal units per second.
    """

    entries_s: np.ndarray
    exits_s: np.ndarray
    c_s: np.ndarray
    entry_jumps: np.ndarray
    exit_jumps: np.ndarray

    @property
    def t_ab_s(self) -> np.ndarray:
        return self.exits_s - self.entries_s

    @property
    def t_bc_s(self) -> np.ndarray:
        """|B − C|, s (the paper's B–C column)."""
        return np.abs(self.exits_s - self.c_s)

    def to_dict(self) -> dict:
        return {
            "entries_s": self.entries_s.tolist(),
            "exits_s": self.exits_s.tolist(),
            "c_s": self.c_s.tolist(),
            "t_ab_s": self.t_ab_s.tolist(),
            "t_bc_s": self.t_bc_s.tolist(),
            "entry_jumps": self.entry_jumps.tolist(),
            "exit_jumps": self.exit_jumps.tolist(),
        }


def _knot_fit(seg: np.ndarray, tau: float):
    """RSS and slope jump of two cubics joined continuously at ``tau`` (sample units)."""
    u = np.arange(seg.size, dtype=float)
    r = np.maximum(u - tau, 0.0)
    basis = np.column_stack([np.ones_like(u), u, u**2, u**3, r, r**2, r**3])
    coef, *_ = np.linalg.lstsq(basis, seg, rcond=None)
    resid = seg - basis @ coef
    return float(resid @ resid), float(coef[4])


def find_kinks(x, fs_hz, *, rel_threshold: float = 0.05, half_window: int = 8) -> Kinks:
    """Find slope discontinuities (kinks) of a noise-free signal with sub-sample precision.

    Parameters
    ----------
    x : (n,) array
        Signal, e.g. raw yb'' from ``simulate_record(..., oversample=1, fs_hz=983040)``.
    fs_hz : float > 0
        Sampling rate, Hz.
    rel_threshold : float in (0, 1)
        Candidates are 3rd-difference peaks above this fraction of the largest one; kinks whose
        fitted slope jump is below this fraction of the largest jump are dropped (smooth ringing).
    half_window : int >= 4
        Half-width of the local fit, samples (±8 µs at 1 MHz: short against the 15 kHz ringing).

    Returns
    -------
    Kinks
    """
    y = np.asarray(x, dtype=np.float64)
    if y.ndim != 1 or y.size < 2 * half_window + 4:
        raise SignalError(f"find_kinks needs a 1-D signal of >= {2 * half_window + 4} samples, got {y.shape}")
    if not np.all(np.isfinite(y)):
        raise SignalError("find_kinks: the signal has non-finite samples")
    if not (math.isfinite(fs_hz) and fs_hz > 0):
        raise ParameterError(f"fs_hz={fs_hz!r} must be a positive number of Hz")
    if not 0 < rel_threshold < 1:
        raise ParameterError(f"rel_threshold={rel_threshold!r} must be in (0, 1)")
    if half_window < 4:
        raise ParameterError(f"half_window={half_window!r} must be >= 4 samples")
    d3 = np.abs(np.diff(y, 3))
    # a kink between samples k and k+1 spreads over d3[k-2..k]; sum over 3 to make one peak
    score = np.convolve(d3, np.ones(3), mode="full")[: d3.size + 2]  # score[i] covers d3[i-2..i]
    top = float(score.max()) if score.size else 0.0
    if top == 0.0:
        return Kinks(times_s=np.empty(0), slope_jumps=np.empty(0))
    peaks, _ = sps.find_peaks(score, height=rel_threshold * top, distance=2 * half_window)
    times, jumps = [], []
    for pk in peaks:
        k = int(pk)  # kink between samples k and k+1 (approximately)
        lo, hi = k - half_window, k + half_window + 2
        if lo < 0 or hi > y.size:
            continue  # too close to the edge to fit
        seg = y[lo:hi]
        centre = k - lo
        grid = np.arange(centre - 2.0, centre + 3.0, 0.1)
        rss = np.array([_knot_fit(seg, g)[0] for g in grid])
        g0 = grid[int(np.argmin(rss))]
        res = optimize.minimize_scalar(
            lambda t, seg=seg: _knot_fit(seg, t)[0],
            bounds=(g0 - 0.1, g0 + 0.1),
            method="bounded",
            options={"xatol": 1e-5},
        )
        tau = float(res.x)
        _, jump = _knot_fit(seg, tau)
        times.append((lo + tau) / fs_hz)
        jumps.append(jump * fs_hz)  # per sample -> per second
    times, jumps = np.array(times), np.array(jumps)
    # large smooth ringing also raises the 3rd difference; its fitted slope jump is ~0
    keep = np.abs(jumps) >= rel_threshold * np.max(np.abs(jumps), initial=0.0)
    return Kinks(times_s=times[keep], slope_jumps=jumps[keep])


def first_maximum_after(x, fs_hz, t_s: float) -> float:
    """Time of the first local maximum of ``x`` after ``t_s`` (parabolic sub-sample refinement), s.

    Returns NaN when there is none before the end of the signal.
    """
    y = np.asarray(x, dtype=np.float64)
    i = max(math.floor(t_s * fs_hz) + 1, 1)
    while i < y.size - 1:
        if y[i] > y[i - 1] and y[i] >= y[i + 1]:
            den = y[i - 1] - 2.0 * y[i] + y[i + 1]
            frac = 0.0 if den == 0 else 0.5 * (y[i - 1] - y[i + 1]) / den
            return (i + frac) / fs_hz
        i += 1
    return math.nan


def detect_passages(x, fs_hz, *, rel_threshold: float = 0.05, half_window: int = 8) -> PassageTiming:
    """Entry (A), exit (B) and C of each ball passage in a noise-free raw yb'' record.

    A is a kink where the slope drops (the outer race's acceleration steps down), B the next kink,
    which must have a rising slope; unpaired kinks (a passage cut by the record's ends) are dropped.
    C is the first maximum of ``x`` after A.

    Parameters
    ----------
    x : (n,) array
        Noise-free raw resonator acceleration yb''.
    fs_hz : float > 0
        Its rate, Hz.
    rel_threshold, half_window
        See :func:`find_kinks`.

    Returns
    -------
    PassageTiming
    """
    kinks = find_kinks(x, fs_hz, rel_threshold=rel_threshold, half_window=half_window)
    ta, tb, ja, jb = [], [], [], []
    t, s = kinks.times_s, kinks.slope_jumps
    i = 0
    while i < t.size - 1:
        if s[i] < 0 < s[i + 1]:
            ta.append(t[i])
            tb.append(t[i + 1])
            ja.append(s[i])
            jb.append(s[i + 1])
            i += 2
        else:
            i += 1
    c = [first_maximum_after(x, fs_hz, a) for a in ta]
    return PassageTiming(
        entries_s=np.array(ta),
        exits_s=np.array(tb),
        c_s=np.array(c),
        entry_jumps=np.array(ja),
        exit_jumps=np.array(jb),
    )


#: Cui et al. (2016) Table 2 widths, mm.
TABLE2_WIDTHS_MM = (0.2, 0.4, 0.5, 2.0, 3.5, 5.0)


def raw_passages(width_mm, *, shaft_speed_hz, fs_hz=983040.0, duration_s=0.018, bearing="6307"):
    """Simulate the raw (no anti-alias filter) noise-free yb'' of one width and find A, B and C in it.

    Returns
    -------
    (SimulatedRecord, PassageTiming)
    """
    from simulator.model import simulate_record

    rec = simulate_record(
        width_mm * 1e-3,
        shaft_speed_hz=shaft_speed_hz,
        bearing=bearing,
        fs_hz=fs_hz,
        oversample=1,
        n_samples=round(duration_s * fs_hz),
    )
    return rec, detect_passages(rec.clean_signal, fs_hz)


def reproduce_table2(
    widths_mm=TABLE2_WIDTHS_MM,
    *,
    fs_hz: float = 983040.0,
    shaft_speed_hz: float = 25.0,
    duration_s: float = 0.018,
    bearing="6307",
) -> list[dict]:
    """Table 2 of Cui et al. (2016) from noise-free raw simulations: A–B and B–C found in yb''.

    Each width is simulated at ``fs_hz`` without anti-alias filter (``oversample=1``) for
    ``duration_s`` (after the default settling), and A, B, C are found by :func:`detect_passages`.

    Returns
    -------
    list of dict
        Per width: ``width_mm``, ``theory_s`` (Δφd/ωc, exact asin), ``theory_small_angle_s``
        (2L/D/ωc, the paper's form), ``ab_s`` and ``bc_s`` (means over the passages found),
        ``ab_error_pct`` and ``bc_error_pct`` (relative to ``theory_s``), ``n_passages``,
        ``ab_max_error_pct`` (worst passage).
    """
    from spall_core.bearing import get_bearing

    g = get_bearing(bearing)
    wc = float(g.cage_speed_rad_s(shaft_speed_hz))
    rows = []
    for width_mm in widths_mm:
        rec, found = raw_passages(
            width_mm, shaft_speed_hz=shaft_speed_hz, fs_hz=fs_hz, duration_s=duration_s, bearing=g
        )
        if found.entries_s.size == 0:
            raise SignalError(f"no complete passage found for L = {width_mm} mm; lengthen duration_s")
        ab = float(np.mean(found.t_ab_s))
        bc = float(np.mean(found.t_bc_s))
        theory = rec.t_ab_s
        rows.append(
            {
                "width_mm": float(width_mm),
                "theory_s": theory,
                "theory_small_angle_s": 2.0 * width_mm * 1e-3 / g.outer_race_diameter_m / wc,
                "ab_s": ab,
                "ab_error_pct": 100.0 * (ab - theory) / theory,
                "ab_max_error_pct": float(100.0 * np.max(np.abs(found.t_ab_s - theory)) / theory),
                "bc_s": bc,
                "bc_error_pct": 100.0 * abs(bc - theory) / theory,
                "n_passages": int(found.entries_s.size),
            }
        )
    return rows
