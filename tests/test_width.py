"""Width stage: the width law, outlier rejection, the interval, and the three kinds of verdict."""

from __future__ import annotations

import dataclasses
from functools import lru_cache

import numpy as np
import pytest

from diagnostics.events import locate_events
from diagnostics.verdicts import Reason
from diagnostics.width import estimate_width, reject_outliers
from spall_core.bearing import get_bearing, t_ab_to_width, width_to_t_ab


@lru_cache(maxsize=2)
def _events_2mm():
    from simulator import simulate_record

    rec = simulate_record(2e-3, seed=0, snr_db=10.0, slip=0.01)
    return rec, locate_events(rec.signal, rec.fs_hz, fault_frequency_hz=rec.bpfo_hz)


def _estimate(ev, **kw):
    return estimate_width(ev, bearing="6307", fault_frequency_hz=ev.fault_frequency_hz, **kw)


def test_width_law_round_trip_cui_table2():
    # Cui et al. (2016) Table 2: 2 mm at 1500 rpm -> T_AB ≈ 0.000942 s (exact asin law)
    g = get_bearing("6307")
    t = width_to_t_ab(2e-3, g, 25.0)
    assert t == pytest.approx(0.000942, rel=2e-3)
    assert t_ab_to_width(t, g, g.cage_speed_rad_s(25.0)) == pytest.approx(2e-3, rel=1e-12)


def test_reject_outliers_drops_far_values_only():
    v = np.r_[np.random.default_rng(0).normal(10, 0.1, 40), 30.0, -5.0]
    keep = reject_outliers(v)
    assert keep[:40].all() and not keep[40] and not keep[41]
    assert reject_outliers(np.ones(5)).all()


def test_resolved_width_and_interval():
    rec, ev = _events_2mm()
    w = _estimate(ev)
    assert w.resolvable and w.verdict_code == "width" and w.reasons == ()
    assert w.width_m == pytest.approx(2e-3, rel=0.01)
    assert w.width_ci_m[0] < 2e-3 < w.width_ci_m[1]
    # the interval is never narrower than the model-error floor (1.96 × 0.1 samples each side)
    assert (w.t_ab_ci_s[1] - w.t_ab_ci_s[0]) * rec.fs_hz >= 2 * 1.96 * 0.1 - 1e-9
    # ωc comes from the measured fault frequency: 2π·BPFO/nb
    assert w.cage_speed_rad_s == pytest.approx(2 * np.pi * ev.fault_frequency_hz / 8)


def test_weak_entry_is_not_separable_and_states_no_bound():
    _, ev = _events_2mm()
    w = _estimate(dataclasses.replace(ev, evidence_a=1.0))
    assert not w.resolvable and w.width_m is None and w.width_bound_m is None
    assert w.verdict_code == "not_separable"
    (reason,) = w.reasons
    assert reason.code == "too_noisy" and reason.value == pytest.approx(1.0 / 2.0) and reason.limit == 1.0
    # the floor: 6 samples at 15,360 Hz and 1500 rpm (VerdictPolicy.min_samples)
    assert w.min_resolvable_width_m == pytest.approx(3.0 * 0.2766e-3, rel=0.01)


def test_short_interval_with_a_clear_exit_gives_an_upper_bound():
    rec, ev = _events_2mm()
    fs = rec.fs_hz
    short = dataclasses.replace(ev, template_t_ab_s=1.5 / fs, t_ab_bootstrap_s=np.full(200, 1.5 / fs))
    w = _estimate(short)
    assert not w.resolvable and w.width_m is None
    assert w.verdict_code == "below_resolution"
    assert "below_resolution" in {r.code for r in w.reasons}
    # the bound is the width of 1.5 × the 6-sample floor (near the floor a spall still reads as one
    # event now and then), and at least the floor
    assert w.width_bound_m == pytest.approx(1.5 * w.min_resolvable_width_m, rel=0.02)
    assert w.width_bound_m > w.min_resolvable_width_m
    # a bound needs a clear exit: evidence 8 (a quarter-size entry would clear its own threshold)
    dim = _estimate(dataclasses.replace(short, evidence_b=7.0))
    assert dim.width_bound_m is None and dim.verdict_code == "not_separable"


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"fit_residual": 0.2}, ("model_misfit", 0.2, 0.03)),
        ({"secondary_events": 1}, ("second_defect", 1.0, 0.0)),
    ],
)
def test_model_failures_give_no_width_and_no_bound(change, match):
    _, ev = _events_2mm()
    w = _estimate(dataclasses.replace(ev, **change))
    assert w.verdict_code == "no_width"
    assert [(r.code, r.value, r.limit) for r in w.reasons] == [match]
    assert w.width_m is None and w.width_bound_m is None


def test_unreliable_timing_withholds_everything():
    _, ev = _events_2mm()
    clip = Reason(code="clipping", value=0.05, limit=None,
                  detail="clipped record (5 % of samples in flat tops)")
    w = _estimate(ev, unreliable=(clip,))
    assert w.verdict_code == "no_width" and w.reasons == (clip,)
    assert w.to_dict()["reasons"] == [{"code": "clipping", "value": 0.05, "limit": None}]
    assert w.width_m is None and w.width_bound_m is None and not w.resolvable


def test_a_reading_narrower_than_the_ball_separates_gets_no_width_and_no_bound():
    """FiniteBallMapping.separable_width_m = 2·sqrt(2·r·δ_max): 0.564 mm for the 6205's 7.94 mm ball,
    0.748 mm for the 6307's 14 mm one. At 15,360 Hz and 1500 rpm the 6-sample floor (0.83 mm) is above
    it; at 51.2 kHz a reading of 0.25 ms (12.8 samples, 0.53 mm) is above the sample floor but below
    what the ball separates: no width, no bound."""
    from diagnostics.events.impacts import FiniteBallMapping

    m = FiniteBallMapping()
    assert m.separable_width_m(7.94e-3 / 2) == pytest.approx(2 * (2 * 3.97e-3 * 10e-6) ** 0.5)
    assert m.separable_width_m(7.94e-3 / 2) == pytest.approx(0.5636e-3, rel=1e-3)
    g = get_bearing("6307")
    assert m.separable_width_m(g.ball_diameter_m / 2) == pytest.approx(0.7483e-3, rel=1e-3)
    _, ev = _events_2mm()
    short = dataclasses.replace(ev, fs_hz=51200.0, template_t_ab_s=0.25e-3,
                                t_ab_bootstrap_s=np.full(200, 0.25e-3))
    plain = _estimate(short)
    assert plain.width_m is not None  # the step model alone would size it
    w = _estimate(short, finite_ball=m)
    assert w.width_m is None and w.width_bound_m is None and w.verdict_code == "not_separable"
    assert [r.code for r in w.reasons] == ["ball_resolution"]
    assert w.reasons[0].limit == pytest.approx(0.7483e-3, rel=1e-3)
    # the 2 mm reading is untouched
    assert _estimate(ev, finite_ball=m).width_m == pytest.approx(_estimate(ev).width_m)
