"""Width stage: outlier rejection, bootstrap interval, width law and the resolvability verdict."""

from __future__ import annotations

import numpy as np
import pytest

from diagnostics.width import bootstrap_mean_ci, reject_outliers
from simulator.bearing import get_bearing, t_ab_to_width, width_to_t_ab
from spall.errors import ParameterError


def test_reject_outliers_drops_far_values_only():
    v = np.r_[np.random.default_rng(0).normal(10, 0.1, 40), 30.0, -5.0]
    keep = reject_outliers(v)
    assert keep[:40].all() and not keep[40] and not keep[41]


def test_reject_outliers_constant_keeps_all():
    assert reject_outliers(np.ones(5)).all()


def test_bootstrap_interval_covers_the_mean_at_the_nominal_rate():
    rng = np.random.default_rng(1)
    hits = 0
    for _ in range(200):
        v = rng.normal(0.0, 1.0, 40)
        lo, hi = bootstrap_mean_ci(v, n_boot=400, rng=rng)
        hits += lo <= 0.0 <= hi
    assert 0.88 <= hits / 200 <= 0.99


def test_bootstrap_is_seeded():
    v = np.arange(10.0)
    assert bootstrap_mean_ci(v, rng=3) == bootstrap_mean_ci(v, rng=3)


def test_bootstrap_rejects_bad_level():
    with pytest.raises(ParameterError, match="level"):
        bootstrap_mean_ci(np.arange(5.0), level=1.5)


def test_width_law_round_trip_cui_table2():
    # Cui et al. (2016) Table 2: 2 mm at 1500 rpm -> T_AB ≈ 0.000942 s (exact asin law)
    g = get_bearing("6307")
    t = width_to_t_ab(2e-3, g, 25.0)
    assert t == pytest.approx(0.000942, rel=2e-3)
    assert t_ab_to_width(t, g, g.cage_speed_rad_s(25.0)) == pytest.approx(2e-3, rel=1e-12)
