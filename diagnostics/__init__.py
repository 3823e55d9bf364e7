"""diagnostics — from a measured vibration record to a fault type and an outer-race spall width.

Events and width: :func:`~diagnostics.events.locate_events`, :func:`~diagnostics.width.estimate_width`;
pipeline: :class:`~diagnostics.pipeline.DiagnosisPipeline`, :func:`~diagnostics.pipeline.diagnose`;
results: :class:`~diagnostics.results.Diagnosis`, :class:`~diagnostics.results.Passage`.
"""

from diagnostics.events import EventAnalysis, EventSettings, locate_events
from diagnostics.pipeline import DiagnosisConfig, DiagnosisPipeline, diagnose
from diagnostics.results import Diagnosis, Passage
from diagnostics.width import WidthEstimate, estimate_width

__all__ = [
    "Diagnosis", "DiagnosisConfig", "DiagnosisPipeline", "EventAnalysis", "EventSettings", "Passage",
    "WidthEstimate", "diagnose", "estimate_width", "locate_events",
]
