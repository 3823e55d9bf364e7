"""``spall report``: the comparison report against Cui et al. (2016) (thin wrapper over spall.report)."""

from __future__ import annotations

import argparse
import shlex

EXAMPLES = """\
examples:
  spall report --quick                         # a few minutes: reports/latest/
  spall report --quick --no-real --out reports/no-real
  spall report --recipe datasets/table3.toml --accuracy-recipe datasets/smoke.toml --out reports/small

The full report (accuracy over datasets/benchmark.toml, ~1,000 records; most of an hour on two
cores) is `spall report`; `spall report --out reports/reference` regenerates the committed
reference report.

Writes OUT/report.md, OUT/report.html (self-contained: opens offline, figures embedded),
OUT/*.png and OUT/results.json (every number the tables show, and the provenance). The folder is
built beside OUT and renamed into place when complete; a previous report in OUT is replaced.
Datasets are generated under --data-dir (default datasets/) or reused when already there.
Exit codes: 0 written (a section whose code is missing says so inside the report), 1 bad recipe /
output problem, 2 usage error.
"""


def add_parser(subparsers, *, name: str, help: str) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        name,
        help=help,
        description="Reproduce Tables 2 and 3 of Cui et al. (2016), draw figures like the paper's, score "
        "the accuracy on a benchmark dataset and the real CWRU/MFPT recordings, and write it all as "
        "Markdown, self-contained HTML, PNG figures and results.json.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--out", default="reports/latest", metavar="DIR",
                   help="report folder (default %(default)s)")
    p.add_argument("--recipe", default=None, metavar="RECIPE.toml",
                   help="Table 3 dataset recipe (default datasets/table3.toml)")
    p.add_argument("--quick", action="store_true",
                   help="small accuracy grid instead of datasets/benchmark.toml (well under 3 minutes)")
    p.add_argument("--accuracy-recipe", default=None, metavar="RECIPE.toml",
                   help="accuracy dataset recipe (overrides the --quick / full default)")
    p.add_argument("--data-dir", default=None, metavar="DIR",
                   help="where datasets are generated or reused (default datasets/)")
    p.add_argument("--real-data-dir", default=None, metavar="DIR",
                   help="real recordings (default $SPALL_DATA_DIR or ../shared/data)")
    p.add_argument("--no-real", action="store_true", help="leave out the real-data section (says so)")
    p.add_argument("--workers", type=int, default=None, metavar="N", help="processes (default: all CPUs)")
    p.add_argument("--dpi", type=int, default=120, metavar="N",
                   help="figure resolution, ≥ 110 for legible legends (default %(default)s)")
    p.add_argument("--force", action="store_true", help="replace a non-empty --out that holds no report")
    return p


def run(args) -> int:
    from spall.report import build_report

    argv = ["spall", "report", "--out", args.out]
    for flag, value in (("--recipe", args.recipe), ("--accuracy-recipe", args.accuracy_recipe),
                        ("--data-dir", args.data_dir), ("--real-data-dir", args.real_data_dir),
                        ("--workers", args.workers), ("--dpi", args.dpi)):
        if value is not None:
            argv += [flag, str(value)]
    argv += [flag for flag, on in (("--quick", args.quick), ("--no-real", args.no_real),
                                   ("--force", args.force)) if on]
    summary = build_report(
        out_dir=args.out,
        recipe=args.recipe,
        quick=args.quick,
        accuracy_recipe=args.accuracy_recipe,
        data_dir=args.data_dir,
        real_data_dir=args.real_data_dir,
        real=not args.no_real,
        workers=args.workers,
        dpi=args.dpi,
        force=args.force,
        command=shlex.join(argv),
    )
    print(f"report written to {summary.out_dir}/report.html ({summary.elapsed_s:.0f} s)")
    for sid, status in summary.sections.items():
        print(f"  {sid:<10} {status}")
    return 0
