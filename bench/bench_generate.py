"""Throughput of `spall generate` on datasets/benchmark.toml and of `spall benchmark` on the result.

Target (issue 4): 1,000 rig records (6307, 15,360 Hz, 8192 points) in <= 60 s on this 2-core machine.

    .venv/bin/python bench/bench_generate.py                 # generate + benchmark, 2 workers
    .venv/bin/python bench/bench_generate.py --workers 1 --seeds-per-cell 1
    .venv/bin/python bench/bench_generate.py --skip-benchmark --keep /tmp/bench-ds

Prints the machine's load average before and after: the machine is shared, so a loaded run is
slower than an idle one; the per-record serial time (in-process, after warm-up) is load-independent
enough to extrapolate: ideal wall time = n_records × serial time / workers.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from simulator import simulate_record  # noqa: E402
from spall.dataset import expand_recipe, generate_dataset, load_recipe, simulate_kwargs  # noqa: E402


def _serial_record_time(recipe, n: int = 12) -> float:
    specs = expand_recipe(recipe)
    step = max(1, len(specs) // n)
    simulate_record(1e-3, n_samples=1024, oversample=8)  # compile / load the numba cache
    times = []
    for s in specs[::step][:n]:
        kw = simulate_kwargs(s.params, seed=s.seed, bearing=recipe.bearings[s.params["bearing"]])
        t0 = time.perf_counter()
        simulate_record(**kw)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--recipe", default=str(ROOT / "datasets" / "benchmark.toml"))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seeds-per-cell", type=int, default=None, help="override the recipe's (quick check: 1)")
    ap.add_argument("--keep", default=None, help="write the dataset here and keep it")
    ap.add_argument("--skip-benchmark", action="store_true")
    ap.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    args = ap.parse_args(argv)

    recipe = load_recipe(args.recipe)
    if args.seeds_per_cell:
        recipe = dataclasses.replace(recipe, seeds_per_cell=args.seeds_per_cell)
    recipe_n = recipe.n_records
    tmp = None
    out = Path(args.keep) if args.keep else Path(tmp := tempfile.mkdtemp(prefix="spall-bench-")) / "ds"
    res = {
        "recipe": args.recipe,
        "n_records": recipe_n,
        "workers": args.workers,
        "cpus": os.cpu_count(),
        "load_before": os.getloadavg(),
    }
    try:
        res["serial_s_per_record"] = _serial_record_time(recipe)
        t0 = time.perf_counter()
        summary = generate_dataset(recipe, out, workers=args.workers, force=True)
        res["generate_wall_s"] = time.perf_counter() - t0
        res["generate_records_per_s"] = summary.n_generated / res["generate_wall_s"]
        res["ideal_wall_s"] = recipe_n * res["serial_s_per_record"] / args.workers
        res["generate_target_met"] = res["generate_wall_s"] * 1000 / recipe_n <= 60.0
        if not args.skip_benchmark:
            try:
                import diagnostics.pipeline  # noqa: F401
            except ImportError as exc:
                res["benchmark"] = f"skipped: diagnostics pipeline not importable ({exc})"
            else:
                from spall.benchmark import run_benchmark

                t0 = time.perf_counter()
                b = run_benchmark(out, workers=args.workers, force=True)
                res["benchmark_wall_s"] = time.perf_counter() - t0
                res["benchmark_records_per_s"] = b.n_records / res["benchmark_wall_s"]
                res["benchmark_median_diagnose_s"] = b.median_diagnose_s
                res["benchmark_n_diagnosed"] = b.n_diagnosed
        res["load_after"] = os.getloadavg()
    finally:
        if tmp:
            shutil.rmtree(tmp, ignore_errors=True)
    if args.json:
        print(json.dumps(res, indent=2))
        return 0
    print(f"recipe {res['recipe']}: {recipe_n} records, {args.workers} workers, {res['cpus']} CPUs")
    print(f"load average before {res['load_before'][0]:.2f}, after {res['load_after'][0]:.2f}")
    print(
        f"simulate_record serial: {res['serial_s_per_record'] * 1e3:.1f} ms per record (median, in process)"
    )
    print(
        f"generate: {res['generate_wall_s']:.1f} s wall, {res['generate_records_per_s']:.1f} records/s "
        f"(ideal {res['ideal_wall_s']:.1f} s); "
        f"per 1,000 records {res['generate_wall_s'] * 1000 / recipe_n:.1f} s "
        f"-> target <= 60 s {'met' if res['generate_target_met'] else 'NOT met'}"
    )
    if "benchmark_wall_s" in res:
        print(
            f"benchmark: {res['benchmark_wall_s']:.1f} s wall, "
            f"{res['benchmark_records_per_s']:.1f} records/s, "
            f"median diagnosis {res['benchmark_median_diagnose_s'] * 1e3:.0f} ms per record, "
            f"{res['benchmark_n_diagnosed']}/{recipe_n} diagnosed"
        )
    elif "benchmark" in res:
        print(f"benchmark: {res['benchmark']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
