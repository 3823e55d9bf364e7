"""Atomic output: nothing half-written is ever left behind.

Every file the toolkit writes goes to a temporary name in the destination folder and is
renamed into place only after it has been written and flushed completely (``os.replace`` is
atomic on POSIX within one file system). An interrupted or failed write leaves the old state.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

from spall_core.errors import OutputError

__all__ = ["atomic_path", "check_writable", "write_text_atomic"]


def check_writable(path, *, force: bool = False) -> Path:
    """Check that ``path`` can be created (its folder exists or can be made, no clobbering).

    Raises
    ------
    OutputError
        If the file exists and ``force`` is false, or the folder cannot be created/written.
    """
    path = Path(path)
    if path.exists() and not force:
        raise OutputError(f"{path} exists; use force=True to overwrite it or choose another path")
    if path.exists() and path.is_dir():
        raise OutputError(f"{path} is a folder; give a file name")
    parent = path.parent if str(path.parent) else Path(".")
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create folder {parent}: {exc.strerror or exc}") from None
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"cannot write to folder {parent}: permission denied")
    return path


@contextlib.contextmanager
def atomic_path(path, *, suffix: str | None = None):
    """Yield a temporary path next to ``path``; rename it to ``path`` on success.

    On any exception the temporary file is removed and the exception propagates.
    ``suffix`` defaults to the destination's suffix, so writers that infer a format
    from the extension (``numpy.savez``, ``wave``) behave the same.
    """
    path = Path(path)
    suffix = path.suffix if suffix is None else suffix
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=suffix + ".part", dir=path.parent)
    except OSError as exc:
        raise OutputError(f"cannot write to folder {path.parent}: {exc.strerror or exc}") from None
    os.close(fd)
    # Writers that append their own suffix (np.savez) need the bare temporary name.
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        with open(tmp_path, "rb+") as fh:
            os.fsync(fh.fileno())
            # mkstemp creates 0600; give the file the mode a plain open() would (0666 & ~umask)
            os.fchmod(fh.fileno(), 0o666 & ~_umask())
        os.replace(tmp_path, path)
    except OSError as exc:
        tmp_path.unlink(missing_ok=True)
        if isinstance(exc, OutputError):
            raise
        raise OutputError(f"cannot write {path}: {exc.strerror or exc}") from None
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise


def _umask() -> int:
    # os.umask can only be read by setting it; restore it at once
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def write_text_atomic(path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically and return the path."""
    path = Path(path)
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return path
