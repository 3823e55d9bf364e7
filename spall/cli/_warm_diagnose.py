"""Preloaded by the forkserver of ``spall diagnose --workers N`` (and imported nowhere else).

Tabulating the timing pulses of the default diagnosis costs a few tenths of a second, once per
process. Done here, in the server the pool's workers are forked from, every worker inherits the
tables instead of computing them on its first file.
"""

from __future__ import annotations

from diagnostics.events.timing import warm_tables
from diagnostics.pipeline import DiagnosisConfig

warm_tables(DiagnosisConfig().events)
