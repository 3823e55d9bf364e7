"""Labelled synthetic datasets: recipes, seeding, manifest, resumable generation.

A *recipe* (TOML) declares fixed values, grid axes and random draws over the simulator's
parameters; :func:`load_recipe` checks it completely (unknown keys, ranges, impossible
combinations) before any work starts. :func:`expand_recipe` turns it into one
:class:`RecordSpec` per record. :func:`generate_dataset` simulates and writes the records with a
process pool (or a Dask cluster), journalling every finished record so that an interrupted run
resumes without redoing or duplicating anything; :func:`verify_dataset` re-checks the hashes.

Seeding
-------
One ``numpy.random.SeedSequence(master_seed)`` per recipe. Record ``i`` uses its spawned child
``SeedSequence(master_seed, spawn_key=(i,))`` (identical to ``SeedSequence(master_seed).spawn(n)[i]``):
the child's own child ``spawn_key=(i, 0)`` draws the record's random parameters, and the 64-bit
integer ``child.generate_state(1, uint64)[0]`` is the simulator seed. Record ``i`` therefore depends
only on the recipe and ``i``, never on the number of workers or on the order of completion, and
``spall simulate --seed <seed>`` with the record's parameters reproduces it alone.

Folder layout written by :func:`generate_dataset`::

    DIR/records/<id>.<npz|csv|wav>   the signal (via simulator.write_record)
    DIR/records/<id>.json            its labels (the simulator's sidecar)
    DIR/manifest.csv                 one row per finished record (columns in manifest.json)
    DIR/manifest.json                column names, types, units; dataset metadata
    DIR/README.md                    dataset card
    DIR/recipe.toml                  the recipe as given
    DIR/.spall/run.json              fingerprint of the recipe, format and version (resume check)
    DIR/.spall/journal.jsonl         append-only, fsync'd log of finished records
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import csv
import dataclasses
import difflib
import fcntl
import hashlib
import io
import itertools
import json
import logging
import math
import multiprocessing
import os
import re
import signal
import time
import tomllib
import traceback
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from spall_core import __version__
from spall_core.bearing import BearingGeometry, get_bearing, width_to_t_ab
from spall_core.errors import InputFileError, OutputError, ParameterError, RecipeError, SpallError
from spall_io.fileio import write_text_atomic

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
    "simulate_kwargs_from_row",
    "verify_dataset",
]

logger = logging.getLogger(__name__)

FORMATS = ("npz", "csv", "wav")
MAX_RECORDS = 1_000_000
#: internal samples per record above which the integrator's time and memory are unreasonable
MAX_INTERNAL_SAMPLES = 50_000_000
SCHEMA_VERSION = 1
META_DIR = ".spall"
RECORDS_DIR = "records"


# --------------------------------------------------------------------------------------------
# Parameter table
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class _Param:
    """One recipe parameter: its recipe unit, default, range and the simulator keyword."""

    name: str
    kind: str  # "float" | "int" | "bearing" | "snr"
    units: str
    default: object
    description: str
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False

    def range_text(self) -> str:
        lo = "(" if self.low_open else "["
        hi = ")" if self.high_open else "]"
        return f"{lo}{self.low:g}, {self.high:g}{hi}"


PARAMETERS: dict[str, _Param] = {
    p.name: p
    for p in (
        _Param(
            name="bearing",
            kind="bearing",
            units="",
            default="6307",
            description="catalogue name (6307, 6205, mfpt) or a geometry .json path (relative to the recipe)",
        ),
        _Param(
            name="width_mm",
            kind="float",
            units="mm",
            default=None,
            low=0.0,
            high=1e3,
            low_open=False,
            description="defect width along the rolling direction (< the ball diameter; 0 = healthy bearing)",
        ),
        _Param(
            name="depth_um",
            kind="float",
            units="um",
            default=50.0,
            low=0.0,
            high=1000.0,
            low_open=True,
            description="defect depth cd",
        ),
        _Param(
            name="defect_position_deg",
            kind="float",
            units="deg",
            default=90.0,
            low=0.0,
            high=360.0,
            high_open=True,
            description="angular position of the defect's leading edge (90 = load-zone centre)",
        ),
        _Param(
            name="cage_angle0_deg",
            kind="float",
            units="deg",
            default=180.0,
            low=0.0,
            high=360.0,
            high_open=True,
            description="initial cage angle φ0",
        ),
        _Param(
            name="rpm",
            kind="float",
            units="rpm",
            default=1500.0,
            low=0.0,
            high=60000.0,
            low_open=True,
            description="shaft speed",
        ),
        _Param(
            name="load_n",
            kind="float",
            units="N",
            default=1000.0,
            low=0.0,
            high=1e6,
            low_open=True,
            description="radial load Fr",
        ),
        _Param(
            name="resonance_hz",
            kind="float",
            units="Hz",
            default=15000.0,
            low=0.0,
            high=1e6,
            low_open=True,
            description="resonator (sensor/structure) natural frequency",
        ),
        _Param(
            name="snr_db",
            kind="snr",
            units="dB",
            default=math.inf,
            low=-60.0,
            high=200.0,
            description='signal-to-noise ratio of the output record; inf (or "none") = noise-free',
        ),
        _Param(
            name="slip",
            kind="float",
            units="1",
            default=0.0,
            low=0.0,
            high=0.1,
            description="cage slip (relative per-passage timing jitter)",
        ),
        _Param(
            name="speed_drift",
            kind="float",
            units="1",
            default=0.0,
            low=-0.5,
            high=0.5,
            low_open=True,
            high_open=True,
            description="relative slow speed drift over the record",
        ),
        _Param(
            name="fs_hz",
            kind="float",
            units="Hz",
            default=15360.0,
            low=0.0,
            high=1e7,
            low_open=True,
            description="output sampling rate",
        ),
        _Param(
            name="n_samples",
            kind="int",
            units="1",
            default=8192,
            low=16,
            high=10_000_000,
            description="output record length in samples",
        ),
        _Param(
            name="oversample",
            kind="int",
            units="1",
            default=32,
            low=1,
            high=1024,
            description="internal integration rate = oversample × fs_hz",
        ),
        # the realistic path (simulator.realistic); omitted from the fingerprint at their defaults
        _Param(
            name="realistic",
            kind="int",
            units="1",
            default=0,
            low=0,
            high=1,
            description="0 = the paper's model; 1 = realistic (finite ball, transfer path, event labels)",
        ),
        _Param(
            name="ball_path",
            kind="int",
            units="1",
            default=1,
            low=0,
            high=1,
            description="realistic only: 1 = finite ball in the spall, 0 = the paper's rectangular depth",
        ),
        _Param(
            name="ball_inertia",
            kind="int",
            units="1",
            default=1,
            low=0,
            high=1,
            description="realistic only: 1 = the ball's radial inertia in the spall (exit impact), 0 = none",
        ),
        _Param(
            name="n_modes",
            kind="int",
            units="1",
            default=3,
            low=0,
            high=20,
            description="realistic only: in-band structural modes of the random transfer path (0 = none)",
        ),
        _Param(
            name="speed_fluctuation",
            kind="float",
            units="1",
            default=0.0,
            low=0.0,
            high=0.1,
            description="realistic path only: RMS relative slow random speed fluctuation (0.2–2 Hz)",
        ),
    )
}
#: parameters added with the realistic path: left out of a recipe's fingerprint while fixed at their
#: default, so the fingerprints (and resumable datasets) of the older recipes do not change
_REALISTIC_KEYS = ("realistic", "ball_path", "ball_inertia", "n_modes", "speed_fluctuation")
_PARAM_ORDER = tuple(PARAMETERS)
_DATASET_KEYS = {
    "name": "dataset name (used in the card)",
    "description": "one paragraph for the dataset card",
    "master_seed": "integer >= 0; the root of every record's SeedSequence",
    "seeds_per_cell": "integer >= 1; records per grid cell",
    "format": "npz | csv | wav (spall generate --format overrides)",
}
_TOP_KEYS = ("dataset", "parameters")
_DIST_KEYS = ("uniform", "loguniform", "choice")


def _unknown(key: str, where: str, valid: Iterable[str]) -> RecipeError:
    valid = sorted(valid)
    close = difflib.get_close_matches(key, valid, n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    return RecipeError(f"{where}{key}: unknown key{hint}; valid keys: {', '.join(valid)}")


def _is_number(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _check_scalar(p: _Param, value, where: str):
    """Validate one value of parameter ``p``; return it normalised (float/int/str)."""
    key = f"{where}{p.name}"
    if p.kind == "bearing":
        if isinstance(value, str) and value:
            return value
        raise RecipeError(f"{key} = {value!r}: must be a bearing name or a geometry .json path (a string)")
    if p.kind == "snr" and (value is None or (isinstance(value, str) and value.lower() in ("inf", "none"))):
        return math.inf
    if p.kind == "int":
        if not (isinstance(value, int) and not isinstance(value, bool)):
            if _is_number(value) and float(value).is_integer():
                value = int(value)
            else:
                raise RecipeError(f"{key} = {value!r}: must be an integer ({p.description})")
    elif not _is_number(value):
        raise RecipeError(
            f"{key} = {value!r}: must be a number in {p.units or 'units of 1'} ({p.description})"
        )
    value = float(value) if p.kind != "int" else int(value)
    if p.kind == "snr" and value == math.inf:
        return math.inf
    if not math.isfinite(value):
        raise RecipeError(f"{key} = {value!r}: must be finite")
    bad_low = value <= p.low if p.low_open else value < p.low
    bad_high = value >= p.high if p.high_open else value > p.high
    if bad_low or bad_high:
        unit = f" {p.units}" if p.units not in ("", "1") else ""
        raise RecipeError(
            f"{key} = {value!r}{unit}: out of range, must be in {p.range_text()} ({p.description})"
        )
    return value


@dataclass(frozen=True, kw_only=True)
class _Axis:
    """How a parameter varies: fixed, a grid axis, or a per-record random draw."""

    kind: str  # "fixed" | "grid" | "uniform" | "loguniform" | "choice"
    values: tuple

    def to_json(self):
        if self.kind == "fixed":
            return _json_value(self.values[0])
        if self.kind == "grid":
            return [_json_value(v) for v in self.values]
        return {self.kind: [_json_value(v) for v in self.values]}


def _json_value(v):
    if isinstance(v, float) and math.isinf(v):
        return "inf"
    return v


def _parse_axis(p: _Param, spec, where: str) -> _Axis:
    key = f"{where}{p.name}"
    if isinstance(spec, list):
        if not spec:
            raise RecipeError(f"{key} = []: a grid axis needs at least one value")
        values = tuple(_check_scalar(p, v, where) for v in spec)
        if len(set(values)) != len(values):
            raise RecipeError(
                f"{key} = {spec!r}: grid values must be distinct (duplicates would repeat cells)"
            )
        return _Axis(kind="grid", values=values)
    if isinstance(spec, dict):
        if len(spec) != 1 or next(iter(spec)) not in _DIST_KEYS:
            raise RecipeError(
                f"{key} = {spec!r}: a random draw is a table with exactly one of "
                f"{', '.join(_DIST_KEYS)}, e.g. {{ uniform = [80, 100] }}"
            )
        dist, args = next(iter(spec.items()))
        if not isinstance(args, list) or not args:
            raise RecipeError(f"{key}.{dist} = {args!r}: must be a non-empty list")
        if dist == "choice":
            values = tuple(_check_scalar(p, v, where) for v in args)
            return _Axis(kind="choice", values=values)
        if p.kind in ("int", "bearing"):
            raise RecipeError(f"{key}: {dist} draws need a continuous parameter; use {{ choice = [...] }}")
        if len(args) != 2:
            raise RecipeError(f"{key}.{dist} = {args!r}: give [low, high]")
        # draws lie in [low, high): an open upper limit may be the high bound (360 deg)
        lo = _check_scalar(p, args[0], where)
        hi = _check_scalar(dataclasses.replace(p, high_open=False), args[1], where)
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise RecipeError(
                f"{key}.{dist} = {args!r}: bounds must be finite (use a grid value inf instead)"
            )
        if not lo < hi:
            raise RecipeError(f"{key}.{dist} = {args!r}: low must be < high")
        if dist == "loguniform" and lo <= 0:
            raise RecipeError(f"{key}.loguniform = {args!r}: bounds must be > 0")
        return _Axis(kind=dist, values=(lo, hi))
    return _Axis(kind="fixed", values=(_check_scalar(p, spec, where),))


# --------------------------------------------------------------------------------------------
# Recipe
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class Recipe:
    """A parsed, validated dataset recipe.

    Parameters
    ----------
    name, description : str
    master_seed : int >= 0
        Root of the recipe's ``numpy.random.SeedSequence``.
    seeds_per_cell : int >= 1
        Records per grid cell (each with its own spawned seed).
    format : {"npz", "csv", "wav"}
    axes : mapping of parameter name -> _Axis
        Every parameter of :data:`PARAMETERS`, in table order (defaults filled in).
    bearings : mapping of bearing spec -> BearingGeometry
        The resolved geometry of every bearing the recipe names.
    source : str
        The TOML text (copied into the dataset folder).
    path : str or None
    """

    name: str
    description: str
    master_seed: int
    seeds_per_cell: int
    format: str
    axes: Mapping[str, _Axis]
    bearings: Mapping[str, BearingGeometry]
    source: str = ""
    path: str | None = None

    @property
    def grid_axes(self) -> tuple[str, ...]:
        """Names of the parameters that are grid axes, in table order."""
        return tuple(n for n, a in self.axes.items() if a.kind == "grid")

    @property
    def random_axes(self) -> tuple[str, ...]:
        return tuple(n for n, a in self.axes.items() if a.kind in _DIST_KEYS)

    @property
    def n_cells(self) -> int:
        return math.prod(len(self.axes[n].values) for n in self.grid_axes)

    @property
    def n_records(self) -> int:
        return self.n_cells * self.seeds_per_cell

    def canonical(self, *, fmt: str | None = None) -> dict:
        """Everything that determines the records' bytes (not name/description), JSON-ready."""
        return {
            "schema_version": SCHEMA_VERSION,
            "master_seed": self.master_seed,
            "seeds_per_cell": self.seeds_per_cell,
            "format": fmt or self.format,
            "parameters": {
                n: a.to_json()
                for n, a in self.axes.items()
                if not (n in _REALISTIC_KEYS and a.kind == "fixed" and a.values[0] == PARAMETERS[n].default)
            },
            "bearings": {k: g.to_dict() for k, g in sorted(self.bearings.items())},
        }

    def fingerprint(self, *, fmt: str | None = None) -> str:
        """sha256 of :meth:`canonical` (hex): two recipes with the same fingerprint give the same bytes."""
        text = json.dumps(self.canonical(fmt=fmt), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "description": self.description,
            "path": self.path,
            "n_cells": self.n_cells,
            "n_records": self.n_records,
            **self.canonical(),
        }


def load_recipe(path) -> Recipe:
    """Read and validate a recipe TOML file.

    Raises
    ------
    InputFileError
        The file is missing or is not valid TOML.
    RecipeError
        Unknown key, value out of range or impossible combination (the message names the key).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputFileError("recipe file not found", path=path) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputFileError(f"cannot read recipe ({exc})", path=path) from None
    return parse_recipe(text, base_dir=path.parent, path=str(path))


def parse_recipe(text_or_mapping, *, base_dir=None, path: str | None = None) -> Recipe:
    """Validate a recipe given as TOML text or an already-parsed mapping.

    The whole recipe is validated here — keys, types, ranges and the combinations its grid and
    draws can produce (worst case over their ranges) — so no work starts on a recipe that would fail
    half-way.
    """
    if isinstance(text_or_mapping, str):
        source = text_or_mapping
        try:
            data = tomllib.loads(source)
        except tomllib.TOMLDecodeError as exc:
            raise InputFileError(f"not valid TOML: {exc}", path=path) from None
    else:
        data = dict(text_or_mapping)
        source = ""
    for key in data:
        if key not in _TOP_KEYS:
            raise _unknown(key, "", _TOP_KEYS)
    ds = data.get("dataset", {})
    params = data.get("parameters")
    if not isinstance(ds, dict):
        raise RecipeError("dataset: must be a table ([dataset])")
    if not isinstance(params, dict):
        raise RecipeError("parameters: missing; a recipe needs a [parameters] table with at least width_mm")
    for key in ds:
        if key not in _DATASET_KEYS:
            raise _unknown(key, "dataset.", _DATASET_KEYS)
    for key in params:
        if key not in PARAMETERS:
            raise _unknown(key, "parameters.", PARAMETERS)

    name = ds.get("name", Path(path).stem if path else "dataset")
    description = ds.get("description", "")
    if not isinstance(name, str) or not name:
        raise RecipeError(f"dataset.name = {name!r}: must be a non-empty string")
    if not isinstance(description, str):
        raise RecipeError(f"dataset.description = {description!r}: must be a string")
    if "master_seed" not in ds:
        raise RecipeError("dataset.master_seed: missing; give an integer >= 0 so the dataset is reproducible")
    master_seed = ds["master_seed"]
    if not (isinstance(master_seed, int) and not isinstance(master_seed, bool)) or master_seed < 0:
        raise RecipeError(f"dataset.master_seed = {master_seed!r}: must be an integer >= 0")
    seeds = ds.get("seeds_per_cell", 1)
    if not (isinstance(seeds, int) and not isinstance(seeds, bool)) or not 1 <= seeds <= MAX_RECORDS:
        raise RecipeError(f"dataset.seeds_per_cell = {seeds!r}: must be an integer in [1, {MAX_RECORDS}]")
    fmt = ds.get("format", "npz")
    if fmt not in FORMATS:
        raise RecipeError(f"dataset.format = {fmt!r}: must be one of {', '.join(FORMATS)}")

    if "width_mm" not in params:
        raise RecipeError(
            "parameters.width_mm: missing; give a width (a number, a grid list or a random draw)"
        )
    axes = {}
    for pname in _PARAM_ORDER:
        p = PARAMETERS[pname]
        spec = params.get(pname, p.default)
        axes[pname] = _parse_axis(p, spec, "parameters.")

    bearings = {}
    base = Path(base_dir) if base_dir is not None else Path(".")
    for spec in axes["bearing"].values:
        ref = spec
        if spec.lower().endswith(".json") and not Path(spec).is_absolute():
            ref = str(base / spec)
        try:
            bearings[spec] = get_bearing(ref)
        except (ParameterError, InputFileError) as exc:
            raise RecipeError(f"parameters.bearing = {spec!r}: {exc}") from None

    recipe = Recipe(
        name=name,
        description=description,
        master_seed=master_seed,
        seeds_per_cell=seeds,
        format=fmt,
        axes=axes,
        bearings=bearings,
        source=source,
        path=path,
    )
    if recipe.n_records > MAX_RECORDS:
        raise RecipeError(
            f"dataset: {recipe.n_cells} cells × seeds_per_cell {seeds} = {recipe.n_records} records exceeds "
            f"{MAX_RECORDS}; split the recipe"
        )
    _check_combinations(recipe, fmt)
    return recipe


def _check_combinations(recipe: Recipe, fmt: str) -> None:
    """Raise RecipeError for an impossible combination anywhere in the recipe's range.

    Each check uses the worst case of the parameters involved (largest width against the smallest
    ball, highest speed against the lowest rate, ...), so it is exact for grids and conservative
    for random draws, and it costs nothing for a million records.
    """
    ax = recipe.axes

    def extremes(name):
        a = ax[name]
        return (min(a.values), max(a.values)) if a.values and a.kind != "fixed" else (a.values[0],) * 2

    w_hi = extremes("width_mm")[1]
    rpm_lo, rpm_hi = extremes("rpm")
    fs_lo, fs_hi = extremes("fs_hz")
    n_lo, _ = extremes("n_samples")
    k_lo, k_hi = extremes("oversample")
    res_hi = extremes("resonance_hz")[1]
    slip_hi = extremes("slip")[1]
    drift_hi = max(abs(v) for v in extremes("speed_drift"))
    for spec, g in recipe.bearings.items():
        label = f" with bearing {spec!r}" if len(recipe.bearings) > 1 else f" (bearing {spec})"
        d_mm = g.ball_diameter_m * 1e3
        if w_hi >= d_mm:
            raise RecipeError(
                f"parameters.width_mm = {w_hi:g}: must be smaller than the ball diameter "
                f"{d_mm:.4g} mm{label} (a wider defect is not a spall the ball rolls over)"
            )
        # the fastest fault line (with slip and drift) must lie below Nyquist of the slowest rate
        bpfo_hi = float(g.bpfo_hz(rpm_hi / 60.0)) * (1.0 + slip_hi + drift_hi)
        if bpfo_hi >= fs_lo / 2:
            raise RecipeError(
                f"parameters.rpm = {rpm_hi:g} with fs_hz = {fs_lo:g}: the fault frequency BPFO = "
                f"{bpfo_hi:.1f} Hz{label} is above the Nyquist frequency {fs_lo / 2:g} Hz; "
                "raise fs_hz or lower rpm"
            )
        # the shortest, slowest record must hold at least 3 fault periods (the diagnosis needs them)
        bpfo_lo = float(g.bpfo_hz(rpm_lo / 60.0)) * (1.0 - drift_hi)
        duration_s = n_lo / fs_hi
        if duration_s * bpfo_lo < 3.0:
            need = math.ceil(3.0 / bpfo_lo * fs_hi)
            raise RecipeError(
                f"parameters.n_samples = {n_lo} at fs_hz = {fs_hi:g}: the record lasts "
                f"{duration_s * 1e3:.1f} ms, fewer than 3 fault periods (BPFO {bpfo_lo:.1f} Hz at "
                f"{rpm_lo:g} rpm{label}); use n_samples >= {need}"
            )
        # the defect must pass within the record at least once: T_AB shorter than the record
        t_ab = float(width_to_t_ab(w_hi * 1e-3, g, rpm_lo / 60.0))
        if t_ab >= duration_s:
            raise RecipeError(f"parameters.width_mm = {w_hi:g}: T_AB {t_ab:g} s exceeds the record length")
    # the simulator integrates at oversample × fs_hz, within [MIN, MAX]_INTERNAL_RATE_HZ; RK4 on the
    # resonator's ±iω is stable only for ω·h < 2.83, i.e. an internal rate above ~2.2 × resonance_hz
    from simulator.model import MAX_INTERNAL_RATE_HZ, MIN_INTERNAL_RATE_HZ

    internal_lo, internal_hi = fs_lo * k_lo, fs_hi * k_hi
    if internal_lo < MIN_INTERNAL_RATE_HZ:
        raise RecipeError(
            f"parameters.oversample = {k_lo} with fs_hz = {fs_lo:g}: the internal rate {internal_lo:g} Hz "
            f"cannot be reached (the model needs >= {MIN_INTERNAL_RATE_HZ:g} Hz); use oversample >= "
            f"{math.ceil(MIN_INTERNAL_RATE_HZ / fs_lo)}"
        )
    if internal_hi > MAX_INTERNAL_RATE_HZ:
        raise RecipeError(
            f"parameters.oversample = {k_hi} with fs_hz = {fs_hi:g}: the internal rate {internal_hi:g} Hz "
            f"is above the model's limit {MAX_INTERNAL_RATE_HZ:g} Hz; lower oversample or fs_hz"
        )
    if internal_lo < 2.5 * res_hi:
        raise RecipeError(
            f"parameters.resonance_hz = {res_hi:g}: the internal rate {internal_lo:g} Hz "
            f"(oversample {k_lo} × fs_hz {fs_lo:g}) cannot integrate it stably "
            f"(needs >= {2.5 * res_hi:g} Hz); raise oversample"
        )
    if (n_internal := extremes("n_samples")[1] * k_hi) > MAX_INTERNAL_SAMPLES:
        raise RecipeError(
            f"parameters.n_samples × oversample = {n_internal}: more than {MAX_INTERNAL_SAMPLES} internal "
            "samples per record; shorten the record or lower oversample"
        )
    if extremes("realistic")[1]:
        sensor_hi = 35000.0  # simulator.transfer.MODE_DEFAULTS["sensor_freq_hz"][1]
        if internal_lo < 4.0 * sensor_hi:
            raise RecipeError(
                f"parameters.realistic = 1: the internal rate {internal_lo:g} Hz (oversample {k_lo} × fs_hz "
                f"{fs_lo:g}) cannot carry the sensor resonance (up to {sensor_hi:g} Hz, needs >= "
                f"{4 * sensor_hi:g} Hz); raise oversample"
            )
        if extremes("n_modes")[1] > 0 and 0.45 * fs_lo <= 2000.0:
            raise RecipeError(
                f"parameters.fs_hz = {fs_lo:g}: no in-band room for structural modes above 2 kHz "
                "(0.45·fs_hz); raise fs_hz or set n_modes = 0"
            )
    if fmt == "wav":
        for fs in ax["fs_hz"].values if ax["fs_hz"].kind in ("fixed", "grid", "choice") else (None,):
            if fs is None or not float(fs).is_integer():
                raise RecipeError(
                    f"parameters.fs_hz = {fs if fs is not None else 'a random draw'}: WAV stores an integer "
                    "rate; use integer fs_hz values or --format npz/csv"
                )


# --------------------------------------------------------------------------------------------
# Expansion and seeding
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class RecordSpec:
    """One record to generate: its identity, parameters (recipe units) and seeds."""

    index: int
    record_id: str
    cell: int
    replicate: int
    params: Mapping[str, object]
    seed_entropy: int
    spawn_key: tuple[int, ...]
    seed: int

    def seed_sequence(self) -> np.random.SeedSequence:
        """The record's spawned child of the recipe's SeedSequence."""
        return np.random.SeedSequence(self.seed_entropy, spawn_key=self.spawn_key)

    def to_dict(self) -> dict:
        return {**dataclasses.asdict(self), "params": dict(self.params), "spawn_key": list(self.spawn_key)}


def record_seed(seed_sequence: np.random.SeedSequence) -> int:
    """The simulator seed of a record: the first 64-bit word of its SeedSequence's state."""
    return int(seed_sequence.generate_state(1, dtype=np.uint64)[0])


def _draw(axis: _Axis, rng: np.random.Generator):
    if axis.kind == "uniform":
        return float(rng.uniform(*axis.values))
    if axis.kind == "loguniform":
        lo, hi = axis.values
        return min(float(math.exp(rng.uniform(math.log(lo), math.log(hi)))), math.nextafter(hi, 0.0))
    return axis.values[int(rng.integers(len(axis.values)))]


def expand_recipe(recipe: Recipe) -> tuple[RecordSpec, ...]:
    """One :class:`RecordSpec` per record, in index order (cell-major, replicate-minor).

    Record ``i`` has ``cell = i // seeds_per_cell`` and the seed child ``spawn_key=(i,)``;
    random parameters are drawn from the grandchild ``spawn_key=(i, 0)`` in table order.
    """
    grid = recipe.grid_axes
    fixed = {n: a.values[0] for n, a in recipe.axes.items() if a.kind == "fixed"}
    random_axes = recipe.random_axes
    width = max(5, len(str(recipe.n_records - 1)))
    specs = []
    i = 0
    for cell, combo in enumerate(itertools.product(*(recipe.axes[n].values for n in grid))):
        for rep in range(recipe.seeds_per_cell):
            child = np.random.SeedSequence(recipe.master_seed, spawn_key=(i,))
            params = dict(fixed)
            params.update(zip(grid, combo, strict=True))
            if random_axes:
                rng = np.random.default_rng(np.random.SeedSequence(recipe.master_seed, spawn_key=(i, 0)))
                for n in random_axes:
                    params[n] = _draw(recipe.axes[n], rng)
            params = {n: params[n] for n in _PARAM_ORDER}
            specs.append(
                RecordSpec(
                    index=i,
                    record_id=f"r{i:0{width}d}",
                    cell=cell,
                    replicate=rep,
                    params=params,
                    seed_entropy=recipe.master_seed,
                    spawn_key=(i,),
                    seed=record_seed(child),
                )
            )
            i += 1
    return tuple(specs)


def simulate_kwargs(params: Mapping[str, object], *, seed: int, bearing=None) -> dict:
    """Map recipe-unit parameters to ``simulator.simulate_record`` keywords (SI)."""
    snr = float(params["snr_db"])
    return {
        "width_m": float(params["width_mm"]) * 1e-3,
        "shaft_speed_hz": float(params["rpm"]) / 60.0,
        "bearing": bearing if bearing is not None else params["bearing"],
        "fs_hz": float(params["fs_hz"]),
        "n_samples": int(params["n_samples"]),
        "oversample": int(params["oversample"]),
        "snr_db": None if math.isinf(snr) else snr,
        "slip": float(params["slip"]),
        "speed_drift": float(params["speed_drift"]),
        "resonance_hz": float(params["resonance_hz"]),
        "load_n": float(params["load_n"]),
        "depth_m": float(params["depth_um"]) * 1e-6,
        "defect_position_rad": math.radians(float(params["defect_position_deg"])),
        "cage_angle0_rad": math.radians(float(params["cage_angle0_deg"])),
        "seed": int(seed),
        "realism": _realism(params),
    }


def _realism(params: Mapping[str, object]):
    if not int(params.get("realistic", 0)):
        return None
    from simulator.realistic import Realism

    ball_path = bool(int(params.get("ball_path", 1)))
    return Realism(
        ball_path=ball_path,
        # the rectangle has no ball inertia (a ball with mass cannot climb its vertical edge)
        ball_inertia=ball_path and bool(int(params.get("ball_inertia", 1))),
        n_modes=int(params.get("n_modes", 3)),
        speed_fluctuation=float(params.get("speed_fluctuation", 0.0)),
    )


def simulate_kwargs_from_row(row: Mapping[str, str], *, dataset_dir=None) -> dict:
    """``simulate_record`` keywords that regenerate one manifest row alone.

    ``bearing`` is taken from the row's sidecar geometry when ``dataset_dir`` is given (it covers
    bearings from geometry files), else from the row's bearing name.
    """
    params = {}
    for name, p in PARAMETERS.items():
        if name in _REALISTIC_KEYS and name not in row:  # a manifest from before the realistic path
            params[name] = p.default
            continue
        raw = row[name]
        params[name] = raw if p.kind == "bearing" else (int(raw) if p.kind == "int" else float(raw))
    bearing = None
    if dataset_dir is not None:
        side = json.loads((Path(dataset_dir) / row["sidecar"]).read_text(encoding="utf-8"))
        bearing = BearingGeometry.from_dict(side["bearing"])
    return simulate_kwargs(params, seed=int(row["seed"]), bearing=bearing)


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
        w.writerow([_fmt(row[c]) for c in _COLUMN_NAMES])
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
def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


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
            "sha256": _sha256(Path(data_path)),
            "sidecar_sha256": _sha256(Path(side_path)),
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


def _worker_init() -> None:
    # Ctrl-C goes to the whole process group; the parent alone decides how to stop.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _run_serial(tasks: list[dict]) -> Iterator[list[dict]]:
    for t in tasks:
        yield [_generate_one(t)]


def _mp_context(preload: tuple[str, ...]):
    # forkserver: workers fork from a clean server that has imported the heavy modules once (fast
    # start, compiled integrator loaded from numba's cache) and never from a parent that may hold
    # threads (a Dask client, a GUI).
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(list(preload))
    return ctx


def run_pool(
    fn: Callable, tasks: list, *, workers: int, preload: tuple[str, ...] = ("simulator", "spall.dataset")
) -> Iterator[list]:
    """Run ``fn`` over ``tasks`` in a process pool, yielding batches of results as they finish.

    At most ``2·workers`` tasks are in flight, so an interrupt stops quickly and loses little.
    On any exception (including KeyboardInterrupt) queued tasks are cancelled and running ones
    are allowed to finish before the pool shuts down.
    """
    ex = cf.ProcessPoolExecutor(
        max_workers=workers, mp_context=_mp_context(preload), initializer=_worker_init
    )
    it = iter(tasks)
    inflight: set = set()
    try:
        while True:
            while len(inflight) < 2 * workers:
                task = next(it, None)
                if task is None:
                    break
                inflight.add(ex.submit(fn, task))
            if not inflight:
                break
            finished, inflight = cf.wait(inflight, return_when=cf.FIRST_COMPLETED)
            yield [f.result() for f in finished]
    finally:
        ex.shutdown(wait=True, cancel_futures=True)


def run_dask(fn: Callable, tasks: list, *, address: str) -> Iterator[list]:
    """Run ``fn`` over ``tasks`` on the dask.distributed scheduler at ``address``.

    The workers write the files themselves, so the output folder must be on a file system they
    see at the same path (a shared disk, or a local cluster).
    """
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise ParameterError(
            "--dask needs dask.distributed, an optional extra: pip install 'spall[dask]'"
        ) from None
    try:
        client = Client(address, timeout="10s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise ParameterError(f"--dask {address}: cannot connect to a Dask scheduler ({exc})") from None
    futures = []
    try:
        futures = client.map(fn, tasks, pure=False)
        for batch in as_completed(futures, with_results=True).batches():
            yield [res for _fut, res in batch]
    finally:
        if futures:
            client.cancel(futures)
        client.close()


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
                _sha256(out / row["file"]) == row["sha256"]
                and _sha256(out / row["sidecar"]) == row["sidecar_sha256"]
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


def default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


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
            journal.append(good)
            for row in good:
                done[row["id"]] = row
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
            if _sha256(p) != digest:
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
