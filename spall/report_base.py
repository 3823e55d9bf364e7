"""Building blocks shared by the sections of the comparison report (:mod:`spall.report`).

Formatting (one set of functions for the tables and the tests), the section builder, figure
saving, and the path hygiene that keeps the report free of the machine it was made on: a path is
shown relative to the repository, or as ``$SPALL_DATA_DIR/...`` for the real recordings, or by its
name alone — never as an absolute path.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import math
import os
import time
from decimal import Decimal
from pathlib import Path

import numpy as np

from spall.plots.labels import fault_label, si_time
from spall.report_render import Figure, Heading, Notice

__all__ = [
    "PathScrubber",
    "Section",
    "condition_label",
    "display_path",
    "fault_label",
    "figure",
    "fmt_interval",
    "fmt_num",
    "fmt_paper",
    "fmt_paper_us",
    "fmt_pct",
    "fmt_s",
    "fmt_us",
    "project_root",
    "si_time",
    "snr_label",
    "timed",
    "unavailable_reason",
]

logger = logging.getLogger("spall.report")


def project_root() -> Path:
    """The repository root in a source checkout (the folder holding the ``spall`` package)."""
    return Path(__file__).resolve().parents[1]


# --------------------------------------------------------------------------------------------
# Numbers
# --------------------------------------------------------------------------------------------
def _none(x) -> bool:
    return x is None or (isinstance(x, float | np.floating) and not math.isfinite(float(x)))


def fmt_s(x) -> str:
    """A time with an SI prefix (``94.41 µs``, ``1.325 ms``), 4 significant digits; ``—`` for none."""
    return "—" if _none(x) else si_time(float(x), digits=4)


def fmt_us(x, *, digits: int = 2) -> str:
    """A time in microseconds with ``digits`` decimals (for a column headed "(µs)"); ``—`` for none."""
    return "—" if _none(x) else f"{float(x) * 1e6:.{digits}f}"


def fmt_paper(x) -> str:
    """A value of the paper's tables exactly as printed (``—`` for an empty cell)."""
    if x is None:
        return "—"
    return np.format_float_positional(float(x), trim="-")


def fmt_paper_us(x) -> str:
    """A time the paper prints in seconds, in microseconds with exactly its printed digits.

    ``0.0000944`` → ``94.4``; ``0.00235622`` → ``2356.22`` (a decimal shift, no rounding).
    """
    if x is None:
        return "—"
    v = Decimal(fmt_paper(x)).scaleb(6)
    return format(v.normalize(), "f")


def fmt_pct(x, *, digits: int = 3) -> str:
    """A percentage with ``digits`` decimals (signed), ``—`` for none."""
    if x is None or not math.isfinite(float(x)):
        return "—"
    return f"{float(x):+.{digits}f}"


def fmt_num(x, *, digits: int = 3) -> str:
    """A plain number with ``digits`` decimals, ``—`` for none."""
    if x is None or not math.isfinite(float(x)):
        return "—"
    return f"{float(x):.{digits}f}"


def fmt_interval(ci, fmt) -> str:
    if not ci or ci[0] is None or ci[1] is None:
        return "—"
    return f"{fmt(ci[0])}–{fmt(ci[1])}"


def snr_label(snr_db) -> str:
    return "noise-free" if snr_db is None or math.isinf(float(snr_db)) else f"{float(snr_db):g} dB"


def condition_label(snr_db, slip) -> str:
    return f"{snr_label(snr_db)}, slip {100 * float(slip):g} %"


# --------------------------------------------------------------------------------------------
# Paths: never the machine's absolute paths in a report
# --------------------------------------------------------------------------------------------
def display_path(path, *, root=None) -> str:
    """``path`` relative to the repository root when inside it, else its last two parts."""
    p = Path(path)
    root = Path(root) if root is not None else project_root()
    try:
        return p.resolve().relative_to(root.resolve()).as_posix()
    except (ValueError, OSError):
        pass
    if not p.is_absolute():
        return p.as_posix()
    return "/".join(p.parts[-2:]) if len(p.parts) > 2 else p.name


class PathScrubber:
    """Replace absolute folder prefixes in every string of a nested structure.

    Parameters
    ----------
    replacements : sequence of (folder, shown_as)
        Longest folders are replaced first (a folder inside another keeps its own name).
    """

    def __init__(self, replacements):
        pairs = []
        for folder, shown in replacements:
            if folder is None:
                continue
            for variant in {str(Path(folder)), str(Path(folder).resolve())}:
                if os.path.isabs(variant) and variant != os.sep:
                    pairs.append((variant.rstrip(os.sep), shown))
        self.pairs = sorted(set(pairs), key=lambda p: -len(p[0]))

    def text(self, s: str) -> str:
        for folder, shown in self.pairs:
            if folder in s:
                s = s.replace(folder + os.sep, f"{shown}/" if shown else "").replace(folder, shown or ".")
        return s

    def __call__(self, obj):
        """A copy of ``obj`` (str, dict, list, tuple or a frozen dataclass such as a report block)."""
        if isinstance(obj, str):
            return self.text(obj)
        if isinstance(obj, dict):
            return {k: self(v) for k, v in obj.items()}
        if isinstance(obj, list):
            return [self(v) for v in obj]
        if isinstance(obj, tuple):
            return tuple(self(v) for v in obj)
        if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
            return dataclasses.replace(obj, **{f.name: self(getattr(obj, f.name))
                                               for f in dataclasses.fields(obj) if f.init})
        return obj


# --------------------------------------------------------------------------------------------
# Sections and figures
# --------------------------------------------------------------------------------------------
class Section:
    """Blocks, figures and results of one report section (a small mutable builder)."""

    def __init__(self, sid: str, title: str):
        self.sid = sid
        self.title = title
        self.blocks: list = [Heading(text=title, level=2, anchor=sid)]
        self.results: dict = {"status": "complete"}
        self.elapsed_s = 0.0

    def missing(self, reason: str) -> None:
        self.results["status"] = "not_available"
        self.results["reason"] = reason
        self.blocks.append(Notice(text=reason, kind="missing"))

    @property
    def status(self) -> str:
        s = self.results["status"]
        return s if s == "complete" else f"{s}: {self.results.get('reason', '')}"


@contextlib.contextmanager
def timed(section: Section):
    t0 = time.perf_counter()
    try:
        yield
    finally:
        section.elapsed_s += time.perf_counter() - t0


def figure(section: Section, folder: Path, name: str, fig, caption: str, *, dpi: int) -> None:
    """Save ``fig`` as ``folder/name`` and add it, with its caption, to ``section``."""
    from spall.plots.paper import save_png

    save_png(fig, folder / name, dpi=dpi)
    section.blocks.append(Figure(file=name, caption=caption))
    section.results.setdefault("figures", []).append(name)


def unavailable_reason(exc: BaseException, what: str) -> str:
    logger.debug("%s: not available", what, exc_info=exc)
    if isinstance(exc, ImportError):
        return (f"{what} could not run: the code it needs is not in this build ({type(exc).__name__}: "
                f"{exc}). This section has no numbers rather than made-up ones.")
    return (f"{what} failed: {type(exc).__name__}: {exc}. This section has no numbers rather than "
            "made-up ones (`spall report --debug` logs the traceback).")
