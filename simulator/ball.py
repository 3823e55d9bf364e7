"""Radial inertia of the ball in the spall: the exit impact as an impact (realistic path, issue 11).

:mod:`simulator.defect` keeps the ball massless: its approach is ``δ0 − u(ψ)`` and re-contact on
the trailing edge is a smooth force rise (δ0 over ~0.1 ms, content below ~5 kHz). A real ball has a
mass of a few grams. Once it has left the load path inside the spall, it moves freely (pushed
outwards only by its centrifugal force) and the trailing edge rising into its path at the closing
speed ``u ≈ v·s/r`` (v the ball-centre speed, ``s = sqrt(2 r δ0)``) strikes it: the ball is caught
between two Hertz contacts, a short (tens of µs), broadband impact that rings the structure
(Sawalhi & Randall, MSSP 25 (2011) 846–870; Moazen-Ahmadi & Howard, JSV 385 (2016)).

Model
-----
While a ball is inside the defect (geometric entry to geometric exit) it gets a radial DOF: ``ρj``,
the outward displacement of its centre along φj (same origin as the races' displacements), with

* mass ``m = ρsteel·π·Db³/6`` (ρsteel = 7,800 kg/m³; 2.04 g for the 6205, 11.2 g for the 6307);
* an inner contact ``δi = (xs cos φj + ys sin φj) − ρj − c`` and an outer contact
  ``δo = ρj − (xp cos φj + yp sin φj) − u(ψj)`` with the finite-ball depth profile u of
  :mod:`simulator.defect` (δi + δo is the massless model's approach δj, Eq. 7);
* Hertz forces ``Fi = ki δi^1.5 + ci δi^0.25 δi'`` and ``Fo = ko δo^1.5 + co δo^0.25 δo'``
  (each only while compressed, never pulling): ``ki = ko = 2^1.5·kb``, the equal split whose series
  combination is the bearing's ``kb`` (two equal Hertz springs in series: δ = 2δc at the same force,
  so kb δ^1.5 = kc δc^1.5 gives kc = 2^1.5 kb). Equal, because Table 1 gives only the series value
  and the inner and outer contacts of a deep-groove bearing differ by some 10–20 % (Harris): an
  unequal split would move the ball mode by a few % and change nothing else here;
* damping with a constant ratio ζb of each contact's linearised oscillator (``ci = 2ζb·sqrt(1.5·m·ki)``,
  so the damping force ``2ζb sqrt(m·k_lin(δ))·δ'`` vanishes with δ and the force is continuous at
  contact); ζb = 0.1 by default, an assumption (lubricant-film damping of a rolling contact is not
  in the paper), enough that the ball's own mode (44–70 kHz for the 6205, 19–31 kHz for the 6307)
  has decayed before the next event;
* the centrifugal force ``m·ωc²·Dp/2`` outwards (at the nominal cage speed: the fluctuation changes
  it by < 2 %); gravity (m·g ≈ 0.02 N) is left out, its direction relative to the load is unknown.

``m ρj'' = Fi − Fo + m ωc² Dp/2``; the shaft feels −Fi, the outer race +Fo along φj. Outside the
defect every ball stays massless (series stiffness kb, the paper's Eq. 8 with the realistic path's
film-regularised onset, :func:`simulator.contact.contact_force_n`): its radial mode lies far above
every band and only follows the slow load variation. The two contacts of a ball with its own DOF
keep the dry Hertz law: the trailing edge strikes it at a closing speed ``u ≈ v·s/r`` of 0.02–0.1 m/s,
two orders above a load-zone entry's approach speed (~0.3 mm/s at 900 rpm), so the film's spread of the
onset (a few tenths of a µm, a few µs at the strike) leaves the impact an impact.

At the geometric entry the ball's DOF starts in the quasi-static state (Fi = Fo + centrifugal
force, velocity the mean of the two races' radial velocities); at the geometric exit it is dropped
(the ball is back on the healthy raceway, its own ringing decayed).

Integration: the ball mode sets the step. Whenever a ball is inside the defect, the RK4 step is cut
into ``n_sub`` equal sub-steps so that the sub-step rate is at least 10× the ball-mode frequency at
1.5× the largest static ball load (:func:`substeps`); outside the defect passages the step is the
record's internal rate as before (the passages take 2.5–25 % of the time for extents of 1–10° and
9 balls).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from simulator.contact import _race_forces
from simulator.defect import (
    _FASTMATH,
    _cage_angle,
    _depth_t,
    _fluctuation_tables,
    _rotate,
)

__all__ = [
    "STEEL_DENSITY_KG_M3",
    "ball_mass_kg",
    "ball_mode_hz",
    "contact_stiffness",
    "integrate_inertia",
    "pack_ball",
    "substeps",
]

#: Density of bearing steel (AISI 52100), kg/m³.
STEEL_DENSITY_KG_M3 = 7800.0
#: Sub-steps per ball-mode period at least (RK4 phase error ~(ωh)⁴/120 per step: 1e-3 at 10).
STEPS_PER_BALL_PERIOD = 10.0


def ball_mass_kg(ball_diameter_m: float, density_kg_m3: float = STEEL_DENSITY_KG_M3) -> float:
    """Mass of a solid steel ball, ``ρ·π·Db³/6`` (2.044 g for the 6205's 7.94 mm ball)."""
    return density_kg_m3 * math.pi * ball_diameter_m**3 / 6.0


def contact_stiffness(kb_n_m1_5: float) -> float:
    """Each of two equal Hertz contacts whose series combination is ``kb``: ``2^1.5·kb``, N/m^1.5."""
    return 2.0**1.5 * kb_n_m1_5


def ball_mode_hz(force_n: float, *, mass_kg: float, kb_n_m1_5: float) -> float:
    """Radial mode of a ball held between its two contacts at the contact force ``force_n``, Hz.

    Each contact's linear stiffness at force F is ``dF/dδ = 1.5·kc^(2/3)·F^(1/3)``; for the ball the
    two act in parallel: ``f = sqrt(2·k_lin/m)/(2π)``.
    """
    kc = contact_stiffness(kb_n_m1_5)
    k_lin = 1.5 * kc ** (2.0 / 3.0) * max(force_n, 1e-9) ** (1.0 / 3.0)
    return math.sqrt(2.0 * k_lin / mass_kg) / (2.0 * math.pi)


def substeps(*, max_ball_force_n: float, mass_kg: float, kb_n_m1_5: float, fs_int_hz: float) -> int:
    """Sub-steps per internal step inside the defect: rate >= 10× the ball mode at 1.5× the force."""
    f = ball_mode_hz(1.5 * max_ball_force_n, mass_kg=mass_kg, kb_n_m1_5=kb_n_m1_5)
    return max(1, math.ceil(STEPS_PER_BALL_PERIOD * f / fs_int_hz))


def pack_ball(
    *, mass_kg: float, kb_n_m1_5: float, damping_ratio: float, cage_speed_rad_s: float, pitch_radius_m: float
) -> np.ndarray:
    """The kernel's ``bp`` vector: m, ki, ko, ci, co, centrifugal acceleration ωc²·Dp/2."""
    kc = contact_stiffness(kb_n_m1_5)
    cc = 2.0 * damping_ratio * math.sqrt(1.5 * mass_kg * kc)
    return np.array(
        [mass_kg, kc, kc, cc, cc, cage_speed_rad_s**2 * pitch_radius_m],
        dtype=np.float64,
    )


# -- compiled kernel ---------------------------------------------------------------------------
@numba.njit(cache=True, fastmath=_FASTMATH, inline="always")
def _forces(di, do, vi, vo, b):
    """Fi, Fo of one ball (Hertz + δ^0.25-scaled damping, compressive only)."""
    fi = 0.0
    fo = 0.0
    if di > 0.0:
        q = math.sqrt(di)
        fi = b[1] * di * q + b[3] * math.sqrt(q) * vi
        if fi < 0.0:
            fi = 0.0
    if do > 0.0:
        q = math.sqrt(do)
        fo = b[2] * do * q + b[4] * math.sqrt(q) * vo
        if fo < 0.0:
            fo = 0.0
    return fi, fo


@numba.njit(cache=True, fastmath=_FASTMATH, inline="always")
def _deriv(y, cth, sth, ca, sa, dep, idx, n_idx, prof, p, b, out):
    """Eq. 1 with massless balls (``dep``; 1 m for the balls that have their own DOF) plus the
    radial DOF of the balls ``idx[:n_idx]`` (outer-contact depth ``prof[j]``)."""
    nb = ca.shape[0]
    ms = p[0]
    mp = p[1]
    mr = p[2]
    ks = p[3]
    cs = p[4]
    kp = p[5]
    cp = p[6]
    kr = p[7]
    cr = p[8]
    kb = p[9]
    c = p[10]
    fr = p[12]
    dx = y[0] - y[2]
    dy = y[1] - y[3]
    # the massless balls' forces, as in simulator.defect._deriv (the film-regularised onset)
    fx, fy = _race_forces(dx, dy, cth, sth, ca, sa, dep, c, kb, p[16])
    fsx = fx  # on the shaft (with a minus sign below)
    fsy = fy
    fpx = fx  # on the outer race
    fpy = fy
    for q in range(10, 10 + 2 * nb):
        out[q] = 0.0
    for k in range(n_idx):
        j = idx[k]
        cj = cth * ca[j] - sth * sa[j]
        sj = sth * ca[j] + cth * sa[j]
        rho = y[10 + j]
        rv = y[10 + nb + j]
        di = y[0] * cj + y[1] * sj - rho - c
        do = rho - (y[2] * cj + y[3] * sj) - prof[j]
        # relative radial velocities (the rotation of the direction, ωc·µm, is negligible here)
        vi = y[5] * cj + y[6] * sj - rv
        vo = rv - (y[7] * cj + y[8] * sj)
        fi, fo = _forces(di, do, vi, vo, b)
        fsx += fi * cj
        fsy += fi * sj
        fpx += fo * cj
        fpy += fo * sj
        out[10 + j] = rv
        out[10 + nb + j] = (fi - fo) / b[0] + b[5]
    out[0] = y[5]
    out[1] = y[6]
    out[2] = y[7]
    out[3] = y[8]
    out[4] = y[9]
    out[5] = (-cs * y[5] - ks * y[0] - fsx) / ms
    out[6] = (-cs * y[6] - ks * y[1] - fsy + fr) / ms
    out[7] = (-cp * y[7] - kp * y[2] + fpx) / mp
    out[8] = (-(cp + cr) * y[8] - (kp + kr) * y[3] + kr * y[4] + cr * y[9] + fpy) / mp
    out[9] = (-cr * (y[9] - y[8]) - kr * (y[4] - y[3])) / mr


@numba.njit(cache=True, fastmath=_FASTMATH, inline="always")
def _fill_prof(cth, sth, ca, sa, idx, n_idx, g, prof):
    for k in range(n_idx):
        j = idx[k]
        prof[j] = _depth_t(cth * ca[j] - sth * sa[j], sth * ca[j] + cth * sa[j], g)


@numba.njit(cache=True)
def _start_ball(y, j, cj, sj, c, b):
    """Quasi-static start of ball j's DOF: Fi = Fo + m·a_c, velocity the mean of the races'."""
    nb2 = (y.shape[0] - 10) // 2
    s = y[0] * cj + y[1] * sj
    pr = y[2] * cj + y[3] * sj
    d = s - pr - c
    fc = b[0] * b[5]
    if d > 0.0:
        di = 0.5 * d
        for _ in range(30):
            do = d - di
            pd = do if do > 0.0 else 0.0
            gres = b[1] * di * math.sqrt(di) - b[2] * pd * math.sqrt(pd) - fc
            dg = 1.5 * b[1] * math.sqrt(di) + 1.5 * b[2] * math.sqrt(pd)
            step = gres / dg
            di -= step
            if di <= 0.0:
                di = 1e-3 * d
            if di > d:
                di = d
            if abs(step) < 1e-16:
                break
        y[10 + j] = s - c - di
        y[10 + nb2 + j] = 0.5 * ((y[5] + y[7]) * cj + (y[6] + y[8]) * sj)
    else:  # unloaded at the entry: resting on the outer race under its centrifugal force
        y[10 + j] = pr + (fc / b[2]) ** (2.0 / 3.0)
        y[10 + nb2 + j] = y[7] * cj + y[8] * sj


@numba.njit(cache=True, fastmath=_FASTMATH)
def integrate_inertia(
    y0,
    p,
    h,
    n_steps,
    i_out0,
    n_out,
    ca0,
    sa0,
    beta0,
    ev_t,
    ev_ball,
    ev_kind,
    ev_c,
    ev_s,
    geo,
    fl,
    bp,
    n_sub,
    max_crossings,
):
    """Split-step RK4 of :func:`simulator.defect.integrate_profile` with the balls' radial DOF.

    Parameters are those of :func:`simulator.defect.integrate_profile` (``y0`` the 10-state of the
    5-DOF model; ``geo`` must have the finite-ball profile, ``geo[7] = 1``), plus

    bp : (6,) float64
        :func:`pack_ball`.
    n_sub : int >= 1
        Sub-steps per internal step while a ball is inside the defect (:func:`substeps`).

    Returns
    -------
    ybdd, ypdd : (n_out,) float64
    y_end : (10 + 2 nb,) float64
        The 5-DOF state, then ρj, then ρj' (meaningful only for balls inside the defect).
    cross_t, cross_ball, cross_kind, cross_v, n_cross
        Contact changes of the balls inside the defect, interpolated linearly inside the sub-step:
        kind 0 = inner contact opens, 1 = inner closes, 2 = outer opens, 3 = outer closes; cross_v
        the rate of the contact's approach over that sub-step (m/s; the closing speed of a strike).
    """
    w0 = p[13]
    a = p[14]
    tm = p[15]
    c = p[10]
    nb = ca0.shape[0]
    ns = 10 + 2 * nb
    g = (geo[0], geo[1], geo[2], geo[3], geo[4], geo[5], geo[6])
    b = (bp[0], bp[1], bp[2], bp[3], bp[4], bp[5])
    ca = ca0.copy()
    sa = sa0.copy()
    beta = beta0.copy()
    y = np.zeros(ns)
    y[:10] = y0[:10]
    yt = np.empty(ns)
    k1 = np.empty(ns)
    k2 = np.empty(ns)
    k3 = np.empty(ns)
    k4 = np.empty(ns)
    ybdd = np.empty(n_out)
    ypdd = np.empty(n_out)
    cross_t = np.empty(max_crossings)
    cross_ball = np.empty(max_crossings, dtype=np.int64)
    cross_kind = np.empty(max_crossings, dtype=np.int64)
    cross_v = np.empty(max_crossings)
    n_cross = 0
    dep = np.zeros(nb)
    prof = np.zeros(nb)
    idx = np.empty(nb, dtype=np.int64)
    n_idx = 0
    prev_i = np.zeros(nb)
    prev_o = np.zeros(nb)
    t_prev = np.zeros(nb)
    n_ev = ev_t.shape[0]
    ie = 0
    tol = 1e-9 * h
    hsub = h / n_sub
    th = _cage_angle(0.0, w0, a, tm, fl)
    c0 = math.cos(th)
    s0 = math.sin(th)
    for j in range(nb):
        if beta[j] != 0.0:
            cj = c0 * ca[j] - s0 * sa[j]
            sj = s0 * ca[j] + c0 * sa[j]
            dep[j] = 1.0
            idx[n_idx] = j
            n_idx += 1
            _start_ball(y, j, cj, sj, c, b)
            prof[j] = _depth_t(cj, sj, g)
            prev_i[j] = y[0] * cj + y[1] * sj - y[10 + j] - c
            prev_o[j] = y[10 + j] - (y[2] * cj + y[3] * sj) - prof[j]
    uniform = a == 0.0 and fl.shape[0] == 0
    ch = math.cos(0.5 * w0 * h)
    sh = math.sin(0.5 * w0 * h)
    cf = math.cos(w0 * h)
    sf = math.sin(w0 * h)
    nfl = fl.shape[0]
    amp, rc, rs, sin_ph = _fluctuation_tables(fl, h)
    fcos = np.empty(nfl)
    fsin = np.empty(nfl)
    th0 = th
    resync = True
    for i in range(n_steps):
        if uniform and (i & 255) == 0:
            th = _cage_angle(i * h, w0, a, tm, fl)
            c0 = math.cos(th)
            s0 = math.sin(th)
        elif not uniform and (resync or (i & 255) == 0):
            th0 = _cage_angle(i * h, w0, a, tm, fl)
            c0 = math.cos(th0)
            s0 = math.sin(th0)
            for q in range(nfl):
                fcos[q] = math.cos(fl[q, 1] * i * h + fl[q, 2])
                fsin[q] = math.sin(fl[q, 1] * i * h + fl[q, 2])
            resync = False
        t1 = (i + 1) * h
        ta = i * h
        first = True
        while True:
            while ie < n_ev and ev_t[ie] <= ta + tol:
                j = ev_ball[ie]
                if ev_kind[ie] == 0:
                    beta[j] = 1.0 - beta[j]
                    cj = c0 * ca[j] - s0 * sa[j]
                    sj = s0 * ca[j] + c0 * sa[j]
                    if beta[j] != 0.0:  # entry: the ball gets its DOF, quasi-static
                        dep[j] = 1.0
                        idx[n_idx] = j
                        n_idx += 1
                        _start_ball(y, j, cj, sj, c, b)
                        prof[j] = 0.0
                        prev_i[j] = y[0] * cj + y[1] * sj - y[10 + j] - c
                        prev_o[j] = y[10 + j] - (y[2] * cj + y[3] * sj)
                        t_prev[j] = ta
                    else:  # exit: massless again
                        dep[j] = 0.0
                        for k in range(n_idx):
                            if idx[k] == j:
                                idx[k] = idx[n_idx - 1]
                                n_idx -= 1
                                break
                        y[10 + j] = 0.0
                        y[10 + nb + j] = 0.0
                else:
                    ca[j] = ev_c[ie]
                    sa[j] = ev_s[ie]
                ie += 1
            tb = t1
            if ie < n_ev and ev_t[ie] < t1 - tol:
                tb = ev_t[ie]
            if n_idx > 0 and tb - ta > hsub * (1.0 + 1e-6):
                tb = ta + hsub
            hs = tb - ta
            if uniform and first and tb == t1:
                cm = c0 * ch - s0 * sh
                sm = s0 * ch + c0 * sh
                c1 = c0 * cf - s0 * sf
                s1 = s0 * cf + c0 * sf
            elif first and tb == t1:  # unsplit step at varying speed
                sum_m = 0.0
                sum_1 = 0.0
                for q in range(nfl):
                    cq = fcos[q] * rc[q] - fsin[q] * rs[q]
                    sq = fsin[q] * rc[q] + fcos[q] * rs[q]
                    sum_m += amp[q] * sq
                    fcos[q] = cq * rc[q] - sq * rs[q]
                    fsin[q] = sq * rc[q] + cq * rs[q]
                    sum_1 += amp[q] * fsin[q]
                tmid = ta + 0.5 * h
                thm = w0 * (tmid + a * ((tmid - tm) * (tmid - tm) - tm * tm) + sum_m - sin_ph)
                th1 = w0 * (t1 + a * ((t1 - tm) * (t1 - tm) - tm * tm) + sum_1 - sin_ph)
                cm, sm = _rotate(c0, s0, thm - th0)
                c1, s1 = _rotate(cm, sm, th1 - thm)
                th0 = th1
            else:
                th = _cage_angle(ta + 0.5 * hs, w0, a, tm, fl)
                cm = math.cos(th)
                sm = math.sin(th)
                th = _cage_angle(tb, w0, a, tm, fl)
                c1 = math.cos(th)
                s1 = math.sin(th)
                resync = True
            _fill_prof(c0, s0, ca, sa, idx, n_idx, g, prof)
            _deriv(y, c0, s0, ca, sa, dep, idx, n_idx, prof, p, b, k1)
            if first:
                k = i - i_out0
                if 0 <= k < n_out:
                    ybdd[k] = k1[9]
                    ypdd[k] = k1[8]
                first = False
            for q in range(ns):
                yt[q] = y[q] + 0.5 * hs * k1[q]
            _fill_prof(cm, sm, ca, sa, idx, n_idx, g, prof)
            _deriv(yt, cm, sm, ca, sa, dep, idx, n_idx, prof, p, b, k2)
            for q in range(ns):
                yt[q] = y[q] + 0.5 * hs * k2[q]
            _deriv(yt, cm, sm, ca, sa, dep, idx, n_idx, prof, p, b, k3)
            for q in range(ns):
                yt[q] = y[q] + hs * k3[q]
            _fill_prof(c1, s1, ca, sa, idx, n_idx, g, prof)
            _deriv(yt, c1, s1, ca, sa, dep, idx, n_idx, prof, p, b, k4)
            for q in range(ns):
                y[q] += hs / 6.0 * (k1[q] + 2.0 * (k2[q] + k3[q]) + k4[q])
            # contact changes of the balls with their own DOF (prof is at tb now)
            for k in range(n_idx):
                j = idx[k]
                cj = c1 * ca[j] - s1 * sa[j]
                sj = s1 * ca[j] + c1 * sa[j]
                di = y[0] * cj + y[1] * sj - y[10 + j] - c
                do = y[10 + j] - (y[2] * cj + y[3] * sj) - prof[j]
                if (di > 0.0) != (prev_i[j] > 0.0):
                    if n_cross < max_crossings:
                        cross_t[n_cross] = t_prev[j] + (tb - t_prev[j]) * prev_i[j] / (prev_i[j] - di)
                        cross_ball[n_cross] = j
                        cross_kind[n_cross] = 0 if di <= 0.0 else 1
                        cross_v[n_cross] = (di - prev_i[j]) / (tb - t_prev[j])
                    n_cross += 1
                if (do > 0.0) != (prev_o[j] > 0.0):
                    if n_cross < max_crossings:
                        cross_t[n_cross] = t_prev[j] + (tb - t_prev[j]) * prev_o[j] / (prev_o[j] - do)
                        cross_ball[n_cross] = j
                        cross_kind[n_cross] = 2 if do <= 0.0 else 3
                        cross_v[n_cross] = (do - prev_o[j]) / (tb - t_prev[j])
                    n_cross += 1
                prev_i[j] = di
                prev_o[j] = do
                t_prev[j] = tb
            c0 = c1
            s0 = s1
            ta = tb
            if tb >= t1 - tol:
                break
    return ybdd, ypdd, y, cross_t, cross_ball, cross_kind, cross_v, n_cross
