"""``spall generate``: a labelled synthetic dataset from a recipe (thin wrapper over spall.dataset)."""

from __future__ import annotations

import argparse
import sys

EXAMPLES = """\
examples:
  spall generate datasets/smoke.toml --out datasets/smoke
  spall generate datasets/benchmark.toml --out datasets/benchmark --workers 2
  spall generate datasets/table3.toml --out datasets/table3 --format csv
  spall generate datasets/smoke.toml --out datasets/smoke --verify

On a Dask cluster, add --dask tcp://HOST:8786 (the address of a running dask.distributed scheduler
whose workers see the --out folder).

recipe (TOML):
  [dataset]     name, description, master_seed (required), seeds_per_cell, format
  [parameters]  width_mm (required), depth_um, defect_position_deg, cage_angle0_deg, rpm, load_n,
                resonance_hz, snr_db (inf = noise-free), slip, speed_drift, bearing, fs_hz,
                n_samples, oversample. Each is a value, a grid list [a, b, ...] or a per-record
                draw { uniform = [lo, hi] } | { loguniform = [lo, hi] } | { choice = [a, b] }.
  Records = product of the grid lists × seeds_per_cell; record i is seeded by
  numpy.random.SeedSequence(master_seed, spawn_key=(i,)), whatever the number of workers.

Re-running the same command resumes an interrupted run (finished records are kept, none is
duplicated). A folder holding a different recipe is refused; --force discards it.
Exit codes: 0 done (or verified), 1 bad recipe / output problem / verification failed,
2 usage error, 130 interrupted (re-run to resume).
"""


def add_parser(subparsers, *, name: str, help: str) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        name,
        help=help,
        description="Simulate every record of a dataset recipe (TOML) and write the signals, their JSON "
        "labels, manifest.csv / manifest.json and a README dataset card into --out.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("recipe", metavar="RECIPE.toml", help="dataset recipe (see datasets/*.toml)")
    p.add_argument(
        "--out", required=True, metavar="DIR", help="dataset folder (created; resumed if unfinished)"
    )
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="worker processes (default: all CPUs; 1 = no pool)",
    )
    p.add_argument("--dask", default=None, metavar="ADDRESS", help="run on this dask.distributed scheduler")
    p.add_argument(
        "--format", choices=("npz", "csv", "wav"), default=None, help="override the recipe's format"
    )
    p.add_argument(
        "--verify", action="store_true", help="only re-check every sha256 in DIR; exit 1 on any problem"
    )
    p.add_argument("--force", action="store_true", help="discard a different dataset already in DIR")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def run(args) -> int:
    from spall.dataset import generate_dataset, load_recipe, verify_dataset

    recipe = load_recipe(args.recipe)
    if args.verify:
        report = verify_dataset(args.out, recipe=recipe, fmt=args.format)
        print(f"{report.n_ok} of {report.n_listed} listed records verified in {args.out}", file=sys.stderr)
        for label, ids in (
            ("missing", report.missing),
            ("corrupt (sha256 mismatch)", report.corrupt),
            ("listed more than once", report.duplicates),
            ("not generated yet", report.not_generated),
        ):
            if ids:
                shown = ", ".join(ids[:10]) + (f", ... ({len(ids)} in all)" if len(ids) > 10 else "")
                print(f"{label}: {shown}", file=sys.stderr)
        for problem in report.problems:
            print(f"problem: {problem}", file=sys.stderr)
        if report.ok:
            print("OK", file=sys.stderr)
            return 0
        print("verification FAILED; re-run the command without --verify to regenerate", file=sys.stderr)
        return 1
    from spall.parallel import ProgressBar

    progress = None if args.quiet else ProgressBar()
    summary = generate_dataset(
        recipe,
        args.out,
        workers=args.workers,
        dask_address=args.dask,
        fmt=args.format,
        force=args.force,
        progress=progress,
    )
    extra = f", {summary.n_resumed} already present" if summary.n_resumed else ""
    if summary.n_repaired:
        extra += f", {summary.n_repaired} missing/corrupt regenerated"
    if summary.n_generated:
        what = (
            f"{summary.n_generated} generated in {summary.elapsed_s:.1f} s, "
            f"{summary.records_per_s:.1f} rec/s, {summary.backend}{extra}"
        )
    else:
        what = f"nothing to do{extra}"
    print(f"{summary.n_done}/{summary.n_records} records in {summary.out_dir} ({what})", file=sys.stderr)
    return 0
