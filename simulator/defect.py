"""Finite ball size in an outer-race spall: the depth a ball can reach, and the compiled integrator.

Cui et al. (2016) switch a rectangular depth ``cd`` on between φd and φd + Δφd: the ball drops the
full depth the instant it crosses the leading edge and climbs it the instant it reaches the
trailing edge. A ball of finite radius cannot do that (Sawalhi & Randall, MSSP 25 (2011) 846–870;
Moazen-Ahmadi & Howard, JSV 385 (2016)): its centre can move outwards only until the ball touches
the leading edge, the trailing edge or the bottom of the spall, whichever comes first.

Geometry (exact, in the plane of the bearing)
---------------------------------------------
Outer raceway radius ``R = D/2`` (D = Dp + Db,
:attr:`~spall_core.bearing.BearingGeometry.outer_race_diameter_m`), ball radius ``r = Db/2``. On the
healthy raceway the ball centre is at radius ``R − r``. The spall's
edges are the raceway points at angles φd and φd + Δφd (chord ``L = 2R·sin(Δφd/2) = D·sin(Δφd/2)``,
Eq. 11); its bottom is the arc of radius ``R + h``. The model's depth term is the outward radial
travel ``u`` the ball centre is allowed before it touches something: in Eq. 7,
``δj = (xs − xp)cos φj + (ys − yp)sin φj − c − u(ψj)`` with ``ψj = φj − φd`` the angle of the ball
centre past the leading edge (0 ≤ ψj ≤ Δφd).

A ball whose centre sits at angle ψ past an edge and radius ``ρ = R − r + u`` touches that edge when
``ρ² + R² − 2ρR·cos ψ = r²`` (law of cosines), i.e.

    e(ψ) = R·cos ψ − sqrt(r² − R²·sin² ψ) − (R − r)          (R·sin ψ < r; else the edge is out of reach)

and the allowed travel is the tightest of the three constraints,

    u(ψ) = min(h, e(ψ), e(Δφd − ψ)).

Small angles: ``e(ψ) ≈ (Rψ)²/(2 r_eff)`` with ``1/r_eff = 1/r − 1/R`` — the raceway is concave, so
its curvature does *not* drop out: a flat-surface formula ``x²/(2r)`` with the arc length ``x = Rψ``
overstates the drop by ``R/(R − r)`` (1.24 for the 6307, 1.28 for the 6205), and the arc position at
which a given drop is reached is ``sqrt(R(R − r))·ψ`` rather than ``Rψ``. The exact form is used
everywhere here, so no small-angle conversion between arc length and cage angle enters the model;
the cage angle *is* the ball-centre angle (the ball centre moves with the cage, Eq. 2).

The bottom (depth h) is reached only when the spall is wide enough: ``e(Δφd/2) > h``. Otherwise the
ball bridges the spall and its deepest travel is ``e(Δφd/2)`` at mid-spall (≈ L²/(8 r_eff)).

What it implies in this model (measured in the report table of :mod:`simulator.realistic`)
-----------------------------------------------------------------------------------------
(For the massless ball of this module; :mod:`simulator.ball` gives the ball its radial inertia,
the realistic path's default, and changes the exit: the free ball is struck by the trailing edge.)
The ball is massless and follows the inner race, so its approach is ``δ0(φ) − u(ψ)`` with ``δ0`` the
approach it would have on the healthy raceway. It unloads where ``u`` exceeds ``δ0`` (arc
≈ sqrt(2 r_eff δ0) past the leading edge, a fraction of a millimetre: δ0 ≈ 2–12 µm at 50 N–1 kN),
travels unloaded, and re-loads where the trailing-edge constraint comes back below the approach
(≈ sqrt(2 r_eff δ0') before the trailing edge, with δ0' slightly larger than δ0 because the shaft
has settled onto the other balls meanwhile). The re-loading is the exit impact; it comes *before*
the geometric exit, so the entry-onset-to-impact interval is shorter than Δφd/ωc by the two
unloading arcs. If h < δ0 the ball never unloads (a shallow defect at a high load): there is no
impact at all, only a smooth dip of the contact force.

Integration
-----------
:func:`integrate_profile` is the split-step RK4 of :mod:`simulator._integrator` with three
differences: the depth of a ball inside the defect is ``u(ψ)`` instead of ``cd`` (or ``cd`` with
``geo[7] = 0``, the paper's rectangle); the cage angle may carry a slow random speed fluctuation
(sum of sinusoids); and after every step the approach of each ball that is (or was, during the
step) inside the defect is checked for a sign change: each contact loss (+ → −) and regain (− → +)
is stored with its instant, linearly interpolated inside the step. The steps are still split at
the geometric entry/exit instants: ``u`` and its slope are continuous there (``e(0) = e'(0) = 0``),
but the depth law switches on there.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from simulator.contact import _FASTMATH, _race_forces

__all__ = [
    "N_GEO",
    "depth_profile_m",
    "drop_angle_rad",
    "edge_drop_m",
    "integrate_profile",
    "pack_fluctuation",
    "pack_geometry",
]

#: Layout of ``geo``: R, r, h, cos φd, sin φd, cos Δφd, sin Δφd, ball_path (1.0) / rectangle (0.0)
N_GEO = 8


# -- geometry (numpy; the kernel below has the same formulas, inlined) -------------------------
def edge_drop_m(psi_rad, *, race_radius_m: float, ball_radius_m: float):
    """Outward travel of a ball centre at angle ψ past a spall edge before it touches the edge, m.

    ``e(ψ) = R cos ψ − sqrt(r² − R² sin² ψ) − (R − r)``; ``inf`` where ``R |sin ψ| >= r`` (the edge
    is out of the ball's reach). Exact for a concave raceway of radius R and a ball of radius r.
    """
    R, r = float(race_radius_m), float(ball_radius_m)
    psi = np.asarray(psi_rad, dtype=float)
    s = np.sin(psi)
    under = r * r - (R * s) ** 2
    with np.errstate(invalid="ignore"):
        # R(cos ψ − 1) written as −2R sin²(ψ/2) keeps µm-scale drops free of cancellation
        e = -2.0 * R * np.sin(0.5 * psi) ** 2 + r - np.sqrt(under)
    return np.where(under > 0.0, e, np.inf)[()]


def depth_profile_m(
    psi_rad, *, defect_angle_rad: float, depth_m: float, race_radius_m: float, ball_radius_m: float
):
    """Allowed outward travel u(ψ) = min(h, e(ψ), e(Δφd − ψ)) of a ball centre inside the spall, m.

    ``psi_rad`` is the ball-centre angle past the leading edge; outside ``[0, Δφd]`` the result is 0.
    """
    psi = np.asarray(psi_rad, dtype=float)
    kw = {"race_radius_m": race_radius_m, "ball_radius_m": ball_radius_m}
    u = np.minimum(np.minimum(edge_drop_m(psi, **kw), edge_drop_m(defect_angle_rad - psi, **kw)), depth_m)
    return np.where((psi >= 0.0) & (psi <= defect_angle_rad), u, 0.0)[()]


def drop_angle_rad(drop_m, *, race_radius_m: float, ball_radius_m: float):
    """Inverse of :func:`edge_drop_m`: the angle past an edge at which the edge allows ``drop_m``.

    From ``ρ² + R² − 2ρR cos ψ = r²`` with ``ρ = R − r + u``: ``1 − cos ψ = u(2r − u)/(2ρR)``, so
    ``ψ = 2·asin(sqrt(u(2r − u)/(4ρR)))`` (the arccos form loses digits at µm drops).
    """
    R, r = float(race_radius_m), float(ball_radius_m)
    u = np.asarray(drop_m, dtype=float)
    rho = R - r + u
    return (2.0 * np.arcsin(np.sqrt(np.clip(u * (2.0 * r - u) / (4.0 * rho * R), 0.0, 1.0))))[()]


def pack_geometry(
    *, race_radius_m, ball_radius_m, depth_m, defect_position_rad, defect_angle_rad, ball_path: bool
) -> np.ndarray:
    """The kernel's ``geo`` vector (layout :data:`N_GEO`)."""
    return np.array(
        [
            race_radius_m,
            ball_radius_m,
            depth_m,
            math.cos(defect_position_rad),
            math.sin(defect_position_rad),
            math.cos(defect_angle_rad),
            math.sin(defect_angle_rad),
            1.0 if ball_path else 0.0,
        ],
        dtype=np.float64,
    )


def pack_fluctuation(amplitudes, angular_freqs_rad_s, phases_rad) -> np.ndarray:
    """The kernel's ``fl`` array, shape (n, 3): relative amplitude εi, Ωi (rad/s), phase ψi (rad).

    The cage speed is ``ω(t) = w0·(1 + 2a(t − tm) + Σ εi cos(Ωi t + ψi))``.
    """
    fl = np.column_stack(
        [np.asarray(amplitudes, float), np.asarray(angular_freqs_rad_s, float), np.asarray(phases_rad, float)]
    )
    return np.ascontiguousarray(fl.reshape(-1, 3))


# -- compiled kernel ---------------------------------------------------------------------------
@numba.njit(cache=True, inline="always")
def _cage_angle(t, w0, a, tm, fl):
    th = t + a * ((t - tm) * (t - tm) - tm * tm)
    for i in range(fl.shape[0]):
        th += fl[i, 0] / fl[i, 1] * (math.sin(fl[i, 1] * t + fl[i, 2]) - math.sin(fl[i, 2]))
    return w0 * th


@numba.njit(cache=True)
def _fluctuation_tables(fl, h):
    """Per component q of the speed fluctuation (rows of ``fl``: ε·ω0-relative amplitude, angular
    frequency, phase): its angle amplitude ``amp``, the half-step rotation ``rc, rs`` and the sum of
    ``amp·sin(phase)`` that anchors the cage angle at t = 0."""
    nfl = fl.shape[0]
    amp = np.empty(nfl)
    rc = np.empty(nfl)
    rs = np.empty(nfl)
    sin_ph = 0.0
    for q in range(nfl):
        amp[q] = fl[q, 0] / fl[q, 1]
        rc[q] = math.cos(0.5 * fl[q, 1] * h)
        rs[q] = math.sin(0.5 * fl[q, 1] * h)
        sin_ph += amp[q] * math.sin(fl[q, 2])
    return amp, rc, rs, sin_ph


@numba.njit(cache=True, fastmath=_FASTMATH, inline="always")
def _rotate(c, s, d):
    """cos/sin of (θ + d) from those of θ, for a small increment d (|d| < ~1e-2 rad)."""
    d2 = d * d
    cd = 1.0 - d2 * (0.5 - d2 * (1.0 / 24.0 - d2 / 720.0))
    sd = d * (1.0 - d2 * (1.0 / 6.0 - d2 / 120.0))
    return c * cd - s * sd, s * cd + c * sd


@numba.njit(cache=True, fastmath=_FASTMATH, inline="always")
def _edge(cp, sp, R, r):
    """e(ψ) from cos ψ, sin ψ (see :func:`edge_drop_m`); a large number when out of reach."""
    under = r * r - R * R * sp * sp
    if under <= 0.0:
        return 1.0
    # 1 − cos ψ = sin²ψ/(1 + cos ψ): no cancellation at µm drops
    return -R * sp * sp / (1.0 + cp) + r - math.sqrt(under)


@numba.njit(cache=True, fastmath=_FASTMATH, inline="always")
def _depth_t(cj, sj, g):
    """u(ψ) of a ball inside the defect from its cos/sin (ψ = φj − φd); ``g`` = tuple(geo[:7])."""
    cp = cj * g[3] + sj * g[4]  # cos(φj − φd)
    sp = sj * g[3] - cj * g[4]  # sin(φj − φd)
    ct = g[5] * cp + g[6] * sp  # cos(Δφd − ψ)
    st = g[6] * cp - g[5] * sp  # sin(Δφd − ψ)
    u = g[2]
    e1 = _edge(cp, sp, g[0], g[1])
    if e1 < u:
        u = e1
    e2 = _edge(ct, st, g[0], g[1])
    if e2 < u:
        u = e2
    if u < 0.0:  # round-off at the edges (ψ a hair outside [0, Δφd])
        u = 0.0
    return u


@numba.njit(cache=True, fastmath=_FASTMATH)
def _depth(cj, sj, geo):
    """:func:`_depth_t` from the packed ``geo`` (the rectangle's depth when ``geo[7] == 0``)."""
    if geo[7] == 0.0:
        return geo[2]
    return _depth_t(cj, sj, (geo[0], geo[1], geo[2], geo[3], geo[4], geo[5], geo[6]))


@numba.njit(cache=True, fastmath=_FASTMATH, inline="always")
def _fill_depth(cth, sth, ca, sa, beta, g, dep):
    """dep[j] = u(ψj) for the balls inside the defect, 0 for the others (finite-ball profile)."""
    for j in range(ca.shape[0]):
        if beta[j] != 0.0:
            dep[j] = _depth_t(cth * ca[j] - sth * sa[j], sth * ca[j] + cth * sa[j], g)
        else:
            dep[j] = 0.0


@numba.njit(cache=True, fastmath=_FASTMATH, inline="always")
def _deriv(y, cth, sth, ca, sa, dep, p, out):
    """Eq. 1 with the depth of ball j given as ``dep[j]`` (the rectangle's βj·cd or u(ψj)).

    The structure of :func:`simulator._integrator._deriv`, on purpose: any further code in this
    loop (a branch on βj, the profile itself) stops LLVM from vectorising it (measured 1.7x
    slower), so the depths are filled in before each stage (:func:`_fill_depth`).
    """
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
    fx, fy = _race_forces(dx, dy, cth, sth, ca, sa, dep, c, kb, p[16])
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
def integrate_profile(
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
    max_crossings,
):
    """Split-step RK4 with the finite-ball depth profile, speed fluctuation and contact crossings.

    Parameters are those of :func:`simulator._integrator.integrate`, plus

    geo : (N_GEO,) float64
        :func:`pack_geometry`.
    fl : (n, 3) float64
        :func:`pack_fluctuation` (n = 0: none).
    max_crossings : int
        Capacity of the crossing arrays (further crossings are counted, not stored).

    Returns
    -------
    ybdd, ypdd : (n_out,) float64
        yb'' and yp'', m/s², at grid indices ``i_out0 ..``.
    y_end : (10,) float64
    cross_t : (max_crossings,) float64
        Instants (integration time, s) where a ball inside the defect lost (kind 0) or regained
        (kind 1) contact, i.e. its approach δj changed sign; interpolated linearly in the step.
    cross_ball, cross_kind : (max_crossings,) int64
    n_cross : int
        Number of crossings found (may exceed ``max_crossings``).
    """
    w0 = p[13]
    a = p[14]
    tm = p[15]
    c = p[10]
    nb = ca0.shape[0]
    profile = geo[7] != 0.0
    cd = geo[2]
    # scalars in a tuple, not an array: array reads in the force loop stop its vectorisation
    g = (geo[0], geo[1], geo[2], geo[3], geo[4], geo[5], geo[6])
    ca = ca0.copy()
    sa = sa0.copy()
    beta = beta0.copy()
    was_in = beta0.copy()
    y = y0.copy()
    yt = np.empty(10)
    k1 = np.empty(10)
    k2 = np.empty(10)
    k3 = np.empty(10)
    k4 = np.empty(10)
    ybdd = np.empty(n_out)
    ypdd = np.empty(n_out)
    cross_t = np.empty(max_crossings)
    cross_ball = np.empty(max_crossings, dtype=np.int64)
    cross_kind = np.empty(max_crossings, dtype=np.int64)
    n_cross = 0
    prev = np.empty(nb)
    dep = beta0 * geo[2]
    n_in = 0  # balls inside the defect: only then is the profile evaluated
    for j in range(nb):
        if beta0[j] != 0.0:
            n_in += 1
    fill = profile and n_in > 0
    t_prev = np.zeros(nb)  # instant of prev (a step end, or the entry instant)
    n_ev = ev_t.shape[0]
    ie = 0
    tol = 1e-9 * h
    th = _cage_angle(0.0, w0, a, tm, fl)
    c0 = math.cos(th)
    s0 = math.sin(th)
    # approach of every ball at t = 0
    for j in range(nb):
        cj = c0 * ca[j] - s0 * sa[j]
        sj = s0 * ca[j] + c0 * sa[j]
        d = (y[0] - y[2]) * cj + (y[1] - y[3]) * sj - c
        if beta[j] != 0.0:
            d -= _depth(cj, sj, geo)
        prev[j] = d
    uniform = a == 0.0 and fl.shape[0] == 0
    ch = math.cos(0.5 * w0 * h)
    sh = math.sin(0.5 * w0 * h)
    cf = math.cos(w0 * h)
    sf = math.sin(w0 * h)
    # varying speed (drift, fluctuation): an unsplit step rotates cos/sin of the cage angle by the
    # exact angle increments (short Taylor series of a ~1e-4 rad increment: exact to 1e-20), and the
    # fluctuation's sinusoids advance by rotation too; re-anchored exactly every 256 steps and after
    # every split step. Saves ~10 transcendental calls per step.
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
                    dep[j] = beta[j] * cd  # the rectangle's depth (refilled per stage for the profile)
                    n_in += 1 if beta[j] != 0.0 else -1
                    fill = profile and n_in > 0
                    if beta[j] != 0.0:
                        # entry: the approach now (the depth is still 0) starts the sign watch
                        was_in[j] = 1.0
                        cj = c0 * ca[j] - s0 * sa[j]
                        sj = s0 * ca[j] + c0 * sa[j]
                        prev[j] = (y[0] - y[2]) * cj + (y[1] - y[3]) * sj - c
                        t_prev[j] = ta
                else:
                    ca[j] = ev_c[ie]
                    sa[j] = ev_s[ie]
                ie += 1
            tb = t1
            if ie < n_ev and ev_t[ie] < t1 - tol:
                tb = ev_t[ie]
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
            if fill:
                _fill_depth(c0, s0, ca, sa, beta, g, dep)
            _deriv(y, c0, s0, ca, sa, dep, p, k1)
            if first:
                k = i - i_out0
                if 0 <= k < n_out:
                    ybdd[k] = k1[9]
                    ypdd[k] = k1[8]
                first = False
            for q in range(10):
                yt[q] = y[q] + 0.5 * hs * k1[q]
            if fill:
                _fill_depth(cm, sm, ca, sa, beta, g, dep)
            _deriv(yt, cm, sm, ca, sa, dep, p, k2)
            for q in range(10):
                yt[q] = y[q] + 0.5 * hs * k2[q]
            _deriv(yt, cm, sm, ca, sa, dep, p, k3)
            for q in range(10):
                yt[q] = y[q] + hs * k3[q]
            if fill:
                _fill_depth(c1, s1, ca, sa, beta, g, dep)
            _deriv(yt, c1, s1, ca, sa, dep, p, k4)
            for q in range(10):
                y[q] += hs / 6.0 * (k1[q] + 2.0 * (k2[q] + k3[q]) + k4[q])
            c0 = c1
            s0 = s1
            ta = tb
            if tb == t1:
                break
        # contact loss/regain of the balls that were inside the defect during this step
        dx = y[0] - y[2]
        dy = y[1] - y[3]
        for j in range(nb):
            if was_in[j] == 0.0 and beta[j] == 0.0:
                continue
            cj = c0 * ca[j] - s0 * sa[j]
            sj = s0 * ca[j] + c0 * sa[j]
            d = dx * cj + dy * sj - c
            if beta[j] != 0.0:
                d -= _depth(cj, sj, geo)
            if was_in[j] != 0.0 and (d > 0.0) != (prev[j] > 0.0):
                if n_cross < max_crossings:
                    cross_t[n_cross] = t_prev[j] + (t1 - t_prev[j]) * prev[j] / (prev[j] - d)
                    cross_ball[n_cross] = j
                    cross_kind[n_cross] = 0 if d <= 0.0 else 1
                n_cross += 1
            prev[j] = d
            t_prev[j] = t1
            was_in[j] = beta[j]
    return ybdd, ypdd, y, cross_t, cross_ball, cross_kind, n_cross
