"""What every format reader shares: the raw result it hands back and the file and array checks."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from spall_core.bearing import BearingGeometry
from spall_core.errors import InputFileError, ParameterError, SignalError

#: Largest input file read (bytes). Above it the loader refuses before reading.
MAX_FILE_BYTES = 1 << 30
#: Largest record (samples): 2**27 float64 samples are 1 GiB.
MAX_SAMPLES = 1 << 27


# What a format reader hands back before the common rate/speed/bearing resolution.
@dataclass(kw_only=True)
class _Raw:
    signal: np.ndarray
    channel: str | int | None
    format: str
    fs: list[tuple[float, str]] = field(default_factory=list)  # (value, source), best first
    speed: list[tuple[float, str]] = field(default_factory=list)
    bearing: tuple[BearingGeometry, str] | None = None
    units: str | None = None
    full_scale: float | None = None
    sample_format: str = "float64"
    time_column: str | int | None = None
    info: list[str] = field(default_factory=list)


def _check_file(path: Path, *, max_bytes: int) -> int:
    try:
        st = path.stat()
    except FileNotFoundError:
        raise InputFileError("file not found", path=path) from None
    except (OSError, ValueError) as exc:  # ValueError: a NUL byte in the name
        raise InputFileError(f"cannot access file ({getattr(exc, 'strerror', None) or exc})",
                             path=repr(str(path))) from None
    if not path.is_file():
        raise InputFileError("not a regular file", path=path)
    if st.st_size == 0:
        raise InputFileError("file is empty (0 bytes)", path=path)
    if st.st_size > max_bytes:
        raise InputFileError(
            f"file is {st.st_size / 2**20:.0f} MiB, above the {max_bytes / 2**20:.0f} MiB limit; "
            "split it into shorter records (or convert to .npz)", path=path)
    if not os.access(path, os.R_OK):
        raise InputFileError("permission denied", path=path)
    return st.st_size


def _open_binary(path: Path):
    try:
        return open(path, "rb")  # closed by the caller's with-block
    except OSError as exc:
        raise InputFileError(f"cannot open file ({exc.strerror or exc})", path=path) from None


def _as_vector(arr, *, name, channel, path, what="array"):
    """A 1-D view of ``arr`` (N,), (N,1), (1,N), or one channel of a 2-D array."""
    a = np.asarray(arr)
    if a.ndim == 0 or a.size == 0:
        raise InputFileError(f"{what} {name!r} holds no samples (shape {a.shape})", path=path)
    if a.ndim == 2 and 1 in a.shape:
        a = a.reshape(-1)
    if a.ndim == 1:
        if channel not in (None, 0):
            raise ParameterError(f"channel={channel} requested but {what} {name!r} has one channel")
        return a, name
    if a.ndim != 2:
        raise InputFileError(f"{what} {name!r} has shape {a.shape}; expected a vector or "
                             "(samples, channels)", path=path)
    axis = 1 if a.shape[1] <= a.shape[0] else 0  # channels along the shorter axis
    n_ch = a.shape[axis]
    if channel is None:
        raise InputFileError(f"{what} {name!r} has {n_ch} channels (shape {a.shape}); pass "
                             f"channel=0..{n_ch - 1}", path=path)
    if not -n_ch <= channel < n_ch:
        raise ParameterError(f"channel={channel} out of range: {what} {name!r} has {n_ch} channels "
                             f"(0..{n_ch - 1})")
    return np.take(a, channel, axis=axis), f"{name}[{channel}]"


def _to_float64(a, *, path, name):
    a = np.asarray(a)
    if a.dtype.kind == "b":
        raise InputFileError(f"{name!r} holds booleans, not samples", path=path)
    if a.dtype.kind == "c":
        raise InputFileError(f"{name!r} holds complex numbers; give the real signal", path=path)
    if a.dtype.kind not in "iuf":
        raise InputFileError(f"{name!r} is not numeric (dtype {a.dtype})", path=path)
    return a.astype(np.float64), a.dtype.kind in "iu", str(a.dtype)


def _check_finite(x: np.ndarray, *, path, name) -> None:
    bad = ~np.isfinite(x)
    if bad.any():
        idx = np.flatnonzero(bad)
        raise SignalError(
            f"{path}: {name}: {idx.size} non-finite sample(s) (NaN/Inf), first at index {idx[0]} "
            f"(value {x[idx[0]]}); repair or cut the record before analysis")
