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
* No rate anywhere is an error telling the caller to pass ``fs``. A missing shaft speed is not an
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

import itertools
import logging
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from spall_core.bearing import BearingGeometry, get_bearing
from spall_core.errors import InputFileError, ParameterError, SpallError
from spall_io._common import MAX_FILE_BYTES, MAX_SAMPLES, _check_file, _check_finite, _Raw
from spall_io.csv_reader import _read_csv
from spall_io.mat_reader import _read_mat
from spall_io.npz_reader import _read_npz
from spall_io.sidecar import parse_sidecar, sidecar_column, sidecar_data_path, sidecar_number
from spall_io.wav_reader import _read_wav

__all__ = [
    "AGREEMENT_RTOL",
    "FORMATS",
    "MAX_FILE_BYTES",
    "MAX_SAMPLES",
    "Recording",
    "load_recording",
]

logger = logging.getLogger(__name__)

#: A given fs or shaft speed may differ from the file's own by at most this fraction.
AGREEMENT_RTOL = 0.01
#: Formats by file extension.
FORMATS = {".csv": "csv", ".txt": "csv", ".tsv": "csv", ".dat": "csv", ".wav": "wav", ".mat": "mat",
           ".npz": "npz", ".json": "sidecar"}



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


def load_recording(
    path,
    *,
    fs: float | None = None,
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
    fs : float > 0, optional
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
    fs = _check_positive("fs", fs)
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
    return _finish(raw, path, fs=fs, shaft_speed_hz=shaft_speed_hz, user_bearing=user_bearing,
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
        fix = {"fs": "the sampling rate (fs=HZ)",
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


def _agree(a: float, b: float) -> bool:
    return abs(a - b) <= AGREEMENT_RTOL * max(abs(a), abs(b))


def _finish(raw: _Raw, path: Path, *, fs, shaft_speed_hz, user_bearing, truth) -> Recording:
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
                                 "pass fs to override after fixing the file", path=path)
    for (v1, s1), (v2, s2) in itertools.pairwise(file_fs):
        if not _agree(v1, v2):
            raise InputFileError(f"the file's rates disagree: {v1:g} Hz ({s1}) vs {v2:g} Hz ({s2})",
                                 path=path)
    given_fs = fs
    if given_fs is not None:
        for v, src in file_fs:
            if not _agree(given_fs, v):
                raise InputFileError(
                    f"given fs {given_fs:g} Hz disagrees with {v:g} Hz from {src} by "
                    f"{abs(given_fs - v) / v:.1%} (> {AGREEMENT_RTOL:.0%}); drop fs or fix it", path=path)
        fs, fs_source = given_fs, "given"
        extra = f" (file: {file_fs[0][0]:g} Hz from {file_fs[0][1]}, agrees)" if file_fs else ""
        info.append(f"fs = {fs:g} Hz as given{extra}")
    elif file_fs:
        fs, fs_source = file_fs[0]
        info.append(f"fs = {fs:g} Hz from {fs_source}")
    else:
        raise InputFileError("the file does not state its sampling rate; pass fs=HZ",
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


