"""The one JSON rule of the toolkit (spall_core.jsonsafe): strict JSON, inf kept, NaN dropped."""

from __future__ import annotations

import json
import math

import numpy as np

from spall_core.jsonsafe import json_safe


def test_the_rule():
    obj = {1: [np.float64(np.inf), -math.inf, math.nan, np.float32(0.5), (np.int64(3), 2j)],
           "a": np.arange(3), "b": None, "c": "inf"}
    out = json_safe(obj)
    assert out == {"1": ["inf", "-inf", None, 0.5, [3, [0.0, 2.0]]], "a": [0, 1, 2], "b": None, "c": "inf"}
    json.dumps(out, allow_nan=False)  # strict


def test_the_diagnosis_json_is_strict():
    from diagnostics import diagnose

    x = np.random.default_rng(0).standard_normal(8192)
    d = diagnose(x, 15360.0, shaft_speed_hz=25.0, bearing="6307").to_dict()
    json.dumps(d, allow_nan=False)
