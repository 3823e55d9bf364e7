"""Widths of the HIT-SM MFS outer-race defects of documented extent (2°, 5°, 8°; 6205 at 51.2 kHz).

The issue's targets, on measured data: for OR5 and OR8 (6 files) the extent within ±15 % of the
documented one on at least 4, and none off by more than 30 % with the truth outside its interval; for
OR2 within ±25 % or no width; the inner-race control gets no outer-race width.
"""

from __future__ import annotations

import functools

import pytest

from diagnostics.pipeline import DiagnosisPipeline
from spall.realdata import RECORDINGS
from spall_io.reading import load_recording

pytestmark = [pytest.mark.realdata, pytest.mark.slow]
HIT = {r.name: r for r in RECORDINGS if r.name.startswith("hit-")}


@functools.cache
def _diagnose(root, name):
    r = HIT[name]
    rec = load_recording(root / r.path, fs=r.fs_hz, shaft_speed_hz=r.shaft_speed_hz, bearing=r.bearing)
    return DiagnosisPipeline().run(rec.signal, rec.fs_hz, shaft_speed_hz=rec.shaft_speed_hz,
                                   bearing=rec.bearing, warn=False), r


def test_or5_or8_extents_within_15_percent_on_at_least_four(real_data_dir):
    within, confident_wrong, uncovered = 0, [], []
    for size in (5, 8):
        for rpm in (600, 900, 1200):
            d, r = _diagnose(real_data_dir, f"hit-or{size}-{rpm}")
            assert d.fault_type == "outer_race"
            if d.extent_deg is None:
                continue
            err = d.extent_deg / r.extent_deg - 1
            within += abs(err) <= 0.15
            lo, hi = d.extent_ci_deg
            if abs(err) > 0.30 and not lo <= r.extent_deg <= hi:
                confident_wrong.append(r.name)
            if not lo <= r.extent_deg <= hi:
                uncovered.append(r.name)
            assert d.width_mm is not None and d.event_method in ("impact_envelope", "impact_echo")
            # a warning must not say there is no width beside the width (the step template's
            # second-group warning, when the envelope path sized)
            assert not any("no width reported" in w for w in d.warnings), d.warnings
    assert within >= 4
    assert not confident_wrong
    # since the envelopes are causal and the mapping allows the ball's drop, every interval holds
    assert not uncovered


@pytest.mark.parametrize("rpm", [600, 900, 1200])
def test_or2_within_25_percent_or_no_width(real_data_dir, rpm):
    d, r = _diagnose(real_data_dir, f"hit-or2-{rpm}")
    assert d.fault_type == "outer_race"
    if d.extent_deg is not None:
        assert d.extent_deg == pytest.approx(r.extent_deg, rel=0.25)
    else:
        assert d.width_mm is None


def test_inner_race_control_gets_no_outer_race_width(real_data_dir):
    d, _ = _diagnose(real_data_dir, "hit-ir8-1200")
    assert d.width_mm is None


def test_json_carries_the_extent(real_data_dir):
    d, _ = _diagnose(real_data_dir, "hit-or8-1200")
    j = d.to_dict()
    assert j["extent_deg"] == pytest.approx(d.extent_deg)
    assert j["extent_ci_deg"][0] < j["extent_deg"] < j["extent_ci_deg"][1]
    assert j["event_method"] == "impact_envelope" and j["width_mm"] > 0


@pytest.mark.parametrize("rpm", [600, 900, 1200])
def test_or8_echo_is_an_independent_estimate_that_holds_the_extent(real_data_dir, rpm):
    """The echo estimator alone (no onset threshold): accepted on every 8° file, carried by at least
    three bands sharing no frequency, and its extent interval — through the finite-ball mapping from
    the events' effective instants — holds the documented 8°."""
    import math

    from spall_core.bearing import cage_speed_from_bpfo, get_bearing

    d, r = _diagnose(real_data_dir, f"hit-or8-{rpm}")
    e = d.stages.impacts.echo
    assert e.accepted and e.n_disjoint >= 3, e.reason
    g = get_bearing("6205")
    wc = float(cage_speed_from_bpfo(d.fault_frequency_hz, g))
    ext, (lo, hi) = DiagnosisPipeline().config.finite_ball.extent_rad(
        e.t_s, e.t_ci_s, cage_speed_rad_s=wc, ball_radius_m=g.ball_diameter_m / 2,
        raceway_diameter_m=g.outer_race_diameter_m, reference="echo")
    assert math.degrees(lo) <= r.extent_deg <= math.degrees(hi)
    assert math.degrees(ext) == pytest.approx(r.extent_deg, rel=0.15)


@pytest.mark.parametrize("rpm", [600, 900])
def test_or5_two_events_of_comparable_strength_carry_the_echo_width(real_data_dir, rpm):
    """OR5 at 600/900 rpm: the earlier of the passage's two events is the strongest in the bands
    above ~3 kHz, so the onset reading sees no entry group of its own and nothing stands one delay
    before those bands' peaks. Both events lie within 6 dB of each other at the same instants in
    at least three disjoint bands: the echo carries the width (5°: 2.05 mm), and the onset reading's
    refusal is a note."""
    d, r = _diagnose(real_data_dir, f"hit-or5-{rpm}")
    assert d.event_method == "impact_echo" and d.stages.impacts.echo.balanced_bands >= 3
    assert d.extent_deg == pytest.approx(r.extent_deg, rel=0.10)
    assert d.extent_ci_deg[0] <= r.extent_deg <= d.extent_ci_deg[1]
    assert any(n.startswith("entry-onset reading:") for n in d.notes)
    assert any("within 6 dB of each other at the same instants" in n for n in d.notes)
