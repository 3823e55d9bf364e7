"""The realistic path's lubricated contact onset: Hertz spread over the EHL film (simulator.defect).

Why it exists: with the dry ``δ^1.5`` onset a simulated *healthy* bearing burst at every load-zone
entry, and near the loads where one ball leaves the load zone as the next enters (6205, 5 µm
clearance: 230–310 N) the detection called it an outer-race fault (5 of 30 healthy records of
``datasets/realistic_honesty.toml``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from simulator import simulate_record
from simulator._integrator import static_equilibrium
from simulator.contact import contact_force_n, film_thickness_m
from simulator.params import ModelParameters
from simulator.realistic import Realism
from spall_core.bearing import get_bearing
from spall_core.errors import ParameterError
from spall_io.sidecar import sidecar_labels

KB = ModelParameters().kb_n_m1_5
G6205 = get_bearing("6205")
G6307 = get_bearing("6307")


def test_contact_force_is_hertz_without_film_and_far_from_the_onset():
    d = np.array([-1e-6, 0.0, 0.5e-6, 3e-6, 10e-6])
    np.testing.assert_array_equal(contact_force_n(d, kb_n_m1_5=KB), KB * np.maximum(d, 0.0) ** 1.5)
    w = 0.2e-6
    f = contact_force_n(d, kb_n_m1_5=KB, film_m=w)
    hertz = KB * np.maximum(d, 0.0) ** 1.5
    # softplus: δe − δ = w·ln(1 + e^(−δ/w)) ≈ w·e^(−δ/w); at 3 µm (15 w) that is 6e-8 relative
    assert f[3] == pytest.approx(hertz[3], rel=1e-7)
    assert f[4] == pytest.approx(hertz[4], rel=1e-12)
    # at the nominal onset: kb·(w ln 2)^1.5 (0.63 N for 0.2 µm), and nothing 5 widths outside it
    assert f[1] == pytest.approx(KB * (w * math.log(2.0)) ** 1.5, rel=1e-12)
    assert contact_force_n(-5e-6, kb_n_m1_5=KB, film_m=w) < 1e-9


def test_film_onset_is_smooth_where_hertz_is_singular():
    # the second derivative of the dry law, 0.75·kb·δ^−0.5, diverges at the onset; with the film
    # it stays bounded there (its largest value sits at the onset, ~0.75·kb/sqrt(w) order)
    w = 0.2e-6
    h = 1e-10
    d = np.linspace(-2e-6, 2e-6, 4001)
    f = contact_force_n(d, kb_n_m1_5=KB, film_m=w)
    curv = np.diff(f, 2) / (d[1] - d[0]) ** 2
    assert np.all(np.isfinite(curv)) and curv.max() < 0.75 * KB / math.sqrt(w)
    dry = contact_force_n(np.array([h, 2 * h, 3 * h]), kb_n_m1_5=KB)
    assert np.diff(dry, 2)[0] / h**2 > 10 * 0.75 * KB / math.sqrt(w)
    assert np.all(np.diff(f) > 0)  # monotone: a closer approach always pushes harder


def test_film_thickness_matches_hamrock_dowson_by_hand():
    # 6205, 900 rpm, 300 N, VG 68 at 40 °C: Rx = 3.1626 mm, u = 0.88183 m/s, U = 7.2153e-11,
    # G = 5016, W = 7.3085e-5 (Q = 166.7 N): h_c = 2.69·Rx·U^0.67·G^0.53·W^−0.067 = 0.236 µm
    h = film_thickness_m(G6205, 15.0, 300.0)
    assert h == pytest.approx(0.236e-6, rel=0.01)
    # u^0.67 with speed, W^−0.067 with load, U^0.67 with viscosity
    assert film_thickness_m(G6205, 30.0, 300.0) / h == pytest.approx(2**0.67, rel=1e-12)
    assert film_thickness_m(G6205, 15.0, 600.0) / h == pytest.approx(2**-0.067, rel=1e-12)
    assert film_thickness_m(G6205, 15.0, 300.0, viscosity_pa_s=0.0295) / h == pytest.approx(0.5**0.67)


def test_static_equilibrium_with_film_balances_the_load():
    p = ModelParameters(load_n=270.0)
    ang = math.radians(90.0) + 2 * math.pi * np.arange(9) / 9
    w = 0.25e-6
    y = static_equilibrium(p, ang, film_m=w)
    dx, dy = y[0] - y[2], y[1] - y[3]
    f = contact_force_n(dx * np.cos(ang) + dy * np.sin(ang) - p.clearance_m, kb_n_m1_5=p.kb_n_m1_5, film_m=w)
    fx, fy = np.sum(f * np.cos(ang)), np.sum(f * np.sin(ang))
    assert p.ks_n_m * y[0] + fx == pytest.approx(0.0, abs=1e-9 * p.load_n)
    assert p.ks_n_m * y[1] + fy == pytest.approx(p.load_n, rel=1e-9)
    assert p.kp_n_m * y[3] == pytest.approx(fy, rel=1e-9)
    # the film carries load a little before the nominal contact: the shaft sits slightly higher
    assert dy < static_equilibrium(p, ang)[1] - static_equilibrium(p, ang)[3]


def test_film_validation_and_label():
    for bad in (-1e-9, 6e-6, True, float("nan")):
        with pytest.raises(ParameterError, match="film_m"):
            simulate_record(0.0, n_samples=64, film_m=bad)
    kw = dict(bearing="6205", shaft_speed_hz=15.0, load_n=300.0, fs=25600.0, n_samples=1024, oversample=8)
    rec = simulate_record(0.0, realism=Realism(n_modes=None), **kw)
    assert rec.contact_film_m == pytest.approx(film_thickness_m(G6205, 15.0, 300.0))
    assert sidecar_labels(rec)["contact_film_m"] == rec.contact_film_m
    rec0 = simulate_record(0.0, realism=Realism(n_modes=None), film_m=0.0, **kw)
    assert sidecar_labels(rec0)["contact_film_m"] == 0.0
    # the paper's path: the same film by default (0.53 µm for the 6307 at 1500 rpm and 1 kN)
    paper = simulate_record(0.0, n_samples=256)
    assert paper.contact_film_m == pytest.approx(film_thickness_m(G6307, 25.0, 1000.0))
    assert 0.4e-6 < paper.contact_film_m < 0.7e-6
    assert simulate_record(0.0, n_samples=256, film_m=0.0).contact_film_m == 0.0


@pytest.mark.parametrize("load", [450.0, 550.0])
def test_healthy_bearing_on_the_paper_path_is_not_a_fault(load):
    """The paper's path at the loads where 2ψl is near 3 ball spacings (the 6307, 1500 rpm, 20 dB).

    Measured (seed 0): with the dry law the 450 N record read "outer race, width 2.03 mm (1.99–2.07)"
    and the 550 N one "outer race, not separable"; with the film both are "no fault"
    (``bench/bench_fault_type.py --healthy``: 87 / 600 → the figure in the README).
    """
    from diagnostics import diagnose

    def run(film_m):
        rec = simulate_record(0.0, load_n=load, snr_db=20.0, seed=0, film_m=film_m)
        return diagnose(np.asarray(rec.signal), rec.fs_hz, shaft_speed_hz=25.0, bearing="6307")

    wet = run(None)
    assert wet.fault_type == "none" and wet.width_mm is None
    dry = run(0.0)
    assert dry.fault_type == "outer_race"


@pytest.mark.parametrize("load", [150.0, 250.0, 280.0, 400.0])
def test_healthy_bearing_on_the_realistic_path_is_not_a_fault(load):
    """The load-zone entries of a healthy bearing: dry Hertz burst, the film's onset does not.

    Measured (900 rpm, 20 dB, 3 modes, seed 0; ``Z_tot`` over its 1 % threshold): dry 4.3 / 10.9 /
    10.9 / 2.8 at 150 / 250 / 280 / 400 N, and the detection calls 250 and 280 N (``Z_vc`` 63 and
    5 times its threshold: the VC lines vanish there, Tomović, Appl. Sci. 10 (2020) 670); with the
    film 0.00 / 0.07 / 0.2 / 0.00 and nothing called (real healthy recordings: 0.01–0.3).
    """
    from diagnostics.detection import detect_fault

    kw = dict(bearing="6205", shaft_speed_hz=15.0, fs=25600.0, n_samples=25600, oversample=8, snr_db=20.0,
              load_n=load, seed=0)
    ff = {"outer_race": G6205.bpfo_hz(15.0), "inner_race": G6205.bpfi_hz(15.0)}
    wet = detect_fault(np.asarray(simulate_record(0.0, realism=Realism(n_modes=3), **kw).signal), 25600.0,
                       fault_frequencies_hz=ff)
    assert wet.detected == ()
    assert wet.statistics["outer_race"] < 0.5
    if 240.0 <= load <= 300.0:  # the window the dry law could not pass
        dry_rec = simulate_record(0.0, realism=Realism(n_modes=3), film_m=0.0, **kw)
        dry = detect_fault(np.asarray(dry_rec.signal), 25600.0, fault_frequencies_hz=ff)
        assert "outer_race" in dry.detected


def test_kernel_softplus_table_matches_the_exact_law():
    # the kernels' tabulated softplus (simulator.contact._softplus_tail_table) against the numpy law
    from simulator.contact import FILM_CUTOFF, _film_force

    w = 0.5e-6
    d = np.random.default_rng(1).uniform(-FILM_CUTOFF * w, 1.5 * FILM_CUTOFF * w, 20_000)
    d = np.concatenate([d, [0.0, w, -w, FILM_CUTOFF * w * (1 - 1e-12)]])
    kernel = np.array([_film_force(x, KB, w) for x in d])
    exact = contact_force_n(d, kb_n_m1_5=KB, film_m=w)
    assert np.max(np.abs(kernel - exact) / np.maximum(exact, KB * w**1.5)) < 1e-9
    # continuous through the onset (the table matches g' = -1/2 at a = 0)
    eps = 1e-6 * w
    assert _film_force(eps, KB, w) - _film_force(-eps, KB, w) == pytest.approx(
        contact_force_n(eps, kb_n_m1_5=KB, film_m=w) - contact_force_n(-eps, kb_n_m1_5=KB, film_m=w), rel=1e-6
    )
