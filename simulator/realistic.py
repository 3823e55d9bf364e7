"""The realistic simulation path: finite ball in the spall, structural transfer path, speed fluctuation.

The paper's model (Cui et al. 2016, Tables 2 and 3) stays the default of
:func:`simulator.model.simulate_record`; ``simulate_record(..., realism=Realism())`` switches on

* the finite-ball depth profile of :mod:`simulator.defect` (``ball_path``): the ball unloads a little
  after the leading edge and re-loads — the exit impact — a little before the trailing edge;
* the transfer path of :mod:`simulator.transfer` (``n_modes``): the measured signal is the outer-race
  acceleration yp'' through randomly drawn in-band modes and a sensor resonance, instead of the
  5-DOF unit resonator yb'';
* a slow random speed fluctuation (``speed_fluctuation``): the cage speed is
  ``ωc(t) = ωc·(1 + Σi εi cos(2π fi t + ψi))`` with 3 components, fi log-uniform in 0.2–2 Hz, ψi
  uniform, and the εi scaled so that the RMS of the relative speed deviation equals
  ``speed_fluctuation`` (on top of the linear ``speed_drift`` and the per-passage ``slip``). Every
  label time follows the actual speed (the entry/exit instants invert the cage angle exactly).

Both paths share the contact law of :mod:`simulator.contact` (Hertz with the EHL film's smooth onset
by default; ``simulate_record(..., film_m=0)`` for the paper's dry law).

Event labels of every passage (seconds from the first output sample; ``null`` where absent):

``entries_s`` (entry onset: the ball centre at the leading edge, x = 0), ``contact_loss_s`` (the
first contact that opens: the ball leaves the load path), ``impact_s`` (the exit impact: the first
trailing-edge strike after the loss — ball with inertia, :mod:`simulator.ball` — or the massless
ball's re-contact), ``hardest_impact_s`` (ball with inertia: the trailing-edge strike with the
largest closing speed; the ball may bounce between the races after the first strike),
``reload_s`` (the ball centre at the trailing edge, x = L: the depth allowance is back to zero and
the ball carries its healthy share; identical to ``exits_s``), ``passage_t_ab_s`` (the kinematic
Δφd/ωc of that passage, = exit − entry at the actual speed) and ``n_contact_changes`` (contacts
opening or closing inside the spall: 2 for a clean loss and re-load, 0 for a ball that never
unloads, more if it bounces). Contact changes are found at the integration rate (with the ball's
sub-steps: ``event_times_rate_hz``). ``ball_inertia`` holds the ball's mass, contact stiffness and
damping, centrifugal force and sub-steps (null for the massless ball).

Measured event instants (``bench/realistic_events.py``, with the dry Hertz onset of the paper,
``film_m=0``, the realistic path's law until 2026-12-17: noise-free, 51.2 kHz × 8 = 409.6 kHz
internal rate plus the ball's sub-steps, 1500 rpm, depth 100 µm, defect at the load-zone centre,
Table-1 masses and stiffnesses for both bearings). Times from the geometric entry (x = 0), as
fractions of the kinematic T = Δφd/ωc, medians over the passages; full re-load = geometric exit = 1
by definition (checked). In brackets: the massless ball of :mod:`simulator.defect`. "HF": RMS of the
outer-race acceleration yp'' in 5–20 kHz over [impact − 0.1 ms, exit + 0.3 ms] against its RMS
between passages (dB; noise-free, so only the ratio column compares the two models); "ratio": the
ball with mass over the massless ball in that window; "—": the ball bridges the spall, no loss:

| bearing | Fr N | L mm | T µs | loss/T | impact/T | hardest/T | exit−impact µs | changes | HF dB | ratio |
|---|---|---|---|---|---|---|---|---|---|---|
| 6205 | 50 | 0.5 | 340.2 | 0.260 | 0.589 (0.695) | 0.724 | 139.8 (103.8) | 6 | 55.5 (56.1) | 1.0 |
| 6205 | 50 | 1 | 680.5 | 0.130 | 0.644 (0.797) | 0.767 | 242.2 (137.9) | 12 | 43.0 (42.0) | 1.0 |
| 6205 | 50 | 2 | 1361.3 | 0.065 | 0.676 (0.921) | 0.808 | 440.8 (108.1) | 20 | 61.8 (52.8) | 2.8 |
| 6205 | 50 | 4 | 2725.0 | 0.032 | 0.823 (0.954) | 0.921 | 483.6 (124.7) | 22 | 59.0 (52.6) | 1.9 |
| 6205 | 500 | 0.5 | 340.2 | — | — (—) | — | — (—) | 0 | — (—) | — |
| 6205 | 500 | 1 | 680.5 | 0.257 | 0.576 (0.648) | 0.652 | 288.4 (239.2) | 8 | 50.8 (50.4) | 1.0 |
| 6205 | 500 | 2 | 1361.3 | 0.129 | 0.636 (0.832) | 0.790 | 495.5 (228.0) | 16 | 49.6 (44.5) | 1.6 |
| 6205 | 500 | 4 | 2725.0 | 0.064 | 0.833 (0.922) | 0.917 | 455.5 (213.3) | 16 | 43.4 (37.6) | 1.4 |
| 6205 | 1000 | 0.5 | 340.2 | — | — (—) | — | — (—) | 0 | — (—) | — |
| 6205 | 1000 | 1 | 680.5 | 0.338 | 0.540 (0.580) | 0.575 | 312.9 (286.1) | 6 | 42.2 (42.5) | 0.9 |
| 6205 | 1000 | 2 | 1361.3 | 0.168 | 0.609 (0.792) | 0.757 | 532.6 (282.5) | 16 | 47.8 (43.7) | 1.4 |
| 6205 | 1000 | 4 | 2725.0 | 0.085 | 0.847 (0.901) | 0.903 | 417.7 (269.4) | 14 | 40.3 (39.6) | 1.0 |
| 6307 | 50 | 0.5 | 235.4 | 0.348 | 0.556 (0.619) | 0.697 | 104.4 (89.7) | 4 | 58.0 (47.6) | 3.1 |
| 6307 | 50 | 1 | 470.8 | 0.174 | 0.622 (0.751) | 0.731 | 178.0 (117.3) | 6 | 23.9 (27.6) | 3.1 |
| 6307 | 50 | 2 | 941.7 | 0.087 | 0.656 (0.849) | 0.804 | 323.5 (142.1) | 12 | 47.7 (30.7) | 7.0 |
| 6307 | 50 | 4 | 1884.1 | 0.043 | 0.676 (0.927) | 0.815 | 609.8 (137.1) | 21 | 53.3 (30.8) | 12.8 |
| 6307 | 500 | 0.5 | 235.4 | — | — (—) | — | — (—) | 0 | — (—) | — |
| 6307 | 500 | 1 | 470.8 | 0.357 | 0.541 (0.574) | 0.601 | 216.0 (200.4) | 4 | 20.2 (18.3) | 1.4 |
| 6307 | 500 | 2 | 941.7 | 0.178 | 0.606 (0.785) | 0.691 | 371.0 (202.8) | 12 | 41.5 (22.7) | 8.9 |
| 6307 | 500 | 4 | 1884.1 | 0.089 | 0.697 (0.897) | 0.870 | 570.0 (194.2) | 16 | 41.2 (26.2) | 5.6 |
| 6307 | 1000 | 0.5 | 235.4 | — | — (—) | — | — (—) | 0 | — (—) | — |
| 6307 | 1000 | 1 | 470.8 | 0.468 | 0.507 (0.510) | 0.507 | 232.2 (230.8) | 4 | 19.9 (19.8) | 1.0 |
| 6307 | 1000 | 2 | 941.7 | 0.234 | 0.574 (0.737) | 0.653 | 400.7 (248.1) | 12 | 44.1 (25.3) | 9.9 |
| 6307 | 1000 | 4 | 1884.1 | 0.117 | 0.730 (0.869) | 0.867 | 507.8 (247.6) | 14 | 44.1 (33.1) | 3.5 |

Reading it: the ball with mass leaves the load path where the massless one does (the loss is set by
the approach and the leading edge), but then it is free: only its centrifugal force (0.16 N for the
6205 at 1500 rpm, ∝ speed²) pulls it outwards, far less than the ~450 m/s² at which the raceway
profile falls away under it, so it stays high in the spall and the trailing edge strikes it early:
the first strike comes 0.2–0.25·T before the massless re-load for L ≥ 2 mm (exit − impact 0.3–0.6
ms instead of 0.1–0.3 ms), and the ball then bounces between the races (12–22 contact changes)
until it is squeezed back into the load path; the hardest blow comes after the first strike (0.65–
0.92·T). So the entry-to-impact interval of this model is *not* T − ψ*/ωc (that is the massless
ball's, H3's table): it depends on the speed (centrifugal fall) and the ball's mass, and a width
mapping must say which event it measures. The 5–20 kHz content of the exit event grows 1.4–13×
for spalls of 2–4 mm (more for the 6307's 11 g ball than for the 6205's 2 g), and not at all where
the ball barely leaves the load path (L ≤ 1 mm at 0.5–1 kN). Noise-free, the exit event of both
models stands 20–60 dB above the between-passage level of yp'' in 5–20 kHz: what hides it in a
record is the noise at the project's SNR, whose power follows the record's (low-frequency) power.
A ball bridges spalls narrower than sqrt(8 r_eff δ1) (0.6–1.1 mm at 0.5–1 kN) without unloading.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from spall_core.errors import ParameterError

__all__ = ["FluctuatingCageLaw", "Realism", "passage_events", "realism_generator"]

@dataclass(frozen=True, kw_only=True)
class Realism:
    """Options of the realistic path (module docstring).

    Parameters
    ----------
    ball_path : bool
        Finite-ball depth profile (True) or the paper's rectangular depth (False).
    ball_inertia : bool
        Radial inertia of the ball inside the spall (:mod:`simulator.ball`; True, the default): the
        exit impact is an impact. False: the massless ball of :mod:`simulator.defect` (a smooth
        re-load). Needs ``ball_path``.
    contact_damping : float in [0, 1)
        Damping ratio ζb of each ball contact's linearised oscillator (:mod:`simulator.ball`).
    n_modes : int in [0, 20] or None
        Number of in-band structural modes of the drawn transfer path; 0 = the sensor resonance
        alone on the outer race; None = no transfer path (the measured signal is yb'' as in the paper).
    speed_fluctuation : float in [0, 0.1]
        RMS of the relative slow speed fluctuation (0.005 = 0.5 %).
    fluctuation_band_hz : (float, float)
        Range of the fluctuation's component frequencies, Hz.
    transfer_path : TransferPath or None
        A given path instead of a random draw (``n_modes`` is then ignored).
    """

    ball_path: bool = True
    ball_inertia: bool = True
    contact_damping: float = 0.1
    n_modes: int | None = 3
    speed_fluctuation: float = 0.0
    fluctuation_band_hz: tuple[float, float] = (0.2, 2.0)
    transfer_path: object = None

    def __post_init__(self):
        if self.ball_inertia and not self.ball_path:
            raise ParameterError(
                "ball_inertia=True needs ball_path=True (a ball with mass cannot climb the rectangle's "
                "vertical edge); set ball_inertia=False for the paper's rectangle"
            )
        zb = self.contact_damping
        if isinstance(zb, bool) or not isinstance(zb, int | float) or not (math.isfinite(zb) and 0 <= zb < 1):
            raise ParameterError(f"contact_damping={zb!r} must be in [0, 1) (a damping ratio; default 0.1)")
        if self.n_modes is not None and (
            isinstance(self.n_modes, bool)
            or not isinstance(self.n_modes, int | np.integer)
            or not 0 <= self.n_modes <= 20
        ):
            raise ParameterError(
                f"n_modes={self.n_modes!r} must be an integer in [0, 20] or None (no transfer path)"
            )
        sf = self.speed_fluctuation
        if (
            isinstance(sf, bool)
            or not isinstance(sf, int | float)
            or not (math.isfinite(sf) and 0 <= sf <= 0.1)
        ):
            raise ParameterError(
                f"speed_fluctuation={sf!r} must be in [0, 0.1] (a fraction: 0.005 = 0.5 % RMS)"
            )
        lo, hi = self.fluctuation_band_hz
        if not 0 < lo <= hi <= 50:
            raise ParameterError(
                f"fluctuation_band_hz={self.fluctuation_band_hz!r} must satisfy 0 < lo <= hi <= 50 Hz"
            )

    def to_dict(self) -> dict:
        return {
            "ball_path": bool(self.ball_path),
            "ball_inertia": bool(self.ball_inertia),
            "contact_damping": float(self.contact_damping),
            "n_modes": None if self.n_modes is None else int(self.n_modes),
            "speed_fluctuation": float(self.speed_fluctuation),
            "fluctuation_band_hz": list(self.fluctuation_band_hz),
        }


def realism_generator(seed) -> np.random.Generator:
    """A third stream of the record's seed (slip and noise keep theirs): transfer path, fluctuation."""
    if isinstance(seed, np.random.Generator):
        return seed.spawn(1)[0]
    if isinstance(seed, np.random.SeedSequence):
        return np.random.default_rng(np.random.SeedSequence(seed.entropy, spawn_key=(*seed.spawn_key, 2)))
    return np.random.default_rng(np.random.SeedSequence(seed).spawn(3)[2])


@dataclass(frozen=True)
class FluctuatingCageLaw:
    """θc(t) = w0·(t + a((t − tm)² − tm²) + Σ εi/Ωi (sin(Ωi t + ψi) − sin ψi)).

    The cage speed is ``w0·(1 + 2a(t − tm) + Σ εi cos(Ωi t + ψi))``; ``fl`` rows are (εi, Ωi, ψi).
    """

    w0: float
    a: float
    tm: float
    fl: np.ndarray

    def angle(self, t):
        t = np.asarray(t, dtype=float)
        th = t + self.a * ((t - self.tm) ** 2 - self.tm**2)
        for eps, om, ph in self.fl:
            th = th + eps / om * (np.sin(om * t + ph) - math.sin(ph))
        return self.w0 * th

    def speed(self, t):
        t = np.asarray(t, dtype=float)
        w = 1.0 + 2.0 * self.a * (t - self.tm)
        for eps, om, ph in self.fl:
            w = w + eps * np.cos(om * t + ph)
        return self.w0 * w

    def time(self, theta):
        """Inverse of :meth:`angle` by Newton's method (the speed stays > 0.5 w0, so it is monotone)."""
        theta = np.asarray(theta, dtype=float)
        b = 1.0 - 2.0 * self.a * self.tm
        c = theta / self.w0
        t = c / b if self.a == 0.0 else 2.0 * c / (b + np.sqrt(b * b + 4.0 * self.a * c))
        if len(self.fl) == 0:  # the closed form of simulator.model._CageLaw, bit for bit
            return t
        for _ in range(50):
            step = (self.angle(t) - theta) / self.speed(t)
            t = t - step
            # quadratic convergence; 1e-13 s is far below the kernel's event tolerance (1e-9 steps)
            # and above the rounding of angle(t) (~1e-16·θ/w0), so the loop always ends
            if np.all(np.abs(step) < 1e-13):
                break
        return t


def draw_fluctuation(rng, *, rms: float, band_hz, n_components: int = 3) -> np.ndarray:
    """Rows (εi, Ωi, ψi) with RMS(Σ εi cos(·)) = ``rms`` (equal εi; each cosine has RMS 1/√2)."""
    if rms <= 0:
        return np.zeros((0, 3))
    lo, hi = band_hz
    f = np.exp(rng.uniform(math.log(lo), math.log(hi), n_components))
    ph = rng.uniform(0.0, 2.0 * math.pi, n_components)
    eps = np.full(n_components, rms * math.sqrt(2.0 / n_components))
    return np.column_stack([eps, 2.0 * math.pi * f, ph])


def passage_events(
    t_entry,
    t_exit,
    ball,
    cross_t,
    cross_ball,
    cross_kind,
    *,
    h_s: float,
    defect_angle_rad=0.0,
    depth_m=0.0,
    race_radius_m=1.0,
    ball_radius_m=0.0,
    first_strike=False,
    cross_v=None,
) -> dict:
    """Per-passage contact loss, exit impact, bottom contact and count of contact changes.

    ``cross_kind`` is even for a contact that opens and odd for one that closes (massless ball: 0/1
    for its approach δj; ball with inertia: 0/1 inner contact, 2/3 outer contact). Each closing is
    classified by the constraint of :func:`simulator.defect.depth_profile_m` that is active at its
    instant (the ball-centre angle ψ is interpolated linearly in time between the passage's entry and
    exit — the speed fluctuation is far too slow to matter over one passage): on the trailing edge
    it is the exit impact, on the bottom a bottom contact. ``contact_loss`` is the first opening,
    ``bottom`` the first bottom closing; ``impact`` the last trailing-edge closing (massless ball,
    ``first_strike=False``: there is one re-load) or the first trailing-edge closing after the loss
    (ball with inertia: the strike; the ball may bounce between the races after it); with the
    closing speeds ``cross_v``, ``hardest_impact`` is the trailing-edge closing after the loss with
    the largest closing speed (the strongest blow of the impact group). All times in
    integration time; ``ball`` is 1-based (paper's j), ``cross_ball`` 0-based.
    """
    from simulator.defect import edge_drop_m

    n = len(t_entry)
    loss = np.full(n, np.nan)
    impact = np.full(n, np.nan)
    bottom = np.full(n, np.nan)
    hardest = np.full(n, np.nan)
    count = np.zeros(n, dtype=np.int64)
    kw = {"race_radius_m": race_radius_m, "ball_radius_m": ball_radius_m}
    for i in range(n):
        sel = (cross_ball == ball[i] - 1) & (cross_t >= t_entry[i] - h_s) & (cross_t <= t_exit[i] + h_s)
        tt, kk = cross_t[sel], cross_kind[sel]
        vv = cross_v[sel] if cross_v is not None else np.zeros(tt.size)
        order = np.argsort(tt, kind="stable")
        tt, kk, vv = tt[order], kk[order], vv[order]
        count[i] = tt.size
        closing = kk % 2 == 1
        lost = np.flatnonzero(~closing)
        if lost.size:
            loss[i] = tt[lost[0]]
        psi = defect_angle_rad * np.clip((tt - t_entry[i]) / (t_exit[i] - t_entry[i]), 0.0, 1.0)
        lead = edge_drop_m(psi, **kw)
        trail = edge_drop_m(defect_angle_rad - psi, **kw)
        on_trail = closing & (trail <= np.minimum(lead, depth_m))
        on_bottom = closing & (depth_m < np.minimum(lead, trail))
        if first_strike and lost.size:
            on_trail &= tt > tt[lost[0]]
            if on_trail.any():
                impact[i] = tt[np.flatnonzero(on_trail)[0]]
                if cross_v is not None:
                    k = np.flatnonzero(on_trail)
                    hardest[i] = tt[k[np.argmax(vv[k])]]
        elif on_trail.any():
            impact[i] = tt[np.flatnonzero(on_trail)[-1]]
        if on_bottom.any():
            bottom[i] = tt[np.flatnonzero(on_bottom)[0]]
    return {
        "contact_loss": loss,
        "impact": impact,
        "hardest_impact": hardest,
        "bottom_contact": bottom,
        "n_contact_changes": count,
    }


def _json_times(a) -> list:
    return [None if not math.isfinite(v) else float(v) for v in np.asarray(a, dtype=float)]


def integrate(
    realism,
    rng,
    *,
    params,
    geometry,
    ev,
    law,
    y0,
    p,
    h,
    n_steps,
    i_out0,
    n_int,
    fs_out,
    fs_int,
    defect_angle,
    t_rec0,
):
    """Run the realistic kernel; return the internal-rate signal, yp'' and a label builder.

    Called by :func:`simulator.model.simulate_record` (which owns validation, events and the
    acquisition chain). The transfer path needs the whole history from rest, so yp'' is kept from
    t = 0 and filtered before the record's margin is cut out.
    """
    from simulator import defect, transfer

    geo = defect.pack_geometry(
        race_radius_m=0.5 * geometry.outer_race_diameter_m,
        ball_radius_m=0.5 * geometry.ball_diameter_m,
        depth_m=params.depth_m,
        defect_position_rad=params.defect_position_rad,
        defect_angle_rad=defect_angle,
        ball_path=realism.ball_path,
    )
    path = realism.transfer_path
    if path is None and realism.n_modes is not None:
        path = transfer.draw_transfer_path(rng, fs=fs_out, n_modes=int(realism.n_modes))
    if path is not None:
        path._check_rate(fs_int)
    keep_all = path is not None
    inertia = realism.ball_inertia and defect_angle > 0
    max_cross = (64 if inertia else 8) * len(ev.t_entry) + 64
    args = (
        y0, p, h, n_steps, 0 if keep_all else i_out0, n_steps if keep_all else n_int,
        ev.ca0, ev.sa0, ev.beta0, ev.ev_t, ev.ev_ball, ev.ev_kind, ev.ev_c, ev.ev_s,
        geo, np.ascontiguousarray(law.fl, dtype=np.float64),
    )  # fmt: skip
    n_sub = 1
    if inertia:
        from simulator import ball

        mass = ball.ball_mass_kg(geometry.ball_diameter_m)
        # the largest static ball load: the approach along the shaft's static offset
        f_max = (
            params.kb_n_m1_5 * max(math.hypot(y0[0] - y0[2], y0[1] - y0[3]) - params.clearance_m, 0.0) ** 1.5
        )
        n_sub = ball.substeps(
            max_ball_force_n=f_max, mass_kg=mass, kb_n_m1_5=params.kb_n_m1_5, fs_int_hz=fs_int
        )
        bp = ball.pack_ball(
            mass_kg=mass,
            kb_n_m1_5=params.kb_n_m1_5,
            damping_ratio=realism.contact_damping,
            cage_speed_rad_s=law.w0,
            pitch_radius_m=0.5 * geometry.pitch_diameter_m,
        )
        ybdd, ypdd, _, cross_t, cross_ball, cross_kind, cross_v, n_cross = ball.integrate_inertia(
            *args, bp, n_sub, max_cross
        )
    else:
        ybdd, ypdd, _, cross_t, cross_ball, cross_kind, n_cross = defect.integrate_profile(*args, max_cross)
        cross_v = None
    if n_cross > max_cross:
        raise ParameterError(
            f"{n_cross} contact changes inside the defect (more than {max_cross}): the ball chatters; "
            "check depth and load"
        )
    if keep_all:
        signal = path.apply(ypdd, fs_int)[i_out0 : i_out0 + n_int]
        ypdd = ypdd[i_out0 : i_out0 + n_int]
    else:
        signal = ybdd
    ev_info = passage_events(
        ev.t_entry,
        ev.t_exit,
        ev.ball,
        cross_t[:n_cross],
        cross_ball[:n_cross],
        cross_kind[:n_cross],
        h_s=h,
        defect_angle_rad=defect_angle,
        depth_m=params.depth_m if realism.ball_path else math.inf,
        race_radius_m=geo[0],
        ball_radius_m=geo[1] if realism.ball_path else 0.0,
        first_strike=inertia,
        cross_v=None if cross_v is None else cross_v[:n_cross],
    )
    # the healthy approach of a ball at the defect's centre (static equilibrium of the start state)
    centre = params.defect_position_rad + 0.5 * defect_angle
    delta0 = (y0[0] - y0[2]) * math.cos(centre) + (y0[1] - y0[3]) * math.sin(centre) - params.clearance_m

    def labels(inside, entries_s, exits_s) -> dict:
        t_in = ev.t_entry[inside]
        t_out = ev.t_exit[inside]
        return {
            "realistic": realism.to_dict(),
            "transfer_path": None if path is None else path.to_dict(),
            "measured_signal": "sensor: transfer path applied to yp''" if path is not None else "yb''",
            "speed_fluctuation": {
                "rms": float(realism.speed_fluctuation),
                "components": [
                    {"amplitude": float(e), "freq_hz": float(o / (2 * math.pi)), "phase_rad": float(ph)}
                    for e, o, ph in law.fl
                ],
            },
            "static_approach_at_defect_m": float(delta0),
            "entry_onset_s": _json_times(entries_s[inside]),
            "contact_loss_s": _json_times(ev_info["contact_loss"][inside] - t_rec0),
            "impact_s": _json_times(ev_info["impact"][inside] - t_rec0),
            "hardest_impact_s": _json_times(ev_info["hardest_impact"][inside] - t_rec0),
            "bottom_contact_s": _json_times(ev_info["bottom_contact"][inside] - t_rec0),
            "reload_s": _json_times(exits_s[inside]),
            "n_contact_changes": [int(v) for v in ev_info["n_contact_changes"][inside]],
            "passage_t_ab_s": _json_times(t_out - t_in),
            "passage_cage_speed_rad_s": _json_times(defect_angle / (t_out - t_in))
            if defect_angle > 0
            else [],
            "event_times_rate_hz": float(fs_int * n_sub),
            "ball_inertia": None
            if not inertia
            else {
                "ball_mass_kg": float(bp[0]),
                "contact_stiffness_n_m1_5": float(bp[1]),
                "contact_damping_ratio": float(realism.contact_damping),
                "centrifugal_force_n": float(bp[0] * bp[5]),
                "substeps_in_defect": int(n_sub),
            },
        }

    return signal, ypdd, labels
