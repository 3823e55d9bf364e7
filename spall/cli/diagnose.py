"""``spall diagnose FILE...`` — fault type, fault frequency and outer-race spall width of recordings."""

from __future__ import annotations

import argparse
import glob
import json
import logging
import os
import sys
import traceback
import warnings
from pathlib import Path
from types import SimpleNamespace

from spall.cli._flags import to_flags
from spall_core.errors import OutputError, SpallError

logger = logging.getLogger(__name__)

EXAMPLES = """\
examples (the files are those the examples of `spall simulate --help` write):
  spall diagnose rig_2mm.csv                     # rate, speed and bearing from the JSON sidecar
  spall diagnose rig_2mm.csv --bearing 6307 --rpm 1500
  spall diagnose noisy.npz raw.npz --json        # one JSON object per file per line
  spall diagnose inband.wav --shaft-hz 25 --bearing my_bearing.json --out results/ --force
  spall diagnose 1797_OR@6_21_DE12.npz           # CWRU: rate, speed and bearing known for this file
  spall diagnose rig_2mm.csv noisy.npz inband.wav --workers 2 --jsonl results.jsonl
  spall diagnose 'rig_*.csv' --json              # a quoted glob, expanded by spall ('**' = any depth)

Many files (e.g. spall diagnose recordings/ --fs 51200 --rpm 1200 --bearing 6205 --jsonl r.jsonl):
a folder stands for the data files in it (.csv .txt .tsv .dat .wav .mat .npz; a sidecar
.json beside its data file is read with it), a quoted glob for its matches (** = any depth). Files
are diagnosed by --workers processes (default: every core; 1 = in this process) or on a Dask cluster
(--dask tcp://HOST:8786, whose workers see the files at the same paths); results are printed in the
order of the inputs, progress goes to stderr for more than 10 files, and a bad file is reported on
one line without stopping the rest. --jsonl FILE appends each file's JSON object as one line when it
is done; re-running the same command skips the files already in FILE (failed files are retried).

A file's own rate and speed are used when none is given. A recording of spall's real-data manifest
(CWRU, MFPT, HIT-SM; same name and sha256) is diagnosed at the manifest's rate and speed — for CWRU
the RPM value stored in the original file — the same values `spall benchmark --real` uses; the
summary says which speed was used and where it came from. A geometry JSON looks like
{"n_balls": 8, "ball_diameter_mm": 22.225, "pitch_diameter_mm": 49.285} (mm or SI keys).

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
    p.add_argument(
        "--workers",
        type=_positive_int,
        default=None,
        metavar="N",
        help="worker processes for several files (default: all cores; 1 = no pool)",
    )
    p.add_argument("--dask", default=None, metavar="ADDRESS", help="run on this dask.distributed scheduler")
    p.add_argument(
        "--jsonl",
        metavar="FILE",
        help="append one JSON object per diagnosed file to FILE; files already in it are skipped",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} must be at least 1")
    return value


def _outputs(out_dir: Path, stem: str) -> dict[str, Path]:
    names = ("json", "passage", "envelope", "kurtogram", "t_ab")
    return {k: out_dir / (f"{stem}.json" if k == "json" else f"{stem}_{k}.png") for k in names}


def _one(path, args, pipeline):
    import dataclasses

    from spall.realdata import identify
    from spall_io.reading import load_recording

    shaft = (
        args.shaft_hz
        if args.shaft_hz is not None
        else (None if args.rpm is None else args.rpm / 60.0)
    )
    speed_source = None if shaft is None else ("given (--shaft-hz)" if args.rpm is None else "given (--rpm)")
    column = args.column
    if column is not None and column.isdigit():
        column = int(column)
    fs, bearing = args.fs, args.bearing
    # a documented recording (same name and sha256 as in spall's real-data manifest) is diagnosed at
    # the manifest's rate and speed — the values `spall benchmark --real` uses, e.g. CWRU's stored
    # X###RPM rather than the nominal speed in the file name
    known = identify(path)
    if known is not None:
        if shaft is None:
            shaft, speed_source = known.shaft_speed_hz, known.speed_source
        fs = known.fs_hz if fs is None else fs
        bearing = known.bearing if bearing is None else bearing
        column = known.column if column is None else column
    rec = load_recording(
        path,
        fs=fs,
        shaft_speed_hz=shaft,
        column=column,
        channel=args.channel,
        bearing=bearing,
    )
    if speed_source is None and rec.speed_source is not None:
        speed_source = f"from {rec.speed_source}"
    for line in rec.info:
        logger.info("%s: %s", path, to_flags(line))
    if rec.shaft_speed_hz is None:
        raise SpallError(f"{path}: no shaft speed in the file; give --rpm or --shaft-hz")
    if rec.bearing is None:
        raise SpallError(f"{path}: no bearing geometry; give --bearing 6307|6205|mfpt|PATH.json")
    diag = pipeline.run(
        rec.signal,
        rec.fs_hz,
        shaft_speed_hz=rec.shaft_speed_hz,
        bearing=rec.bearing,
        file=str(path),
        scale_known=bool(rec.scale_known or rec.full_scale is not None),
    )
    return dataclasses.replace(diag, shaft_speed_source=speed_source), rec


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


# --------------------------------------------------------------------------------------------
# many files: expansion, one task per file (in this process, a pool or Dask), ordered output, JSONL
#: Options of one run that a worker needs (plain values: they travel to other processes).
_TASK_OPTIONS = ("fs", "rpm", "shaft_hz", "bearing", "column", "channel", "json", "out", "force", "debug")
#: Suffixes that a folder or a glob contributes: every readable format (a sidecar .json only when
#: its data file is not itself among the inputs, since the reader finds the sidecar beside it).
_GLOB_CHARS = frozenset("*?[")
#: More files than this and a progress bar goes to stderr.
PROGRESS_MIN_FILES = 10


def expand_inputs(items) -> tuple[list[str], list[str]]:
    """The files named by ``items`` (files, folders, globs), in order, and one error per empty item.

    A plain file is kept as given (a missing one fails when it is read, with the reader's message);
    a folder stands for its readable files, a glob (``**`` for any depth) for its readable matches,
    each sorted by name. A sidecar ``.json`` is dropped when its data file is also listed.
    """
    from spall_io.reading import FORMATS

    files, errors = [], []
    for item in items:
        item = str(item)
        if os.path.isdir(item):
            found = [os.path.join(item, name) for name in os.listdir(item)]
            what = "no readable data file in folder"
        elif _GLOB_CHARS & set(item) and not os.path.exists(item):
            found = glob.glob(item, recursive=True)
            what = "no readable data file matches"
        else:
            files.append(item)
            continue
        found = sorted(f for f in found if os.path.isfile(f) and Path(f).suffix.lower() in FORMATS)
        data_stems = {os.path.splitext(f)[0] for f in found if not f.lower().endswith(".json")}
        found = [
            f for f in found if not (f.lower().endswith(".json") and os.path.splitext(f)[0] in data_stems)
        ]
        if not found:
            errors.append(f"{item}: {what} (spall reads {', '.join(sorted(FORMATS))})")
        files.extend(found)
    return files, errors


_PIPELINE = None


def _pipeline():
    global _PIPELINE
    if _PIPELINE is None:
        from diagnostics.pipeline import DiagnosisPipeline

        _PIPELINE = DiagnosisPipeline()
    return _PIPELINE


class _LogCapture(logging.Handler):
    def __init__(self, level):
        super().__init__(level=level)
        self.records: list[tuple[str, int, str]] = []

    def emit(self, record):
        self.records.append((record.name, record.levelno, record.getMessage()))


def _diagnose_task(task: dict) -> dict:
    """Diagnose one file (``task``: index, path, options); never raises for a bad file.

    In another process (``capture``), its warnings and log messages are collected and returned, so
    that the parent shows them beside the file's result.
    """
    opts = SimpleNamespace(**task["options"])
    path = task["path"]
    res = {"index": task["index"], "path": path, "status": "ok", "warnings": [], "logs": []}
    capture = task.get("capture", False)
    root = logging.getLogger()
    handler, old_level = None, root.level
    if capture:
        handler = _LogCapture(logging.DEBUG if opts.debug else logging.WARNING)
        root.addHandler(handler)
        root.setLevel(handler.level)
    try:
        with warnings.catch_warnings(record=capture) as caught:
            if capture:
                warnings.simplefilter("always")
            try:
                diag, rec = _one(path, opts, _pipeline())
                if opts.out is not None:
                    _write(diag, rec, Path(opts.out), force=opts.force)
                res["line"] = json.dumps(diag.to_dict())
                res["text"] = res["line"] if opts.json else diag.summary()
            except SpallError as exc:
                if opts.debug and not capture:
                    raise
                res.update(status="error", message=to_flags(str(exc)))
            except MemoryError:
                if opts.debug and not capture:
                    raise
                res.update(status="error", message="out of memory; use shorter records or fewer --workers")
            except Exception as exc:  # a bug: report it for this file and go on with the others
                if opts.debug and not capture:
                    raise
                res.update(
                    status="error",
                    message=f"internal error ({type(exc).__name__}: {exc}); --debug shows the traceback",
                )
            if res["status"] != "ok" and opts.debug:
                res["traceback"] = traceback.format_exc()
        if capture:
            res["warnings"] = [
                (str(w.message), w.category, w.filename, w.lineno) for w in caught or ()
            ]
    finally:
        if handler is not None:
            root.removeHandler(handler)
            root.setLevel(old_level)
            res["logs"] = handler.records
    return res


def _error_line(path, message: str) -> str:
    return (
        f"spall diagnose: error: {message}"
        if str(path) in message
        else f"spall diagnose: error: {path}: {message}"
    )


class JsonlLog:
    """An append-only JSON-lines file of finished diagnoses: one object per line, one write each.

    Each line goes to the file in a single ``write`` on a descriptor opened with ``O_APPEND``, so a
    line is either all there or (after a crash mid-write) an incomplete last line, which the next
    run drops before it appends. The files already present (by their resolved path) are skipped.
    """

    def __init__(self, path):
        self.path = Path(path)
        if self.path.is_dir():
            raise OutputError(f"--jsonl {self.path} is a folder; give a file name")
        self.done: set[str] = set()
        self._read_existing()
        try:
            self.fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        except OSError as exc:
            raise OutputError(
                f"--jsonl {self.path}: cannot write ({exc.strerror}); check the folder"
            ) from None

    def _read_existing(self) -> None:
        try:
            data = self.path.read_bytes()
        except FileNotFoundError:
            return
        except OSError as exc:
            raise OutputError(f"--jsonl {self.path}: cannot read ({exc.strerror})") from None
        end = data.rfind(b"\n") + 1
        if end < len(data):  # an interrupted write left an incomplete last line: drop it
            print(f"spall: warning: {self.path}: dropped an incomplete last line (an interrupted run)",
                  file=sys.stderr)
            try:
                os.truncate(self.path, end)
            except OSError as exc:
                raise OutputError(f"--jsonl {self.path}: cannot repair ({exc.strerror})") from None
        for n, line in enumerate(data[:end].splitlines(), 1):
            if not line.strip():
                continue
            try:
                obj = json.loads(line)
                self.done.add(_key(obj["file"]))
            except (ValueError, TypeError, KeyError):
                raise OutputError(
                    f"--jsonl {self.path}:{n}: not a spall diagnosis line; give another file"
                ) from None

    def is_done(self, path) -> bool:
        return _key(path) in self.done

    def append(self, line: str) -> None:
        data = (line + "\n").encode()
        try:
            while data:
                data = data[os.write(self.fd, data):]
        except OSError as exc:
            raise OutputError(f"--jsonl {self.path}: cannot write ({exc.strerror})") from None

    def close(self) -> None:
        os.close(self.fd)


def _emit(res: dict, registry: dict) -> bool:
    """Show one file's warnings, logs and result (or its error line); True when it succeeded."""
    for name, level, message in res["logs"]:
        logging.getLogger(name).log(level, "%s", message)
    for message, category, filename, lineno in res["warnings"]:
        warnings.warn_explicit(message, category, filename, lineno, registry=registry)
    if res["status"] != "ok":
        if res.get("traceback"):
            print(res["traceback"], end="", file=sys.stderr)
        print(_error_line(res["path"], res["message"]), file=sys.stderr)
        return False
    print(res["text"], flush=True)
    return True


def _key(path) -> str:
    return os.path.realpath(str(path))


def run(args) -> int:
    from spall.parallel import ProgressBar, default_workers, run_dask, run_pool

    if args.out is not None:
        out_dir = Path(args.out)
        if out_dir.exists() and not out_dir.is_dir():
            raise OutputError(f"--out {out_dir} is a file; give a folder")
    files, errors = expand_inputs(args.files)
    status = 0
    for msg in errors:
        print(f"spall diagnose: error: {msg}", file=sys.stderr)
        status = 1
    log = None if args.jsonl is None else JsonlLog(args.jsonl)
    try:
        if log is not None:
            todo = [f for f in files if not log.is_done(f)]
            if len(todo) < len(files):
                print(
                    f"spall diagnose: {len(files) - len(todo)} of {len(files)} files already in "
                    f"{log.path}; skipped",
                    file=sys.stderr,
                )
            files = todo
        options = {k: getattr(args, k, None) for k in _TASK_OPTIONS}
        workers = args.workers or default_workers()
        remote = args.dask is not None
        capture = remote or (workers > 1 and len(files) > 1)
        if remote:  # Dask workers see the files at the same absolute paths, not from our folder
            files = [os.path.abspath(f) for f in files]
            options["out"] = None if args.out is None else os.path.abspath(args.out)
        # (pool workers start in this process's folder: multiprocessing passes it to each of them)
        tasks = [{"index": i, "path": f, "options": options, "capture": capture} for i, f in enumerate(files)]
        if remote:
            batches = run_dask(_diagnose_task, tasks, address=args.dask)
        elif capture:
            batches = run_pool(
                _diagnose_task,
                tasks,
                workers=min(workers, len(tasks)),
                preload=("diagnostics.pipeline", "spall_io.reading", "spall.cli.diagnose",
                         "spall.cli._warm_diagnose"),
            )
        else:
            batches = ([_diagnose_task(t)] for t in tasks)
        progress = (
            ProgressBar(label="files")
            if len(tasks) > PROGRESS_MIN_FILES and not args.quiet
            else None
        )
        if progress is not None:
            progress(0, len(tasks))
        registry: dict = {}
        pending: dict[int, dict] = {}
        n_done = next_index = 0
        for batch in batches:
            for res in batch:
                n_done += 1
                if log is not None and res["status"] == "ok":
                    log.append(res["line"])  # as soon as it is done: an interrupt loses little
                pending[res["index"]] = res
            while next_index in pending:  # print in the order of the inputs
                if not _emit(pending.pop(next_index), registry):
                    status = 1
                next_index += 1
            if progress is not None:
                progress(n_done, len(tasks))
    finally:
        if log is not None:
            log.close()
    return status
