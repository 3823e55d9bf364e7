"""Labelled synthetic datasets: manifest, resumable generation, verification.

:func:`generate_dataset` simulates and writes the records of a recipe (:mod:`spall.recipe`) with a
process pool (or a Dask cluster, :mod:`spall.parallel`), journalling every finished record so that
an interrupted run resumes without redoing or duplicating anything; :func:`verify_dataset`
re-checks the hashes. The recipe names (:func:`load_recipe`, :class:`Recipe`, ...) are importable
from here too.

Folder layout written by :func:`generate_dataset`::

    DIR/records/<id>.<npz|csv|wav>   the signal (via spall_io.records.write_record)
    DIR/records/<id>.json            its labels (the simulator's sidecar)
    DIR/manifest.csv                 one row per finished record (columns in manifest.json)
    DIR/manifest.json                column names, types, units; dataset metadata
    DIR/README.md                    dataset card
    DIR/recipe.toml                  the recipe as given
    DIR/.spall/run.json              fingerprint of the recipe, format and version (resume check)
    DIR/.spall/journal.jsonl         append-only, fsync'd log of finished records
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import fcntl
import io
import json
import logging
import math
import os
import re
import time
import traceback
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from spall.parallel import default_workers, run_dask, run_pool
from spall.recipe import (
    FORMATS,
    PARAMETERS,
    SCHEMA_VERSION,
    Recipe,
    RecordSpec,
    _check_combinations,
    _json_value,
    expand_recipe,
    load_recipe,
    parse_recipe,
    record_seed,
    simulate_kwargs,
    simulate_kwargs_from_row,
)
from spall_core import __version__
from spall_core.errors import InputFileError, OutputError, ParameterError, RecipeError, SpallError
from spall_io.fileio import sha256_file, write_text_atomic

__all__ = [
    "FORMATS",
    "MANIFEST_COLUMNS",
    "PARAMETERS",
    "GenerateSummary",
    "Recipe",
    "RecordSpec",
    "VerifyReport",
    "expand_recipe",
    "generate_dataset",
    "load_recipe",
    "parse_recipe",
    "read_manifest",
    "record_seed",
    "simulate_kwargs",
    "simulate_kwargs_from_row",
    "verify_dataset",
]

logger = logging.getLogger(__name__)

META_DIR = ".spall"
RECORDS_DIR = "records"


# --------------------------------------------------------------------------------------------
# Manifest
# --------------------------------------------------------------------------------------------
#: (name, type, units, description) of every manifest.csv column, in order
MANIFEST_COLUMNS: tuple[tuple[str, str, str, str], ...] = (
    ("id", "str", "", "record id (file stem)"),
    ("index", "int", "", "record index i; its seed is SeedSequence(seed_entropy, spawn_key=(i,))"),
    ("file", "str", "", "data file, relative to the dataset folder"),
    ("sidecar", "str", "", "JSON labels (simulator sidecar), relative to the dataset folder"),
    ("format", "str", "", "npz | csv | wav"),
    ("sha256", "str", "", "sha256 of the data file"),
    ("sidecar_sha256", "str", "", "sha256 of the sidecar"),
    ("bytes", "int", "B", "size of the data file"),
    ("cell", "int", "", "grid cell index (records of one cell differ only by seed and random draws)"),
    ("replicate", "int", "", "seed index within the cell"),
    ("seed_entropy", "int", "", "SeedSequence entropy (the recipe's master_seed)"),
    ("spawn_key", "str", "", "SeedSequence spawn_key of the record's child, e.g. '12'"),
    ("seed", "int", "", "simulator seed = child.generate_state(1, uint64)[0]"),
    *(
        (p.name, {"bearing": "str", "int": "int"}.get(p.kind, "float"), p.units, p.description)
        for p in PARAMETERS.values()
    ),
    ("shaft_speed_hz", "float", "Hz", "truth: shaft speed rpm/60"),
    ("fault_type", "str", "", "truth: outer_race, or none for width 0 (healthy)"),
    ("width_m", "float", "m", "truth: defect width"),
    ("defect_angle_rad", "float", "rad", "truth: defect angular extent Δφd = 2 asin(L/D)"),
    ("t_ab_s", "float", "s", "truth: entry-to-exit time T_AB = Δφd/ωc"),
    ("t_ab_samples", "float", "samples", "truth: T_AB × fs_hz"),
    ("bpfo_hz", "float", "Hz", "truth: ball-pass frequency, outer race"),
    ("cage_speed_rad_s", "float", "rad/s", "truth: cage speed ωc"),
    ("n_passages", "int", "", "truth: ball passages over the defect within the record"),
)
_COLUMN_NAMES = tuple(c[0] for c in MANIFEST_COLUMNS)


def _fmt(value) -> str:
    if isinstance(value, float):
        return "inf" if math.isinf(value) else repr(value)
    return str(value)


def _manifest_csv(rows: Iterable[Mapping]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(_COLUMN_NAMES)
    for row in rows:
        # a journal written before a parameter existed (the realistic keys): its default
        w.writerow([_fmt(row[c] if c in row or c not in PARAMETERS else PARAMETERS[c].default)
                    for c in _COLUMN_NAMES])
    return buf.getvalue()


def read_manifest(dataset_dir) -> list[dict[str, str]]:
    """Rows of ``DIR/manifest.csv`` as dicts of strings (column meanings in manifest.json)."""
    path = Path(dataset_dir) / "manifest.csv"
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            reader = csv.DictReader(fh)
            rows = list(reader)
            fields = reader.fieldnames or []
    except FileNotFoundError:
        raise InputFileError("no manifest.csv: not a dataset written by spall generate", path=path) from None
    missing = [c for c in ("id", "file", "sha256") if c not in fields]
    if missing:
        raise InputFileError(f"manifest lacks the columns {missing}", path=path, line=1)
    return rows


def _manifest_json(recipe: Recipe, fmt: str, n_done: int) -> str:
    doc = {
        "schema_version": SCHEMA_VERSION,
        "spall_version": __version__,
        "dataset": recipe.name,
        "fingerprint": recipe.fingerprint(fmt=fmt),
        "master_seed": recipe.master_seed,
        "format": fmt,
        "n_records": recipe.n_records,
        "n_records_done": n_done,
        "complete": n_done == recipe.n_records,
        "seeding": "record i: numpy.random.SeedSequence(seed_entropy, spawn_key=(i,)); "
        "simulator seed = generate_state(1, uint64)[0]; random draws from spawn_key=(i, 0)",
        "columns": [{"name": n, "type": t, "units": u, "description": d} for n, t, u, d in MANIFEST_COLUMNS],
    }
    return json.dumps(doc, indent=2) + "\n"


def _readme(recipe: Recipe, fmt: str, specs: tuple[RecordSpec, ...], n_done: int) -> str:
    grid = recipe.grid_axes
    lines = [
        f"# Dataset `{recipe.name}`",
        "",
        recipe.description.strip() or "Synthetic outer-race spall records from the spall 5-DOF simulator.",
        "",
        f"- generated by spall {__version__} (`spall generate`), recipe `recipe.toml`"
        f" (fingerprint `{recipe.fingerprint(fmt=fmt)[:16]}`)",
        f"- master seed {recipe.master_seed}; record i is seeded by "
        "`numpy.random.SeedSequence(master_seed, spawn_key=(i,))`",
        f"- {n_done} of {recipe.n_records} records"
        + (
            " (complete)"
            if n_done == recipe.n_records
            else " — INCOMPLETE: re-run the same command to finish"
        ),
        f"- {recipe.n_cells} grid cells × {recipe.seeds_per_cell} seeds; format `{fmt}`",
        "",
        "## Parameters",
        "",
        "| parameter | units | values |",
        "| --- | --- | --- |",
    ]
    for n, a in recipe.axes.items():
        kind = {"fixed": "", "grid": "grid: "}.get(a.kind, f"random {a.kind}: ")
        vals = ", ".join(str(_json_value(v)) for v in a.values)
        lines.append(f"| {n} | {PARAMETERS[n].units} | {kind}{vals} |")
    first = specs[0].record_id if specs else "r00000"
    ext = fmt
    lines += [
        "",
        f"Grid axes: {', '.join(grid) if grid else 'none'}. Every record is an outer-race defect; the",
        "labels"
        " (entry/exit times of every passage, T_AB, BPFO, ...) are in each record's JSON sidecar and the",
        "truth columns of `manifest.csv` (columns, types and units in `manifest.json`).",
        "",
        "## Loading",
        "",
        "```python",
        "import csv, json, numpy as np",
        "rows = list(csv.DictReader(open('manifest.csv')))",
        "row = rows[0]",
        "labels = json.load(open(row['sidecar']))",
    ]
    if fmt == "npz":
        lines.append("x = np.load(row['file'])['acceleration_m_s2']   # m/s², fs = labels['fs_hz']")
    elif fmt == "csv":
        lines.append("x = np.loadtxt(row['file'], delimiter=',', skiprows=1)[:, 1]   # m/s²")
    else:
        lines.append("import scipy.io.wavfile; fs, x = scipy.io.wavfile.read(row['file'])   # float32, m/s²")
    lines += [
        "```",
        "",
        f"Diagnose one record: `spall diagnose records/{first}.{ext}` (rate, speed and bearing come from the",
        "sidecar). Score the diagnosis on all of them: `spall benchmark .`. Check integrity:",
        "`spall generate recipe.toml --out . --verify`.",
        "",
        "Regenerate one record alone: `spall.dataset.simulate_kwargs_from_row(row)` gives the",
        "`simulator.simulate_record` keywords (its `seed` column is the simulator seed).",
        "",
    ]
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# Journal
# --------------------------------------------------------------------------------------------
def _read_journal(path: Path) -> list[dict]:
    """Parsed journal lines; a torn last line (kill during a write) is dropped."""
    if not path.exists():
        return []
    rows = []
    with open(path, encoding="utf-8") as fh:
        for lineno, line in enumerate(fh, 1):
            try:
                row = json.loads(line)
                if not line.endswith("\n") or not isinstance(row, dict) or "id" not in row:
                    raise ValueError
            except ValueError:
                logger.warning("journal %s line %d is incomplete (interrupted write); dropped", path, lineno)
                continue
            rows.append(row)
    return rows


class _Journal:
    """Append-only log of finished records: one JSON line each, flushed and fsync'd."""

    def __init__(self, path: Path):
        self._fh = open(path, "a", encoding="utf-8")

    def append(self, rows: list[dict]) -> None:
        if rows:
            self._fh.write("".join(json.dumps(r, separators=(",", ":")) + "\n" for r in rows))
            self._fh.flush()
            os.fsync(self._fh.fileno())

    def close(self) -> None:
        self._fh.close()


# --------------------------------------------------------------------------------------------
# One record (runs in a worker)
# --------------------------------------------------------------------------------------------
def _generate_one(task: dict) -> dict:
    """Simulate and write one record; return its manifest row (or an ``error`` entry)."""
    try:
        from simulator import simulate_record
        from spall_io.records import write_record

        kw = simulate_kwargs(task["params"], seed=task["seed"], bearing=task["bearing_geometry"])
        rec = simulate_record(**kw)
        out = Path(task["out_dir"])
        data_path, side_path = write_record(rec, out / task["file"], force=True)
        row = {
            "id": task["id"],
            "index": task["index"],
            "file": task["file"],
            "sidecar": str(Path(side_path).relative_to(out)),
            "format": task["format"],
            "sha256": sha256_file(Path(data_path)),
            "sidecar_sha256": sha256_file(Path(side_path)),
            "bytes": Path(data_path).stat().st_size,
            "cell": task["cell"],
            "replicate": task["replicate"],
            "seed_entropy": task["seed_entropy"],
            "spawn_key": " ".join(map(str, task["spawn_key"])),
            "seed": task["seed"],
            **task["params"],
            "shaft_speed_hz": float(rec.shaft_speed_hz),
            "fault_type": "outer_race" if rec.width_m > 0 else "none",
            "width_m": float(rec.width_m),
            "defect_angle_rad": float(rec.defect_angle_rad),
            "t_ab_s": float(rec.t_ab_s),
            "t_ab_samples": float(rec.t_ab_s) * float(rec.fs_hz),
            "bpfo_hz": float(rec.bpfo_hz),
            "cage_speed_rad_s": float(rec.cage_speed_rad_s),
            "n_passages": len(rec.entries_s),
        }
        return row
    except SpallError as exc:
        return {"id": task["id"], "error": f"{type(exc).__name__}: {exc}", "user_error": True}
    except Exception as exc:  # a bug: keep the traceback for the parent's message
        return {
            "id": task["id"],
            "error": f"{type(exc).__name__}: {exc}",
            "user_error": False,
            "traceback": traceback.format_exc(),
        }


def _run_serial(tasks: list[dict]) -> Iterator[list[dict]]:
    for t in tasks:
        yield [_generate_one(t)]


# --------------------------------------------------------------------------------------------
# Generation
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class GenerateSummary:
    """What a :func:`generate_dataset` call did."""

    out_dir: str
    n_records: int
    n_done: int
    n_generated: int
    n_resumed: int
    n_repaired: int
    elapsed_s: float
    workers: int
    backend: str

    @property
    def complete(self) -> bool:
        return self.n_done == self.n_records

    @property
    def records_per_s(self) -> float:
        return self.n_generated / self.elapsed_s if self.elapsed_s > 0 else math.inf

    def to_dict(self) -> dict:
        return {**dataclasses.asdict(self), "complete": self.complete, "records_per_s": self.records_per_s}


def _our_files(out: Path) -> list[Path]:
    """Files a previous ``spall generate`` wrote in ``out`` (for --force)."""
    files = [out / n for n in ("manifest.csv", "manifest.json", "README.md", "recipe.toml")]
    meta = out / META_DIR
    journal = _read_journal(meta / "journal.jsonl")
    for row in journal:
        files += [out / row["file"], out / row["sidecar"]]
    rec_dir = out / RECORDS_DIR
    if rec_dir.is_dir():  # also records written but not journalled (killed run) and temporary files
        files += [p for p in rec_dir.iterdir() if _RECORD_NAME.fullmatch(p.name)]
    if meta.is_dir():
        files += [p for p in meta.iterdir() if p.name != "lock"]  # the lock is held by this run
    return files


_RECORD_NAME = re.compile(r"r\d+\.(npz|csv|wav|json)|\.r\d+\..*\.part")


class _Lock:
    """An exclusive lock on ``DIR/.spall/lock`` for the duration of a run (two runs into one folder
    would interleave their journals)."""

    def __init__(self, path: Path):
        self.path = path
        self._fh = None

    def __enter__(self):
        self._fh = open(self.path, "a+", encoding="utf-8")
        try:
            fcntl.flock(self._fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self._fh.seek(0)
            owner = self._fh.read().strip() or "?"
            self._fh.close()
            raise OutputError(
                f"{self.path.parent.parent} is being written by another spall generate (pid {owner}); "
                "wait for it or stop it first"
            ) from None
        self._fh.seek(0)
        self._fh.truncate()
        self._fh.write(str(os.getpid()))
        self._fh.flush()
        return self

    def __exit__(self, *exc):
        self._fh.truncate(0)  # leave no pid behind: the folder's bytes do not depend on the run
        self._fh.flush()
        fcntl.flock(self._fh.fileno(), fcntl.LOCK_UN)
        self._fh.close()


def _prepare(out: Path, recipe: Recipe, fmt: str, *, force: bool) -> dict:
    """Create or re-open the dataset folder; refuse a folder holding something else."""
    run_path = out / META_DIR / "run.json"
    run = {
        "spall_version": __version__,
        "fingerprint": recipe.fingerprint(fmt=fmt),
        "format": fmt,
        "dataset": recipe.name,
        "n_records": recipe.n_records,
    }
    if out.exists() and not out.is_dir():
        raise OutputError(f"--out {out} is a file; give a folder")
    existing = out.is_dir() and any(out.iterdir())
    if existing:
        old = None
        if run_path.exists():
            try:
                old = json.loads(run_path.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                old = None
        if old is None and not force:
            raise OutputError(
                f"--out {out} is not empty and is not a dataset written by spall generate; "
                "choose an empty or new folder (or --force to write into it anyway)"
            )
        mismatch = None
        if old is not None and old.get("fingerprint") != run["fingerprint"]:
            mismatch = (
                f"it holds dataset {old.get('dataset')!r} from a different recipe or format "
                f"(fingerprint {str(old.get('fingerprint'))[:12]} != {run['fingerprint'][:12]})"
            )
        elif old is not None and old.get("spall_version") != __version__:
            mismatch = (
                f"it was generated by spall {old.get('spall_version')} and this is {__version__} "
                "(records would mix versions)"
            )
        if force and old is not None:
            removed = 0
            for p in _our_files(out):
                if p.is_file():
                    p.unlink()
                    removed += 1
            logger.warning("--force: removed %d files of the previous dataset in %s", removed, out)
        elif mismatch:
            raise OutputError(
                f"--out {out}: {mismatch}; re-run with the same recipe to resume, choose another --out, "
                "or --force to discard it"
            )
    try:
        (out / META_DIR).mkdir(parents=True, exist_ok=True)
        (out / RECORDS_DIR).mkdir(exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create {out}: {exc.strerror or exc}") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise OutputError(f"cannot write to {out}: permission denied")
    write_text_atomic(run_path, json.dumps(run, indent=2) + "\n")
    if recipe.source:
        write_text_atomic(out / "recipe.toml", recipe.source)
    return run


def _check_done(out: Path, journal: list[dict], ids: set[str]) -> tuple[dict[str, dict], int]:
    """Journal rows whose files exist with the recorded hashes (others will be regenerated)."""
    done: dict[str, dict] = {}
    bad = 0
    for row in journal:
        rid = row.get("id")
        if rid not in ids or rid in done:
            continue  # a duplicate line (harmless) or a row of another recipe
        try:
            ok = (
                sha256_file(out / row["file"]) == row["sha256"]
                and sha256_file(out / row["sidecar"]) == row["sidecar_sha256"]
            )
        except (OSError, KeyError):
            ok = False
        if ok:
            done[rid] = row
        else:
            bad += 1
            logger.warning("record %s is missing or corrupt on disk; it will be regenerated", rid)
    return done, bad


def _consolidate(out: Path, recipe: Recipe, fmt: str, specs, done: Mapping[str, dict]) -> None:
    rows = sorted(done.values(), key=lambda r: r["index"])
    write_text_atomic(out / "manifest.csv", _manifest_csv(rows))
    write_text_atomic(out / "manifest.json", _manifest_json(recipe, fmt, len(rows)))
    write_text_atomic(out / "README.md", _readme(recipe, fmt, specs, len(rows)))


def generate_dataset(
    recipe: Recipe,
    out_dir,
    *,
    workers: int | None = None,
    dask_address: str | None = None,
    fmt: str | None = None,
    force: bool = False,
    progress: Callable[[int, int], None] | None = None,
    consolidate_every_s: float = 10.0,
) -> GenerateSummary:
    """Generate (or finish) the dataset of ``recipe`` in ``out_dir``.

    Parameters
    ----------
    recipe : Recipe
        From :func:`load_recipe`.
    out_dir : path
        Empty or new folder, or a folder holding an unfinished run of the same recipe and format
        (which is resumed: records already journalled with matching hashes are kept).
    workers : int >= 1, optional
        Processes (default: the CPUs available). 1 runs in this process.
    dask_address : str, optional
        Run on this dask.distributed scheduler instead (``workers`` is ignored).
    fmt : {"npz", "csv", "wav"}, optional
        Overrides the recipe's format.
    force : bool
        Discard a different dataset in ``out_dir`` (only files spall generate wrote) and start over.
    progress : callable(done, total), optional
        Called after every finished batch (the CLI draws a progress bar with it).

    Raises
    ------
    RecipeError, OutputError
        Before any record is simulated.
    """
    t0 = time.perf_counter()
    fmt = fmt or recipe.format
    if fmt not in FORMATS:
        raise ParameterError(f"format {fmt!r} must be one of {', '.join(FORMATS)}")
    if fmt != recipe.format:
        _check_combinations(recipe, fmt)
    if workers is not None and (not isinstance(workers, int) or workers < 1):
        raise ParameterError(f"workers={workers!r} must be an integer >= 1")
    specs = expand_recipe(recipe)
    out = Path(out_dir)
    with contextlib.ExitStack() as stack:
        if (out / META_DIR).is_dir():
            stack.enter_context(_Lock(out / META_DIR / "lock"))
            _prepare(out, recipe, fmt, force=force)
        else:
            _prepare(out, recipe, fmt, force=force)
            stack.enter_context(_Lock(out / META_DIR / "lock"))
        return _generate_locked(
            recipe,
            out.resolve(),
            specs,
            fmt=fmt,
            workers=workers,
            dask_address=dask_address,
            progress=progress,
            consolidate_every_s=consolidate_every_s,
            t0=t0,
        )


def _remove_stale_temporaries(out: Path) -> int:
    """Delete the temporary files a killed run left (kill -9 cannot clean up); we hold the lock."""
    stale = list((out / RECORDS_DIR).glob(".*.part"))
    stale += list((out / META_DIR).glob(".*.part"))
    stale += [p for stem in ("manifest", "README", "recipe") for p in out.glob(f".{stem}.*.part")]
    for p in stale:
        p.unlink(missing_ok=True)
    if stale:
        logger.info("removed %d temporary files of an interrupted run", len(stale))
    return len(stale)


def _generate_locked(recipe, out, specs, *, fmt, workers, dask_address, progress, consolidate_every_s, t0):
    _remove_stale_temporaries(out)
    journal_path = out / META_DIR / "journal.jsonl"
    old_rows = _read_journal(journal_path)
    done, n_bad = _check_done(out, old_rows, {s.record_id for s in specs})
    # compact the journal (drops torn lines, duplicates and bad records) before appending
    write_text_atomic(
        journal_path,
        "".join(
            json.dumps(r, separators=(",", ":")) + "\n"
            for r in sorted(done.values(), key=lambda r: r["index"])
        ),
    )
    n_resumed = len(done)
    if n_resumed:
        logger.info("resuming: %d of %d records already done", n_resumed, len(specs))
    pending = [s for s in specs if s.record_id not in done]
    tasks = [
        {
            "id": s.record_id,
            "index": s.index,
            "cell": s.cell,
            "replicate": s.replicate,
            "file": f"{RECORDS_DIR}/{s.record_id}.{fmt}",
            "format": fmt,
            "out_dir": str(out),
            "params": dict(s.params),
            "bearing_geometry": recipe.bearings[s.params["bearing"]],
            "seed": s.seed,
            "seed_entropy": s.seed_entropy,
            "spawn_key": list(s.spawn_key),
        }
        for s in pending
    ]
    n_workers = 1 if dask_address is None and not tasks else (workers or default_workers())
    if dask_address is not None:
        backend, batches = "dask", run_dask(_generate_one, tasks, address=dask_address)
    elif n_workers == 1 or len(tasks) <= 1:
        backend, batches = "serial", _run_serial(tasks)
    else:
        backend, batches = "pool", run_pool(_generate_one, tasks, workers=min(n_workers, len(tasks)))
    journal = _Journal(journal_path)
    n_generated = 0
    last = time.monotonic()
    if progress is not None:
        progress(len(done), len(specs))
    try:
        for batch in batches:
            good = []
            for row in batch:
                if "error" in row:
                    if row.get("user_error"):
                        spec = specs[int(row["id"][1:])]
                        raise RecipeError(f"record {row['id']} ({_describe(spec.params)}): {row['error']}")
                    raise RuntimeError(
                        f"record {row['id']} failed: {row['error']}\n{row.get('traceback', '')}"
                    )
                if backend == "dask" and not (out / row["file"]).exists():
                    raise OutputError(
                        f"the Dask workers wrote {row['file']} where this process cannot see it; "
                        "--out must be on a file system shared by the workers, at the same path"
                    )
                good.append(row)
            # done before the journal: a Ctrl-C between the two then leaves the manifest listing at
            # least every journalled record (each file is complete before its row arrives)
            for row in good:
                done[row["id"]] = row
            journal.append(good)
            n_generated += len(good)
            if progress is not None:
                progress(len(done), len(specs))
            if time.monotonic() - last > consolidate_every_s:
                _consolidate(out, recipe, fmt, specs, done)
                last = time.monotonic()
    finally:
        if hasattr(batches, "close"):
            batches.close()  # stop the pool / cancel Dask futures now, not at garbage collection
        journal.close()
        _consolidate(out, recipe, fmt, specs, done)
        if len(done) < len(specs):
            logger.warning("%d of %d records done; re-run the same command to finish", len(done), len(specs))
    return GenerateSummary(
        out_dir=str(out),
        n_records=len(specs),
        n_done=len(done),
        n_generated=n_generated,
        n_resumed=n_resumed,
        n_repaired=n_bad,
        elapsed_s=time.perf_counter() - t0,
        workers=n_workers,
        backend=backend,
    )


def _describe(params: Mapping) -> str:
    return ", ".join(f"{k}={_json_value(v)}" for k, v in params.items())


# --------------------------------------------------------------------------------------------
# Verification
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class VerifyReport:
    """Result of :func:`verify_dataset`: every problem found, by kind."""

    out_dir: str
    n_expected: int | None
    n_listed: int
    n_ok: int
    missing: tuple[str, ...] = ()
    corrupt: tuple[str, ...] = ()
    duplicates: tuple[str, ...] = ()
    not_generated: tuple[str, ...] = ()
    problems: tuple[str, ...] = field(default=())

    @property
    def ok(self) -> bool:
        return not (self.missing or self.corrupt or self.duplicates or self.not_generated or self.problems)

    def to_dict(self) -> dict:
        return {**dataclasses.asdict(self), "ok": self.ok}


def verify_dataset(out_dir, *, recipe: Recipe | None = None, fmt: str | None = None) -> VerifyReport:
    """Re-check the sha256 of every record listed in ``manifest.csv`` (data file and sidecar).

    With ``recipe``, also check that the folder was made from it and that no record is missing
    from the manifest.
    """
    out = Path(out_dir)
    rows = read_manifest(out)
    problems = []
    expected_ids = None
    if recipe is not None:
        fmt = fmt or recipe.format
        expected_ids = [s.record_id for s in expand_recipe(recipe)]
        try:
            run = json.loads((out / META_DIR / "run.json").read_text(encoding="utf-8"))
            if run.get("fingerprint") != recipe.fingerprint(fmt=fmt):
                problems.append("the folder was generated from a different recipe or format")
        except (OSError, ValueError):
            problems.append(f"{META_DIR}/run.json missing or unreadable")
    seen: dict[str, int] = {}
    missing, corrupt = [], []
    n_ok = 0
    for row in rows:
        rid = row["id"]
        seen[rid] = seen.get(rid, 0) + 1
        if seen[rid] > 1:
            continue
        paths = [(row["file"], row["sha256"])]
        if row.get("sidecar"):
            paths.append((row["sidecar"], row.get("sidecar_sha256", "")))
        state = "ok"
        for rel, digest in paths:
            p = out / rel
            if not p.is_file():
                state = "missing"
                break
            if sha256_file(p) != digest:
                state = "corrupt"
        if state == "ok":
            n_ok += 1
        else:
            (missing if state == "missing" else corrupt).append(rid)
    duplicates = tuple(sorted(k for k, v in seen.items() if v > 1))
    not_generated = () if expected_ids is None else tuple(i for i in expected_ids if i not in seen)
    return VerifyReport(
        out_dir=str(out),
        n_expected=None if expected_ids is None else len(expected_ids),
        n_listed=len(rows),
        n_ok=n_ok,
        missing=tuple(missing),
        corrupt=tuple(corrupt),
        duplicates=duplicates,
        not_generated=not_generated,
        problems=tuple(problems),
    )
