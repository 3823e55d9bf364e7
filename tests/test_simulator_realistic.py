"""The realistic simulation path (issue 11): finite-ball profile, transfer path, speed fluctuation, labels."""

from __future__ import annotations

import json
import math
import shlex

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from simulator import simulate_record
from simulator._integrator import static_equilibrium
from simulator.defect import _depth, depth_profile_m, drop_angle_rad, edge_drop_m, pack_geometry
from simulator.params import ModelParameters
from simulator.realistic import FluctuatingCageLaw, Realism, draw_fluctuation
from simulator.transfer import Mode, TransferPath, draw_transfer_path
from spall_core.bearing import get_bearing, width_to_angle
from spall_core.errors import ParameterError
from spall_io.sidecar import sidecar_labels

G6307 = get_bearing("6307")
R6307 = G6307.outer_race_diameter_m / 2  # 35.75 mm
r6307 = G6307.ball_diameter_m / 2  # 7 mm
KW = {"race_radius_m": R6307, "ball_radius_m": r6307}


# -- geometry ----------------------------------------------------------------------------------
def test_ball_bridging_a_2mm_spall_sinks_by_the_pythagorean_drop():
    # a 7 mm ball resting on both edges of a 2 mm chord of the 35.75 mm raceway: the chord's midpoint
    # lies sqrt(R² − 1) mm from the bearing centre, the ball centre sqrt(r² − 1) mm inside it, so the
    # drop is sqrt(R² − 1) − sqrt(r² − 1) − (R − r) = 0.0578080188832 mm (decimal arithmetic); on a
    # flat surface it would be r − sqrt(r² − 1) = 0.0717967697245 mm (concavity: ×(R − r)/R)
    dphi = float(width_to_angle(2e-3, G6307))
    u = depth_profile_m(dphi / 2, defect_angle_rad=dphi, depth_m=1e-3, **KW)
    assert u == pytest.approx(57.8080188832307e-6, rel=1e-9)
    assert edge_drop_m(dphi / 2, **KW) == pytest.approx(u, rel=1e-12)


@given(st.floats(1e-5, 0.15))
def test_edge_drop_touches_the_edge_exactly(psi):
    # law of cosines: the ball centre at (R − r + e, ψ) is at distance r from the edge point (R, 0)
    e = edge_drop_m(psi, **KW)
    if not np.isfinite(e):
        assert R6307 * math.sin(psi) >= r6307
        return
    rho = R6307 - r6307 + e
    dist = math.sqrt(rho**2 + R6307**2 - 2 * rho * R6307 * math.cos(psi))
    assert dist == pytest.approx(r6307, rel=1e-12)
    assert float(drop_angle_rad(e, **KW)) == pytest.approx(psi, rel=1e-6)


def test_small_angle_drop_uses_the_relative_curvature():
    # e ≈ (Rψ)²/(2 r_eff), 1/r_eff = 1/r − 1/R: the concave race is not negligible (24 % for the 6307)
    psi = 1e-3
    r_eff = 1.0 / (1.0 / r6307 - 1.0 / R6307)
    assert edge_drop_m(psi, **KW) == pytest.approx((R6307 * psi) ** 2 / (2 * r_eff), rel=1e-5)


def test_profile_is_zero_outside_capped_by_depth_and_symmetric():
    dphi = float(width_to_angle(4e-3, G6307))
    psi = np.linspace(-0.01, dphi + 0.01, 2001)
    u = depth_profile_m(psi, defect_angle_rad=dphi, depth_m=50e-6, **KW)
    assert np.all(u[(psi < 0) | (psi > dphi)] == 0.0)
    assert u.max() == pytest.approx(50e-6) and np.all(u >= 0)
    inside = (psi >= 0) & (psi <= dphi)
    mirrored = depth_profile_m(dphi - psi[inside], defect_angle_rad=dphi, depth_m=50e-6, **KW)
    np.testing.assert_allclose(u[inside], mirrored, rtol=1e-9, atol=1e-15)


def test_compiled_profile_equals_the_numpy_profile():
    dphi = float(width_to_angle(3e-3, G6307))
    phid = 1.3
    geo = pack_geometry(race_radius_m=R6307, ball_radius_m=r6307, depth_m=40e-6, defect_position_rad=phid,
                        defect_angle_rad=dphi, ball_path=True)  # fmt: skip
    for psi in np.linspace(0.0, dphi, 97):
        phi = phid + psi
        want = depth_profile_m(psi, defect_angle_rad=dphi, depth_m=40e-6, **KW)
        assert _depth(math.cos(phi), math.sin(phi), geo) == pytest.approx(want, rel=1e-9, abs=1e-16)
    geo[7] = 0.0  # the paper's rectangle
    assert _depth(math.cos(phid + 0.01), math.sin(phid + 0.01), geo) == 40e-6


# -- the kernel against the paper's kernel -----------------------------------------------------
@pytest.mark.parametrize("film_m", [None, 0.0])
def test_rectangle_through_the_realistic_kernel_reproduces_the_paper_model(film_m):
    base = simulate_record(2e-3, n_samples=2048, slip=0.01, seed=5, film_m=film_m)
    rect = simulate_record(
        2e-3,
        n_samples=2048,
        slip=0.01,
        seed=5,
        film_m=film_m,
        realism=Realism(ball_path=False, ball_inertia=False, n_modes=None),
    )
    np.testing.assert_allclose(rect.signal, base.signal, rtol=0, atol=1e-9 * np.abs(base.signal).max())
    np.testing.assert_array_equal(rect.entries_s, base.entries_s)
    lab = sidecar_labels(rect)
    # the rectangle's ball re-contacts at the exit instant (within one integration step)
    imp = np.array(lab["impact_s"], dtype=float)
    assert np.all(np.abs(imp - np.array(lab["reload_s"])) <= 1.0 / lab["internal_rate_hz"])
    assert set(lab["n_contact_changes"]) == {2}


def test_varying_speed_rotation_path_reproduces_the_paper_kernel_with_drift():
    # with speed drift the paper's kernel evaluates the cage angle exactly at every stage; the
    # realistic kernel rotates it by exact increments (its fast path for drift and fluctuation)
    kw = {"n_samples": 4096, "slip": 0.01, "speed_drift": 0.2, "seed": 2}
    base = simulate_record(2e-3, **kw)
    rect = simulate_record(2e-3, **kw, realism=Realism(ball_path=False, ball_inertia=False, n_modes=None))
    np.testing.assert_allclose(rect.signal, base.signal, rtol=0, atol=1e-9 * np.abs(base.signal).max())


def test_default_sidecar_has_no_realistic_keys():
    lab = sidecar_labels(simulate_record(2e-3, n_samples=512))
    assert "impact_s" not in lab and "transfer_path" not in lab and "realistic" not in lab


# -- physics of the finite ball ----------------------------------------------------------------
def _approach_without_ball(params, geometry, phi):
    others = phi + 2 * math.pi * np.arange(1, geometry.n_balls) / geometry.n_balls
    y = static_equilibrium(params, others)
    return (y[0] - y[2]) * math.cos(phi) + (y[1] - y[3]) * math.sin(phi) - params.clearance_m


@pytest.mark.parametrize(
    ("bearing", "load", "width"), [("6307", 1000.0, 2e-3), ("6307", 1000.0, 4e-3), ("6205", 500.0, 4e-3)]
)
def test_exit_impact_comes_where_the_trailing_edge_meets_the_quasi_static_approach(bearing, load, width):
    # at re-contact the ball carries no force, so the shaft sits in the equilibrium of the bearing
    # without it; its approach δ1 fixes the angle ψ* before the trailing edge where the edge allows
    # δ1. Measured (bench/realistic_events.py): within 0.02·T at these sizes (shaft dynamics).
    g = get_bearing(bearing)
    params = ModelParameters(load_n=load, depth_m=50e-6)
    rec = simulate_record(
        width, bearing=g, params=params, n_samples=2048, realism=Realism(n_modes=None, ball_inertia=False)
    )
    lab = sidecar_labels(rec)
    dphi = rec.defect_angle_rad
    kw = {"race_radius_m": g.outer_race_diameter_m / 2, "ball_radius_m": g.ball_diameter_m / 2}
    d1 = _approach_without_ball(params, g, params.defect_position_rad + dphi / 2)
    psi_star = float(drop_angle_rad(d1, **kw))
    t = rec.t_ab_s
    entry = np.array(lab["entry_onset_s"])
    impact = np.array(lab["impact_s"], dtype=float) - entry
    loss = np.array(lab["contact_loss_s"], dtype=float) - entry
    assert rec.n_passages >= 5 and set(lab["n_contact_changes"]) == {2}
    np.testing.assert_allclose(impact / t, 1.0 - psi_star / dphi, atol=0.02)
    # the loss comes before the quasi-static δ1 prediction (the shaft lags behind the unloading)
    # but after the healthy approach δ0 is used up
    d0 = lab["static_approach_at_defect_m"]
    psi0 = float(drop_angle_rad(d0, **kw))
    assert np.all((loss > psi0 / dphi * t) & (loss < psi_star / dphi * t))


def test_shallow_spall_under_load_never_unloads():
    # h = 10 µm below the ~18 µm approach of the 6307 at 1 kN: a dip of the force, no impact at all
    rec = simulate_record(
        2e-3, depth_m=10e-6, n_samples=1024, realism=Realism(n_modes=None, ball_inertia=False)
    )
    lab = sidecar_labels(rec)
    assert set(lab["n_contact_changes"]) == {0}
    assert all(v is None for v in lab["impact_s"] + lab["contact_loss_s"])


# -- transfer path -----------------------------------------------------------------------------
def test_drawn_modes_are_the_peaks_of_the_response():
    fs = 409600.0
    path = draw_transfer_path(np.random.default_rng(4), fs=51200.0, n_modes=4)
    assert len(path.modes) == 4
    assert all(2000 <= m.freq_hz <= 20000 and 0.01 <= m.damping <= 0.05 for m in path.modes)
    assert all(3 <= abs(m.gain) <= 30 for m in path.modes)
    assert 25000 <= path.sensor_freq_hz <= 35000
    # each mode alone: |H| peaks at its frequency with its gain (prewarped bilinear: exact)
    for m in path.modes:
        one = TransferPath(modes=(m,), direct_gain=0.0, sensor_freq_hz=None)
        f = m.freq_hz * np.linspace(0.9, 1.1, 4001)
        h = np.abs(one.frequency_response(f, fs))
        assert f[np.argmax(h)] == pytest.approx(m.freq_hz, rel=1e-3)
        assert h.max() == pytest.approx(abs(m.gain), rel=1e-4)


def test_transfer_path_filter_matches_its_frequency_response():
    fs = 409600.0
    path = TransferPath(modes=(Mode(freq_hz=3000.0, damping=0.02, gain=-10.0),), sensor_freq_hz=30000.0)
    t = np.arange(int(0.2 * fs)) / fs
    for f in (1000.0, 3000.0, 12000.0):
        y = path.apply(np.sin(2 * np.pi * f * t), fs)[len(t) // 2 :]  # after the transient
        want = abs(path.frequency_response(np.array([f]), fs)[0])
        assert np.sqrt(2 * np.mean(y**2)) == pytest.approx(want, rel=2e-3)


def test_transfer_path_draws_follow_the_seed_and_are_in_the_labels():
    kw = {"n_samples": 4096, "fs": 25600.0, "oversample": 8, "bearing": "6205"}
    a = sidecar_labels(simulate_record(2e-3, seed=1, realism=Realism(n_modes=3), **kw))
    b = sidecar_labels(simulate_record(2e-3, seed=1, realism=Realism(n_modes=3), **kw))
    c = sidecar_labels(simulate_record(2e-3, seed=2, realism=Realism(n_modes=3), **kw))
    assert a["transfer_path"] == b["transfer_path"] != c["transfer_path"]
    assert len(a["transfer_path"]["modes"]) == 3
    assert all(m["freq_hz"] <= 0.45 * 25600 for m in a["transfer_path"]["modes"])
    assert a["measured_signal"].startswith("sensor")


def test_transfer_path_validation():
    with pytest.raises(ParameterError, match="damping"):
        Mode(freq_hz=3000.0, damping=0.0, gain=1.0)
    with pytest.raises(ParameterError, match="n_modes"):
        draw_transfer_path(np.random.default_rng(0), fs=51200.0, n_modes=21)
    with pytest.raises(ParameterError, match="in-band room"):
        draw_transfer_path(np.random.default_rng(0), fs=4000.0, n_modes=2)
    with pytest.raises(ParameterError, match="oversample"):
        simulate_record(2e-3, fs=15360.0, oversample=7, n_samples=512, realism=Realism(n_modes=0))
    with pytest.raises(ParameterError, match="n_modes"):
        Realism(n_modes=-1)
    with pytest.raises(ParameterError, match="speed_fluctuation"):
        Realism(speed_fluctuation=0.5)


# -- speed fluctuation and labels --------------------------------------------------------------
def test_fluctuating_law_inverts_exactly():
    fl = draw_fluctuation(np.random.default_rng(3), rms=0.02, band_hz=(0.2, 2.0))
    law = FluctuatingCageLaw(60.0, 0.001, 0.5, fl)
    t = np.linspace(0.0, 3.0, 301)
    np.testing.assert_allclose(law.time(law.angle(t)), t, rtol=0, atol=1e-12)
    dev = law.speed(np.linspace(0, 200, 200001)) / 60.0 - 1.0 - 0.002 * (np.linspace(0, 200, 200001) - 0.5)
    assert np.sqrt(np.mean(dev**2)) == pytest.approx(0.02, rel=0.05)


def test_labels_are_present_consistent_and_follow_the_actual_speed():
    rec = simulate_record(
        2e-3, bearing="6205", shaft_speed_hz=20.0, fs=51200.0, n_samples=51200, oversample=8, slip=0.01,
        snr_db=5.0, seed=9, realism=Realism(n_modes=3, speed_fluctuation=0.01),
    )  # fmt: skip
    lab = json.loads(json.dumps(sidecar_labels(rec), allow_nan=False))
    n = lab["n_passages"]
    keys = ("entry_onset_s", "contact_loss_s", "impact_s", "bottom_contact_s", "reload_s",
            "n_contact_changes", "passage_t_ab_s", "passage_cage_speed_rad_s")  # fmt: skip
    assert n > 50 and all(len(lab[k]) == n for k in keys)
    e, lo, im, re = (
        np.array(lab[k], dtype=float) for k in ("entry_onset_s", "contact_loss_s", "impact_s", "reload_s")
    )
    np.testing.assert_array_equal(e, lab["entries_s"])
    np.testing.assert_array_equal(re, lab["exits_s"])
    assert np.all((e < lo) & (lo < im) & (im < re))
    # each passage's kinematic T follows the speed: it varies by ~the fluctuation, not the slip
    t_ab = np.array(lab["passage_t_ab_s"])
    np.testing.assert_allclose(t_ab, re - e, rtol=1e-12)
    assert 0.002 < np.std(t_ab) / lab["t_ab_s"] < 0.03
    speed = np.array(lab["passage_cage_speed_rad_s"])
    np.testing.assert_allclose(speed * t_ab, rec.defect_angle_rad, rtol=1e-12)
    comps = lab["speed_fluctuation"]["components"]
    assert len(comps) == 3 and all(0.2 <= c["freq_hz"] <= 2.0 for c in comps)


# -- CLI and recipes -----------------------------------------------------------------------------
def test_cli_realistic_example_from_help_runs(tmp_path, monkeypatch, capsys):
    from spall.cli import main
    from spall.cli.simulate import EXAMPLES

    monkeypatch.chdir(tmp_path)
    lines = EXAMPLES.splitlines()
    starts = [i for i, line in enumerate(lines) if line.strip().startswith("spall simulate --realistic")]
    assert len(starts) == 2
    for i in starts:
        cmd = lines[i].strip()
        while cmd.endswith("\\"):
            i += 1
            cmd = cmd[:-1] + " " + lines[i].strip()
        argv = shlex.split(cmd)[1:]
        assert main(argv) == 0
    lab = json.loads((tmp_path / "real.json").read_text())
    assert lab["realistic"]["n_modes"] == 3 and lab["fs_hz"] == 51200.0 and len(lab["impact_s"]) > 20
    rect = json.loads((tmp_path / "rect.json").read_text())
    assert rect["realistic"]["ball_path"] is False and rect["transfer_path"] is None


def test_cli_realistic_flags_need_realistic(tmp_path, capsys):
    from spall.cli import main

    out = tmp_path / "x.npz"
    assert main(["simulate", "--width-mm", "2", "--modes", "3", "--out", str(out)]) == 2
    assert "--realistic" in capsys.readouterr().err
    assert main(["simulate", "--width-mm", "2", "--massless-ball", "--out", str(out)]) == 2
    assert "--massless-ball" in capsys.readouterr().err
    assert main(["simulate", "--realistic", "--modes", "3", "--no-transfer-path", "--width-mm", "2",
                 "--out", str(out)]) == 2  # fmt: skip
    assert not list(tmp_path.iterdir())


def test_realistic_recipe_keys_keep_old_fingerprints():
    from spall.dataset import parse_recipe

    base = "[dataset]\nmaster_seed = 1\n[parameters]\nwidth_mm = 2\nn_samples = 4096\noversample = 10\n"
    assert (
        parse_recipe(base).fingerprint() == parse_recipe(base + "realistic = 0\nn_modes = 3\n").fingerprint()
    )
    assert parse_recipe(base).fingerprint() != parse_recipe(base + "realistic = 1\n").fingerprint()


def test_realistic_recipes_parse_and_the_smoke_recipe_generates(tmp_path):
    from conftest import PROJECT_ROOT

    from spall.dataset import expand_recipe, generate_dataset, load_recipe, read_manifest

    full = load_recipe(PROJECT_ROOT / "datasets" / "realistic.toml")
    specs = expand_recipe(full)
    assert 150 <= len(specs) <= 250
    assert all(s.params["realistic"] == 1 and s.params["bearing"] == "6205" for s in specs)
    ext = [2 * math.degrees(math.asin(s.params["width_mm"] / 46.97872)) for s in specs]
    assert 0.99 <= min(ext) and max(ext) <= 10.01
    smoke = load_recipe(PROJECT_ROOT / "datasets" / "realistic_smoke.toml")
    generate_dataset(smoke, tmp_path / "ds", workers=1)
    rows = read_manifest(tmp_path / "ds")
    assert len(rows) == 8
    for row in rows:
        lab = json.loads((tmp_path / "ds" / row["sidecar"]).read_text())
        assert lab["transfer_path"]["modes"] and len(lab["impact_s"]) == lab["n_passages"]


# -- ball inertia (simulator.ball) ---------------------------------------------------------------
def test_ball_mass_and_contact_split_reference_values():
    from simulator.ball import ball_mass_kg, ball_mode_hz, contact_stiffness

    # 7,800 kg/m³ × π × (7.94 mm)³ / 6 = 2.044348 g (6205), × (14 mm)³ = 11.20669 g (6307) (decimal)
    assert ball_mass_kg(7.94e-3) == pytest.approx(2.04434756e-3, rel=1e-8)
    assert ball_mass_kg(14e-3) == pytest.approx(11.20668931e-3, rel=1e-8)
    # two equal contacts in series carry the same force at half the approach each: kb δ^1.5
    kb = 1.8978e10
    kc = contact_stiffness(kb)
    delta = 12e-6
    assert kc * (delta / 2) ** 1.5 == pytest.approx(kb * delta**1.5, rel=1e-12)
    # ball mode: two contacts in parallel, each dF/dδ = 1.5 kc δc^0.5 at the force's δc
    f = 300.0
    dc = (f / kc) ** (2 / 3)
    want = math.sqrt(2 * 1.5 * kc * math.sqrt(dc) / 2.044e-3) / (2 * math.pi)
    assert ball_mode_hz(f, mass_kg=2.044e-3, kb_n_m1_5=kb) == pytest.approx(want, rel=1e-9)


def _hf_at_impacts(rec, lab, fs):
    """RMS of yp'' in 5–20 kHz in [impact − 0.1 ms, exit + 0.3 ms] (bench/realistic_events.py)."""
    from scipy import signal as sps

    x = sps.sosfiltfilt(
        sps.butter(6, [5000.0, 20000.0], btype="band", fs=fs, output="sos"), rec.outer_race_signal
    )
    t = np.arange(x.size) / fs
    win = np.zeros(x.size, bool)
    for v, b in zip(lab["impact_s"], lab["reload_s"], strict=True):
        if v is not None:
            win |= (t > v - 0.1e-3) & (t < b + 0.3e-3)
    return math.sqrt(np.mean(x[win] ** 2))


@pytest.mark.parametrize(("bearing", "load", "factor"), [("6307", 500.0, 5.0), ("6205", 50.0, 2.0)])
def test_ball_inertia_makes_the_exit_impact_broadband(bearing, load, factor):
    # measured (bench/realistic_events.py, 2 mm, 100 µm, 1500 rpm): the 5–20 kHz RMS of yp'' over
    # the exit event is 8.9x (6307, 500 N) and 2.8x (6205, 50 N) the massless ball's; the massless
    # re-load is a smooth force rise, the ball with mass is struck by the trailing edge
    fs = 51200.0
    out = {}
    for inertia in (False, True):
        rec = simulate_record(
            2e-3, bearing=bearing, shaft_speed_hz=25.0, fs=fs, n_samples=4096, oversample=8, load_n=load,
            depth_m=100e-6, keep_outer_race=True, realism=Realism(n_modes=None, ball_inertia=inertia),
        )  # fmt: skip
        out[inertia] = (_hf_at_impacts(rec, sidecar_labels(rec), fs), sidecar_labels(rec))
    assert out[True][0] > factor * out[False][0]
    # the free ball falls less deep than the profile allows, so the trailing edge strikes it earlier
    # than the massless ball's re-load
    imp = {
        k: np.nanmedian(np.array(v[1]["impact_s"], float) - np.array(v[1]["entry_onset_s"]))
        for k, v in out.items()
    }
    assert imp[True] < imp[False]


def test_ball_inertia_labels_are_consistent():
    rec = simulate_record(
        3e-3, bearing="6205", shaft_speed_hz=15.0, fs=25600.0, n_samples=25600, oversample=10, slip=0.01,
        load_n=400.0, depth_m=80e-6, snr_db=5.0, seed=4, realism=Realism(n_modes=3, speed_fluctuation=0.005),
    )  # fmt: skip
    lab = json.loads(json.dumps(sidecar_labels(rec), allow_nan=False))
    e, lo, im, re = (
        np.array(lab[k], dtype=float) for k in ("entry_onset_s", "contact_loss_s", "impact_s", "reload_s")
    )
    assert lab["n_passages"] > 40
    hard = np.array(lab["hardest_impact_s"], dtype=float)
    assert np.all((e < lo) & (lo < im) & (im <= hard) & (hard < re))
    # loaded at the entry and at the exit: every opening is closed again
    changes = np.array(lab["n_contact_changes"])
    assert np.all(changes >= 2) and np.all(changes % 2 == 0)
    info = lab["ball_inertia"]
    assert info["ball_mass_kg"] == pytest.approx(2.04438e-3, rel=1e-4)
    # sub-steps: at least 10 per ball-mode period at 1.5x the largest static ball load
    assert info["substeps_in_defect"] >= 2 and lab["event_times_rate_hz"] >= 700e3
    assert lab["realistic"]["ball_inertia"] is True


def test_ball_inertia_converges_with_the_internal_rate():
    # ×8 (409.6 kHz, 2 sub-steps in the defect) against ×32: impacts within 1 µs (measured 0.4 µs),
    # the 5–20 kHz waveform of yp'' within 3 % (measured 1.1 %, part of it the different anti-alias filters)
    from scipy import signal as sps

    sos = sps.butter(6, [5000.0, 20000.0], btype="band", fs=51200.0, output="sos")
    res = []
    for k in (8, 32):
        rec = simulate_record(
            2e-3, bearing="6205", shaft_speed_hz=25.0, fs=51200.0, n_samples=4096, oversample=k,
            load_n=1000.0, depth_m=100e-6, keep_outer_race=True, realism=Realism(n_modes=None),
        )  # fmt: skip
        res.append(
            (sps.sosfiltfilt(sos, rec.outer_race_signal), np.array(sidecar_labels(rec)["impact_s"], float))
        )
    (y8, i8), (y32, i32) = res
    assert np.max(np.abs(i8 - i32)) < 1e-6
    assert np.sqrt(np.mean((y8 - y32) ** 2) / np.mean(y32**2)) < 0.03


def test_ball_inertia_runtime_guard():
    import time

    kw = {"bearing": "6205", "shaft_speed_hz": 20.0, "fs": 51200.0, "oversample": 8, "seed": 3}
    simulate_record(4e-3, n_samples=2048, realism=Realism(), **kw)  # compiled / loaded from cache
    t = time.perf_counter()
    simulate_record(4e-3, n_samples=51200, snr_db=10.0, realism=Realism(speed_fluctuation=0.005), **kw)
    # measured 0.3 s on the shared 2-core machine (massless: 0.13 s); loose for a loaded machine
    assert time.perf_counter() - t < 5.0


def test_ball_inertia_validation():
    with pytest.raises(ParameterError, match="ball_path"):
        Realism(ball_path=False)
    with pytest.raises(ParameterError, match="contact_damping"):
        Realism(contact_damping=1.5)
    assert Realism(ball_path=False, ball_inertia=False).to_dict()["ball_inertia"] is False


def _passage_contrast_db(rec, lab, band):
    """Peak of the passage-averaged squared envelope in ``band`` over its level before the entry, dB."""
    from scipy import signal as sps

    fs = rec.fs_hz
    y = sps.sosfiltfilt(sps.butter(4, list(band), btype="band", fs=fs, output="sos"), rec.signal)
    env = np.abs(sps.hilbert(y)) ** 2
    n0, n1 = int(1.5 * rec.t_ab_s * fs), int(1.6 * rec.t_ab_s * fs)
    segs = [env[i - n0 : i + n1] for i in np.round(np.array(lab["entry_onset_s"]) * fs).astype(int)
            if i - n0 >= 0 and i + n1 < env.size]  # fmt: skip
    m = np.mean(segs, axis=0)
    return 10 * math.log10(m.max() / np.median(m[: int(rec.t_ab_s * fs)]))


def test_ball_inertia_lifts_the_hf_passage_envelope_like_real_recordings():
    # HIT-SM MFS (shared/data/hit_sm_mfs/SOURCE.md): the passage-averaged squared envelope rises 30–36
    # dB above the background, a weak entry then a strong exit impact. A 5° spall at 600 rpm, 100 N,
    # 4 modes, 20 dB, 1.5 s: in 5–20 kHz the ball with mass rises 32.3 dB, the massless ball 12.6 dB
    # (seeds 1–3: 28.5–32.9 dB vs 5.9–19.5 dB, difference 10.2–22.6 dB); in 1–20 kHz both are
    # dominated by the 2–5 kHz re-load ringing (3 s records: 35 / 32 dB)
    g = get_bearing("6205")
    kw = {"bearing": g, "shaft_speed_hz": 10.0, "fs": 51200.0, "n_samples": 76800, "oversample": 8,
          "load_n": 100.0, "depth_m": 100e-6, "snr_db": 20.0, "seed": 3001, "slip": 0.01}  # fmt: skip
    width = g.outer_race_diameter_m * math.sin(math.radians(5.0) / 2)
    c = {}
    for inertia in (True, False):
        rec = simulate_record(width, **kw, realism=Realism(n_modes=4, ball_inertia=inertia))
        c[inertia] = _passage_contrast_db(rec, sidecar_labels(rec), (5000.0, 20000.0))
    assert c[True] > 25.0 and c[True] - c[False] > 10.0
