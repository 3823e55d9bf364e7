"""Write a simulated record: the signal (CSV / WAV / NPZ by extension) and a JSON sidecar of labels.

Formats (the toolkit's contract):

* ``.csv`` — header ``time_s,acceleration_m_s2``, one row per sample, full float64 precision;
* ``.wav`` — mono IEEE float32 at round(fs) Hz, the signal as is (m/s², not normalised);
* ``.npz`` — ``acceleration_m_s2`` (float64) and ``fs_hz``.

The sidecar has the same stem (``x.csv`` → ``x.json``) and holds :func:`spall_io.sidecar.sidecar_labels`
plus a ``signal`` entry naming the data file. Both files are written to temporary names and renamed
only when both are complete, so a failure leaves nothing behind.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np

from spall_core.errors import OutputError
from spall_io.fileio import atomic_path, check_writable
from spall_io.sidecar import sidecar_labels, sidecar_path

__all__ = ["FORMATS", "sidecar_path", "write_record"]

logger = logging.getLogger(__name__)

FORMATS = ("csv", "npz", "wav")
COLUMN = "acceleration_m_s2"


def _format_of(path: Path) -> str:
    fmt = path.suffix.lower().lstrip(".")
    if fmt not in FORMATS:
        raise OutputError(
            f"cannot tell the output format of {path}: use a .csv, .wav or .npz file name "
            f"(got {path.suffix or 'no extension'!r})"
        )
    return fmt


def check_record_path(path, *, force: bool = False) -> tuple[Path, Path, str]:
    """Check that a record and its sidecar can be written at ``path`` (before any work is done).

    Returns
    -------
    data_path, sidecar_path, format
    """
    path = Path(path)
    fmt = _format_of(path)
    side = sidecar_path(path)
    check_writable(path, force=force)
    check_writable(side, force=force)
    return path, side, fmt


def _write_csv(fh_path: Path, x: np.ndarray, fs: float) -> None:
    t = np.arange(x.size) / fs
    with open(fh_path, "w", encoding="utf-8", newline="\n") as fh:
        fh.write(f"time_s,{COLUMN}\n")
        np.savetxt(fh, np.column_stack([t, x]), fmt="%.17g", delimiter=",")


def _write_npz(fh_path: Path, x: np.ndarray, fs: float) -> None:
    with open(fh_path, "wb") as fh:  # a file object: np.savez must not append ".npz"
        np.savez(fh, **{COLUMN: np.asarray(x, dtype=np.float64), "fs_hz": np.float64(fs)})


def _write_wav(fh_path: Path, x: np.ndarray, fs: float) -> None:
    from scipy.io import wavfile

    rate = round(fs)
    if not 1 <= rate < 2**32:
        raise OutputError(f"fs_hz={fs:g} cannot be stored in a WAV header (1 Hz to 4.29 GHz)")
    if rate != fs:
        logger.warning(
            "WAV stores integer rates: fs %.6g Hz written as %d Hz (sidecar keeps fs_hz)", fs, rate
        )
    with open(fh_path, "wb") as fh:
        wavfile.write(fh, rate, np.asarray(x, dtype=np.float32))


_WRITERS = {"csv": _write_csv, "npz": _write_npz, "wav": _write_wav}


def write_record(rec, path, *, force: bool = False) -> tuple[Path, Path]:
    """Write ``rec.signal`` to ``path`` (format by extension) and its labels to the JSON sidecar.

    Parameters
    ----------
    rec : SimulatedRecord
    path : str or os.PathLike
        ``.csv``, ``.wav`` or ``.npz``; the sidecar is ``path`` with ``.json``.
    force : bool
        Overwrite existing files (otherwise :class:`~spall_core.errors.OutputError`).

    Returns
    -------
    data_path, sidecar_path : Path
    """
    data, side, fmt = check_record_path(path, force=force)
    labels = sidecar_labels(rec)
    labels["signal"] = {"file": data.name, "format": fmt, "column": COLUMN, "units": "m/s^2"}
    text = json.dumps(labels, indent=2, allow_nan=False) + "\n"
    side_done = False
    try:
        with atomic_path(data) as tmp_data:
            _WRITERS[fmt](tmp_data, np.asarray(rec.signal), rec.fs_hz)
            with atomic_path(side) as tmp_side:
                tmp_side.write_text(text, encoding="utf-8")
            side_done = True
    except BaseException:
        if side_done:  # the data file failed to land: a sidecar must not survive alone
            side.unlink(missing_ok=True)
        raise
    logger.info("wrote %s and %s", data, side)
    return data, side
