"""The sidecar of a simulated record: its schema version, what is written and how it is read back.

One contract, one home. :func:`sidecar_labels` is what ``spall simulate`` / ``spall generate``
write beside each data file (the ``signal`` entry naming the data file is added by
:func:`spall_io.records.write_record`); :func:`parse_sidecar` and the helpers below are what
:func:`spall_io.reading.load_recording` checks when it reads one back.

Schema version 1 (JSON object): ``schema_version``, ``spall_version``, ``fs_hz``, ``n_samples``,
``rpm``, ``shaft_speed_hz``, ``bearing`` (geometry, SI keys), ``width_mm``/``width_m``, ``depth_m``,
defect position and angle, ``t_ab_s``, ``bpfo_hz``, ``cage_speed_rad_s``, ``n_passages``,
``entries_s``/``exits_s``/``ball_index``/``slip_offsets_rad`` (the ground truth per passage), noise,
slip, drift, seed, resonance, load, oversampling, anti-alias filter, the model parameters, and
``signal`` = ``{file, format, column, units}``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from simulator import acquisition
from spall_core import __version__
from spall_core.errors import InputFileError

__all__ = ["SCHEMA_VERSION", "parse_sidecar", "sidecar_labels", "sidecar_path"]

#: Version of the sidecar schema written and the only one read.
SCHEMA_VERSION = 1


def sidecar_path(path) -> Path:
    """The JSON sidecar of a data file (same folder and stem, ``.json``)."""
    return Path(path).with_suffix(".json")


def sidecar_labels(rec) -> dict:
    """JSON-ready labels of a :class:`~simulator.model.SimulatedRecord` (schema :data:`SCHEMA_VERSION`)."""
    return {
        "schema_version": SCHEMA_VERSION,
        "spall_version": __version__,
        "fs_hz": rec.fs_hz,
        "n_samples": rec.n_samples,
        "rpm": rec.rpm,
        "shaft_speed_hz": rec.shaft_speed_hz,
        "bearing": rec.bearing.to_dict(),
        # the truth in words: a width-0 record is a healthy bearing (varying compliance only)
        "condition": "healthy" if rec.width_m == 0 else "outer_race_spall",
        "width_mm": round(rec.width_m * 1e3, 12),
        "width_m": rec.width_m,
        "depth_m": rec.depth_m,
        "defect_position_rad": rec.defect_position_rad,
        "defect_angle_rad": rec.defect_angle_rad,
        "t_ab_s": rec.t_ab_s,
        "bpfo_hz": rec.bpfo_hz,
        "cage_speed_rad_s": rec.cage_speed_rad_s,
        "n_passages": rec.n_passages,
        "entries_s": rec.entries_s.tolist(),
        "exits_s": rec.exits_s.tolist(),
        "ball_index": rec.ball_index.tolist(),
        "slip_offsets_rad": rec.slip_offsets_rad.tolist(),
        "snr_db": rec.snr_db,
        "noise_sigma_m_s2": rec.noise_sigma,
        "slip": rec.slip,
        "speed_drift": rec.speed_drift,
        "seed": _seed_to_json(rec.seed),
        "resonance_hz": rec.params.resonance_hz,
        "load_n": rec.params.load_n,
        # the contact law's onset width (simulator.contact.contact_force_n): 0 = the paper's dry Hertz
        "contact_film_m": getattr(rec, "contact_film_m", 0.0),
        "oversample": rec.oversample,
        "internal_rate_hz": rec.oversample * rec.fs_hz,
        "settle_s": rec.settle_s,
        "model_time_of_first_sample_s": rec.model_time_of_first_sample_s,
        "antialias": None
        if rec.oversample == 1
        else {
            "type": "linear-phase Kaiser FIR, delay-compensated (zero-phase)",
            "pass_edge_hz": acquisition.PASS_EDGE * rec.fs_hz,
            "stop_edge_hz": acquisition.STOP_EDGE * rec.fs_hz,
            "stop_attenuation_db": acquisition.STOP_ATTENUATION_DB,
        },
        "model": rec.params.to_dict(),
        # the realistic path's labels (simulator.realistic); absent on the paper's path
        **(getattr(rec, "extra_labels", None) or {}),
    }


def _seed_to_json(seed):
    if seed is None or isinstance(seed, int | np.integer):
        return None if seed is None else int(seed)
    if isinstance(seed, np.random.SeedSequence):
        return {"entropy": seed.entropy, "spawn_key": list(seed.spawn_key)}
    return repr(seed)


def parse_sidecar(raw: bytes, path, *, required: bool):
    """The sidecar mapping read from the bytes of ``path``, or None if it is not a sidecar.

    None is returned only when not ``required`` (a JSON file that is not ours); otherwise every
    problem is an :class:`~spall_core.errors.InputFileError` naming ``path``.
    """
    try:
        data = json.loads(raw.decode("utf-8-sig"))
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        if not required:
            return None
        msg = exc.__class__.__name__ if isinstance(exc, RecursionError) else str(exc)
        raise InputFileError(f"not a readable JSON sidecar ({msg})", path=path) from None
    if not isinstance(data, dict) or "schema_version" not in data:
        if not required:
            return None
        raise InputFileError("not a spall sidecar (a JSON object with 'schema_version' and 'signal'); "
                             "pass the data file instead", path=path)
    if data["schema_version"] != SCHEMA_VERSION:
        raise InputFileError(f"sidecar schema_version {data['schema_version']!r} is not supported "
                             f"(this spall reads version {SCHEMA_VERSION})", path=path)
    return data


def sidecar_data_path(path: Path, sidecar: dict) -> Path:
    """The data file a sidecar names (``signal.file``, relative to the sidecar's folder)."""
    sig = sidecar.get("signal")
    name = sig.get("file") if isinstance(sig, dict) else None
    if not isinstance(name, str) or not name:
        raise InputFileError("sidecar has no 'signal': {'file': ...} naming its data file", path=path)
    return path.parent / name


def sidecar_column(sidecar: dict, fmt: str):
    """The column/key of the data file the sidecar names (CSV and NPZ only), or None."""
    sig = sidecar.get("signal")
    if isinstance(sig, dict) and isinstance(sig.get("column"), str) and fmt in ("csv", "npz"):
        return sig["column"]
    return None


def sidecar_number(sidecar, key, path):
    """A finite-or-not float value of the sidecar, None if absent; a non-number is an error."""
    value = sidecar.get(key)
    if value is None:
        return None
    try:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise TypeError
        return float(value)
    except (TypeError, OverflowError):
        raise InputFileError(f"sidecar {key}={str(value)[:40]!r} is not a usable number", path=path) from None
