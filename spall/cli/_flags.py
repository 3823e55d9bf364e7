"""Library terms → command-line flags, for the messages the CLI shows.

The libraries name what the caller can change by its Python name (``fs_hz=HZ``,
``shaft_speed_hz``, ``column=NAME``, ``force=True``); a user of the command line has flags
instead. This table is the one place that knows both, so a library message never has to.
"""

from __future__ import annotations

import re

__all__ = ["to_flags"]

#: (library wording, CLI wording), applied in order; each pattern is specific enough not to
#: touch a parameter named with its value (``fs_hz=15360 must be ...`` stays as it is).
_FLAGS = [
    (re.compile(r"\bfs(_hz)?=HZ\b"), "--fs HZ"),
    (re.compile(r"\bshaft_speed_hz=HZ\b"), "--rpm RPM or --shaft-hz HZ"),
    (re.compile(r"\bcheck shaft_speed_hz and fs\b"), "check --rpm/--shaft-hz and --fs"),
    (re.compile(r"\b(pass|drop) fs(_hz)?\b"), r"\1 --fs"),
    (re.compile(r"\bdrop shaft_speed_hz\b"), "drop --rpm/--shaft-hz"),
    (re.compile(r"\bbearing=(6307\|6205\|mfpt\|PATH\.json|PATH\.json)"), r"--bearing \1"),
    (re.compile(r"\bcolumn=(NAME\|INDEX|NAME|INDEX|KEY|PATH)\b"), r"--column \1"),
    (re.compile(r"\bchannel=(N\b|\d+\.\.)"), r"--channel \1"),
    (re.compile(r"\buse force=True to overwrite it or choose another path\b"),
     "use --force to overwrite it or choose another --out"),
]


def to_flags(message: str) -> str:
    """``message`` with the library's parameter wording replaced by the matching CLI flags."""
    for pattern, flag in _FLAGS:
        message = pattern.sub(flag, message)
    return message
