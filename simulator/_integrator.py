"""Compiled fixed-step RK4 of the 5-DOF model, split at every defect entry/exit (Cui et al. 2016, Eq. 1–11).

State vector (SI): ``[xs, ys, xp, yp, yb, xs', ys', xp', yp', yb']``.

Why the step is split: when a ball enters or leaves the defect, βj switches and the contact force
jumps. A fixed step straddling the jump integrates a discontinuous right-hand side and converges
only to first order (0.5–1 % waveform error even at 1 MHz). The entry/exit instants are known from
the kinematics, so each step that contains one is cut there and RK4 keeps its 4th order.

Why it is fast: ball angles are ``θc(t) + aj`` with one cage angle θc(t) shared by all balls and a
per-ball constant aj (pocket position + slip offset), so each stage needs one ``cos/sin`` of θc and
two multiplications per ball (angle addition) instead of one ``cos/sin`` per ball; a ball whose
compression δj is not positive costs no ``sqrt``.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from simulator.contact import _FASTMATH, _race_forces

__all__ = ["N_PARAMS", "integrate", "pack_parameters", "static_equilibrium"]

#: Layout of the packed parameter vector ``p`` passed to the kernel.
_P_NAMES = (
    "ms", "mp", "mr", "ks", "cs", "kp", "cp", "kr", "cr", "kb", "c", "cd", "fr", "w0", "a", "tm", "tw",
)  # fmt: skip
N_PARAMS = len(_P_NAMES)



def pack_parameters(
    params, *, cage_speed_rad_s: float, drift_a: float = 0.0, drift_tm_s: float = 0.0, film_m: float = 0.0
):
    """Pack :class:`~simulator.params.ModelParameters`, the cage-angle law and the contact film into the
    kernel vector (``tw = film_m``, the width of :func:`simulator.contact.contact_force_n`'s onset; 0 =
    the paper's dry Hertz law).

    The cage angle is ``θc(t) = w0·(t + a·((t − tm)² − tm²))`` (``a = 0``: constant speed), i.e. the
    cage speed ``w0·(1 + 2a·(t − tm))`` varies linearly and equals ``w0`` at ``t = tm``.
    """
    p = params
    return np.array(
        [
            p.ms_kg,
            p.mp_kg,
            p.mr_kg,
            p.ks_n_m,
            p.cs_n_s_m,
            p.kp_n_m,
            p.cp_n_s_m,
            p.kr_n_m,
            p.cr_n_s_m,
            p.kb_n_m1_5,
            p.clearance_m,
            p.depth_m,
            p.load_n,
            cage_speed_rad_s,
            drift_a,
            drift_tm_s,
            film_m,
        ],
        dtype=np.float64,
    )


@numba.njit(cache=True, inline="always")
def _cage_angle(t, w0, a, tm):
    return w0 * (t + a * ((t - tm) * (t - tm) - tm * tm))


@numba.njit(cache=True, fastmath=_FASTMATH, inline="always")
def _deriv(y, cth, sth, ca, sa, dep, p, out):
    """Right-hand side of Eq. 1 at one instant; ``cth, sth`` = cos/sin of the cage angle, ``dep[j]`` =
    βj·cd, the depth ball j sees."""
    ms = p[0]
    mp = p[1]
    mr = p[2]
    ks = p[3]
    cs = p[4]
    kp = p[5]
    cp = p[6]
    kr = p[7]
    cr = p[8]
    fr = p[12]
    fx, fy = _race_forces(y[0] - y[2], y[1] - y[3], cth, sth, ca, sa, dep, p[10], p[9], p[16])
    out[0] = y[5]
    out[1] = y[6]
    out[2] = y[7]
    out[3] = y[8]
    out[4] = y[9]
    out[5] = (-cs * y[5] - ks * y[0] - fx) / ms
    out[6] = (-cs * y[6] - ks * y[1] - fy + fr) / ms
    out[7] = (-cp * y[7] - kp * y[2] + fx) / mp
    out[8] = (-(cp + cr) * y[8] - (kp + kr) * y[3] + kr * y[4] + cr * y[9] + fy) / mp
    out[9] = (-cr * (y[9] - y[8]) - kr * (y[4] - y[3])) / mr


@numba.njit(cache=True, fastmath=_FASTMATH)
def integrate(y0, p, h, n_steps, i_out0, n_out, ca0, sa0, beta0, ev_t, ev_ball, ev_kind, ev_c, ev_s):
    """Integrate ``n_steps`` RK4 steps of size ``h`` from t = 0, splitting at the events.

    Parameters
    ----------
    y0 : (10,) float64
        Initial state.
    p : (N_PARAMS,) float64
        Packed parameters (:func:`pack_parameters`).
    h : float
        Step, s (1 / internal rate).
    n_steps : int
        Number of full steps; must be >= ``i_out0 + n_out``.
    i_out0, n_out : int
        Grid indices ``i_out0 .. i_out0 + n_out - 1`` (t = i·h) are written to the outputs.
    ca0, sa0 : (nb,) float64
        cos/sin of each ball's angle offset aj at t = 0 (ball angle = θc(t) + aj).
    beta0 : (nb,) float64
        1.0 for a ball inside the defect at t = 0, else 0.0.
    ev_t, ev_ball, ev_kind, ev_c, ev_s : (n_events,)
        Events sorted by time: kind 0 toggles βj of ``ev_ball`` (defect entry or exit); kind 1 sets
        that ball's offset to the angle whose cos/sin are ``ev_c, ev_s`` (a slip switch, applied while
        the ball is unloaded). Every event also splits the step it falls in.

    Returns
    -------
    ybdd, ypdd : (n_out,) float64
        Resonator acceleration yb'' (the measured vibration) and outer-race acceleration yp'', m/s².
    y_end : (10,) float64
        State after the last step.
    """
    w0 = p[13]
    a = p[14]
    tm = p[15]
    ca = ca0.copy()
    sa = sa0.copy()
    beta = beta0.copy()
    dep = beta * p[11]
    y = y0.copy()
    yt = np.empty(10)
    k1 = np.empty(10)
    k2 = np.empty(10)
    k3 = np.empty(10)
    k4 = np.empty(10)
    ybdd = np.empty(n_out)
    ypdd = np.empty(n_out)
    n_ev = ev_t.shape[0]
    ie = 0
    tol = 1e-9 * h
    # cos/sin of the cage angle at the start of the current (sub)step, reused from the previous end
    th = _cage_angle(0.0, w0, a, tm)
    c0 = math.cos(th)
    s0 = math.sin(th)
    # constant speed: a full step rotates the cage by w0·h, half a step by w0·h/2 (angle addition
    # instead of cos/sin; re-anchored on the exact angle every 256 steps against round-off drift)
    uniform = a == 0.0
    ch = math.cos(0.5 * w0 * h)
    sh = math.sin(0.5 * w0 * h)
    cf = math.cos(w0 * h)
    sf = math.sin(w0 * h)
    for i in range(n_steps):
        if uniform and (i & 255) == 0:
            th = _cage_angle(i * h, w0, a, tm)
            c0 = math.cos(th)
            s0 = math.sin(th)
        t1 = (i + 1) * h
        ta = i * h
        first = True
        while True:
            while ie < n_ev and ev_t[ie] <= ta + tol:
                j = ev_ball[ie]
                if ev_kind[ie] == 0:
                    beta[j] = 1.0 - beta[j]
                    dep[j] = beta[j] * p[11]
                else:
                    ca[j] = ev_c[ie]
                    sa[j] = ev_s[ie]
                ie += 1
            tb = t1
            if ie < n_ev and ev_t[ie] < t1 - tol:
                tb = ev_t[ie]
            hs = tb - ta
            if uniform and first and tb == t1:  # an unsplit step
                cm = c0 * ch - s0 * sh
                sm = s0 * ch + c0 * sh
                c1 = c0 * cf - s0 * sf
                s1 = s0 * cf + c0 * sf
            else:
                th = _cage_angle(ta + 0.5 * hs, w0, a, tm)
                cm = math.cos(th)
                sm = math.sin(th)
                th = _cage_angle(tb, w0, a, tm)
                c1 = math.cos(th)
                s1 = math.sin(th)
            _deriv(y, c0, s0, ca, sa, dep, p, k1)
            if first:
                k = i - i_out0
                if 0 <= k < n_out:
                    ybdd[k] = k1[9]
                    ypdd[k] = k1[8]
                first = False
            for q in range(10):
                yt[q] = y[q] + 0.5 * hs * k1[q]
            _deriv(yt, cm, sm, ca, sa, dep, p, k2)
            for q in range(10):
                yt[q] = y[q] + 0.5 * hs * k2[q]
            _deriv(yt, cm, sm, ca, sa, dep, p, k3)
            for q in range(10):
                yt[q] = y[q] + hs * k3[q]
            _deriv(yt, c1, s1, ca, sa, dep, p, k4)
            for q in range(10):
                y[q] += hs / 6.0 * (k1[q] + 2.0 * (k2[q] + k3[q]) + k4[q])
            c0 = c1
            s0 = s1
            ta = tb
            if tb == t1:
                break
    return ybdd, ypdd, y


def static_equilibrium(
    params, ball_angles_rad, *, tol_m: float = 1e-15, max_iter: int = 60, film_m: float = 0.0
) -> np.ndarray:
    """Static equilibrium of the healthy bearing (all βj = 0) for the given ball angles.

    ``film_m > 0``: with the film-regularised contact law (:func:`simulator.contact.contact_force_n`,
    the default of both paths), so the integration starts at rest; 0: the paper's dry law.

    With all velocities zero, Eq. 1 gives ``yb = yp``, ``kp·xp = fx``, ``kp·yp = fy``,
    ``ks·xs = −fx``, ``ks·ys = Fr − fy``; the remaining unknown is the relative displacement
    (dx, dy) = (xs − xp, ys − yp), found by damped Newton on
    ``(1 + ks/kp)·f(dx, dy) + ks·(dx, dy) − (0, Fr) = 0`` (Hertz forces of Eq. 8).

    Returns
    -------
    (10,) float64
        The state ``[xs, ys, xp, yp, yb, 0, 0, 0, 0, 0]``.
    """
    p = params
    kb, c, fr, ks, kp = p.kb_n_m1_5, p.clearance_m, p.load_n, p.ks_n_m, p.kp_n_m
    cj = np.cos(ball_angles_rad)
    sj = np.sin(ball_angles_rad)
    g = 1.0 + ks / kp

    def forces(d):
        delta = d[0] * cj + d[1] * sj - c
        if film_m > 0.0:  # softplus onset: δe = w·ln(1 + e^(δ/w)), dδe/dδ = 1/(1 + e^(−δ/w))
            pos = film_m * np.logaddexp(0.0, delta / film_m)
            slope = 0.5 * (1.0 + np.tanh(0.5 * delta / film_m))
        else:
            pos = np.maximum(delta, 0.0)
            slope = 1.0
        f = kb * pos**1.5
        df = 1.5 * kb * np.sqrt(pos) * slope
        force = np.array([np.sum(f * cj), np.sum(f * sj)])
        kxy = np.sum(df * cj * sj)
        jac = np.array([[np.sum(df * cj * cj), kxy], [kxy, np.sum(df * sj * sj)]])
        return force, jac

    # start: the most loaded ball alone carries the load
    d = np.array([0.0, c + (fr / kb) ** (2.0 / 3.0)])
    for _ in range(max_iter):
        force, jac = forces(d)
        res = g * force + ks * d - np.array([0.0, fr])
        jac = g * jac + ks * np.eye(2)
        step = np.linalg.solve(jac, res)
        # damp: never move more than half the current compression (Hertz is stiff and one-sided)
        scale = 1.0
        limit = 0.5 * max(abs(d[1]) - c, 1e-7)
        if np.max(np.abs(step)) > limit:
            scale = limit / np.max(np.abs(step))
        d = d - scale * step
        if np.max(np.abs(step)) * scale < tol_m:
            break
    force, _ = forces(d)
    xp = force[0] / kp
    yp = force[1] / kp
    # xs = xp + dx satisfies ks·xs + fx = 0 by the residual above
    xs = xp + d[0]
    ys = yp + d[1]
    return np.array([xs, ys, xp, yp, yp, 0.0, 0.0, 0.0, 0.0, 0.0])
