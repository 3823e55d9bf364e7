"""Benchmark of the simulator (issue 2): one rig record (8192 samples at 15,360 Hz = 0.533 s of output,
~0.56 s of model time with settling and filter margins) at 16× and 32× the rig rate, with the default
film onset of the contact law, and at 32× with the paper's dry law (``film_m=0``).

Prints, per internal rate, the median wall time per record after compilation (the whole
``simulate_record`` call and the RK4 kernel alone), the real-time factor (record seconds per wall
second) and the first-call time in a fresh interpreter, with an empty numba cache (compilation)
and with the cache filled. Pinned to one core. Target: <= 0.12 s per record at 491.52 kHz.

Run: ``.venv/bin/python bench/bench_simulator.py [--repeat 7]``
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

FIRST_CALL = """
import time
t0 = time.perf_counter()
from simulator import simulate_record
t1 = time.perf_counter()
simulate_record(2e-3, oversample={k})
t2 = time.perf_counter()
print(t1 - t0, t2 - t1)
"""


def _first_call(k: int, cache_dir: str | None) -> tuple[float, float]:
    env = dict(os.environ)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    out = subprocess.run(
        [sys.executable, "-c", FIRST_CALL.format(k=k)], capture_output=True, text=True, check=True, env=env
    )
    imp, call = (float(v) for v in out.stdout.split())
    return imp, call


def _pin_one_core() -> str:
    try:
        cpu = min(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {cpu})
        return f"pinned to CPU {cpu}"
    except (AttributeError, OSError):  # not Linux
        return "not pinned"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--repeat", type=int, default=7, help="timed records per rate (median reported)")
    args = parser.parse_args(argv)
    pin = _pin_one_core()

    from simulator import simulate_record

    print(f"simulator benchmark: one record of 8192 samples at 15360 Hz, {pin}, median of {args.repeat}")
    rows = []
    for k, film in ((16, None), (32, None), (32, 0.0)):
        simulate_record(2e-3, oversample=k, film_m=film)  # compile / load from cache, design the filter
        walls = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            rec = simulate_record(2e-3, oversample=k, film_m=film)
            walls.append(time.perf_counter() - t0)
        # the kernel alone: time the integrate() call inside simulate_record
        from simulator import _integrator

        kernel_times = []
        original = _integrator.integrate

        def timed(*a, _orig=original, _acc=kernel_times):
            t = time.perf_counter()
            out = _orig(*a)
            _acc.append(time.perf_counter() - t)
            return out

        _integrator.integrate = timed
        try:
            for _ in range(args.repeat):
                simulate_record(2e-3, oversample=k, film_m=film)
        finally:
            _integrator.integrate = original
        wall = statistics.median(walls)
        model_s = rec.model_time_of_first_sample_s + rec.duration_s  # ≈ integrated model time
        law = "film onset (default)" if film is None else "dry Hertz (--dry-contact)"
        kern = statistics.median(kernel_times)
        rows.append((k, wall, kern, rec.duration_s / wall, model_s, min(walls), law))
    for k, wall, kern, rtf, model_s, best, law in rows:
        print(
            f"  {k:2d}x = {k * 15360 / 1e3:7.2f} kHz, {law}: {wall * 1e3:6.1f} ms per record "
            f"(fastest {best * 1e3:.1f}; "
            f"RK4 kernel {kern * 1e3:5.1f} ms; {model_s:.3f} s of model time), real-time factor {rtf:5.1f}x"
        )
    print("  first call in a fresh interpreter (import / first simulate_record):")
    with tempfile.TemporaryDirectory() as empty:
        imp, call = _first_call(32, empty)
        print(f"    empty numba cache (compiles):  import {imp:.2f} s, first record {call:.2f} s")
    _first_call(32, None)  # make sure the default cache is filled
    imp, call = _first_call(32, None)
    print(f"    cached:                        import {imp:.2f} s, first record {call:.2f} s")
    target = rows[1][1]  # 32x, the default law
    print(f"  target <= 0.12 s per record at 491.52 kHz: {'met' if target <= 0.12 else 'NOT met'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
