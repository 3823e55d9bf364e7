"""Event instants of the finite-ball spall model (issue 11, item 1): the table for the width mapping.

For each bearing, load, depth and width, one noise-free record at 491.52 kHz internal rate (1500 rpm,
defect at the load-zone centre, no transfer path, no slip) is simulated with the realistic path and
the median over its passages of the simulated instants is printed, relative to the geometric entry
(x = 0) and as fractions of the kinematic T = Δφd/ωc: contact loss, impact (re-contact) and full
re-load (x = L, = 1 by definition). Beside them, the quasi-static prediction: at the instant of loss
or re-contact the ball carries no force, so the shaft sits in the static equilibrium of the bearing
*without* that ball, whose approach δ1 in the ball's direction gives the angle past the edge
ψ* = acos(((R−r+δ1)² + R² − r²)/(2(R−r+δ1)R)) (:func:`simulator.defect.drop_angle_rad`): loss at
ψ*, impact at Δφd − ψ*; "—" where the quasi-static ball would not unload (min(h, mid-spall drop)
< δ1; the simulated ball may still unload because the shaft lags behind the load change). "bottom":
first re-contact on the spall's bottom (a shallow spall: the ball lands on the bottom, then climbs the
trailing edge in contact, so there is no exit impact).

Run: ``PYTHONPATH=$PWD .venv/bin/python bench/realistic_events.py [--markdown]``
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from simulator import simulate_record
from simulator._integrator import static_equilibrium
from simulator.defect import depth_profile_m, drop_angle_rad
from simulator.params import ModelParameters
from simulator.realistic import Realism
from spall_core.bearing import get_bearing, width_to_angle
from spall_io.sidecar import sidecar_labels

BEARINGS = ("6205", "6307")
LOADS_N = (50.0, 500.0, 1000.0)
DEPTHS_M = (10e-6, 50e-6, 1e-3)
WIDTHS_M = (0.5e-3, 1e-3, 2e-3, 4e-3)
RPM = 1500.0


def approach_without_ball(params, geometry, phi):
    """Approach (m) in direction φ of the static equilibrium with the ball at φ removed."""
    nb = geometry.n_balls
    others = phi + 2 * math.pi * np.arange(1, nb) / nb
    y = static_equilibrium(params, others)
    return (y[0] - y[2]) * math.cos(phi) + (y[1] - y[3]) * math.sin(phi) - params.clearance_m


def one(bearing, load, depth, width):
    g = get_bearing(bearing)
    params = ModelParameters(load_n=load, depth_m=depth)
    rec = simulate_record(
        width,
        bearing=g,
        shaft_speed_hz=RPM / 60,
        params=params,
        n_samples=2048,
        oversample=32,
        realism=Realism(n_modes=None),
    )
    lab = sidecar_labels(rec)
    t = rec.t_ab_s
    e = np.array(lab["entry_onset_s"], dtype=float)
    f = lambda k: np.array([np.nan if v is None else v for v in lab[k]], dtype=float)  # noqa: E731
    loss, imp, rel, bot = f("contact_loss_s"), f("impact_s"), f("reload_s"), f("bottom_contact_s")
    R, r = g.outer_race_diameter_m / 2, g.ball_diameter_m / 2
    dphi = float(width_to_angle(width, g))
    d1 = approach_without_ball(params, g, params.defect_position_rad + dphi / 2)
    bottom = depth_profile_m(dphi / 2, defect_angle_rad=dphi, depth_m=1.0, race_radius_m=R, ball_radius_m=r)
    psi = float(drop_angle_rad(d1, race_radius_m=R, ball_radius_m=r))
    unloads = min(depth, bottom) > d1
    return {
        "bearing": bearing,
        "load_n": load,
        "depth_um": depth * 1e6,
        "width_mm": width * 1e3,
        "t_us": t * 1e6,
        "delta1_um": d1 * 1e6,
        "mid_drop_um": bottom * 1e6,
        "loss": np.nanmedian(loss - e) / t if np.isfinite(loss).any() else np.nan,
        "loss_pred": psi / dphi if unloads else np.nan,
        "impact": np.nanmedian(imp - e) / t if np.isfinite(imp).any() else np.nan,
        "impact_pred": 1 - psi / dphi if unloads else np.nan,
        "reload": np.median(rel - e) / t,
        "bottom": np.nanmedian(bot - e) / t if np.isfinite(bot).any() else np.nan,
        "impact_us": np.nanmedian(imp - e) * 1e6 if np.isfinite(imp).any() else np.nan,
        "lead_us": np.nanmedian(rel - imp) * 1e6 if np.isfinite(imp).any() else np.nan,
        "lead_pred_us": psi / rec.cage_speed_rad_s * 1e6 if unloads else np.nan,
        "changes": int(np.median(lab["n_contact_changes"])),
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.parse_args(argv)
    fmt = lambda v, p=3: "—" if not np.isfinite(v) else f"{v:.{p}f}"  # noqa: E731
    print(
        "| bearing | Fr N | h µm | L mm | T µs | δ1 µm | loss/T (pred) | impact/T (pred) | bottom/T "
        "| entry→impact µs | exit−impact µs (pred) | changes |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    rows = []
    for b in BEARINGS:
        for load in LOADS_N:
            for depth in DEPTHS_M:
                for w in WIDTHS_M:
                    x = one(b, load, depth, w)
                    assert abs(x["reload"] - 1.0) < 1e-9  # full re-load = geometric exit, by definition
                    rows.append(x)
                    print(
                        f"| {b} | {load:g} | {x['depth_um']:g} | {x['width_mm']:g} | {x['t_us']:.1f} | "
                        f"{x['delta1_um']:.2f} | {fmt(x['loss'])} ({fmt(x['loss_pred'])}) | "
                        f"{fmt(x['impact'])} ({fmt(x['impact_pred'])}) | {fmt(x['bottom'])} | "
                        f"{fmt(x['impact_us'], 1)} | {fmt(x['lead_us'], 1)} ({fmt(x['lead_pred_us'], 1)}) | "
                        f"{x['changes']} |"
                    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
