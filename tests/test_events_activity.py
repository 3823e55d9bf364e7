"""The entry-activity check: a width needs an event in the raw passage where the fit put A (issue 10)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from diagnostics.events.activity import entry_activity
from diagnostics.pipeline import DiagnosisPipeline


def test_reference_values():
    x = np.zeros(120)
    x[20:56] = np.tile([1.0, -1.0], 18)     # background: mean square 1
    x[59:63] = 3.0                          # entry window A-1 .. A+3 at A = 60: mean square 9
    x[80] = 50.0                            # B, outside the entry window
    assert entry_activity(x, 60.0, 80.0) == pytest.approx(9.0)
    # the window stops a sample before B: B's own response is not the entry's
    y = np.zeros(120)
    y[20:56] = np.tile([1.0, -1.0], 18)
    y[62] = 100.0
    assert entry_activity(y, 60.0, 63.0) == pytest.approx(0.0)
    assert entry_activity(y, 60.0, 64.0) == pytest.approx(100.0**2 / 4)   # A-1 .. A+2


def test_edge_cases():
    x = np.ones(100)
    assert math.isnan(entry_activity(x, 5.0, 50.0))       # no room for the background window
    z = np.zeros(100)
    z[60] = 1.0
    assert entry_activity(z, 60.0, 80.0) == math.inf      # activity over a silent background
    assert math.isnan(entry_activity(np.zeros(100), 60.0, 80.0))


@settings(max_examples=40, deadline=None)
@given(scale=st.floats(1e-6, 1e6), seed=st.integers(0, 2**31 - 1), t_a=st.floats(45.0, 90.0),
       gap=st.floats(3.0, 30.0))
def test_scale_free_and_one_for_stationary_noise(scale, seed, t_a, gap):
    x = np.random.default_rng(seed).normal(size=160)
    r = entry_activity(x, t_a, t_a + gap)
    assert entry_activity(scale * x, t_a, t_a + gap) == pytest.approx(r, rel=1e-9)
    # white noise: the ratio of two mean squares of 2-4 and 36 samples — far below the limit of 10
    # except with probability ~1e-4 per draw
    assert 0.0 <= r < 30.0


# Two confident wrong widths of datasets/honesty.toml before the check (the exact records: their
# recipe parameters and seeds). r00237: 0.05 mm read as 1.10 mm (95 % 1.06–1.14); r00124: 0.02 mm
# read as 1.90 mm. Both had the fit's A 8–14 samples before B, where the raw passage is quiet.
SUB_RESOLUTION = {
    "r00237": dict(width_m=0.05e-3, shaft_speed_hz=25.0, bearing="6307", fs=15360.0, n_samples=8192,
                   oversample=32, snr_db=10.0, slip=0.01, speed_drift=0.0, resonance_hz=3500.0,
                   load_n=2000.0, depth_m=50e-6, defect_position_rad=math.radians(97.23538505977194),
                   cage_angle0_rad=math.radians(123.91749231807388), seed=3777839309389769734),
    "r00124": dict(width_m=0.02e-3, shaft_speed_hz=25.0, bearing="6307", fs=15360.0, n_samples=8192,
                   oversample=32, snr_db=-5.0, slip=0.01, speed_drift=0.0, resonance_hz=15000.0,
                   load_n=700.0, depth_m=50e-6, defect_position_rad=math.radians(90.37427458872668),
                   cage_angle0_rad=math.radians(245.2757522207532), seed=2254584779786987665),
}


@pytest.mark.parametrize("name", sorted(SUB_RESOLUTION))
def test_sub_resolution_spall_gets_no_width(name):
    from simulator import simulate_record

    rec = simulate_record(**SUB_RESOLUTION[name])
    d = DiagnosisPipeline().run(rec.signal, rec.fs_hz, shaft_speed_hz=rec.shaft_speed_hz, bearing="6307",
                                warn=False)
    assert d.width_mm is None
    ev = d.stages.events
    assert ev is not None and ev.entry_activity < 10.0
    assert "no_entry_event" in [r.code for r in d.reasons]
    # and the sentence says so in plain words
    assert "one event, not two" in d.verdict


def test_a_real_entry_is_active():
    from simulator import simulate_record

    rec = simulate_record(2e-3, seed=0, snr_db=0.0, slip=0.01)
    d = DiagnosisPipeline().run(rec.signal, rec.fs_hz, shaft_speed_hz=rec.shaft_speed_hz, bearing="6307",
                                warn=False)
    assert d.width_mm is not None and d.stages.events.entry_activity > 20.0
