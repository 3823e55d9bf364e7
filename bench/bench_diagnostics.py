"""Benchmark of the diagnosis on simulator records: accuracy over a grid, and speed.

    .venv/bin/python bench/bench_diagnostics.py            # reduced grid (rpm 1500, 2 seeds)
    .venv/bin/python bench/bench_diagnostics.py --full     # issue 3 grid (3 rpm, 3 seeds)

Accuracy: median and 90th-percentile |error| % of the width (reported widths only), coverage of the 95 %
interval, share reported as unresolvable, per cell group. Speed: median in-process time of the whole
pipeline on one 8192-point record after warm-up, and of the kurtogram alone.
"""

from __future__ import annotations

import argparse
import itertools
import statistics
import time
import warnings
from concurrent.futures import ProcessPoolExecutor

import numpy as np

WIDTHS_MM = (0.5, 1.0, 1.3, 2.0, 2.7, 3.5, 5.0)
SNRS_DB = (None, 10.0, 0.0, -5.0)


def _one(case):
    width_mm, snr_db, slip, rpm, res_hz, seed = case
    warnings.simplefilter("ignore")
    from diagnostics.pipeline import DiagnosisPipeline
    from simulator import simulate_record

    rec = simulate_record(
        width_mm * 1e-3,
        shaft_speed_hz=rpm / 60,
        snr_db=snr_db,
        slip=slip,
        resonance_hz=res_hz,
        seed=seed,
    )
    try:
        d = DiagnosisPipeline().run(
            rec.signal, rec.fs_hz, shaft_speed_hz=rpm / 60, bearing="6307", warn=False
        )
    except Exception as exc:  # a benchmark records failures instead of stopping
        return case, None, None, False, repr(exc)
    if d.width_mm is None:
        return case, None, None, False, d.verdict
    err = 100 * (d.width_mm / width_mm - 1)
    covered = d.width_ci_mm[0] <= width_mm <= d.width_ci_mm[1]
    return case, err, covered, True, ""


def _summary(rows, label):
    errs = [abs(r[1]) for r in rows if r[3]]
    cov = [r[2] for r in rows if r[3]]
    n = len(rows)
    unres = 100 * (n - len(errs)) / max(n, 1)
    if errs:
        print(
            f"{label:<44} n={n:3d}  median|err| {np.median(errs):6.2f} %  "
            f"p90 {np.percentile(errs, 90):6.2f} %"
            f"  coverage {100 * np.mean(cov):5.1f} %  unresolvable {unres:5.1f} %"
        )
    else:
        print(f"{label:<44} n={n:3d}  (no width reported)  unresolvable {unres:5.1f} %")


def accuracy(full: bool, workers: int = 2):
    rpms = (1200, 1500, 1800) if full else (1500,)
    seeds = (0, 1, 2) if full else (0, 1)
    snrs = SNRS_DB if full else (None, 0.0)
    cases = list(itertools.product(WIDTHS_MM, snrs, (0.0, 0.01), rpms, (None, 3500.0), seeds))
    with ProcessPoolExecutor(max_workers=workers) as pool:
        rows = list(pool.map(_one, cases, chunksize=4))
    print(f"{len(rows)} records")
    for res in (None, 3500.0):
        tag = "15 kHz (out of band)" if res is None else "3.5 kHz (in band)"
        sel = [r for r in rows if r[0][4] == res]
        _summary(
            [r for r in sel if r[0][1] is None and r[0][0] >= 1.0], f"{tag}: noise-free, L >= 1 mm"
        )
        _summary(
            [r for r in sel if r[0][1] == 0.0 and r[0][2] == 0.01 and 2.0 <= r[0][0] <= 5.0],
            f"{tag}: SNR 0 dB, slip 1 %, L 2-5 mm",
        )
        _summary([r for r in sel if r[0][0] == 0.5], f"{tag}: L = 0.5 mm, all")
        for snr in snrs:
            _summary([r for r in sel if r[0][1] == snr], f"{tag}: SNR {snr} dB, all L")
    _summary(rows, "all")


def speed(n_rep: int = 30):
    from diagnostics.kurtogram import fast_kurtogram
    from diagnostics.pipeline import DiagnosisPipeline
    from simulator import simulate_record

    warnings.simplefilter("ignore")
    rec = simulate_record(2e-3, snr_db=10, seed=0)
    pipe = DiagnosisPipeline()
    for _ in range(3):
        pipe.run(rec.signal, rec.fs_hz, shaft_speed_hz=25.0, bearing="6307", warn=False)
    t = []
    for _ in range(n_rep):
        t0 = time.perf_counter()
        pipe.run(rec.signal, rec.fs_hz, shaft_speed_hz=25.0, bearing="6307", warn=False)
        t.append(time.perf_counter() - t0)
    k = []
    for _ in range(n_rep):
        t0 = time.perf_counter()
        fast_kurtogram(rec.signal, rec.fs_hz)
        k.append(time.perf_counter() - t0)
    print(
        f"pipeline: median {1e3 * statistics.median(t):.1f} ms; kurtogram alone: median "
        f"{1e3 * statistics.median(k):.1f} ms ({n_rep} runs, 8192 points)"
    )


if __name__ == "__main__":
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--full", action="store_true")
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    speed()
    accuracy(a.full, a.workers)
