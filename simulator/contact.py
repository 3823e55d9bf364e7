"""The ball–race contact law: Hertz (Cui et al. 2016, Eq. 8) with the onset spread over the EHL film.

``contact_force_n`` is the law in numpy; ``_film_force`` and ``_race_forces`` are the same law inlined
in the compiled kernels (:mod:`simulator._integrator`, the paper's model; :mod:`simulator.defect`
and :mod:`simulator.ball`, the realistic path). ``film_thickness_m`` gives the film width both paths
use by default (:func:`simulator.model.simulate_record` ``film_m=None``); ``film_m=0`` is the
paper's dry law exactly.

Why the film on the paper's path too (measured 2026-12-17, ``bench/bench_fault_type.py --healthy``,
600 healthy 6307 records at 300–3000 N, 900–2100 rpm, SNR ∞/20/10/0 dB): with the dry onset, 87 of
the 156 healthy records at 407–690 N were called outer race, 10 of them with a confident width
(a 450 N record at 20 dB read "width 1.98 mm (1.93–2.02)"). There 2ψl is close to 3 ball spacings,
one ball leaves the load zone as another enters, the varying-compliance lines vanish and what is
left at BPFO is the dry onset's burst at every load-zone entry — an artefact of ``δ^1.5`` at
approaches of a few nm, which a lubricated contact does not have (:func:`contact_force_n`).

Editing this file: the kernels that inline these functions are cached by numba under their own
files' timestamps, so clear ``simulator/__pycache__/*.nb[ic]`` (or touch those files) after a change.
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["FILM_CUTOFF", "contact_force_n", "film_thickness_m"]

# LLVM may reassociate and fuse (vectorises the ball loops, ~1.5x faster); NaN/inf semantics are kept
# so a diverging integration still shows up as non-finite output. Shared by every kernel.
_FASTMATH = {"reassoc", "contract", "nsz", "arcp"}

#: Beyond ±FILM_CUTOFF film widths the kernels take Hertz (or zero) for the softplus: above the onset
#: the force then differs by < 1.5·e^−20/20 = 1.5e-10 of the ball's force, under it by
#: < kb·(w·e^−20)^1.5 (1e-12 N at w = 0.5 µm).
FILM_CUTOFF = 20.0
#: Node spacing of the kernels' table of ``g(a) = ln(1 + e^−a)``, a = |δ|/w in [0, FILM_CUTOFF].
_G_STEP = 1.0 / 32.0


def _softplus_tail_table(cutoff: float = FILM_CUTOFF, step: float = _G_STEP) -> np.ndarray:
    """Cubic Hermite coefficients (rows ``c0..c3``, ``g = c0 + t(c1 + t(c2 + t·c3))`` for
    ``a = (i + t)·step``) of ``g(a) = ln(1 + e^−a)``, with ``softplus(x) = max(x, 0) + g(|x|)``.

    Why a table: each exact softplus costs an exp and a log1p, and most loaded balls lie within the
    cutoff, so the paper's kernel took 333 ms per rig record with them (192 ms with a cutoff of 12;
    dry law 99 ms; one core, 2026-12-17). The table matches g and g' at every node (g'(0) = −1/2
    exactly, so the softplus stays C¹ through the onset); its largest error is 3.1e-10 (on 2·10⁵
    random points), i.e. ≤ 4e-10 of the force (of ``kb·w^1.5`` below the onset), far below the RK4
    error at 32× (1e-4 of the waveform). Against the exact softplus with a cutoff of 30, the 2 mm rig
    record moves by 1.9e-10 of its peak and a 6205 realistic record by 4.1e-10; the paper's kernel
    takes 148–157 ms per rig record (exact: 333 ms; dry law 95–100 ms; one core, same minutes).
    """
    a = np.arange(0.0, cutoff + 0.5 * step, step)
    g = np.log1p(np.exp(-a))
    dg = -1.0 / (1.0 + np.exp(a))  # g'(a)
    g0, g1, m0, m1 = g[:-1], g[1:], step * dg[:-1], step * dg[1:]
    table = np.stack([g0, m0, 3.0 * (g1 - g0) - 2.0 * m0 - m1, 2.0 * (g0 - g1) + m0 + m1], axis=1)
    return np.ascontiguousarray(table)


_G_TABLE = _softplus_tail_table()


def contact_force_n(delta_m, *, kb_n_m1_5: float, film_m: float = 0.0):
    """Ball contact force for the nominal approach ``δ`` (m): Hertz, with its onset spread over a film.

    ``film_m = 0``: the paper's Eq. 8, ``kb·δ^1.5`` for ``δ > 0`` (dry Hertz). ``film_m = w > 0``
    (the default of :func:`simulator.model.simulate_record`): ``kb·δe^1.5`` with the softplus
    ``δe = w·ln(1 + e^(δ/w))``, equal to Hertz within ``kb·δ^1.5·1.5·(w/δ)·e^(−δ/w)`` once ``δ ≫ w``
    and smooth (every derivative continuous) through the onset.

    Why: a dry Hertz onset ``F ∝ δ^1.5`` has an infinite curvature at ``δ = 0``; a ball entering the
    load zone at the approach speed ``v`` then applies ``F ∝ (v t)^1.5``, whose spectrum
    ``∝ ω^−2.5`` comes entirely from that singularity, i.e. from approaches below ``v/ω`` — 0.03 µm
    at the shaft–contact mode (1.5 kHz) for a 6205 at 900 rpm. At such approaches a lubricated
    rolling contact is not a dry Hertz contact: the elastohydrodynamic film (0.1–1 µm, Hamrock &
    Dowson, Ball Bearing Lubrication, Wiley 1981) and the surface roughness (composite Rq ≈ 0.05
    µm) carry the first load, so the load rises smoothly over an approach of the order of the film
    thickness. Measured (6205 on the realistic path, 600–1800 rpm, 100–1000 N, 20 dB, 3 modes; the
    detection of :mod:`diagnostics.detection`, statistics over their 1 % thresholds): with the dry
    onset every simulated *healthy* bearing's load-zone entries make BPFO-periodic bursts in the
    shaft–contact band (band kurtosis 2–12) that put ``Z_tot`` at 3–11× its threshold (the real
    healthy recordings CWRU 97 and HIT-SM Normal ×3: 0.01–0.3×), so only the ``Z_vc`` part kept them
    "none" — until, at 230–310 N, one ball leaves the load zone as the next enters (ψl → 60° for
    9 balls, 5 µm clearance), the VC displacement lines vanish (Tomović, Appl. Sci. 10 (2020) 670)
    and ``Z_vc`` reached 5–60×: 5 of the 30 healthy records of ``datasets/realistic_honesty.toml``
    were called outer race. With ``w`` = the central film (:func:`film_thickness_m`,
    0.18–0.38 µm there) ``Z_tot`` is 0.00–0.2× away from that window and ≤ 1.6× in it, ``Z_vc`` ≤ 0.06×,
    and no healthy record is called (0 / 30 on that recipe, 0 / 100 on a fresh draw). The force
    at the nominal onset is ``kb·(w ln 2)^1.5`` (0.6 N at ``w`` = 0.15 µm on Table 1's kb), far
    below any loaded ball's share.
    """
    d = np.asarray(delta_m, dtype=float)
    if film_m == 0.0:
        pos = np.maximum(d, 0.0)
        return kb_n_m1_5 * pos**1.5
    de = film_m * np.logaddexp(0.0, d / film_m)
    return kb_n_m1_5 * de**1.5


@numba.njit(cache=True, fastmath=_FASTMATH, inline="always")
def _film_force(d, kb, tw):
    """``kb·δe^1.5`` with ``δe = w·ln(1 + e^(δ/w))`` (:func:`contact_force_n`) for ``|d| < FILM_CUTOFF·w``
    (Hertz above), through the table of :func:`_softplus_tail_table`."""
    if d >= FILM_CUTOFF * tw:
        return kb * d * math.sqrt(d)
    a = abs(d) / (tw * _G_STEP)
    i = min(int(a), _G_TABLE.shape[0] - 1)
    t = a - i
    g = _G_TABLE[i, 0] + t * (_G_TABLE[i, 1] + t * (_G_TABLE[i, 2] + t * _G_TABLE[i, 3]))
    de = tw * g + max(d, 0.0)
    return kb * de * math.sqrt(de)


@numba.njit(cache=True, fastmath=_FASTMATH, inline="always")
def _race_forces(dx, dy, cth, sth, ca, sa, dep, c, kb, tw):
    """Sum (x, y) of the massless balls' contact forces (Eq. 8) at the races' relative displacement
    (dx, dy), ball j at cage angle (cth, sth)·(ca[j], sa[j]) over a depth ``dep[j]``: dry Hertz
    (``tw = 0``, the paper's law) or with the onset spread over a film of width ``tw``
    (:func:`contact_force_n`). Two loops, so the dry one stays vectorised (the film's costs the paper's
    kernel 1.5× with the table of :func:`_softplus_tail_table`)."""
    fx = 0.0
    fy = 0.0
    if tw == 0.0:
        for j in range(ca.shape[0]):
            cj = cth * ca[j] - sth * sa[j]
            sj = sth * ca[j] + cth * sa[j]
            d = dx * cj + dy * sj - c - dep[j]
            if d > 0.0:
                f = kb * d * math.sqrt(d)
                fx += f * cj
                fy += f * sj
    else:
        for j in range(ca.shape[0]):
            cj = cth * ca[j] - sth * sa[j]
            sj = sth * ca[j] + cth * sa[j]
            d = dx * cj + dy * sj - c - dep[j]
            if d > -FILM_CUTOFF * tw:
                f = _film_force(d, kb, tw)
                fx += f * cj
                fy += f * sj
    return fx, fy



#: Lubricant of :func:`film_thickness_m`: a mineral oil of ISO VG 68 at 40 °C (68 mm²/s × 870 kg/m³).
OIL_VISCOSITY_PA_S = 0.059
#: Its pressure–viscosity coefficient α, 1/Pa (mineral oils: 1.5–3e-8; Hamrock & Dowson 1981).
OIL_PRESSURE_VISCOSITY_PA = 2.2e-8
#: Effective modulus of two steel bodies, E' = E/(1 − ν²) = 2.08e11 / 0.91 Pa (Hamrock's convention).
STEEL_EFFECTIVE_MODULUS_PA = 2.28e11


def film_thickness_m(
    geometry,
    shaft_speed_hz: float,
    load_n: float,
    *,
    viscosity_pa_s: float = OIL_VISCOSITY_PA_S,
    pressure_viscosity_pa: float = OIL_PRESSURE_VISCOSITY_PA,
) -> float:
    """Central EHL film thickness of the most loaded inner-race contact (Hamrock & Dowson), m.

    ``h_c = 2.69·Rx·U^0.67·G^0.53·W^−0.067`` (Hamrock & Dowson, ASME J. Lubr. Technol. 99 (1977)
    264–276; the ellipticity factor ``1 − 0.61 e^(−0.73 k)`` is 1 to 0.1 % for a deep-groove
    contact, k ≈ 8–10), with ``Rx = (Db/2)(1 − γ)``, ``γ = Db cos α / Dp``, the entrainment speed
    ``u = (Dp/4)(1 − γ²)·ωs`` (inner ring rotating), ``U = η0 u/(E' Rx)``, ``G = α E'`` and
    ``W = Q/(E' Rx²)`` at Stribeck's largest ball load ``Q = 5 Fr/(nb cos α)``. The film is
    nearly load-independent (``W^−0.067``) and grows with speed as ``u^0.67``: 0.17 / 0.22 / 0.36 µm
    for the 6205 at 600 / 900 / 1800 rpm and 300 N with the default oil (ISO VG 68 at 40 °C).
    It is the width over which :func:`contact_force_n` spreads the Hertz onset
    (the default of both paths, :func:`simulator.model.simulate_record` ``film_m=None``).
    """
    db = geometry.ball_diameter_m
    dp = geometry.pitch_diameter_m
    cos_a = math.cos(geometry.contact_angle_rad)
    gamma = db * cos_a / dp
    rx = 0.5 * db * (1.0 - gamma)
    u = 0.25 * dp * (1.0 - gamma**2) * 2.0 * math.pi * shaft_speed_hz
    e = STEEL_EFFECTIVE_MODULUS_PA
    q = 5.0 * load_n / (geometry.n_balls * cos_a)
    big_u = viscosity_pa_s * u / (e * rx)
    big_g = pressure_viscosity_pa * e
    big_w = q / (e * rx * rx)
    return 2.69 * rx * big_u**0.67 * big_g**0.53 * big_w ** (-0.067)
