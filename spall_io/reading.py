"""Loading measured vibration records: CSV, WAV, MATLAB ``.mat``, NumPy ``.npz`` and spall sidecars.

:func:`load_recording` turns a file into a :class:`Recording`: one channel as read-only float64,
the sampling rate, and — when the file states them — the shaft speed, the bearing and the labels of
a simulated record. Every decision the loader takes (where fs came from, which channel, units,
scale) is written to ``Recording.info`` so the report can show it.

Rules
-----
* A value the file states (WAV header rate, time column, CWRU ``X###RPM``, MFPT ``sr``/``rate``,
  a CWRU npz file name, a spall sidecar) is used when the caller gives none; a given value that
  differs from it by more than 1 % (:data:`AGREEMENT_RTOL`) is an :class:`~spall_core.errors.InputFileError`
  naming both values.
* No rate anywhere is an error telling the caller to pass ``fs_hz``. A missing shaft speed is not an
  error here (``shaft_speed_hz=None``); :mod:`diagnostics.validation` decides whether the analysis
  needs it.
* Channel and column indices are 0-based (``column=-1`` is the last column).
* Size limits: files above :data:`MAX_FILE_BYTES` (1 GiB) and records above :data:`MAX_SAMPLES`
  (2**27 samples, 1 GiB as float64) are refused before anything large is read; CSV text is parsed
  in chunks, so memory stays near the size of the output array.
* Only :class:`~spall_core.errors.InputFileError`, :class:`~spall_core.errors.SignalError` and
  :class:`~spall_core.errors.ParameterError` leave this module.

File layouts
------------
CSV
    Optional single header line, delimiter detected among comma, semicolon, tab and whitespace,
    decimal commas accepted with ``;``/tab/whitespace delimiters, ``#`` comment lines skipped. A time
    column is found by name (``time``, ``t``, ``time_s``, ``time_ms``, ``seconds`` ...) or, for the
    first column, by being strictly increasing and uniform with a step below 1 s.
WAV
    RIFF/WAVE, PCM 8/16/24/32-bit (normalised to full scale ±1, physical units unknown) and IEEE
    float 32/64-bit (values as stored), plain or WAVE_FORMAT_EXTENSIBLE.
MAT (v4–v7; v7.3/HDF5 is refused with the fix)
    CWRU: ``X###_DE_time`` (default), ``X###_FE_time``, ``X###_BA_time`` (``column="FE"`` or the
    full name), ``X###RPM`` → shaft speed; bearing SKF 6205. MFPT: struct ``bearing`` with ``gs``
    (g), ``sr`` (Hz), ``rate`` (shaft Hz), ``load``; bearing ``mfpt``. Otherwise a single numeric
    vector, or the one ``column`` names, with an optional scalar ``fs``/``sr``/``fs_hz``.
NPZ
    ``column`` picks the key; default: the only vector, else ``DE`` (CWRU), else
    ``acceleration_m_s2`` (simulator). Scalars ``fs_hz``/``fs``/``sr`` give the rate. CWRU names
    ``<rpm>_<label>_DE12.npz`` / ``_DE48`` give the nominal speed and 12/48 kHz; ``<rpm>_Normal.npz``
    is CWRU's 48 kHz baseline.
Sidecar JSON (``schema_version``; schema in :mod:`spall_io.sidecar`)
    Beside a data file with the same stem, or passed itself (it names its data file): fs, shaft
    speed, bearing geometry, units and the truth labels are taken from it.
"""

from __future__ import annotations

import codecs
import itertools
import logging
import math
import os
import re
import warnings
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from spall_core.bearing import BearingGeometry, get_bearing
from spall_core.errors import InputFileError, ParameterError, SignalError, SpallError
from spall_io.sidecar import parse_sidecar, sidecar_column, sidecar_data_path, sidecar_number

__all__ = [
    "AGREEMENT_RTOL",
    "FORMATS",
    "MAX_FILE_BYTES",
    "MAX_SAMPLES",
    "Recording",
    "load_recording",
]

logger = logging.getLogger(__name__)

#: Largest input file read (bytes). Above it the loader refuses before reading.
MAX_FILE_BYTES = 1 << 30
#: Largest record (samples): 2**27 float64 samples are 1 GiB.
MAX_SAMPLES = 1 << 27
#: A given fs or shaft speed may differ from the file's own by at most this fraction.
AGREEMENT_RTOL = 0.01
#: Formats by file extension.
FORMATS = {".csv": "csv", ".txt": "csv", ".tsv": "csv", ".dat": "csv", ".wav": "wav", ".mat": "mat",
           ".npz": "npz", ".json": "sidecar"}

_CSV_CHUNK_LINES = 1 << 16
_SNIFF_LINES = 50


@dataclass(frozen=True, kw_only=True)
class Recording:
    """One channel of a vibration record as loaded from a file.

    Attributes
    ----------
    signal : ndarray of float64, shape (n_samples,), read-only
        The samples, in ``units`` when known (PCM WAV: fraction of full scale).
    fs_hz : float > 0
        Sampling rate, Hz.
    shaft_speed_hz : float > 0 or None
        Shaft speed, Hz, from the caller or the file; None when neither states it.
    bearing : BearingGeometry or None
        From the caller, else implied by the file (CWRU → 6205, MFPT → mfpt, sidecar → its geometry).
    path : str
        The data file read (for a sidecar passed directly: the data file it names).
    format : str
        ``"csv"``, ``"wav"``, ``"mat"`` or ``"npz"``.
    channel : str or int or None
        Column name/index, WAV channel, npz key or mat variable that was read.
    units : str or None
        Physical units of ``signal`` when the file states them (``"m/s^2"``, ``"g"``).
    n_samples : int
    truth : dict or None
        The spall sidecar (simulated records' labels), when present.
    info : tuple of str
        What the loader found and decided, one line each.
    fs_source, speed_source, bearing_source : str or None
        Where each value came from (``"given"``, ``"time column"``, ``"WAV header"``, ...).
    time_column : str or int or None
        The CSV time column used for fs, if any.
    scale_known : bool
        True when the amplitudes are in stated physical units.
    integer_counts : bool
        True when the stored samples are integers (ADC counts) with no scale to physical units.
    full_scale : float or None
        Converter limit in the units of ``signal`` when known (1.0 for PCM WAV).
    sample_format : str
        Storage type in the file (``"float64"``, ``"pcm16"``, ``"text"`` ...).
    """

    signal: np.ndarray
    fs_hz: float
    shaft_speed_hz: float | None
    bearing: BearingGeometry | None
    path: str
    format: str
    channel: str | int | None
    units: str | None
    n_samples: int
    truth: dict | None = None
    info: tuple[str, ...] = ()
    fs_source: str = "given"
    speed_source: str | None = None
    bearing_source: str | None = None
    time_column: str | int | None = None
    scale_known: bool = False
    integer_counts: bool = False
    full_scale: float | None = None
    sample_format: str = "float64"

    @property
    def duration_s(self) -> float:
        """Record length, s."""
        return self.n_samples / self.fs_hz

    def to_dict(self) -> dict:
        """JSON-ready summary (everything but the samples and the truth labels)."""
        return {
            "path": self.path,
            "format": self.format,
            "fs_hz": self.fs_hz,
            "n_samples": self.n_samples,
            "duration_s": self.duration_s,
            "shaft_speed_hz": self.shaft_speed_hz,
            "bearing": None if self.bearing is None else self.bearing.to_dict(),
            "channel": self.channel,
            "units": self.units,
            "fs_source": self.fs_source,
            "speed_source": self.speed_source,
            "bearing_source": self.bearing_source,
            "time_column": self.time_column,
            "scale_known": self.scale_known,
            "integer_counts": self.integer_counts,
            "full_scale": self.full_scale,
            "sample_format": self.sample_format,
            "has_truth": self.truth is not None,
            "info": list(self.info),
        }


# --------------------------------------------------------------------------------------------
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


def load_recording(
    path,
    *,
    fs_hz: float | None = None,
    shaft_speed_hz: float | None = None,
    column: str | int | None = None,
    channel: int | None = None,
    bearing=None,
    max_samples: int = MAX_SAMPLES,
    max_bytes: int = MAX_FILE_BYTES,
) -> Recording:
    """Load one channel of a vibration record from a CSV, WAV, MAT or NPZ file (or a spall sidecar).

    Parameters
    ----------
    path : str or os.PathLike
        The data file; its extension picks the format (``.csv``/``.txt``/``.tsv``/``.dat``,
        ``.wav``, ``.mat``, ``.npz``, or a ``.json`` sidecar that names its data file).
    fs_hz : float > 0, optional
        Sampling rate, Hz. Required when the file does not state one; must agree within 1 % with
        the file's own rate when it does.
    shaft_speed_hz : float > 0, optional
        Shaft speed, Hz; must agree within 1 % with the file's own when it states one.
    column : str or int, optional
        CSV column (header name or 0-based index), npz key or mat variable (for CWRU also
        ``"DE"``/``"FE"``/``"BA"``).
    channel : int >= 0, optional
        Channel of a multi-channel WAV or of a 2-D array; for CSV an alias of an index ``column``.
    bearing : str or BearingGeometry or path, optional
        Overrides the bearing the file implies.
    max_samples, max_bytes : int
        Refuse records longer / files larger than this (defaults :data:`MAX_SAMPLES`,
        :data:`MAX_FILE_BYTES`).

    Returns
    -------
    Recording

    Raises
    ------
    InputFileError
        The file is missing, unreadable, malformed, too large, or disagrees with a given value.
    SignalError
        The samples hold NaN or Inf.
    ParameterError
        A given fs, speed, column, channel or bearing is invalid.
    """
    fs_hz = _check_positive("fs_hz", fs_hz)
    shaft_speed_hz = _check_positive("shaft_speed_hz", shaft_speed_hz)
    if channel is not None and (isinstance(channel, bool) or not isinstance(channel, int | np.integer)):
        raise ParameterError(f"channel={channel!r} must be a 0-based integer index")
    if column is not None and (isinstance(column, bool) or not isinstance(column, str | int | np.integer)):
        raise ParameterError(f"column={column!r} must be a name or a 0-based integer index")
    user_bearing = None if bearing is None else get_bearing(bearing)

    if not isinstance(path, str | os.PathLike):
        raise ParameterError(f"path={path!r} must be a file name")
    path = Path(path)
    sidecar, sidecar_path = None, None
    fmt = _format_of(path)
    if fmt == "sidecar":
        sidecar, sidecar_path = _read_sidecar(path, required=True, max_bytes=max_bytes), path
        path = sidecar_data_path(path, sidecar)
        fmt = _format_of(path)
        if fmt == "sidecar":
            raise InputFileError("a sidecar's signal file must be a data file, not another .json", path=path)
    _check_file(path, max_bytes=max_bytes)
    sidecar_info = []
    if sidecar is None:
        beside = path.with_suffix(".json")
        if beside.is_file():
            sidecar, sidecar_path = _read_sidecar(beside, required=False, max_bytes=max_bytes), beside
            if sidecar is None:
                sidecar_info.append(f"{beside.name} beside the data is not a spall sidecar; ignored")
    if sidecar is not None and column is None and channel is None:
        column = sidecar_column(sidecar, fmt)

    reader = {"csv": _read_csv, "wav": _read_wav, "mat": _read_mat, "npz": _read_npz}[fmt]
    try:
        raw = reader(path, column=column, channel=channel, max_samples=max_samples)
    except SpallError:
        raise
    except MemoryError:
        raise InputFileError("not enough memory to read this file; split it or pass a shorter record",
                             path=path) from None
    raw.info[:0] = sidecar_info
    if sidecar is not None:
        _apply_sidecar(raw, sidecar, sidecar_path, path)
    return _finish(raw, path, fs_hz=fs_hz, shaft_speed_hz=shaft_speed_hz, user_bearing=user_bearing,
                   truth=sidecar)


# --------------------------------------------------------------------------------------------
# common helpers
def _check_positive(name, value):
    if value is None:
        return None
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name}={value!r} must be a positive number") from None
    if not (math.isfinite(v) and v > 0):
        fix = {"fs_hz": "the sampling rate (fs_hz=HZ)",
               "shaft_speed_hz": "the running shaft's speed (shaft_speed_hz=HZ); a stopped or "
                                 "reversed shaft gives no fault frequency"}.get(name, "a positive value")
        raise ParameterError(f"{name}={value!r} must be a positive finite number: give {fix}")
    return v


def _format_of(path: Path) -> str:
    fmt = FORMATS.get(path.suffix.lower())
    if fmt is None:
        raise InputFileError(
            f"unknown file type {path.suffix or '(no extension)'!r}; spall reads "
            + ", ".join(sorted(FORMATS)), path=path)
    return fmt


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


def _agree(a: float, b: float) -> bool:
    return abs(a - b) <= AGREEMENT_RTOL * max(abs(a), abs(b))


def _finish(raw: _Raw, path: Path, *, fs_hz, shaft_speed_hz, user_bearing, truth) -> Recording:
    info = list(raw.info)
    x = np.ascontiguousarray(raw.signal, dtype=np.float64)
    if x is raw.signal:
        x = x.copy()
    n = int(x.size)
    if n == 0:
        raise InputFileError("no samples in the file", path=path)
    _check_finite(x, path=path, name=str(raw.channel))

    # sampling rate
    file_fs = [(float(v), src) for v, src in raw.fs if v is not None]
    for v, src in file_fs:
        if not (math.isfinite(v) and v > 0):
            raise InputFileError(f"the file states an impossible sampling rate {v!r} Hz ({src}); "
                                 "pass fs_hz to override after fixing the file", path=path)
    for (v1, s1), (v2, s2) in itertools.pairwise(file_fs):
        if not _agree(v1, v2):
            raise InputFileError(f"the file's rates disagree: {v1:g} Hz ({s1}) vs {v2:g} Hz ({s2})",
                                 path=path)
    if fs_hz is not None:
        for v, src in file_fs:
            if not _agree(fs_hz, v):
                raise InputFileError(
                    f"given fs {fs_hz:g} Hz disagrees with {v:g} Hz from {src} by "
                    f"{abs(fs_hz - v) / v:.1%} (> {AGREEMENT_RTOL:.0%}); drop fs_hz or fix it", path=path)
        fs, fs_source = fs_hz, "given"
        extra = f" (file: {file_fs[0][0]:g} Hz from {file_fs[0][1]}, agrees)" if file_fs else ""
        info.append(f"fs = {fs:g} Hz as given{extra}")
    elif file_fs:
        fs, fs_source = file_fs[0]
        info.append(f"fs = {fs:g} Hz from {fs_source}")
    else:
        raise InputFileError("the file does not state its sampling rate; pass fs_hz=HZ",
                             path=path)

    # shaft speed: a non-positive file value is dropped (with a note), not fatal
    file_speed = []
    for v, src in raw.speed:
        if v is None:
            continue
        if math.isfinite(v) and v > 0:
            file_speed.append((float(v), src))
        else:
            info.append(f"ignored the file's shaft speed {v!r} Hz ({src}): not a positive number")
    if shaft_speed_hz is not None:
        for v, src in file_speed:
            if not _agree(shaft_speed_hz, v):
                raise InputFileError(
                    f"given shaft speed {shaft_speed_hz:g} Hz ({shaft_speed_hz * 60:g} rpm) disagrees with "
                    f"{v:g} Hz ({v * 60:g} rpm) from {src} by {abs(shaft_speed_hz - v) / v:.1%} "
                    f"(> {AGREEMENT_RTOL:.0%}); drop shaft_speed_hz or fix it", path=path)
        speed, speed_source = shaft_speed_hz, "given"
        info.append(f"shaft speed = {speed:g} Hz ({speed * 60:g} rpm) as given")
    elif file_speed:
        speed, speed_source = file_speed[0]
        info.append(f"shaft speed = {speed:g} Hz ({speed * 60:g} rpm) from {speed_source}")
    else:
        speed, speed_source = None, None
        info.append("shaft speed not stated by the file; pass shaft_speed_hz=HZ")

    # bearing
    if user_bearing is not None:
        geometry, bearing_source = user_bearing, "given"
        if raw.bearing is not None and raw.bearing[0] != user_bearing:
            info.append(f"the file implies bearing {raw.bearing[0].name} ({raw.bearing[1]}); "
                        f"using the given {user_bearing.name}")
    elif raw.bearing is not None:
        geometry, bearing_source = raw.bearing
        info.append(f"bearing {geometry.name} from {bearing_source}")
    else:
        geometry, bearing_source = None, None

    integer_counts = raw.sample_format.startswith(("int", "uint")) or (
        raw.sample_format == "text" and raw.units is None and bool(np.all(x == np.round(x))))
    units = raw.units
    if integer_counts and units is None:
        info.append("samples are integer counts with no scale: amplitudes are in counts "
                    "(timing is unaffected)")
    elif units is None and raw.full_scale is None:
        info.append("units not stated by the file")
    elif units is not None:
        info.append(f"units: {units}")
    info.insert(0, f"read {n} samples ({n / fs:.4g} s) of {raw.channel!r} from {raw.format.upper()} "
                   f"{path.name}")
    for line in info:
        logger.info("%s: %s", path.name, line)
    x.setflags(write=False)
    return Recording(
        signal=x, fs_hz=float(fs), shaft_speed_hz=speed, bearing=geometry, path=str(path),
        format=raw.format, channel=raw.channel, units=units, n_samples=n, truth=truth,
        info=tuple(info), fs_source=fs_source, speed_source=speed_source,
        bearing_source=bearing_source, time_column=raw.time_column, scale_known=units is not None,
        integer_counts=integer_counts, full_scale=raw.full_scale, sample_format=raw.sample_format)


# --------------------------------------------------------------------------------------------
# sidecar
def _read_sidecar(path: Path, *, required: bool, max_bytes: int):
    """The sidecar mapping, or None (only when not ``required``) if ``path`` is not a sidecar."""
    _check_file(path, max_bytes=min(max_bytes, 64 << 20))
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise InputFileError(f"cannot read ({exc.strerror or exc})", path=path) from None
    return parse_sidecar(raw, path, required=required)


def _apply_sidecar(raw: _Raw, sidecar: dict, spath: Path, data_path: Path) -> None:
    fs = sidecar_number(sidecar, "fs_hz", spath)
    if fs is not None:
        raw.fs.insert(0, (fs, f"sidecar {spath.name}"))
    speed = sidecar_number(sidecar, "shaft_speed_hz", spath)
    if speed is None:
        rpm = sidecar_number(sidecar, "rpm", spath)
        speed = None if rpm is None else rpm / 60.0
    if speed is not None:
        raw.speed.insert(0, (speed, f"sidecar {spath.name}"))
    geometry = sidecar.get("bearing")
    if geometry is not None:
        try:
            if isinstance(geometry, dict):
                g = BearingGeometry.from_dict(geometry)
            elif isinstance(geometry, str):
                g = get_bearing(geometry)
            else:
                raise ParameterError(f"bearing {geometry!r} is neither a name nor a geometry object")
        except (TypeError, ValueError, OverflowError) as exc:  # ParameterError is a ValueError
            raise InputFileError(f"sidecar bearing: {exc}", path=spath) from None
        raw.bearing = (g, f"sidecar {spath.name}")
    sig = sidecar.get("signal")
    if isinstance(sig, dict) and isinstance(sig.get("units"), str) and raw.full_scale is None:
        raw.units = sig["units"]
    n = sidecar.get("n_samples")
    if isinstance(n, int) and not isinstance(n, bool) and n != raw.signal.size:
        raise InputFileError(f"sidecar {spath.name} says n_samples={n} but the data file holds "
                             f"{raw.signal.size}", path=data_path)
    raw.info.append(f"labels (truth) and settings from sidecar {spath.name}")


# --------------------------------------------------------------------------------------------
# CSV
_TIME_NAMES = {"t": 1.0, "time": 1.0, "times": 1.0, "sec": 1.0, "secs": 1.0, "second": 1.0,
               "seconds": 1.0, "ts": 1.0, "tsec": 1.0, "timesec": 1.0, "timeseconds": 1.0,
               "tms": 1e-3, "timems": 1e-3, "timemsec": 1e-3, "ms": 1e-3, "tus": 1e-6, "timeus": 1e-6}
_INDEX_NAMES = {"n", "i", "idx", "index", "sample", "samples", "sampleindex", "samplenumber", "k"}
_DECIMAL_COMMA = re.compile(r"^\s*[+-]?\d*,\d+([eE][+-]?\d+)?\s*$")
_UNIT_SUFFIX = {"m_s2": "m/s^2", "ms2": "m/s^2", "mps2": "m/s^2", "g": "g", "v": "V", "mv": "mV",
                "mm_s": "mm/s", "um": "µm"}


def _time_scale(name: str) -> float | None:
    """Seconds per unit when ``name`` looks like a time column (``time_s``, ``Time [ms]``), else None."""
    key = re.sub(r"[^a-z]", "", name.lower().replace("µ", "u"))
    if key.endswith("s") and key[:-1] in ("time", "t"):
        key = key[:-1]
    return _TIME_NAMES.get(key)


def _units_from_name(name: str) -> str | None:
    m = re.search(r"[\[(]\s*([^\])]+?)\s*[\])]\s*$", name)
    if m:
        return m.group(1)
    low = name.lower()
    for suffix, units in _UNIT_SUFFIX.items():
        if low.endswith("_" + suffix):
            return units
    return None


def _decode_probe(path: Path) -> str:
    """Pick the text encoding from the first 64 KiB; binary data is an error."""
    with _open_binary(path) as fh:
        head = fh.read(65536)
    if head.startswith((codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE)):
        return "utf-16"
    if head.startswith(codecs.BOM_UTF8):
        return "utf-8-sig"
    if b"\x00" in head:
        raise InputFileError("binary data, not a text CSV (NUL bytes); is it a .wav/.npz/.mat file "
                             "with the wrong extension?", path=path)
    # text has (almost) no control bytes besides tab/CR/LF, whatever its encoding
    controls = sum(b < 32 and b not in (9, 10, 12, 13) for b in head)
    if controls > 0.01 * len(head):
        raise InputFileError("binary data, not a text CSV (control bytes); check the file type", path=path)
    try:
        head.decode("utf-8")
        return "utf-8"
    except UnicodeDecodeError as exc:
        if exc.start >= len(head) - 3:  # a multi-byte character cut by the probe window
            return "utf-8"
    return "latin-1"


def _iter_lines(path: Path, encoding: str):
    """(line_number, text) for non-blank, non-comment lines; undecodable text is an error."""
    try:
        with open(path, encoding=encoding, newline=None) as fh:
            for lineno, line in enumerate(fh, start=1):
                s = line.strip()
                if s and not s.startswith("#"):
                    yield lineno, s
    except UnicodeDecodeError as exc:
        raise _DecodeError(f"cannot decode the text as {encoding} ({exc.reason}); save it as UTF-8",
                           path=path) from None
    except OSError as exc:
        raise InputFileError(f"cannot read ({exc.strerror or exc})", path=path) from None


def _is_number(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def _split(line: str, delim: str | None) -> list[str]:
    if delim is None:
        return [line]
    if delim == " ":
        return line.split()
    parts = line.split(delim)
    if len(parts) > 1 and parts[-1].strip() == "":
        parts = parts[:-1]  # a trailing delimiter does not make a column
    return parts


def _sniff(lines: list[tuple[int, str]], path: Path):
    """Decide header, delimiter and decimal comma from the first lines."""
    first_fields = {d: _split(lines[0][1], d) for d in ("\t", ";", ",", " ")}
    # a header line is one whose fields are not all numbers under every delimiter
    def numeric(fields, dc):
        return all(_is_number(f.replace(",", ".") if dc else f) for f in fields)

    has_header = not any(numeric(f, d != ",") for d, f in first_fields.items())
    data = lines[1:] if has_header else lines
    if not data:
        raise InputFileError("header only: no data rows after the header line", path=path, line=lines[0][0])
    best = None
    header_line = lines[0][1] if has_header else None
    for rank, delim in enumerate(("\t", ";", ",", " ", None)):
        rows = [_split(s, delim) for _, s in data]
        n = len(rows[0])
        # most rows must share the first row's field count; a ragged row is reported later by line
        if (delim is not None and n < 2) or 2 * sum(len(r) == n for r in rows) < len(rows):
            continue
        dc = delim != "," and any(_DECIMAL_COMMA.match(f) for r in rows[:5] for f in r)
        numeric = [sum(_is_number(f.replace(",", ".") if dc else f) for f in r) for r in rows]
        all_numeric = sum(k == n for k in numeric) / len(rows)
        # a header splits into as many fields as the data (this settles "1,5" = one decimal-comma column)
        header_ok = header_line is None or len(_split(header_line, delim)) == n
        score = (all_numeric > 0, header_ok, all_numeric, sum(numeric) / len(rows), n, -rank)
        if best is None or score > best[0]:
            best = (score, delim, dc)
    if best is None or best[0][3] == 0:
        delim = None
        dc = bool(_DECIMAL_COMMA.match(data[0][1]))
    else:
        _, delim, dc = best
    return has_header, delim, dc


def _parse_chunk(values: list[str], linenos: list[int], *, dc: bool, path, colname):
    if dc:
        values = [v.replace(",", ".") for v in values]
    try:
        return np.array(values, dtype=np.float64)
    except ValueError:
        pass
    # slow path: find the offending line (numpy and float() differ on rare spellings like "1_0")
    out = np.empty(len(values), dtype=np.float64)
    for k, (v, ln) in enumerate(zip(values, linenos, strict=True)):
        try:
            out[k] = float(v)
        except ValueError:
            shown = v.strip() or "(empty field)"
            raise InputFileError(f"text in numeric column {colname!r}: {shown[:40]!r}", path=path,
                                 line=ln) from None
    return out


class _DecodeError(InputFileError):
    """Text that stopped decoding after the probe window (retried as latin-1)."""


def _read_csv(path: Path, *, column, channel, max_samples) -> _Raw:
    encoding = _decode_probe(path)
    try:
        return _read_csv_as(path, encoding, column=column, channel=channel, max_samples=max_samples)
    except _DecodeError:
        if encoding != "utf-8":
            raise
    # valid UTF-8 at the start, not further on: latin-1 decodes any byte, and the parser then
    # reports any text that is not a number with its line
    raw = _read_csv_as(path, "latin-1", column=column, channel=channel, max_samples=max_samples)
    raw.info.append("text is not UTF-8 throughout; read as latin-1")
    return raw


def _read_csv_as(path: Path, encoding: str, *, column, channel, max_samples) -> _Raw:
    if column is None and channel is not None:
        column = int(channel)
    lines_iter = _iter_lines(path, encoding)
    head: list[tuple[int, str]] = []
    for item in lines_iter:
        head.append(item)
        if len(head) >= _SNIFF_LINES:
            break
    lines_iter.close()
    if not head:
        raise InputFileError("no data: the file holds only blank or comment lines", path=path)
    has_header, delim, dc = _sniff(head, path)
    info = []
    if encoding not in ("utf-8", "utf-8-sig"):
        info.append(f"text decoded as {encoding}")
    if has_header:
        names = [f.strip().strip('"').strip("'") for f in _split(head[0][1], delim)]
        header_line = head[0][0]
        data_head = head[1:]
    else:
        names, header_line, data_head = None, None, head
    n_fields = len(_split(data_head[0][1], delim))
    delim_name = {None: "none (one column)", "\t": "tab", ";": "semicolon", ",": "comma",
                  " ": "whitespace"}[delim]
    if names is not None and len(names) != n_fields:
        raise InputFileError(
            f"the header has {len(names)} field(s) but the first data row has {n_fields} (delimiter "
            f"{delim_name}); do the header and the data use different delimiters?", path=path,
            line=header_line)
    first_row = _split(data_head[0][1], delim)
    numeric_cols = [i for i, f in enumerate(first_row) if _is_number(f.replace(",", ".") if dc else f)]
    if not numeric_cols and names is not None and n_fields > 1:
        raise InputFileError(
            f"text where numbers are expected: {data_head[0][1][:60]!r} (spall reads one header line; "
            "remove extra header or unit lines)", path=path, line=data_head[0][0])
    if not numeric_cols:
        raise InputFileError(
            f"no numeric column in the first data row {data_head[0][1][:60]!r}: wrong delimiter? "
            "(spall detects comma, semicolon, tab and whitespace)", path=path, line=data_head[0][0])
    labels = names if names is not None else [str(i) for i in range(n_fields)]

    def resolve(col):
        # a header name wins over reading "1" as an index (the CLI passes --column as text)
        if isinstance(col, str) and (not col.lstrip("-").isdigit() or (names is not None and col in names)):
            if names is None:
                raise ParameterError(f"column={col!r}: the file has no header; give a 0-based index "
                                     f"0..{n_fields - 1}")
            matches = [i for i, nm in enumerate(names) if nm == col] or \
                      [i for i, nm in enumerate(names) if nm.lower() == col.lower()]
            if not matches:
                raise ParameterError(f"column {col!r} not found; the columns are {names}")
            return matches[0]
        idx = int(col)
        if not -n_fields <= idx < n_fields:
            raise ParameterError(f"column index {idx} out of range: the file has {n_fields} columns "
                                 f"(0..{n_fields - 1}) {labels}")
        return idx % n_fields

    # time column: by name, else (first column) by values
    time_idx, time_scale, time_by_name = None, 1.0, False
    if names is not None:
        for i, nm in enumerate(names):
            scale = _time_scale(nm)
            if scale is not None:
                time_idx, time_scale, time_by_name = i, scale, True
                break
    sig_idx = None if column is None else resolve(column)
    if sig_idx is not None and sig_idx == time_idx:
        raise ParameterError(f"column {labels[sig_idx]!r} is the time column; choose a signal column")
    if time_by_name and time_idx not in numeric_cols:
        raise InputFileError(f"time column {labels[time_idx]!r} is not numeric", path=path,
                             line=data_head[0][0])
    index_cols = {i for i, nm in enumerate(names or []) if re.sub(r"[^a-z]", "", nm.lower()) in _INDEX_NAMES}
    candidates = [i for i in numeric_cols if i != time_idx and i not in index_cols]
    tentative = False  # signal column chosen on the assumption that column 0 is time
    if sig_idx is not None:
        if sig_idx not in numeric_cols:
            raise InputFileError(f"column {labels[sig_idx]!r} holds text "
                                 f"({first_row[sig_idx].strip()[:40]!r}), not samples", path=path,
                                 line=data_head[0][0])
    else:
        preferred = [i for i in candidates if names is not None and names[i] == "acceleration_m_s2"]
        if preferred:
            sig_idx = preferred[0]
        elif len(candidates) == 1:
            sig_idx = candidates[0]
        elif len(candidates) == 2 and candidates[0] == 0 and time_idx is None:
            sig_idx, tentative = candidates[1], True
        elif not candidates:
            text_cols = [i for i in range(n_fields) if i not in numeric_cols]
            if text_cols:  # say which column is text rather than that none is numeric
                i = text_cols[0]
                raise InputFileError(f"text in numeric column {labels[i]!r}: "
                                     f"{first_row[i].strip()[:40] or '(empty field)'!r}; the only numeric "
                                     "column is the time/index column", path=path, line=data_head[0][0])
            raise InputFileError("no numeric signal column besides the time/index columns", path=path)
        else:
            raise InputFileError(f"several signal columns {[labels[i] for i in candidates]}; pick one "
                                 "with column=NAME|INDEX", path=path)
    probe_time = time_idx is None and sig_idx != 0 and 0 in numeric_cols and 0 not in index_cols
    parse = {sig_idx}
    if time_idx is not None:
        parse.add(time_idx)
    if probe_time:
        parse.add(0)

    # stream the selected columns
    cols = sorted(parse)
    data = _stream_columns(path, encoding, skip_through=data_head[0][0] - 1, delim=delim, n_fields=n_fields,
                           cols=cols, dc=dc, labels=labels, delim_name=delim_name, max_samples=max_samples)
    first_data_line = data_head[0][0]

    # time column checks (named: errors; an unnamed first column: a probe)
    fs_list = []
    if probe_time:
        problem, _ = _time_problem(data[0])
        if problem is None:
            time_idx = 0
        elif tentative:
            raise InputFileError(
                f"several signal columns {[labels[i] for i in candidates]} (column {labels[0]!r} is not "
                f"a time column: it {problem[0]}); pick one with column=NAME|INDEX", path=path)
    if time_idx is not None:
        with np.errstate(over="ignore"):
            t = data[time_idx] * time_scale
        problem, fs_t = _time_problem(t)
        if problem is not None:
            msg, row = problem
            raise InputFileError(f"time column {labels[time_idx]!r} {msg}; fix the time column or "
                                 "drop it and pass fs_hz", path=path,
                                 line=_row_line(path, encoding, first_data_line, row))
        fs_list.append((fs_t, f"time column {labels[time_idx]!r}"))
        info.append(f"time column {labels[time_idx]!r}"
                    + (f" (in units of {time_scale:g} s)" if time_scale != 1.0 else "")
                    + ("" if time_by_name else " recognised by its uniform increasing values"))
    x = data[sig_idx]
    if delim is not None:
        info.append(f"delimiter {delim_name}" + (", decimal commas" if dc else "")
                    + (", header line" if has_header else ", no header"))
    name = names[sig_idx] if names is not None else sig_idx
    return _Raw(signal=x, channel=name, format="csv", fs=fs_list,
                units=_units_from_name(names[sig_idx]) if names is not None else None,
                sample_format="text", time_column=_time_label(time_idx, names), info=info)


def _stream_columns(path, encoding, *, skip_through, delim, n_fields, cols, dc, labels, delim_name,
                    max_samples) -> dict[int, np.ndarray]:
    """Parse columns ``cols`` of every data line after line ``skip_through``, a chunk of lines at a time.

    Only the output arrays grow with the file; the text is held one chunk at a time.
    """
    chunks: dict[int, list[np.ndarray]] = {i: [] for i in cols}
    n_rows = 0
    base = 1  # file line number of raw[0]
    try:
        with open(path, encoding=encoding, newline=None) as fh:
            while raw := list(itertools.islice(fh, _CSV_CHUNK_LINES)):
                stripped = [line.strip() for line in raw]
                keep = [k for k, t in enumerate(stripped) if t and t[0] != "#" and base + k > skip_through]
                if delim is None:
                    fields = [[stripped[k]] for k in keep]
                elif delim == " ":
                    fields = [stripped[k].split() for k in keep]
                else:
                    fields = [stripped[k].split(delim) for k in keep]
                lengths = list(map(len, fields))
                if lengths.count(n_fields) != len(lengths):
                    for j, f in enumerate(fields):
                        if len(f) == n_fields + 1 and delim not in (None, " ") and f[-1].strip() == "":
                            f.pop()  # a trailing delimiter does not make a column
                        elif len(f) != n_fields:
                            raise InputFileError(f"ragged row: {len(f)} field(s), expected {n_fields} "
                                                 f"(delimiter {delim_name})", path=path, line=base + keep[j])
                n_rows += len(fields)
                if n_rows > max_samples:
                    raise InputFileError(f"more than {max_samples} rows (limit); split the file into shorter "
                                         "records", path=path)
                for i in cols:
                    chunks[i].append(_parse_chunk([f[i] for f in fields], [base + k for k in keep], dc=dc,
                                                  path=path, colname=labels[i]))
                base += len(raw)
    except UnicodeDecodeError as exc:
        raise _DecodeError(f"cannot decode the text as {encoding} ({exc.reason}); save it as UTF-8",
                           path=path) from None
    except OSError as exc:
        raise InputFileError(f"cannot read ({exc.strerror or exc})", path=path) from None
    return {i: np.concatenate(chunks[i]) if chunks[i] else np.empty(0) for i in cols}


def _time_label(time_idx, names):
    if time_idx is None:
        return None
    return names[time_idx] if names is not None else time_idx


def _time_problem(t: np.ndarray):
    """((message, row) or None, fs_hz) for a candidate time column."""
    with np.errstate(all="ignore"):  # absurd values overflow; they fail the checks below
        return _time_problem_checked(t)


def _time_problem_checked(t: np.ndarray):
    if t.size < 2:
        return ("has a single value: fs cannot be derived from it", 0), None
    if np.all(np.isfinite(t)) and np.max(np.abs(t)) > 1e150:
        return (f"holds values up to {np.max(np.abs(t)):.3g}: not a time in seconds", 0), None
    if not np.all(np.isfinite(t)):
        row = int(np.flatnonzero(~np.isfinite(t))[0])
        return ("holds NaN/Inf", row), None
    dt = np.diff(t)
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        return (f"is not increasing ({t[bad[0]]:g} then {t[bad[0] + 1]:g})", int(bad[0]) + 1), None
    step = (t[-1] - t[0]) / (t.size - 1)
    if step >= 1.0:
        return (f"has a step of {step:g} s (>= 1 s): a sample index, not a time in seconds", 1), None
    # a local gap/duplicate, or a cumulative drift of more than one sample against a uniform grid;
    # the tolerance allows the rounding of printed times
    local = np.flatnonzero(np.abs(dt - step) > 0.5 * step)
    if local.size:
        i = int(local[0])
        return (f"is not uniform: step {dt[i]:g} s at this row vs the mean {step:g} s", i + 1), None
    drift = t - (t[0] + step * np.arange(t.size))
    far = np.flatnonzero(np.abs(drift) > step)
    if far.size:
        i = int(far[0])
        return (f"is not uniform: drifts {drift[i] / step:+.2f} samples from a uniform grid", i), None
    # least-squares step: averages the rounding of printed times instead of trusting two endpoints
    i = np.arange(t.size, dtype=np.float64) - 0.5 * (t.size - 1)
    step_ls = float(np.dot(i, t - t.mean()) / np.dot(i, i))
    return None, 1.0 / step_ls


def _row_line(path: Path, encoding: str, first_line: int, row: int) -> int | None:
    """File line number of data row ``row`` (0-based); re-reads the file only on an error path."""
    for k, (lineno, _) in enumerate(item for item in _iter_lines(path, encoding) if item[0] >= first_line):
        if k == row:
            return lineno
    return None


# --------------------------------------------------------------------------------------------
# WAV
_KSDATAFORMAT_PCM = bytes.fromhex("0100000000001000800000aa00389b71")
_KSDATAFORMAT_FLOAT = bytes.fromhex("0300000000001000800000aa00389b71")


def _read_wav(path: Path, *, column, channel, max_samples) -> _Raw:
    if column is not None:
        if isinstance(column, int | np.integer) or (isinstance(column, str) and column.isdigit()):
            if channel is not None and int(column) != channel:
                raise ParameterError(f"column={column!r} and channel={channel} disagree; use channel")
            channel = int(column)
        else:
            raise ParameterError(f"column={column!r}: WAV channels are chosen by index (channel=N)")
    size = path.stat().st_size
    with _open_binary(path) as fh:
        riff = fh.read(12)
        if len(riff) < 12 or riff[:4] not in (b"RIFF", b"RIFX") or riff[8:12] != b"WAVE":
            if riff[:4] == b"RF64":
                raise InputFileError("RF64 (>4 GiB) WAV is not supported; split the recording", path=path)
            raise InputFileError("not a RIFF/WAVE file (bad header); is the extension right?", path=path)
        if riff[:4] == b"RIFX":
            raise InputFileError("big-endian RIFX WAV is not supported; convert to standard WAV",
                                 path=path)
        fmt = None
        pos = 12
        while True:
            hdr = fh.read(8)
            if len(hdr) < 8:
                if fmt is None:
                    raise InputFileError("truncated WAV: no 'fmt ' chunk before the end of the file",
                                         path=path)
                raise InputFileError("truncated WAV: no 'data' chunk (the file ends after the header)",
                                     path=path)
            cid, clen = hdr[:4], int.from_bytes(hdr[4:], "little")
            pos += 8
            if cid == b"fmt ":
                if clen < 16 or clen > 4096:
                    raise InputFileError(f"invalid WAV 'fmt ' chunk of {clen} bytes", path=path)
                body = fh.read(clen)
                if len(body) < clen:
                    raise InputFileError("truncated WAV: the 'fmt ' chunk is cut off", path=path)
                fmt = _wav_format(body, path)
                if clen % 2:
                    fh.read(1)
                pos += clen + clen % 2
            elif cid == b"data":
                if fmt is None:
                    raise InputFileError("invalid WAV: 'data' chunk before the 'fmt ' chunk", path=path)
                remaining = size - pos
                if clen > remaining:
                    raise InputFileError(
                        f"truncated WAV: the header promises {clen} bytes of samples but only "
                        f"{remaining} follow; the recording was cut off (re-export or repair it)", path=path)
                break
            else:
                if clen > size - pos:
                    raise InputFileError(f"truncated WAV: chunk {cid!r} runs past the end of the file",
                                         path=path)
                fh.seek(clen + clen % 2, os.SEEK_CUR)
                pos += clen + clen % 2
        kind, bits, n_ch, rate, block = fmt
        if clen == 0:
            raise InputFileError("WAV holds no samples (empty 'data' chunk)", path=path)
        if clen % block:
            raise InputFileError(f"truncated WAV: {clen} data bytes is not a whole number of "
                                 f"{block}-byte frames", path=path)
        n_frames = clen // block
        if n_frames > max_samples:
            raise InputFileError(f"{n_frames} samples per channel, above the {max_samples} limit; split the "
                                 "recording", path=path)
        if n_ch > 1 and channel is None:
            raise InputFileError(f"WAV has {n_ch} channels; choose one with channel=0..{n_ch - 1}",
                                 path=path)
        if channel is not None and not -n_ch <= channel < n_ch:
            raise ParameterError(f"channel={channel} out of range: the WAV has {n_ch} channel(s) "
                                 f"(0..{n_ch - 1})")
        raw_bytes = fh.read(clen)
    ch = 0 if channel is None else channel % n_ch
    width = bits // 8
    frames = np.frombuffer(raw_bytes, dtype=np.uint8).reshape(n_frames, block)[:, ch * width:(ch + 1) * width]
    info = [f"WAV {'PCM' if kind == 'pcm' else 'IEEE float'} {bits}-bit, {n_ch} channel(s), "
            f"header rate {rate} Hz"]
    if kind == "float":
        x = np.ascontiguousarray(frames).view("<f4" if bits == 32 else "<f8").reshape(-1).astype(np.float64)
        full_scale, sample_format = None, f"float{bits}"
    else:
        if bits == 8:
            x = (frames[:, 0].astype(np.float64) - 128.0) / 128.0
        elif bits == 24:
            b = frames.astype(np.int32)
            v = b[:, 0] | (b[:, 1] << 8) | (b[:, 2] << 16)
            v = np.where(v >= 1 << 23, v - (1 << 24), v)
            x = v.astype(np.float64) / float(1 << 23)
        else:
            dt = {16: "<i2", 32: "<i4"}[bits]
            x = np.ascontiguousarray(frames).view(dt).reshape(-1).astype(np.float64) / float(1 << (bits - 1))
        full_scale, sample_format = 1.0, f"pcm{bits}"
        info.append("PCM normalised to full scale ±1; physical units unknown (amplitudes are relative, "
                    "timing is unaffected)")
    return _Raw(signal=x, channel=ch, format="wav", fs=[(float(rate), "WAV header")],
                full_scale=full_scale, sample_format=sample_format, info=info)


def _wav_format(body: bytes, path: Path):
    tag = int.from_bytes(body[0:2], "little")
    n_ch = int.from_bytes(body[2:4], "little")
    rate = int.from_bytes(body[4:8], "little")
    block = int.from_bytes(body[12:14], "little")
    bits = int.from_bytes(body[14:16], "little")
    if tag == 0xFFFE:
        if len(body) < 40:
            raise InputFileError("invalid WAVE_FORMAT_EXTENSIBLE header (too short)", path=path)
        guid = body[24:40]
        tag = 1 if guid == _KSDATAFORMAT_PCM else 3 if guid == _KSDATAFORMAT_FLOAT else -1
    if tag == 1 and bits in (8, 16, 24, 32):
        kind = "pcm"
    elif tag == 3 and bits in (32, 64):
        kind = "float"
    else:
        raise InputFileError(f"unsupported WAV encoding (format tag {tag}, {bits} bits); spall reads PCM "
                             "8/16/24/32-bit and IEEE float 32/64-bit", path=path)
    if n_ch < 1:
        raise InputFileError("invalid WAV header: 0 channels", path=path)
    if rate < 1:
        raise InputFileError("invalid WAV header: sampling rate 0 Hz", path=path)
    if block != n_ch * bits // 8:
        raise InputFileError(f"invalid WAV header: block align {block} != {n_ch} channels × {bits // 8} "
                             "bytes", path=path)
    return kind, bits, n_ch, rate, block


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
    if column is not None:
        name = str(column)
        if name not in shapes:
            raise InputFileError(f"variable {name!r} not in the file; it has: {have}", path=path)
    elif len(vectors) == 1:
        name = vectors[0]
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
