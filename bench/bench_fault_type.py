"""Fault-type check on the paper path: are random outer-race spalls called outer race?

    PYTHONPATH=. .venv/bin/python bench/bench_fault_type.py                # seeds 1 and 2, 300 each
    PYTHONPATH=. .venv/bin/python bench/bench_fault_type.py --seeds 3 --n 500 --workers 2
    PYTHONPATH=. .venv/bin/python bench/bench_fault_type.py --healthy      # width 0: false alarms

Each record is a spall of 0.5 / 1 / 2 / 3.5 / 5 mm on the 6307 (``simulate_record``, the paper's
model) at a load log-uniform in 300–3000 N, 900–2100 rpm, the 15 kHz or the 3.5 kHz resonator and
SNR ∞ / 20 / 10 / 0 dB, all drawn from ``default_rng(seed)``; the diagnosis is ``diagnose`` with its
defaults. Prints every record not called outer race (its conditions, the type called, the detection
statistics of the outer- and inner-race combs, the verdict code) and the counts by type called.
``--healthy`` draws the same conditions with no defect and prints every record called faulty.
"""

from __future__ import annotations

import argparse
import collections
import math
import multiprocessing
import warnings

import numpy as np

WIDTHS_MM = (0.5, 1.0, 2.0, 3.5, 5.0)
SNRS_DB = (None, 20.0, 10.0, 0.0)


def draw_cases(seed: int, n: int, *, healthy: bool = False) -> list[tuple]:
    """``n`` (width mm, load N, rpm, resonance Hz, SNR dB or None, record seed) from ``seed``
    (width 0 for every record when ``healthy``, the other draws unchanged)."""
    rng = np.random.default_rng(seed)
    cases = []
    for _ in range(n):
        width_mm = float(rng.choice(WIDTHS_MM))
        load_n = float(math.exp(rng.uniform(math.log(300), math.log(3000))))
        rpm = float(rng.uniform(900, 2100))
        resonance_hz = float(rng.choice([15000.0, 3500.0]))
        snr_db = SNRS_DB[int(rng.integers(len(SNRS_DB)))]
        seed_k = int(rng.integers(1000))
        cases.append((0.0 if healthy else width_mm, load_n, rpm, resonance_hz, snr_db, seed_k))
    return cases


def _one(case):
    warnings.simplefilter("ignore")
    from diagnostics import diagnose
    from simulator import simulate_record

    width_mm, load_n, rpm, resonance_hz, snr_db, seed = case
    rec = simulate_record(width_mm * 1e-3, shaft_speed_hz=rpm / 60, load_n=load_n, resonance_hz=resonance_hz,
                          snr_db=snr_db, seed=seed)
    d = diagnose(rec.signal, rec.fs_hz, shaft_speed_hz=rpm / 60, bearing="6307")
    stats = d.stages.detection.statistics
    return case, d.fault_type, stats["outer_race"], stats["inner_race"], d.width_mm, d.verdict_code


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2], help="scan seeds (default 1 2)")
    ap.add_argument("--n", type=int, default=300, help="records per seed (default 300)")
    ap.add_argument("--workers", type=int, default=1, help="processes (default 1)")
    ap.add_argument("--healthy", action="store_true", help="no defect: count the false alarms")
    args = ap.parse_args(argv)
    cases = [c for s in args.seeds for c in draw_cases(s, args.n, healthy=args.healthy)]
    expected = "none" if args.healthy else "outer_race"
    called = collections.Counter()
    n_width = 0
    ctx = multiprocessing.get_context("forkserver")
    with ctx.Pool(args.workers) as pool:
        for case, kind, z_or, z_ir, width, code in pool.imap(_one, cases, chunksize=4):
            called[kind] += 1
            n_width += width is not None
            if kind != expected:
                w, load, rpm, res, snr, seed = case
                print(f"{w:4.1f} mm {load:6.0f} N {rpm:5.0f} rpm {res:5.0f} Hz SNR {snr} seed {seed}: "
                      f"{kind} (outer race {z_or:.2f}, inner race {z_ir:.2f}; {code})", flush=True)
    what = "healthy bearings" if args.healthy else "spalls"
    print(f"{len(cases)} {what}: " + ", ".join(f"{k} {v}" for k, v in called.most_common())
          + f"; {n_width} with a width")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
