"""Event instants and exit-impact spectrum of the finite-ball spall model (issue 11, item 1).

For each bearing, load and width, one noise-free record (51.2 kHz, oversample 8 = 409.6 kHz
internal rate with the ball sub-steps of :mod:`simulator.ball`, 1500 rpm, depth 100 µm, defect at
the load-zone centre, no transfer path, no slip) is simulated on the realistic path twice: with the
ball's radial inertia (the default) and with the massless ball of :mod:`simulator.defect`. Printed,
as medians over the passages, relative to the geometric entry (x = 0) and as fractions of the
kinematic T = Δφd/ωc:

* loss: the first contact that opens (the ball leaves the load path);
* impact: the first trailing-edge strike after the loss (inertia) / the re-contact (massless);
* hardest: the trailing-edge strike with the largest closing speed (inertia; the strongest blow);
* full re-load: the geometric exit x = L (= 1 by definition, checked);
* changes: contact openings and closings inside the defect (2 for a clean loss and re-load);
* HF: RMS of the outer-race acceleration yp'' in 5–20 kHz over the exit-event window
  [impact − 0.1 ms, exit + 0.3 ms] over its RMS between passages (outside [entry − 0.5 ms,
  exit + 1.5 ms]), in dB, and the ratio of the inertia model's window RMS to the massless model's.

Run: ``PYTHONPATH=$PWD .venv/bin/python bench/realistic_events.py``
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from scipy import signal as sps

from simulator import simulate_record
from simulator.params import ModelParameters
from simulator.realistic import Realism
from spall_io.sidecar import sidecar_labels

BEARINGS = ("6205", "6307")
LOADS_N = (50.0, 500.0, 1000.0)
WIDTHS_M = (0.5e-3, 1e-3, 2e-3, 4e-3)
DEPTH_M = 100e-6
RPM = 1500.0
FS = 51200.0


def _times(lab, key):
    return np.array([np.nan if v is None else v for v in lab[key]], dtype=float)


def one(bearing, load, width, *, inertia):
    params = ModelParameters(load_n=load, depth_m=DEPTH_M)
    rec = simulate_record(
        width, bearing=bearing, shaft_speed_hz=RPM / 60, fs=FS, n_samples=8192, oversample=8,
        params=params, keep_outer_race=True, realism=Realism(n_modes=None, ball_inertia=inertia),
    )  # fmt: skip
    lab = sidecar_labels(rec)
    e, rel = _times(lab, "entry_onset_s"), _times(lab, "reload_s")
    loss, imp = _times(lab, "contact_loss_s"), _times(lab, "impact_s")
    hard = _times(lab, "hardest_impact_s") if "hardest_impact_s" in lab else np.full(e.size, np.nan)
    x = sps.sosfiltfilt(sps.butter(6, [5000.0, 20000.0], btype="band", fs=FS, output="sos"),
                        rec.outer_race_signal)  # fmt: skip
    t = np.arange(x.size) / FS
    between = np.ones(x.size, bool)
    for a, b in zip(e, rel, strict=True):
        between &= ~((t > a - 0.5e-3) & (t < b + 1.5e-3))
    win = np.zeros(x.size, bool)
    for i, b in zip(imp, rel, strict=True):
        if np.isfinite(i):
            win |= (t > i - 0.1e-3) & (t < b + 0.3e-3)
    rms_imp = math.sqrt(np.mean(x[win] ** 2)) if win.any() else math.nan
    rms_bg = math.sqrt(np.mean(x[between] ** 2))
    T = rec.t_ab_s
    med = lambda a: float(np.nanmedian(a)) if np.isfinite(a).any() else math.nan  # noqa: E731
    return {
        "t_us": T * 1e6,
        "loss": med(loss - e) / T,
        "impact": med(imp - e) / T,
        "hardest": med(hard - e) / T,
        "reload": med(rel - e) / T,
        "lead_us": med(rel - imp) * 1e6,
        "changes": int(np.median(lab["n_contact_changes"])),
        "rms_imp": rms_imp,
        "hf_db": 20 * math.log10(rms_imp / rms_bg) if math.isfinite(rms_imp) else math.nan,
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.parse_args(argv)
    fmt = lambda v, p=3: "—" if not np.isfinite(v) else f"{v:.{p}f}"  # noqa: E731
    print(
        "| bearing | Fr N | L mm | T µs | loss/T | impact/T (massless) | hardest/T | exit−impact µs "
        "(massless) | changes | HF dB (massless) | HF ratio |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for b in BEARINGS:
        for load in LOADS_N:
            for w in WIDTHS_M:
                x = one(b, load, w, inertia=True)
                m = one(b, load, w, inertia=False)
                assert abs(x["reload"] - 1.0) < 1e-9  # full re-load = geometric exit, by definition
                print(
                    f"| {b} | {load:g} | {w * 1e3:g} | {x['t_us']:.1f} | {fmt(x['loss'])} | "
                    f"{fmt(x['impact'])} ({fmt(m['impact'])}) | {fmt(x['hardest'])} | "
                    f"{fmt(x['lead_us'], 1)} ({fmt(m['lead_us'], 1)}) | "
                    f"{x['changes']} | {fmt(x['hf_db'], 1)} ({fmt(m['hf_db'], 1)}) | "
                    f"{fmt(x['rms_imp'] / m['rms_imp'], 1)} |",
                    flush=True,
                )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
