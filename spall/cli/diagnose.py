"""``spall diagnose FILE...`` — fault type, fault frequency and outer-race spall width of recordings."""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

from spall.cli._flags import to_flags
from spall_core.errors import OutputError, SpallError

logger = logging.getLogger(__name__)

EXAMPLES = """\
examples:
  spall diagnose rig.csv --bearing 6307 --rpm 1500
  spall diagnose data/*.npz --bearing 6205 --rpm 1797 --json
  spall diagnose rig.wav --shaft-hz 25 --bearing my_bearing.json --out results/ --force

exit codes: 0 the analysis ran (fault or not), 1 a bad file or impossible input, 2 usage error
"""


def add_parser(subparsers, *, name, help):
    p = subparsers.add_parser(
        name,
        help=help,
        description="Find the bearing fault in each file and size "
        "an outer-race spall from its entry/exit events (Cui et al. 2016).",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "files", nargs="+", metavar="FILE", help="CSV, WAV, MAT, NPZ (or a simulator sidecar)"
    )
    p.add_argument("--fs", type=float, metavar="HZ", help="sampling rate (when the file has none)")
    speed = p.add_mutually_exclusive_group()
    speed.add_argument("--rpm", type=float, metavar="RPM", help="shaft speed, rev/min")
    speed.add_argument("--shaft-hz", type=float, metavar="HZ", help="shaft speed, Hz")
    p.add_argument(
        "--bearing", metavar="NAME|PATH.json", help="6307, 6205, mfpt or a geometry JSON"
    )
    p.add_argument("--column", metavar="C", help="CSV/NPZ column name or index")
    p.add_argument("--channel", type=int, metavar="N", help="WAV/MAT channel index")
    p.add_argument(
        "--json", action="store_true", help="one JSON object per file per line on stdout"
    )
    p.add_argument("--out", metavar="DIR", help="write <stem>.json and figures into DIR")
    p.add_argument("--force", action="store_true", help="overwrite existing outputs in --out")
    return p


def _outputs(out_dir: Path, stem: str) -> dict[str, Path]:
    names = ("json", "passage", "envelope", "kurtogram", "t_ab")
    return {k: out_dir / (f"{stem}.json" if k == "json" else f"{stem}_{k}.png") for k in names}


def _one(path, args, pipeline):
    from spall_io.reading import load_recording

    shaft = (
        args.shaft_hz
        if args.shaft_hz is not None
        else (None if args.rpm is None else args.rpm / 60.0)
    )
    column = args.column
    if column is not None and column.isdigit():
        column = int(column)
    rec = load_recording(
        path,
        fs_hz=args.fs,
        shaft_speed_hz=shaft,
        column=column,
        channel=args.channel,
        bearing=args.bearing,
    )
    for line in rec.info:
        logger.info("%s: %s", path, to_flags(line))
    if rec.shaft_speed_hz is None:
        raise SpallError(f"{path}: no shaft speed in the file; give --rpm or --shaft-hz")
    if rec.bearing is None:
        raise SpallError(f"{path}: no bearing geometry; give --bearing 6307|6205|mfpt|PATH.json")
    return pipeline.run(
        rec.signal,
        rec.fs_hz,
        shaft_speed_hz=rec.shaft_speed_hz,
        bearing=rec.bearing,
        file=str(path),
        scale_known=bool(rec.scale_known or rec.full_scale is not None),
    ), rec


def _write(diag, rec, out_dir: Path, *, force: bool):
    """Write the JSON and the figures of one file as a set: all of them, or none."""
    from spall.plots.diagnosis import render_figures
    from spall_io import fileio

    stem = Path(diag.file).stem
    outs = _outputs(out_dir, stem)
    for p in outs.values():
        fileio.check_writable(p, force=force)
    payload = {"json": (json.dumps(diag.to_dict(), indent=2) + "\n").encode()}
    payload.update(render_figures(diag, rec.signal))  # rendered in memory before anything is written
    written = []
    try:
        for key, data in payload.items():
            with fileio.atomic_path(outs[key]) as tmp:
                tmp.write_bytes(data)
            written.append(outs[key])
    except BaseException:
        for p in written:
            p.unlink(missing_ok=True)
        raise


def run(args) -> int:
    from diagnostics.pipeline import DiagnosisPipeline

    pipeline = DiagnosisPipeline()
    if args.out is not None:
        out_dir = Path(args.out)
        if out_dir.exists() and not out_dir.is_dir():
            raise OutputError(f"--out {out_dir} is a file; give a folder")
    status = 0
    for path in args.files:
        try:
            diag, rec = _one(path, args, pipeline)
            if args.out is not None:
                _write(diag, rec, Path(args.out), force=args.force)
        except SpallError as exc:
            if args.debug:
                raise
            msg = to_flags(str(exc))
            print(
                f"spall diagnose: error: {msg}"
                if str(path) in msg
                else f"spall diagnose: error: {path}: {msg}",
                file=sys.stderr,
            )
            status = 1
            continue
        if args.json:
            print(json.dumps(diag.to_dict()), flush=True)
        else:
            print(diag.summary(), flush=True)
    return status
