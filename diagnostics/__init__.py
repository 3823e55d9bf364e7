"""diagnostics — from a measured vibration record to a fault type and an outer-race spall width.

Events and width: :func:`~diagnostics.events.locate_events`, :func:`~diagnostics.width.estimate_width`;
pipeline: :class:`~diagnostics.pipeline.DiagnosisPipeline`, :func:`~diagnostics.pipeline.diagnose`;
results: :class:`~diagnostics.results.Diagnosis`, :class:`~diagnostics.results.Passage`,
:class:`~diagnostics.results.DiagnosisStages`; the verdict policy: :mod:`diagnostics.verdicts`;
condition indicators (the learned baseline's features): :mod:`diagnostics.indicators`.

Stands on :mod:`spall_core` only; never imports :mod:`simulator`, :mod:`spall_io` or :mod:`spall`.
"""

from diagnostics.events import EventAnalysis, EventSettings, locate_events
from diagnostics.pipeline import DiagnosisConfig, DiagnosisPipeline, diagnose
from diagnostics.results import Diagnosis, Passage
from diagnostics.width import WidthEstimate, estimate_width

__all__ = [
    "Diagnosis", "DiagnosisConfig", "DiagnosisPipeline", "EventAnalysis", "EventSettings", "Passage",
    "WidthEstimate", "diagnose", "estimate_width", "locate_events",
]
