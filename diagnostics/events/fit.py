"""Step 4 — the two-event fit on the averaged passage: B, then A, then both jointly.

B is the strongest pulse near the aligned exit. A is anchored at the broadband onset of the passage
(a variance change point, then the earliest downward step of comparable height that explains most of
the local variance) and fitted in the timing signal within ±1.5 samples of it; both onsets are then
fitted jointly by variable projection (Gauss–Newton; ``y(n) = a·p(n − tA) + b·p(n − tB)``,
amplitudes linear, onsets continuous). When T_AB is long enough a second pass in a narrower band
further above the modes refines them (the trap at L ≈ 1 mm).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass

import numpy as np

from diagnostics.envelope import analytic_signal
from diagnostics.events.passages import Passages, _change_point, _windows, average
from diagnostics.events.settings import EventSettings
from diagnostics.events.timing import StepPulse, lowpass_step, step_pulse, timing_signal
from diagnostics.filters import butter_sos, sosfiltfilt
from spall_core.errors import SignalError

__all__ = ["TwoEventFit", "fit_residual", "fit_two_events", "refine_fit"]

#: Machine epsilon of float64 (lstsq's default rcond per dimension; np.finfo costs microseconds per
#: call, and _lstsq_stack is called ~90 times per record).
_EPS = float(np.finfo(float).eps)

try:  # the generalized ufunc behind np.linalg.lstsq (see _lstsq_stack)
    from numpy.linalg._umath_linalg import lstsq as _UMATH_LSTSQ
except ImportError:  # pragma: no cover - a numpy without it: one lstsq call per matrix
    _UMATH_LSTSQ = None

#: B is searched within ±8 samples of the aligned exit (the alignment's own residual is ~1 sample),
#: on a grid of ±4 samples by 1/4 sample around the envelope's maximum.
EXIT_SEARCH_HALF = 8
EXIT_GRID_HALF, EXIT_GRID_STEP = 4.0, 0.25
#: Samples kept between the longest interval searched and the window start (onset-scan room).
ENTRY_LEAD = 6
#: High-pass (2nd order, fraction of Nyquist) under the change-point search: removes the slow
#: pedestal mode, keeps the broadband activity the entry starts.
ACTIVITY_HIGHPASS = 0.03
#: Coarse onset grid: ±8 samples around the change point and the last 6 samples before B (a small
#: spall's A sits there), by 1/4 sample, ending 0.75 sample before B (two pulses closer than that
#: are one pulse).
ONSET_HALF, ONSET_BEFORE_B, ONSET_STEP, MIN_SEPARATION = 8.0, 6.0, 0.25, 0.75
#: Fine entry grid: ±1.5 samples around the coarse onset by 1/8 sample.
ENTRY_HALF, ENTRY_STEP = 1.5, 0.125
#: The joint fit may move A or B at most this far from the scan (samples) — beyond it the fit has
#: left the events; the refining pass, which starts from the fit, at most half as far.
MAX_MOVE, MAX_MOVE_REFINE = 3.0, 1.5
#: Gauss–Newton iterations of the joint fit (converged to < 1e-3 sample from a scan start).
N_GAUSS_NEWTON = 8


@dataclass(frozen=True, kw_only=True, eq=False)
class TwoEventFit:
    """A and B fitted on the averaged passage (template samples).

    ``y``, ``windows``, ``template``, ``noise_rms`` and ``pulse`` are those of the timing band the
    fit was finally made in (the refining band when it was used).
    """

    t_a: float
    t_b: float
    amp_a: float
    amp_b: float
    window: tuple[int, int]
    t_onset: float
    onset_share: float
    pulse: StepPulse
    y: np.ndarray
    windows: np.ndarray
    template: np.ndarray
    noise_rms: float
    notes: tuple[str, ...] = ()

    @property
    def coef(self) -> np.ndarray:
        return np.array([self.amp_a, self.amp_b])


def fit_two_events(y, passages: Passages, period, settings: EventSettings) -> TwoEventFit:
    """B, A and their joint fit on the template of ``passages`` (timing signal ``y``)."""
    notes = []
    template, template_raw, pre = passages.template, passages.template_raw, passages.pre
    pulse = step_pulse(settings)
    step = lowpass_step(settings)
    n = np.arange(passages.length, dtype=float)
    # B: the strongest pulse near the aligned exit
    env = np.abs(analytic_signal(template))
    half = EXIT_SEARCH_HALF
    b_c = float(np.argmax(env[pre - half:pre + half + 1]) + pre - half)
    exit_grid = np.arange(b_c - EXIT_GRID_HALF, b_c + EXIT_GRID_HALF + 0.01, EXIT_GRID_STEP)
    _, t_b0, amp_b = _single_scan(template, n, pulse, exit_grid)
    if t_b0 is None:
        raise SignalError("no exit pulse could be fitted in the averaged passage")
    # A: where the passage's broadband activity starts, of the opposite sign
    t_max = settings.max_angle_fraction * period
    lo = int(max(2, t_b0 - t_max - ENTRY_LEAD))
    activity = sosfiltfilt(butter_sos(2, ACTIVITY_HIGHPASS, "highpass"), template_raw)
    cp = lo + _change_point(activity[lo:int(t_b0)])
    # coarse entry: the downward band-limited step in the averaged record around where the activity
    # starts, and right before B (for a small spall A sits there)
    onset_grid = np.union1d(
        np.arange(max(lo, cp - ONSET_HALF), min(t_b0 - MIN_SEPARATION, cp + ONSET_HALF) + 1e-9, ONSET_STEP),
        np.arange(max(lo, t_b0 - ONSET_BEFORE_B), t_b0 - MIN_SEPARATION + 1e-9, ONSET_STEP))
    t_on, onset_share = _onset_scan(template_raw, n, step, onset_grid, sign=-np.sign(amp_b))
    if t_on is None:
        t_on = float(cp)
        notes.append("no entry step found where the passage's activity starts")
    entry_grid = np.arange(max(lo, t_on - ENTRY_HALF), min(t_b0 - MIN_SEPARATION, t_on + ENTRY_HALF) + 1e-9,
                           ENTRY_STEP)
    t_a0, _ = _scan_entry(template, n, pulse, t_b0, amp_b, entry_grid, settings)
    if t_a0 is None:
        raise SignalError("no entry pulse of the opposite sign to the exit pulse")
    t_a, t_b, coef, window = _fit_pair(template, pulse, t_a0, t_b0, settings.fit_margin_samples,
                                       max_move=MAX_MOVE)
    if (t_a, t_b) == (t_a0, t_b0):
        notes.append("joint fit moved far from the scan; kept the scan values")
    return TwoEventFit(t_a=t_a, t_b=t_b, amp_a=float(coef[0]), amp_b=float(coef[1]), window=window,
                       t_onset=t_on, onset_share=onset_share, pulse=pulse, y=y, windows=passages.windows,
                       template=template, noise_rms=passages.noise_rms, notes=tuple(notes))


def refine_fit(source, fs, passages: Passages, fit: TwoEventFit, settings: EventSettings, *,
               spectrum: np.ndarray | None = None) -> TwoEventFit:
    """Second pass in ``refine_highpass_fractions`` when T_AB is at least ``refine_min_samples``.

    The first pass has placed A and B, so the longer pulse of the narrower band no longer risks a
    wrong lobe, and less of the ringing A excites leaks under B. ``fit`` comes back unchanged when
    the pass is off, too short, or moves the events too far. ``spectrum``: the record's
    :func:`~diagnostics.events.timing.padded_spectrum`, when the first pass has it.
    """
    if settings.refine_highpass_fractions is None or (fit.t_b - fit.t_a) < settings.refine_min_samples:
        return fit
    refine = _refine_settings(tuple(settings.refine_highpass_fractions), tuple(settings.lowpass_fractions))
    y2 = timing_signal(source, fs, settings=refine, spectrum=spectrum)
    windows2 = _windows(y2, passages.anchors - passages.pre, passages.length)
    pulse2 = step_pulse(refine)
    t_a2, t_b2, coef2, window2 = _fit_pair(windows2.mean(axis=0), pulse2, fit.t_a, fit.t_b,
                                           settings.fit_margin_samples, max_move=MAX_MOVE_REFINE)
    if (t_a2, t_b2) == (fit.t_a, fit.t_b):
        return fit
    template, noise_rms = average(windows2)
    return dataclasses.replace(fit, t_a=t_a2, t_b=t_b2, amp_a=float(coef2[0]), amp_b=float(coef2[1]),
                               window=window2, pulse=pulse2, y=y2, windows=windows2, template=template,
                               noise_rms=noise_rms)


@functools.lru_cache(maxsize=8)
def _refine_settings(highpass: tuple, lowpass: tuple) -> EventSettings:
    """The refining pass's timing band (validated once per band, not on every record)."""
    return EventSettings(highpass_fractions=highpass, lowpass_fractions=lowpass,
                         refine_highpass_fractions=None)


def fit_residual(fit: TwoEventFit) -> float:
    """Share of the fit window's energy the two-pulse model leaves unexplained, beyond the template's
    own noise (≈ 0 when the model holds)."""
    w_lo, w_hi = fit.window
    nn = np.arange(w_lo, w_hi, dtype=float)
    seg = fit.template[w_lo:w_hi]
    rss = _pair_rss(seg, nn, fit.pulse, fit.t_a, fit.t_b)[0]
    return float((rss - seg.size * fit.noise_rms**2) / max(seg @ seg, 1e-300))


# ---------------------------------------------------------------------------------------------------
# the pieces
def _pair_design(pulse, n, t_a, t_b):
    """Columns ``p(n − tA), p(n − tB)``: the two steps of one passage."""
    return _pair_columns(pulse, n, t_a, t_b)[0]


def _pair_columns(pulse, n, t_a, t_b):
    """``(design, p'(n − tA), p'(n − tB))``: the two steps of one passage and their slopes.

    Both onsets are read from the tables at once (:meth:`StepPulse.with_derivative`): the same
    values as one :func:`_pair_design` and two ``pulse.derivative`` calls, in contiguous arrays.
    """
    p, dp = pulse.with_derivative(n[None, :] - np.array([[float(t_a)], [float(t_b)]]))
    return np.ascontiguousarray(p.T), dp[0], dp[1]  # column_stack's (m, 2) C-ordered copy


def _lstsq1(a, b):
    """``np.linalg.lstsq(a, b, rcond=None)[0]`` for one matrix (see :func:`_lstsq_stack`; the
    generalized ufunc called on the matrix itself: ~60 calls per record in the joint fits)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    m, p = a.shape
    if _UMATH_LSTSQ is None or m == 0 or p == 0:
        return _lstsq_stack(a[None], b[None])[0]
    with np.errstate(all="ignore"):
        x = _UMATH_LSTSQ(a, b[:, None], _EPS * max(m, p), signature="ddd->ddid")[0][:, 0]
    if not np.isfinite(x).all():  # a failed solve: lstsq's own error (or result) instead
        return np.linalg.lstsq(a, b, rcond=None)[0]
    return x


def _pair_rss(y, n, pulse, t_a, t_b):
    m = _pair_design(pulse, n, t_a, t_b)
    coef = _lstsq1(m, y)
    r = y - m @ coef
    return float(r @ r), coef


def _single_scan(y, n, pulse, grid, *, sign=None, half=10.0):
    """Best single pulse position on ``grid`` (largest explained energy), optionally of one sign."""
    grid = np.asarray(grid, float)
    # every grid point's pulse over the whole passage at once (elementwise: p(n[m] − t) = p(n − t)[m])
    shifted = n[None, :] - grid[:, None]
    inside = np.abs(shifted) < half
    table = pulse(shifted)
    first, count = _run_bounds(inside)
    vv, yv = np.zeros(grid.size), np.zeros(grid.size)
    # the points whose windows hold the same number of samples at once: batched matmul makes the
    # same dot products as one ``v @ v`` and ``y[m] @ v`` each (see _rss_stack)
    for size in np.unique(count).tolist():
        sel, idx = _runs_of_length(first, count, size)
        v, ym = table[sel[:, None], idx], y[idx]
        vv[sel] = np.matmul(v[:, None, :], v[:, :, None])[:, 0, 0]
        yv[sel] = np.matmul(ym[:, None, :], v[:, :, None])[:, 0, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        a = yv / vv
        gain = a * yv
    # the first point of largest gain above 0 (a strict "gain > best" scan from 0: NaN never wins)
    ok = (vv > 0) & (gain > 0)
    if sign is not None:
        ok &= np.sign(a) == sign
    if not ok.any():
        return 0.0, None, 0.0
    j = np.flatnonzero(ok)[np.argmax(gain[ok])]
    return gain[j], float(grid[j]), float(a[j])


def _runs(inside):
    """``[np.flatnonzero(row) for row in inside]`` for rows that are each one run of consecutive
    True (a window ``lo < n < hi`` over the increasing sample index ``n``)."""
    first, count = _run_bounds(inside)
    return [np.arange(f, f + c) for f, c in zip(first.tolist(), count.tolist(), strict=True)]


def _run_bounds(inside):
    """(first index, length) of each row's run (see :func:`_runs`)."""
    return np.argmax(inside, axis=1), inside.sum(axis=1)


def _runs_of_length(first, count, size):
    """Rows whose run is ``size`` long and their sample indices ``(rows, size)``: the rows of
    :func:`_runs` of that length stacked (a run is ``first + arange(size)``)."""
    sel = np.flatnonzero(count == size)
    return sel, first[sel][:, None] + np.arange(size)[None, :]


def _rss_stack(y, a, coef):
    """``r @ r`` with ``r = y[i] − a[i] @ coef[i]`` for every i of a stack: batched ``matmul``, which
    makes the same matrix-vector and dot products per matrix as one ``@`` each (checked in the tests
    against the one-by-one forms)."""
    r = y - np.matmul(a, coef[:, :, None])[:, :, 0]
    return np.matmul(r[:, None, :], r[:, :, None])[:, 0, 0]


def _lstsq_stack(a, b):
    """``np.linalg.lstsq(a[i], b[i])[0]`` for every i of a stack a (k, m, p), b (k, m) → (k, p).

    The LAPACK routine behind ``lstsq`` called once on the whole stack (numpy's own generalized
    ufunc, which ``lstsq`` calls for a single matrix): the same solution bit for bit, without the
    per-call overhead. Falls back to one ``lstsq`` per matrix where that private ufunc is missing.
    """
    a, b = np.asarray(a, float), np.asarray(b, float)
    if _UMATH_LSTSQ is None or 0 in a.shape:
        return np.array([np.linalg.lstsq(ai, bi, rcond=None)[0] for ai, bi in zip(a, b, strict=True)])
    m, p = a.shape[-2:]
    rcond = _EPS * max(m, p)  # lstsq's default
    with np.errstate(all="ignore"):
        x = _UMATH_LSTSQ(a, b[..., None], rcond, signature="ddd->ddid")[0][..., 0]
    if not np.isfinite(x).all():  # a failed solve: lstsq's own error (or result) instead
        return np.array([np.linalg.lstsq(ai, bi, rcond=None)[0] for ai, bi in zip(a, b, strict=True)])
    return x


def _onset_scan(y, n, step, grid, *, sign, before=6.0, after=2.0, keep=0.8, min_height=0.25):
    """Coarse onset of a band-limited step of the given sign.

    Over a short window reaching mostly before the onset (where the passage is still quiet), compare
    "linear background" with "linear background + step at t" by the share of the window's variance the
    step explains. Ringing later in the passage can look like a step over a few samples, but the entry
    is the *first* place where one appears: the earliest local maximum within ``keep`` of the best share
    — among steps at least ``min_height`` of the largest well-explained one (the share is scale-free, so
    a small noise dip in a quiet stretch must not pass for the entry).
    """
    grid = np.asarray(grid, float)
    shares = np.zeros(len(grid))
    heights = np.zeros(len(grid))
    inside = (n[None, :] > grid[:, None] - before) & (n[None, :] < grid[:, None] + after)
    first, count = _run_bounds(inside)
    # the onsets whose windows hold the same number of samples are solved as one stack (the
    # same LAPACK solve per window as one call each, without ~450 calls' overhead per record)
    for n_in in np.unique(count[count >= 5]).tolist():
        sel, idx = _runs_of_length(first, count, n_in)
        ym_all, rel_all = y[idx], n[idx] - grid[sel][:, None]
        base_all = np.stack([np.ones_like(rel_all), rel_all], axis=-1)
        full_all = np.concatenate([base_all, step(rel_all)[..., None]], axis=-1)
        c1_all = _lstsq_stack(full_all, ym_all)
        ok = np.sign(c1_all[:, 2]) == sign
        if not ok.any():
            continue
        # the background-only fit only where the step has the sign looked for (each matrix of a
        # stack is solved on its own: the same solutions as solving them all)
        base_ok, ym_ok = base_all[ok], ym_all[ok]
        rss0 = _rss_stack(ym_ok, base_ok, _lstsq_stack(base_ok, ym_ok))
        rss1 = _rss_stack(ym_ok, full_all[ok], c1_all[ok])
        at = np.asarray(sel)[ok]
        shares[at] = 1.0 - rss1 / np.maximum(rss0, 1e-300)
        heights[at] = np.abs(c1_all[ok, 2])
    return _first_onset(grid, shares, heights, keep=keep, min_height=min_height)


def _first_onset(grid, shares, heights, *, keep, min_height):
    """(onset, share) of the earliest local maximum of the explained share among the tall steps
    (height ≥ ``min_height`` of the tallest well-explained one) within ``keep`` of the best share;
    (None, 0) when no onset explains anything."""
    if not shares.any():
        return None, 0.0
    good = shares >= 0.5 * shares.max()
    tall = heights >= min_height * heights[good].max()
    padded = np.r_[-1.0, shares, -1.0]
    local = (shares >= padded[:-2]) & (shares >= padded[2:])
    peaks = np.flatnonzero(local & tall & (shares >= keep * shares[tall].max()))
    if peaks.size == 0:
        peaks = np.flatnonzero(tall)
    return float(grid[peaks[0]]), float(shares[peaks[0]])


def _fit_pair(template, pulse, t_a0, t_b0, margin, *, max_move):
    """Joint least-squares onsets of the two pulses near (t_a0, t_b0) (Gauss–Newton; the amplitudes
    are linear and solved at every step, i.e. variable projection).

    Returns ``t_a, t_b, amplitudes, (lo, hi)`` with the window used; the start values come back when
    the optimum moves more than ``max_move`` samples (a sign the fit left the events).
    """
    n = np.arange(template.size, dtype=float)
    lo = max(0, int(t_a0 - margin))
    hi = min(template.size, int(t_b0 + margin) + 1)
    nn, yy = n[lo:hi], template[lo:hi]

    t_a, t_b = _gauss_newton(yy, nn, pulse, float(t_a0), float(t_b0), n_iter=N_GAUSS_NEWTON)
    if abs(t_a - t_a0) > max_move or abs(t_b - t_b0) > max_move or t_b <= t_a:
        t_a, t_b = float(t_a0), float(t_b0)
    _, coef = _pair_rss(yy, nn, pulse, t_a, t_b)
    return t_a, t_b, coef, (lo, hi)


def _gauss_newton(y, n, pulse, t_a, t_b, n_iter=3):
    """A few Gauss–Newton steps of the two-pulse fit from (t_a, t_b)."""
    jac = np.empty((n.size, 4))
    for _ in range(n_iter):
        design, slope_a, slope_b = _pair_columns(pulse, n, t_a, t_b)
        coef = _lstsq1(design, y)
        # the columns [design, -a·p'(n − tA), -b·p'(n − tB)] written in place (column_stack's numbers)
        jac[:, :2] = design
        np.multiply(-coef[0], slope_a, out=jac[:, 2])
        np.multiply(-coef[1], slope_b, out=jac[:, 3])
        _, _, d_a, d_b = _lstsq1(jac, y - design @ coef).tolist()
        # a step larger than a sample means the linearisation is not to be trusted: damp it
        scale = min(1.0, 1.0 / max(abs(d_a), abs(d_b), 1e-12))
        t_a, t_b = t_a + scale * d_a, t_b + scale * d_b
    return float(t_a), float(t_b)


def _scan_entry(y, n, pulse, t_b, amp_b, grid, settings):
    """Entry onset on ``grid``: two-pulse fit (B re-fitted) of least RSS whose A has B's opposite sign."""
    grid = np.asarray(grid, float)
    margin = settings.fit_margin_samples
    inside = (n[None, :] > grid[:, None] - margin) & (n[None, :] < t_b + margin)
    first, count = _run_bounds(inside)
    rss, coef = np.zeros(grid.size), np.zeros((grid.size, 2))
    # windows of one length solved as one stack (_lstsq_stack: the same solutions as _pair_rss)
    for size in np.unique(count).tolist():
        sel, idx = _runs_of_length(first, count, size)
        nn = n[idx]
        design = np.stack([pulse(nn - grid[sel][:, None]), pulse(nn - t_b)], axis=-1)
        yy = y[idx]
        coef[sel] = _lstsq_stack(design, yy)
        rss[sel] = _rss_stack(yy, design, coef[sel])
    # compare windows of different length by the RSS per sample; the first least one of the onsets
    # whose A has B's opposite sign (a strict "<" scan from inf: NaN never wins)
    r = rss / count
    ok = (np.sign(coef[:, 0]) == -np.sign(amp_b)) & (np.sign(coef[:, 1]) == np.sign(amp_b)) & (r < math.inf)
    if not ok.any():
        return None, 0.0
    j = np.flatnonzero(ok)[np.argmin(r[ok])]
    return float(grid[j]), float(coef[j, 0])
