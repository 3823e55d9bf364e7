"""Cui et al. (2016) Table 2 reproduced from the simulated signal, and RK4 step convergence.

A and B are found in the noise-free raw resonator acceleration yb'' by the kink detector of
:mod:`simulator.verify` — from the signal, not from the labels.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from simulator import simulate_record
from simulator.verify import detect_passages
from spall_core.bearing import get_bearing, width_to_t_ab

G = get_bearing("6307")
FS_RAW = 983040.0  # 64 × the rig rate, raw model output (oversample=1)
PAPER_RPM = 1495.97  # the speed implied by the paper's To = 13.254 ms (model spec)

# Cui et al. (2016) Table 2 as printed: L (mm), theory (s), AB simulated (s), AB error (%)
TABLE2 = [
    (0.2, 0.0000944, 0.0000942, 0.212),
    (0.4, 0.000189, 0.000188, 0.529),
    (0.5, 0.000236, 0.000235, 0.423),
    (2.0, 0.000944, 0.000942, 0.212),
    (3.5, 0.001652, 0.001649, 0.181),
    (5.0, 0.002360, 0.002356, 0.169),
]


def _decimals(value: float) -> float:
    """Half a unit of the last printed digit (the tolerance the print supports)."""
    text = f"{value:.7f}".rstrip("0")
    return 0.5 * 10.0 ** -(len(text.split(".")[1]))


@pytest.mark.parametrize(("width_mm", "theory_s", "ab_paper_s", "ab_err_paper"), TABLE2)
def test_table2_theory_column_at_the_paper_speed(width_mm, theory_s, ab_paper_s, ab_err_paper):
    # the paper's theory column: small-angle 2L/D at ωc = 59.257 rad/s (1495.97 rpm)
    wc = G.cage_speed_rad_s(PAPER_RPM / 60.0)
    assert wc == pytest.approx(59.257, abs=5e-4)
    small_angle = 2 * width_mm * 1e-3 / G.outer_race_diameter_m / wc
    assert small_angle == pytest.approx(theory_s, abs=_decimals(theory_s)), "Cui et al. 2016 Table 2"
    # and the paper's own AB error column is consistent with its AB column
    assert 100 * abs(ab_paper_s - theory_s) / theory_s == pytest.approx(ab_err_paper, rel=0.05, abs=0.01)


@pytest.mark.parametrize("film_m", [None, 0.0], ids=["film", "dry"])  # the default law and Eq. 8
@pytest.mark.parametrize(("width_mm", "theory_s", "ab_paper_s", "ab_err_paper"), TABLE2)
def test_table2_ab_found_in_the_simulated_signal(width_mm, theory_s, ab_paper_s, ab_err_paper, film_m):
    rec = simulate_record(
        width_mm * 1e-3, fs=FS_RAW, oversample=1, n_samples=round(0.018 * FS_RAW), film_m=film_m
    )
    truth = float(width_to_t_ab(width_mm * 1e-3, G, 25.0))  # Δφd/ωc, exact asin, 1500 rpm
    assert rec.t_ab_s == pytest.approx(truth, rel=1e-12)
    found = detect_passages(rec.clean_signal, FS_RAW)
    assert found.entries_s.size == rec.n_passages >= 1
    err = np.abs(found.t_ab_s - truth) / truth
    assert np.all(err < 3e-3), f"A–B error {100 * err.max():.3f} % exceeds 0.3 % (issue 2)"
    # a kink detector on the 983 kHz record does much better than the bar: < 0.1 %
    assert np.all(err < 1e-3)
    # C (first maximum after A) is the wrong reference: B−C misses T_AB by > 2 % at every size
    assert np.all(np.abs(found.t_bc_s - truth) / truth > 0.02)


def test_b_minus_c_error_falls_with_width():
    errors = []
    for width_mm in (0.2, 0.5, 2.0, 5.0):
        rec = simulate_record(width_mm * 1e-3, fs=FS_RAW, oversample=1, n_samples=round(0.006 * FS_RAW))
        found = detect_passages(rec.clean_signal, FS_RAW)
        errors.append(float(abs(found.t_bc_s[0] - rec.t_ab_s) / rec.t_ab_s))
    assert errors == sorted(errors, reverse=True)  # as in the paper's B–C column: 1085 % ... 35 %


def test_rk4_step_convergence_is_fourth_order():
    # Same model times at internal rates 245.76, 491.52 and 983.04 kHz (settle 12.5 ms = whole samples
    # at every rate); halving the step must shrink the waveform change by 2^4 = 16.
    t_s = 0.016  # after 12.5 ms of settling: two passages of a 2 mm spall
    waves = []
    for fs in (245760.0, 491520.0, 983040.0):
        rec = simulate_record(2e-3, fs=fs, oversample=1, n_samples=round(t_s * fs), settle_s=0.0125)
        assert rec.n_passages >= 1
        waves.append(rec.clean_signal[:: round(fs / 245760.0)])
    n = min(w.size for w in waves)
    waves = [w[:n] for w in waves]
    e1 = np.linalg.norm(waves[0] - waves[1])
    e2 = np.linalg.norm(waves[1] - waves[2])
    assert e1 / e2 == pytest.approx(16.0, rel=0.1)
    # and the 491.52 kHz waveform (32× the rig rate) is within 1e-4 of the 983 kHz one
    assert np.max(np.abs(waves[1] - waves[2])) / np.max(np.abs(waves[2])) < 1e-4
    assert math.isfinite(e1)


def test_reproduce_table2_rows_for_the_report():
    # the one reproduction of Table 2 (the report's): median over the passages found
    from spall.report_paper import reproduce_table2

    rows, _ = reproduce_table2(rpm=1500.0, widths_mm=(0.5, 3.5), duration_s=0.006)
    assert [r.width_mm for r in rows] == [0.5, 3.5]
    for row in rows:
        assert abs(row.ab_error_pct) < 0.3 and row.n_passages == 1
        assert abs(row.bc_error_pct) > 2.0
        # 2L/D (the paper's form) vs 2·asin(L/(D)): 0.08 % apart at 5 mm, less below
        assert row.theory_small_angle_s == pytest.approx(row.theory_exact_s, rel=1e-3)
