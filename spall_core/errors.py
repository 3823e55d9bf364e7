"""The toolkit's own errors and warnings.

Every error a user can cause is a :class:`SpallError`; the CLI turns it into one line on
stderr and a non-zero exit code (a traceback only with ``--debug``). The classes also
subclass the matching built-in, so ``except ValueError`` keeps working for library users.
"""

from __future__ import annotations

__all__ = [
    "ClippingWarning",
    "InputFileError",
    "OutputError",
    "ParameterError",
    "RecipeError",
    "SignalError",
    "SpallError",
    "SpallWarning",
]


class SpallError(Exception):
    """Base class of every error the toolkit raises on purpose."""


class ParameterError(SpallError, ValueError):
    """A parameter is out of range or inconsistent (the message names it, its value and the fix)."""


class InputFileError(SpallError, ValueError):
    """An input file cannot be read as a vibration record.

    Parameters
    ----------
    message : str
        What is wrong and how to fix it.
    path : str or os.PathLike, optional
        The offending file; prefixed to the message.
    line : int, optional
        1-based line number for text formats.
    """

    def __init__(self, message: str, *, path=None, line: int | None = None):
        self.path = None if path is None else str(path)
        self.line = line
        where = ""
        if self.path is not None:
            where = self.path + (f":{line}" if line is not None else "") + ": "
        super().__init__(where + message)


class SignalError(SpallError, ValueError):
    """The samples cannot support the analysis (non-finite, constant, too short, ...)."""


class OutputError(SpallError, OSError):
    """An output cannot be written (unwritable folder, existing file without ``--force``, ...)."""


class RecipeError(ParameterError):
    """A dataset recipe has an unknown key, a value out of range or an impossible combination."""


class SpallWarning(UserWarning):
    """Something the user should know about a result that is still produced."""


class ClippingWarning(SpallWarning):
    """The record has flat tops at the converter's limit; A/B timing near them is unreliable."""
