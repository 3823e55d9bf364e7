"""``spall generate``: a labelled synthetic dataset from a recipe (thin wrapper over spall.dataset)."""

from __future__ import annotations

import argparse
import math
import sys
import time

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


class ProgressBar:
    """Records done / total, rate and ETA on stderr (redrawn in place on a terminal, else a line per 10 %)."""

    def __init__(self, stream=None, *, label: str = "records"):
        self.stream = stream or sys.stderr
        self.label = label
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.t0 = None
        self.start_done = 0
        self.last_draw = 0.0
        self.last_decile = -1

    def __call__(self, done: int, total: int) -> None:
        now = time.monotonic()
        if self.t0 is None:
            self.t0, self.start_done = now, done
        elapsed = now - self.t0
        new = done - self.start_done
        rate = new / elapsed if elapsed > 0 and new > 0 else math.nan
        eta = (total - done) / rate if rate == rate and rate > 0 else math.nan
        frac = done / total if total else 1.0
        eta_txt = "--" if eta != eta else _hms(eta)
        rate_txt = "--" if rate != rate else f"{rate:.1f}"
        text = f"{done}/{total} {self.label} {100 * frac:5.1f}% | {rate_txt} rec/s | ETA {eta_txt}"
        if self.tty:
            if now - self.last_draw < 0.1 and done < total:
                return
            width = 24
            bar = "#" * int(width * frac) + "-" * (width - int(width * frac))
            self.stream.write(f"\r[{bar}] {text}   ")
            if done >= total:
                self.stream.write("\n")
            self.stream.flush()
            self.last_draw = now
        else:
            decile = int(10 * frac)
            if decile != self.last_decile or done >= total:
                if done >= total and self.last_decile == 10:
                    return
                self.stream.write(text + "\n")
                self.stream.flush()
                self.last_decile = decile


def _hms(seconds: float) -> str:
    seconds = round(seconds)
    h, rem = divmod(seconds, 3600)
    m, s = divmod(rem, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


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
