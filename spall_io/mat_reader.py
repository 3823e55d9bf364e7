"""MATLAB records (v4–v7): the CWRU and MFPT layouts, a single vector with an optional rate, or a
signal inside structs (e.g. the Paderborn bearing data set's ``<record>.Y(k).Data``, named by
``Y(k).Name``), picked by its path or its name."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np

from spall_core.bearing import get_bearing
from spall_core.errors import InputFileError
from spall_io._common import (
    _as_vector,
    _open_binary,
    _Raw,
    _to_float64,
)

# --------------------------------------------------------------------------------------------
# MAT
_CWRU_VAR = re.compile(r"^X(\d+)_(DE|FE|BA)_time$")
_CWRU_RPM = re.compile(r"^X(\d+)RPM$")
_FS_NAMES = ("fs_hz", "fs", "Fs", "FS", "sr", "sample_rate", "sampling_rate", "SampleRate", "srate")
_HDF5_MAGIC = b"\x89HDF\r\n\x1a\n"


def _mat_error(path, exc):
    return InputFileError(f"not a readable MATLAB file ({type(exc).__name__}: {str(exc)[:120]})", path=path)


def _read_mat(path: Path, *, column, channel, max_samples) -> _Raw:
    import scipy.io

    with _open_binary(path) as fh:
        head = fh.read(520)
    if b"MATLAB 7.3" in head[:116] or head[512:520] == _HDF5_MAGIC or head[:8] == _HDF5_MAGIC:
        raise InputFileError("MATLAB v7.3 (HDF5) .mat is not supported; re-save it in MATLAB with "
                             "save(name, '-v7') or export the signal to .npz/.csv", path=path)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # malformed files warn before they fail; the error says it
            listing = scipy.io.whosmat(str(path))
    except Exception as exc:  # scipy's reader raises many types on malformed bytes
        raise _mat_error(path, exc) from None
    shapes = {name: (shape, cls) for name, shape, cls in listing}
    if not shapes:
        raise InputFileError("the .mat file holds no variables", path=path)
    have = ", ".join(f"{n} {'x'.join(map(str, s))} {c}" for n, (s, c) in shapes.items())

    def load(names):
        for n in names:
            shape, _ = shapes[n]
            if int(np.prod(shape, dtype=np.int64)) > max_samples:
                raise InputFileError(f"variable {n!r} has shape {shape}, above the {max_samples}-sample "
                                     "limit; split the record", path=path)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                return scipy.io.loadmat(str(path), variable_names=list(names), squeeze_me=False,
                                        struct_as_record=False, mat_dtype=False)
        except Exception as exc:  # malformed bytes inside a variable
            raise _mat_error(path, exc) from None

    cwru = {m.group(0): m for m in map(_CWRU_VAR.match, shapes) if m}
    mfpt_names = (None, "bearing", "gs", "bearing.gs")
    if "bearing" in shapes and shapes["bearing"][1] == "struct" and column in mfpt_names:
        return _read_mfpt(path, load(["bearing"]), channel=channel, have=have)
    if cwru and (column is None or (isinstance(column, str) and (column.upper() in ("DE", "FE", "BA")
                                                                 or column in cwru))):
        return _read_cwru_mat(path, cwru, shapes, load, column=column, channel=channel, have=have)
    # generic: a named variable or the only numeric vector
    numeric = [n for n, (s, c) in shapes.items() if c not in ("struct", "cell", "char", "object",
                                                              "sparse", "function_handle")]
    vectors = [n for n in numeric if int(np.prod(shapes[n][0])) >= 2]
    nested = [n for n, (_, c) in shapes.items() if c in ("struct", "cell")]
    if column is not None and str(column) not in shapes and nested:
        return _read_nested(path, load(nested), column=str(column), channel=channel, have=have)
    if column is not None:
        name = str(column)
        if name not in shapes:
            raise InputFileError(f"variable {name!r} not in the file; it has: {have}", path=path)
    elif len(vectors) == 1:
        name = vectors[0]
    elif not vectors and nested:
        return _read_nested(path, load(nested), column=None, channel=channel, have=have)
    else:
        raise InputFileError("no CWRU (X###_DE_time) or MFPT (struct 'bearing') variables and no single "
                             f"signal vector; the file has: {have}; pick one with column=NAME", path=path)
    fs_vars = [n for n in _FS_NAMES if n in shapes and int(np.prod(shapes[n][0])) == 1]
    mat = load([name, *fs_vars[:1]])
    arr = mat.get(name)
    if not isinstance(arr, np.ndarray) or arr.dtype.kind not in "iuf":
        raise InputFileError(f"variable {name!r} is not a numeric array; the file has: {have}", path=path)
    vec, chan = _as_vector(arr, name=name, channel=channel, path=path, what="variable")
    x, _, dtype = _to_float64(vec, path=path, name=name)
    fs = []
    if fs_vars:
        v = _scalar(mat.get(fs_vars[0]))
        if v is not None:
            fs.append((v, f"variable {fs_vars[0]!r}"))
    return _Raw(signal=x, channel=chan, format="mat", fs=fs, sample_format=dtype)


#: Fields whose text names the signal beside it in a struct (Paderborn: ``Y(k).Name``).
_LABEL_FIELDS = ("Name", "name", "Label", "label", "Channel", "channel")
#: Structs and cells are searched this deep for signals.
_MAX_DEPTH = 8


def _struct_signals(mat, names):
    """Every numeric array of two or more samples inside the struct/cell variables ``names`` of a
    loaded ``mat``: ``[(path, label, array, rate)]``, ``path`` in MATLAB's notation
    (``rec.Y(3).Data``, 1-based indices of struct arrays and cells), ``label`` the text of a sibling
    name field or None, ``rate`` ``(Hz, path)`` of a sibling sampling-rate field (:data:`_FS_NAMES`)
    or of an enclosing struct's, else None."""
    found = []

    def walk(obj, path, label, rate, depth):
        if depth > _MAX_DEPTH:
            return
        if isinstance(obj, np.ndarray) and obj.dtype.kind in "iuf":
            if obj.size >= 2:
                found.append((path, label, obj, rate))
            return
        if isinstance(obj, np.ndarray) and obj.dtype == object:
            flat = obj.reshape(-1)
            for i, item in enumerate(flat):
                walk(item, f"{path}({i + 1})" if flat.size > 1 else path, label, rate, depth + 1)
            return
        fields = getattr(obj, "_fieldnames", None)
        if not fields:
            return
        texts = [np.asarray(getattr(obj, f)) for f in _LABEL_FIELDS if f in fields]
        label = next((str(t.reshape(-1)[0]) for t in texts if t.dtype.kind in "US" and t.size), label)
        for f in _FS_NAMES:
            if f in fields and (v := _scalar(getattr(obj, f))) is not None and v > 0:
                rate = (v, f"{path}.{f}")
                break
        for f in fields:
            if f not in _LABEL_FIELDS and f not in _FS_NAMES:
                walk(getattr(obj, f), f"{path}.{f}", label, rate, depth + 1)

    for n in names:
        walk(mat[n], n, None, None, 0)
    return found


def _describe(signals) -> str:
    return "; ".join(f"{p}{f' ({lab!r})' if lab else ''} {'x'.join(map(str, a.shape))}"
                     for p, lab, a, _ in signals[:12]) + (f"; … {len(signals) - 12} more" if len(signals) > 12
                                                      else "")


def _read_nested(path, mat, *, column, channel, have) -> _Raw:
    """The signal inside the file's structs or cells that ``column`` names (its path, its path without
    the variable's name, or the name field beside it), or the only one there is."""
    signals = _struct_signals(mat, [k for k in mat if not k.startswith("__")])
    if not signals:
        raise InputFileError(f"no numeric signal inside the file's structs or cells; the file has: {have}",
                             path=path)
    if column is None:
        if len(signals) > 1:
            raise InputFileError(f"several signals inside structs: {_describe(signals)}; pick one with "
                                 "column=PATH or its name", path=path)
        chosen = signals
    else:
        chosen = [s for s in signals if column in (s[0], s[0].split(".", 1)[-1], s[1])]
        if not chosen:
            raise InputFileError(f"no signal {column!r} in the file; inside its structs: "
                                 f"{_describe(signals)}", path=path)
        if len(chosen) > 1:
            raise InputFileError(f"{len(chosen)} signals match {column!r}: {_describe(chosen)}; give the "
                                 "path", path=path)
    where, label, arr, rate = chosen[0]
    vec, chan = _as_vector(arr, name=where, channel=channel, path=path, what="signal")
    x, _, dtype = _to_float64(vec, path=path, name=where)
    info = [f"signal {where}" + (f" ({label})" if label else "") + " inside the file's structs"]
    fs = [] if rate is None else [(rate[0], f"field {rate[1]}")]
    return _Raw(signal=x, channel=chan, format="mat", fs=fs, sample_format=dtype, info=info)


def _scalar(v):
    try:
        a = np.asarray(v, dtype=np.float64)
    except (TypeError, ValueError):
        return None
    return float(a.reshape(-1)[0]) if a.size == 1 else None


def _read_cwru_mat(path, cwru, shapes, load, *, column, channel, have) -> _Raw:
    sensor = "DE"
    if isinstance(column, str) and column in cwru:
        name = column
        sensor = cwru[name].group(2)
        number = cwru[name].group(1)
    else:
        if isinstance(column, str):
            sensor = column.upper()
        names = [n for n, m in cwru.items() if m.group(2) == sensor]
        if not names:
            raise InputFileError(f"no CWRU {sensor} channel (X###_{sensor}_time); the file has: {have}",
                                 path=path)
        if len(names) > 1:  # some CWRU files carry a second record's variables; prefer the one with RPM
            with_rpm = [n for n in names if f"X{cwru[n].group(1)}RPM" in shapes]
            names = with_rpm if len(with_rpm) == 1 else names
        if len(names) > 1:
            raise InputFileError(f"several CWRU {sensor} records {sorted(names)}; pick one with "
                                 "column=NAME", path=path)
        name = names[0]
        number = cwru[name].group(1)
    rpm_name = f"X{number}RPM"
    wanted = [name] + ([rpm_name] if rpm_name in shapes else [])
    mat = load(wanted)
    vec, chan = _as_vector(mat[name], name=name, channel=channel, path=path, what="variable")
    x, _, dtype = _to_float64(vec, path=path, name=name)
    speed = []
    info = [f"CWRU layout: record {number}, {sensor} accelerometer"]
    if rpm_name in mat:
        rpm = _scalar(mat[rpm_name])
        if rpm is not None:
            speed.append((rpm / 60.0, f"{rpm_name} = {rpm:g} rpm"))
    fs = []
    rate = _cwru_rate_from_path(path)
    if rate is not None:
        fs.append((rate[0], rate[1]))
        info.append(f"CWRU rate {rate[0]:g} Hz inferred from {rate[1]} (CWRU .mat files do not store it)")
    g = get_bearing("6205")
    info.append("CWRU drive-end bearing SKF 6205 assumed "
                "(fan-end faults are on a 6203: pass bearing=PATH.json)")
    return _Raw(signal=x, channel=chan, format="mat", fs=fs, speed=speed,
                bearing=(g, "CWRU layout"), units=None, sample_format=dtype, info=info)


def _cwru_rate_from_path(path: Path):
    """12/48 kHz from a CWRU file or folder name (``*_DE12``, ``12k``, ``48kHz_DE_data``), else None."""
    m = re.search(r"_(?:DE|FE)(12|48)$", path.stem)
    if m:
        return float(m.group(1)) * 1000.0, f"file name {path.name}"
    for part in reversed(path.parent.parts[-3:]):
        m = re.match(r"^(12|48)\s*k(?:hz)?(?:$|[\s_-])", part, flags=re.IGNORECASE)
        if m:
            return float(m.group(1)) * 1000.0, f"folder name {part!r}"
    return None


def _read_mfpt(path, mat, *, channel, have) -> _Raw:
    s = mat["bearing"]
    s = s.reshape(-1)[0] if isinstance(s, np.ndarray) and s.dtype == object and s.size == 1 else s
    fields = getattr(s, "_fieldnames", None)
    if not fields or "gs" not in fields:
        raise InputFileError(f"struct 'bearing' has no 'gs' signal (fields: {fields}); the file has: {have}",
                             path=path)
    gs = s.gs
    if not isinstance(gs, np.ndarray) or gs.dtype.kind not in "iuf":
        raise InputFileError("bearing.gs is not a numeric array", path=path)
    vec, _ = _as_vector(gs, name="bearing.gs", channel=channel, path=path, what="variable")
    x, _, dtype = _to_float64(vec, path=path, name="bearing.gs")
    fs, speed = [], []
    info = ["MFPT layout: struct 'bearing' (gs in g)"]
    if "sr" in fields and (v := _scalar(s.sr)) is not None:
        fs.append((v, "MFPT bearing.sr"))
    if "rate" in fields and (v := _scalar(s.rate)) is not None:
        speed.append((v, "MFPT bearing.rate"))
    if "load" in fields:
        load = s.load
        text = str(np.asarray(load).reshape(-1)[0]) if np.asarray(load).size else ""
        info.append(f"MFPT load {text} lb")
    return _Raw(signal=x, channel="bearing.gs", format="mat", fs=fs, speed=speed,
                bearing=(get_bearing("mfpt"), "MFPT layout"), units="g", sample_format=dtype, info=info)
