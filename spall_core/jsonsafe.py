"""One rule for writing numbers as strict JSON (RFC 8259 has no NaN or infinity).

``NaN`` → ``null`` (no value); ``±inf`` → the strings ``"inf"`` / ``"-inf"`` (a real, unbounded
value, e.g. a noise-free SNR, that must not be confused with a missing one); NumPy scalars and
arrays → Python numbers and lists; tuples → lists; mapping keys → strings; complex → ``[re, im]``.
Every JSON file the toolkit writes goes through :func:`json_safe`.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["json_safe"]


def json_safe(obj):
    """A copy of ``obj`` that ``json.dumps(..., allow_nan=False)`` accepts (see the module rule)."""
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_safe(obj.tolist())
    if isinstance(obj, np.generic):
        return json_safe(obj.item())
    if isinstance(obj, complex):
        return [json_safe(obj.real), json_safe(obj.imag)]
    if isinstance(obj, float):
        if math.isnan(obj):
            return None
        if math.isinf(obj):
            return "inf" if obj > 0 else "-inf"
    return obj
