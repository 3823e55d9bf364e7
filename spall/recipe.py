"""Dataset recipes: parsing and checking a recipe against the parameter table
(:mod:`spall.recipe_parameters`), expansion and seeding.

A *recipe* (TOML) declares fixed values, grid axes and random draws over the simulator's
parameters; :func:`load_recipe` checks it completely (unknown keys, ranges, impossible
combinations) before any work starts. :func:`expand_recipe` turns it into one
:class:`RecordSpec` per record; :func:`simulate_kwargs` into the simulator's arguments.

Seeding
-------
One ``numpy.random.SeedSequence(master_seed)`` per recipe. Record ``i`` uses its spawned child
``SeedSequence(master_seed, spawn_key=(i,))`` (identical to ``SeedSequence(master_seed).spawn(n)[i]``):
the child's own child ``spawn_key=(i, 0)`` draws the record's random parameters, and the 64-bit
integer ``child.generate_state(1, uint64)[0]`` is the simulator seed. Record ``i`` therefore depends
only on the recipe and ``i``, never on the number of workers or on the order of completion, and
``spall simulate --seed <seed>`` with the record's parameters reproduces it alone.
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import itertools
import json
import logging
import math
import tomllib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from spall.recipe_parameters import _LATER_KEYS, _PARAM_ORDER, PARAMETERS, _Param
from spall_core.bearing import BearingGeometry, get_bearing, width_to_t_ab
from spall_core.errors import InputFileError, ParameterError, RecipeError

__all__ = [
    "FORMATS",
    "PARAMETERS",
    "Recipe",
    "RecordSpec",
    "expand_recipe",
    "load_recipe",
    "parse_recipe",
    "record_seed",
    "simulate_kwargs",
    "simulate_kwargs_from_row",
]

logger = logging.getLogger(__name__)

FORMATS = ("npz", "csv", "wav")
MAX_RECORDS = 1_000_000
#: internal samples per record above which the integrator's time and memory are unreasonable
MAX_INTERNAL_SAMPLES = 50_000_000
#: Version of the dataset layout (recipe fingerprint, manifest.json) written and read.
SCHEMA_VERSION = 1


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
                if not (n in _LATER_KEYS and a.kind == "fixed" and a.values[0] == PARAMETERS[n].default)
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
        "fs": float(params["fs_hz"]),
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
        "film_m": 0.0 if int(params.get("dry_contact", 0)) else None,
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
        if name in _LATER_KEYS and name not in row:  # a manifest from before these keys
            # before dry_contact, the paper's path had the dry law (the realistic path the film)
            old_dry = name == "dry_contact" and not int(row.get("realistic", 0))
            params[name] = 1 if old_dry else p.default
            continue
        raw = row[name]
        params[name] = raw if p.kind == "bearing" else (int(raw) if p.kind == "int" else float(raw))
    bearing = None
    if dataset_dir is not None:
        side = json.loads((Path(dataset_dir) / row["sidecar"]).read_text(encoding="utf-8"))
        bearing = BearingGeometry.from_dict(side["bearing"])
    return simulate_kwargs(params, seed=int(row["seed"]), bearing=bearing)
