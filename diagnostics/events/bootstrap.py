"""Step 6 — the bootstrap: T_AB's sampling distribution from re-averaged, re-fitted templates.

Passages whose T_AB disagrees with the others (robust MAD rule) are dropped and the template re-fitted
on the agreeing ones; templates re-averaged from passages drawn with replacement are re-fitted by a
few batched Gauss–Newton steps from that solution.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from diagnostics.events.fit import TwoEventFit, _gauss_newton
from diagnostics.events.influence import Influence, reject_outliers
from diagnostics.events.passages import MIN_PASSAGES
from diagnostics.events.settings import EventSettings

__all__ = ["Bootstrap", "bootstrap_t_ab", "inlier_fit", "resample"]


@dataclass(frozen=True, kw_only=True, eq=False)
class Bootstrap:
    """The template fit on the inlier passages and the bootstrap T_AB (samples)."""

    t_a: float
    t_b: float
    inliers: np.ndarray
    t_ab: np.ndarray
    notes: tuple[str, ...] = ()


def bootstrap_t_ab(fit: TwoEventFit, influence: Influence, settings: EventSettings) -> Bootstrap:
    """Drop the outlying passages, re-fit the template on the others and bootstrap its T_AB."""
    return resample(fit, inlier_fit(fit, influence, settings), settings)


def inlier_fit(fit: TwoEventFit, influence: Influence, settings: EventSettings) -> Bootstrap:
    """The first half of :func:`bootstrap_t_ab`: the outlying passages dropped and the template re-fitted
    on the others; ``t_ab`` is still empty (:func:`resample` fills it)."""
    n_pass = fit.windows.shape[0]
    inliers = reject_outliers(influence.t_b - influence.t_a, k=settings.outlier_k)
    if inliers.sum() < MIN_PASSAGES:  # too few agree to call the rest outliers: keep them all
        inliers = np.ones(n_pass, bool)
    t_a, t_b, notes = fit.t_a, fit.t_b, ()
    if not inliers.all():
        # the fit on the agreeing passages only
        nn, seg_windows = _fit_window(fit)
        t_a, t_b = _gauss_newton(seg_windows[inliers].mean(axis=0), nn, fit.pulse, t_a, t_b)
        notes = (f"{int((~inliers).sum())} of {n_pass} passages dropped as outliers",)
    return Bootstrap(t_a=t_a, t_b=t_b, inliers=inliers, t_ab=np.empty(0), notes=notes)


def resample(fit: TwoEventFit, inlier: Bootstrap, settings: EventSettings, *,
             segments: np.ndarray | None = None) -> Bootstrap:
    """The second half of :func:`bootstrap_t_ab`: T_AB of the re-averaged inlier templates.

    ``segments``: the passages' samples in the fit window (``fit.windows[:, w_lo:w_hi]``), when
    ``fit`` no longer holds its windows (:func:`~diagnostics.events.step_template.fit_reading`).
    """
    nn, seg_windows = _fit_window(fit)
    if segments is not None:
        seg_windows = segments
    boot = _bootstrap_t_ab(seg_windows[inlier.inliers], nn, fit.pulse, inlier.t_a, inlier.t_b,
                           n_boot=settings.n_bootstrap, rng=settings.seed)
    return dataclasses.replace(inlier, t_ab=boot)


def _fit_window(fit):
    """Sample times and passage segments of the fit window."""
    w_lo, w_hi = fit.window
    return np.arange(w_lo, w_hi, dtype=float), fit.windows[:, w_lo:w_hi]


#: Elements of one gathered block of resampled passages in :func:`_bootstrap_t_ab` (bounds memory).
_GATHER_BLOCK = 1 << 22


def _dot(u, v):
    """``Σ_w u[w]·v[w]`` for every replicate (columns), summed in window order from 0.

    The order ``np.einsum("bwi,bwj->bij", ...)`` sums in (checked in the tests), a sum along the
    leading axis; einsum spent its time on the small inner axes of the (replicates, width, 4) stacks.
    """
    return np.add.reduce(u * v, axis=0, initial=0.0)


def _gram(cols):
    """(replicates, k, k) Gram matrices ``Σ_w c_i[w]·c_j[w]`` of k columns (width, replicates)."""
    k = len(cols)
    g = np.empty((cols[0].shape[1], k, k))
    for i in range(k):
        for j in range(i, k):
            g[:, i, j] = g[:, j, i] = _dot(cols[i], cols[j])
    return g


def _cross(cols, y):
    """(replicates, k): ``Σ_w c_i[w]·y[w]`` of k columns and y, all (width, replicates)."""
    return np.stack([_dot(c, y) for c in cols], axis=-1)


def _bootstrap_t_ab(windows, n, pulse, t_a, t_b, *, n_boot, rng, n_iter=3):
    """T_AB (samples) of bootstrap templates: passages resampled with replacement, each re-fitted by a
    few (batched) Gauss–Newton steps from the template solution."""
    gen = np.random.default_rng(rng)
    k = windows.shape[0]
    draws = gen.integers(0, k, size=(int(n_boot), k))
    # averaged a block of replicates at a time: the gathered (n_boot, k, width) array is GiBs on a
    # long record (k passages); each replicate's mean is summed in the same order either way
    tpl = np.empty((draws.shape[0], windows.shape[1]))
    step = max(1, _GATHER_BLOCK // max(k * windows.shape[1], 1))
    for a in range(0, draws.shape[0], step):
        tpl[a:a + step] = windows[draws[a:a + step]].mean(axis=1)
    ta = np.full(tpl.shape[0], float(t_a))
    tb = np.full(tpl.shape[0], float(t_b))
    tpl_t = tpl.T  # (width, replicates): the sums over the window run over the leading axis
    for _ in range(n_iter):
        # both onsets of every replicate read from the tables at once, (width, replicates) each
        (pa, pb), (da, db) = pulse.with_derivative(n[None, :, None] - np.stack([ta, tb])[:, None, :])
        coef = np.linalg.solve(_gram((pa, pb)) + 1e-12 * np.eye(2),
                               _cross((pa, pb), tpl_t)[..., None])[..., 0]
        resid = tpl - (pa.T * coef[:, :1] + pb.T * coef[:, 1:])
        jac = (pa, pb, -coef[:, 0] * da, -coef[:, 1] * db)
        jtj = _gram(jac) + 1e-12 * np.eye(4)
        step = np.linalg.solve(jtj, _cross(jac, resid.T)[..., None])[..., 0]
        scale = np.minimum(1.0, 1.0 / np.maximum(np.abs(step[:, 2:]).max(axis=1), 1e-12))
        ta, tb = ta + scale * step[:, 2], tb + scale * step[:, 3]
    return tb - ta
