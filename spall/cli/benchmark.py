"""``spall benchmark``: score the diagnosis on a generated dataset or on the real recordings."""

from __future__ import annotations

import argparse
import math
import sys

EXAMPLES = """\
examples:
  spall benchmark datasets/smoke
  spall benchmark datasets/benchmark --out reports/benchmark --workers 2
  spall benchmark --real --out reports/real
  SPALL_DATA_DIR=/data/shared spall benchmark --real

Outputs (DIR/benchmark by default): results.csv (per record), summary_cells.csv (per grid cell),
summary.json, summary.md, error_vs_width.png, error_vs_snr.png. With --real: real_results.json and
real_summary.md (default --out benchmark-real). Existing outputs are refused unless --force.
Exit codes: 0 done, 1 bad dataset / data folder / output, 2 usage error.
"""


def add_parser(subparsers, *, name: str, help: str) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        name,
        help=help,
        description="Run the diagnosis over a dataset written by `spall generate` and compare with its "
        "labels (physics-based width beside a learned baseline), or over the real CWRU/MFPT recordings "
        "with --real.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("dataset", nargs="?", metavar="DIR", help="dataset folder (manifest.csv, records/)")
    p.add_argument("--real", action="store_true", help="benchmark the real recordings instead")
    p.add_argument(
        "--data-dir",
        metavar="PATH",
        default=None,
        help="real-data folder (default $SPALL_DATA_DIR or ../shared/data)",
    )
    p.add_argument("--out", metavar="DIR", default=None, help="output folder")
    p.add_argument(
        "--workers", type=int, default=None, metavar="N", help="worker processes (default: all CPUs)"
    )
    p.add_argument("--no-baseline", action="store_true", help="skip the learned baseline")
    p.add_argument("--force", action="store_true", help="overwrite existing outputs")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(_parser=p)
    return p


def run(args) -> int:
    from spall.benchmark import run_benchmark, run_real_benchmark
    from spall.cli.generate import ProgressBar
    from spall_core.errors import ParameterError

    if args.real == (args.dataset is not None):
        args._parser.print_usage(sys.stderr)
        print("spall benchmark: error: give a dataset DIR or --real (not both)", file=sys.stderr)
        return 2
    if args.workers is not None and args.workers < 1:
        raise ParameterError(f"--workers {args.workers}: must be >= 1")
    progress = None if args.quiet else ProgressBar(label="files" if args.real else "records")
    if args.real:
        res = run_real_benchmark(
            data_dir=args.data_dir,
            out_dir=args.out or "benchmark-real",
            workers=args.workers,
            force=args.force,
            progress=progress,
        )
        for e in res["files"]:
            print(f"{e['file']}: {e['verdict']}", file=sys.stderr)
        print(f"wrote {args.out or 'benchmark-real'}/real_results.json and real_summary.md", file=sys.stderr)
        return 0
    res = run_benchmark(
        args.dataset,
        out_dir=args.out,
        workers=args.workers,
        force=args.force,
        progress=progress,
        baseline=not args.no_baseline,
    )
    o = res.summary.get("overall") or {}

    def f(v):
        return "–" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.3g}"

    print(
        f"{res.n_diagnosed}/{res.n_records} records diagnosed in {res.elapsed_s:.1f} s "
        f"({res.records_per_s:.1f} records/s); median |error| {f(o.get('median_abs_error_pct'))} %, "
        f"coverage {f(o.get('coverage'))}, unresolvable {f(o.get('share_unresolvable'))}; "
        f"outputs in {res.out_dir}",
        file=sys.stderr,
    )
    return 0
