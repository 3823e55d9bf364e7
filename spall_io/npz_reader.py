"""NumPy ``.npz`` records: a key chosen or inferred; CWRU file names give speed and rate."""

from __future__ import annotations

import re
import zipfile
from pathlib import Path

import numpy as np

from spall_core.bearing import get_bearing
from spall_core.errors import InputFileError
from spall_io._common import (
    _as_vector,
    _Raw,
    _to_float64,
)

# --------------------------------------------------------------------------------------------
# NPZ
_CWRU_NPZ = re.compile(r"^(\d{3,4})_(.+)_(DE|FE)(12|48)$")
_CWRU_NORMAL = re.compile(r"^(\d{3,4})_Normal$", flags=re.IGNORECASE)
_SPEED_HZ_NAMES = ("shaft_speed_hz", "shaft_hz")
_RPM_NAMES = ("rpm", "RPM")


def _npz_shapes(path: Path):
    """{key: (shape, dtype)} from the npy headers, without reading the arrays."""
    import numpy.lib.format as npf

    out = {}
    with zipfile.ZipFile(path) as zf:
        for member in zf.namelist():
            if not member.endswith(".npy"):
                continue
            with zf.open(member) as fh:
                version = npf.read_magic(fh)
                if version == (1, 0):
                    shape, _, dtype = npf.read_array_header_1_0(fh)
                else:
                    shape, _, dtype = npf.read_array_header_2_0(fh)
            out[member[:-4]] = (shape, dtype)
    return out


def _read_npz(path: Path, *, column, channel, max_samples) -> _Raw:
    try:
        shapes = _npz_shapes(path)
    except Exception as exc:  # zipfile/npy header parsing raises many types on malformed bytes
        raise InputFileError(f"not a readable .npz file ({type(exc).__name__}: {str(exc)[:120]})",
                             path=path) from None
    if not shapes:
        raise InputFileError("the .npz file holds no arrays", path=path)
    have = ", ".join(f"{k} {v[0]} {v[1]}" for k, v in shapes.items())

    def size(k):
        return int(np.prod(shapes[k][0], dtype=np.int64))

    vectors = [k for k in shapes if shapes[k][1].kind in "iuf" and size(k) >= 2]
    if column is not None:
        key = str(column)
        if key not in shapes:
            raise InputFileError(f"key {key!r} not in the file; it has: {have}", path=path)
    elif len(vectors) == 1:
        key = vectors[0]
    elif "DE" in shapes:
        key = "DE"
    elif "acceleration_m_s2" in shapes:
        key = "acceleration_m_s2"
    else:
        raise InputFileError(f"cannot tell which array is the signal; it has: {have}; pick one with "
                             "column=KEY", path=path)
    if size(key) > max_samples:
        raise InputFileError(f"array {key!r} has shape {shapes[key][0]}, above the {max_samples}-sample "
                             "limit; split the record", path=path)
    scalars = {k for k in shapes if size(k) == 1 and shapes[k][1].kind in "iuf"}
    try:
        with np.load(path, allow_pickle=False) as npz:
            arr = npz[key]
            extras = {k: float(npz[k].reshape(-1)[0]) for k in scalars}
    except Exception as exc:  # corrupt member data, CRC errors, object arrays
        raise InputFileError(f"cannot read array {key!r} ({type(exc).__name__}: {str(exc)[:120]})",
                             path=path) from None
    vec, chan = _as_vector(arr, name=key, channel=channel, path=path, what="array")
    x, _, dtype = _to_float64(vec, path=path, name=key)
    fs, speed, info = [], [], []
    bearing = None
    for k in ("fs_hz", "fs", "sr", "sample_rate", "sampling_rate"):
        if k in extras:
            fs.append((extras[k], f"npz key {k!r}"))
            break
    for k in _SPEED_HZ_NAMES:
        if k in extras:
            speed.append((extras[k], f"npz key {k!r}"))
            break
    else:
        for k in _RPM_NAMES:
            if k in extras:
                speed.append((extras[k] / 60.0, f"npz key {k!r} = {extras[k]:g} rpm"))
                break
    looks_cwru = bool({"DE", "FE", "BA"} & set(shapes))
    m = _CWRU_NPZ.match(path.stem)
    normal = _CWRU_NORMAL.match(path.stem)
    if looks_cwru and (m or normal):
        rpm = float((m or normal).group(1))
        rate = float(m.group(4)) * 1000.0 if m else 48000.0
        src = f"CWRU file name {path.name}"
        fs.append((rate, src + ("" if m else " (CWRU normal baselines are 48 kHz)")))
        speed.append((rpm / 60.0, f"{src} (nominal {rpm:g} rpm)"))
        info.append(f"CWRU npz: rate {rate:g} Hz and nominal speed {rpm:g} rpm taken from the file name")
        if m is None or m.group(3) == "DE":
            bearing = (get_bearing("6205"), "CWRU layout (drive-end SKF 6205)")
        else:
            info.append("CWRU fan-end fault (6203 bearing): pass bearing=PATH.json")
    return _Raw(signal=x, channel=chan, format="npz", fs=fs, speed=speed, bearing=bearing,
                units="m/s^2" if key == "acceleration_m_s2" else None, sample_format=dtype, info=info)
