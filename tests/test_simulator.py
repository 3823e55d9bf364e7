"""The simulator: parameters, ground truth, acquisition chain, noise, slip, determinism (issue 2).

Physics oracles: the kinematics of Cui et al. (2016) Eq. 2–13 (labels), the step signs of §2 (A down,
B up and larger), periodicity at To, and the SNR definition of the model spec.
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from simulator import ModelParameters, simulate_record
from simulator.verify import detect_passages
from spall_core.bearing import get_bearing
from spall_core.errors import ParameterError
from spall_io.sidecar import sidecar_labels

G6307 = get_bearing("6307")
FS_RIG = 15360.0
TO_1500 = 1.0 / G6307.bpfo_hz(25.0)  # 13.218 ms


@pytest.fixture(scope="module")
def rig_2mm():
    # half a rig record is enough for every property below (20 passages)
    return simulate_record(2e-3, n_samples=4096, keep_outer_race=True)


# -- parameters -------------------------------------------------------------------------------
def test_table1_defaults():
    p = ModelParameters()
    # Cui et al. (2016) Table 1, plus the spec's values for what the paper leaves out
    assert p.kr_n_m == pytest.approx(8.8826e9, rel=1e-4)
    assert p.cr_n_s_m == pytest.approx(9424.8, rel=1e-4)
    assert p.cp_n_s_m / (2 * math.sqrt(p.kp_n_m * p.mp_kg)) == pytest.approx(0.080, abs=5e-4)
    assert (p.ms_kg, p.mp_kg, p.mr_kg) == (1.2638, 12.638, 1.0)
    assert (p.ks_n_m, p.cs_n_s_m, p.kp_n_m, p.kb_n_m1_5) == (4.241e4, 1376.8, 15.1056e6, 1.8978e10)
    assert (p.clearance_m, p.load_n, p.depth_m) == (5e-6, 1000.0, 50e-6)
    assert (p.defect_position_rad, p.cage_angle0_rad) == (math.pi / 2, math.pi)
    d = p.to_dict()
    assert ModelParameters.from_dict(d) == p
    assert {"kr_n_m", "cr_n_s_m", "ks_n_m", "load_n"} <= set(d)


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"ms_kg": -1.0}, r"'ms_kg' model parameter must be > 0\. Got -1\.0"),
        ({"kb_n_m1_5": 0.0}, "'kb_n_m1_5' model parameter must be > 0"),
        ({"cs_n_s_m": -5.0}, "'cs_n_s_m' model parameter must be >= 0"),
        ({"load_n": float("nan")}, "'load_n' model parameter must be finite"),
        ({"depth_m": 50.0}, "micrometres"),
        ({"clearance_m": 5.0}, "micrometres"),
        ({"resonator_damping_ratio": 1.5}, "must be < 1"),
        ({"defect_position_rad": 90.0}, "degrees"),
        ({"mr_kg": "heavy"}, "must be a real number"),
    ],
)
def test_parameter_validation(changes, match):
    with pytest.raises(ParameterError, match=match):
        ModelParameters(**changes)


def test_parameter_replace_and_unknown_field():
    p = ModelParameters().replace(ks_n_m=7.4e7)
    assert p.ks_n_m == 7.4e7
    with pytest.raises(ParameterError, match=r"unknown model parameter\(s\) \['kp'\]"):
        ModelParameters().replace(kp=1.0)
    with pytest.raises(ParameterError, match="disagrees"):
        ModelParameters.from_dict({**ModelParameters().to_dict(), "kr_n_m": 1.0})


# -- ground truth -----------------------------------------------------------------------------
def test_labels_follow_the_kinematics(rig_2mm):
    rec = rig_2mm
    wc = G6307.cage_speed_rad_s(25.0)
    assert rec.cage_speed_rad_s == pytest.approx(59.417, abs=5e-4)
    assert rec.bpfo_hz == pytest.approx(75.652, abs=5e-4)
    assert rec.defect_angle_rad == pytest.approx(2 * math.asin(2e-3 / 71.5e-3), rel=1e-12)
    assert rec.t_ab_s == pytest.approx(rec.defect_angle_rad / wc, rel=1e-12)
    np.testing.assert_allclose(rec.exits_s - rec.entries_s, rec.t_ab_s, rtol=1e-9)
    np.testing.assert_allclose(np.diff(rec.entries_s), TO_1500, rtol=1e-9)
    # ball numbering of Eq. 2 (j = 1..nb): with φ0 = π the balls reach φd in the order 4, 3, 2, 1, 8, ...
    assert rec.ball_index[:5].tolist() == [4, 3, 2, 1, 8]
    assert rec.n_passages == 20
    assert rec.entries_s[0] >= 0 and rec.exits_s[-1] <= (rec.n_samples - 1) / rec.fs_hz


def test_paper_eq12_sixth_ball_enters_at_2pi_over_nb_wc():
    # Cui et al. Eq. 12: with φ0 = π and φd = π/2 ball 6 enters at model time t = 2π/(nb·ωc)
    rec = simulate_record(0.5e-3, fs_hz=983040.0, oversample=1, n_samples=5000, settle_s=0.01)
    assert rec.model_time_of_first_sample_s == math.ceil(0.01 * 983040) / 983040  # whole samples
    assert rec.ball_index.tolist() == [6]
    t_model = rec.entries_s[0] + rec.model_time_of_first_sample_s
    assert t_model == pytest.approx(2 * math.pi / (8 * rec.cage_speed_rad_s), abs=1e-12)


def test_a_is_a_downward_step_and_b_a_larger_upward_step(rig_2mm):
    # at the rig rate the 15 kHz resonator is filtered out: the record is the band-limited yp''
    x, fs = rig_2mm.clean_signal, rig_2mm.fs_hz
    for a, b in zip(rig_2mm.entries_s, rig_2mm.exits_s, strict=True):
        ia, ib = int(a * fs), int(b * fs)  # the event lies between samples i and i + 1
        step_a = x[ia + 1] - x[ia - 1]
        step_b = x[ib + 1] - x[ib - 1]
        assert step_a < 0 < step_b
        assert step_b / -step_a > 1.5  # band-limited, so it depends on the sub-sample phase
    o = rig_2mm.outer_race_signal
    ia = int(rig_2mm.entries_s[3] * fs)
    assert o[ia + 1] - o[ia - 1] < 0


def test_kinks_in_raw_yb_have_the_step_signs():
    fs = 983040.0
    rec = simulate_record(2e-3, fs_hz=fs, oversample=1, n_samples=round(0.03 * fs), keep_outer_race=True)
    p = detect_passages(rec.clean_signal, fs)
    assert p.entries_s.size == rec.n_passages == 3
    assert np.all(p.entry_jumps < 0) and np.all(p.exit_jumps > 0)
    # raw outer-race acceleration: a clean step down at A, up at B and 2.5–3× larger (model spec)
    o = rec.outer_race_signal
    ia = (rec.entries_s * fs).astype(int)
    ib = (rec.exits_s * fs).astype(int)
    step_a, step_b = o[ia + 1] - o[ia], o[ib + 1] - o[ib]
    assert np.all(step_a < -40) and np.all(step_b > 100)
    np.testing.assert_allclose(step_b / -step_a, 2.72, atol=0.1)
    # labels agree with the signal to a fraction of a microsecond
    np.testing.assert_allclose(p.entries_s, rec.entries_s, atol=0.2e-6)
    np.testing.assert_allclose(p.exits_s, rec.exits_s, atol=0.2e-6)
    # impacts repeat at To (found in the signal)
    np.testing.assert_allclose(np.diff(p.entries_s), TO_1500, rtol=2e-5)


def test_impacts_repeat_at_to_in_the_rig_record(rig_2mm):
    x = rig_2mm.clean_signal - rig_2mm.clean_signal.mean()
    fs = rig_2mm.fs_hz
    lags = np.arange(int(0.5 * TO_1500 * fs), int(1.5 * TO_1500 * fs))
    r = np.array([np.dot(x[:-lag], x[lag:]) / np.dot(x[:-lag], x[:-lag]) for lag in lags])
    assert abs(lags[np.argmax(r)] - TO_1500 * fs) <= 1.0  # 203.0 samples
    assert r.max() > 0.9


def test_healthy_bearing_has_no_passages():
    rec = simulate_record(0.0, n_samples=2048)
    assert rec.n_passages == 0 and rec.t_ab_s == 0.0
    # only the slow ball-pass modulation of the load zone remains: far below a defect's steps
    assert np.max(np.abs(rec.clean_signal)) < 2.0


def test_resonance_in_band_rings():
    rec = simulate_record(2e-3, resonance_hz=3500.0, n_samples=2048)
    f = np.fft.rfftfreq(rec.n_samples, 1 / rec.fs_hz)
    spec = np.abs(np.fft.rfft(rec.clean_signal * np.hanning(rec.n_samples)))
    assert abs(f[np.argmax(spec)] - 3500.0) < 200.0
    assert rec.params.resonance_hz == 3500.0 and sidecar_labels(rec)["resonance_hz"] == 3500.0


# -- noise, slip, drift, seeds -------------------------------------------------------------------
@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("snr_db", [10.0, 0.0, -5.0])
def test_noise_has_the_requested_snr(rig_2mm, snr_db, seed):
    rec = simulate_record(2e-3, n_samples=4096, snr_db=snr_db, seed=seed)
    np.testing.assert_array_equal(rec.clean_signal, rig_2mm.clean_signal)
    noise = rec.signal - rec.clean_signal
    measured = 10 * math.log10(np.mean(rec.clean_signal**2) / np.mean(noise**2))
    assert measured == pytest.approx(snr_db, abs=0.2)
    assert rec.noise_sigma == pytest.approx(math.sqrt(np.mean(rec.clean_signal**2) / 10 ** (snr_db / 10)))
    assert abs(np.mean(noise)) < 4 * rec.noise_sigma / math.sqrt(rec.n_samples)


def test_same_seed_same_output_different_seed_different_noise():
    a = simulate_record(2e-3, n_samples=2048, snr_db=5, slip=0.01, seed=11)
    b = simulate_record(2e-3, n_samples=2048, snr_db=5, slip=0.01, seed=11)
    c = simulate_record(2e-3, n_samples=2048, snr_db=5, slip=0.01, seed=12)
    assert a.signal.tobytes() == b.signal.tobytes()
    np.testing.assert_array_equal(a.entries_s, b.entries_s)
    assert not np.allclose(a.signal - a.clean_signal, c.signal - c.clean_signal)
    assert not np.allclose(a.entries_s, c.entries_s)
    # SeedSequence and Generator seeds work and are reproducible
    ss = simulate_record(2e-3, n_samples=512, snr_db=5, seed=np.random.SeedSequence(11))
    assert ss.signal.tobytes() == simulate_record(2e-3, n_samples=512, snr_db=5, seed=11).signal.tobytes()
    g1 = simulate_record(2e-3, n_samples=512, snr_db=5, seed=np.random.default_rng(5))
    g2 = simulate_record(2e-3, n_samples=512, snr_db=5, seed=np.random.default_rng(5))
    assert g1.signal.tobytes() == g2.signal.tobytes()


def test_slip_jitters_passages_but_not_t_ab():
    rec = simulate_record(2e-3, n_samples=8 * 8192, slip=0.02, seed=3)  # ~320 passages
    intervals = np.diff(rec.entries_s) / TO_1500
    assert intervals.mean() == pytest.approx(1.0, abs=2e-3)
    # slip = coefficient of variation of the ball-pass interval; 320 intervals: ±8 % sampling error
    assert intervals.std() == pytest.approx(0.02, rel=0.2)
    np.testing.assert_allclose(rec.exits_s - rec.entries_s, rec.t_ab_s, rtol=1e-9)
    expected = (2 * math.pi / 8) * 0.02 / math.sqrt(2)
    assert rec.slip_offsets_rad.std() == pytest.approx(expected, rel=0.15)


def test_slip_labels_follow_the_signal():
    fs = 983040.0
    rec = simulate_record(2e-3, fs_hz=fs, oversample=1, n_samples=round(0.045 * fs), slip=0.02, seed=4)
    p = detect_passages(rec.clean_signal, fs)
    assert p.entries_s.size == rec.n_passages >= 3
    assert np.ptp(np.diff(rec.entries_s)) > 20e-6  # the jitter is real ...
    np.testing.assert_allclose(p.entries_s, rec.entries_s, atol=0.2e-6)  # ... and the labels follow it
    np.testing.assert_allclose(p.exits_s, rec.exits_s, atol=0.2e-6)


def test_speed_drift_changes_the_ball_pass_interval():
    rec = simulate_record(2e-3, n_samples=8192, speed_drift=0.05)
    intervals = np.diff(rec.entries_s)
    # speed +5 % across the record: intervals shrink by ~5 %, the mean stays nominal
    assert (intervals[0] - intervals[-1]) / TO_1500 == pytest.approx(0.05 * 38 / 40, abs=0.005)
    assert intervals.mean() == pytest.approx(TO_1500, rel=2e-3)
    t_ab = rec.exits_s - rec.entries_s
    assert t_ab[0] > rec.t_ab_s > t_ab[-1]


# -- interface ---------------------------------------------------------------------------------
def test_record_arrays_are_read_only(rig_2mm):
    for name in ("signal", "clean_signal", "entries_s", "exits_s", "ball_index", "outer_race_signal"):
        with pytest.raises(ValueError, match="read-only"):
            getattr(rig_2mm, name)[0] = 1


def test_sidecar_is_json_ready(rig_2mm):
    import json

    side = json.loads(json.dumps(sidecar_labels(rig_2mm), allow_nan=False))
    assert side["schema_version"] == 1 and side["rpm"] == 1500.0 and side["width_mm"] == 2.0
    assert side["entries_s"] == rig_2mm.entries_s.tolist()
    assert side["model"]["ks_n_m"] == 4.241e4 and side["snr_db"] is None


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"width_m": -1e-3}, r"width_m=-0\.001 must be finite in \[0"),
        ({"width_m": 14e-3}, "smaller than the ball diameter 0.014 m"),
        ({"width_m": 2.0}, "smaller than the ball diameter"),
        ({"oversample": 4}, r"internal rate .* 61440 Hz cannot be used.*oversample to >= 7"),
        ({"fs_hz": 2e6, "oversample": 16}, "lower fs_hz or oversample"),
        ({"bearing": "6308"}, "unknown bearing '6308'"),
        ({"slip": 0.5}, r"slip=0\.5 must be finite in \[0, 0\.1\]"),
        ({"n_samples": 8}, "n_samples=8 must be an integer >= 16"),
        ({"n_samples": 100.5}, "must be an integer"),
        ({"shaft_speed_hz": 0.0}, "shaft_speed_hz=0.0 must be finite"),
        ({"settle_s": 0.001}, r"settle_s=0\.001 must be finite in \[0\.01"),
        ({"speed_drift": 0.7}, "speed_drift"),
        ({"load_n": -5.0}, "'load_n' model parameter must be > 0"),
        ({"params": {"ks_n_m": 1.0}}, "params must be a ModelParameters"),
        ({"resonance_hz": 40e3, "oversample": 8}, r"too low for a 40000 Hz resonator.*oversample to >= 11"),
    ],
)
def test_bad_arguments(kwargs, match):
    kwargs = {"width_m": 2e-3, **kwargs}
    width = kwargs.pop("width_m")
    with pytest.raises(ParameterError, match=match):
        simulate_record(width, n_samples=kwargs.pop("n_samples", 256), **kwargs)


def test_divergence_is_an_error_not_garbage():
    from spall_core.errors import SignalError

    stiff = ModelParameters(kb_n_m1_5=1e16, clearance_m=0.0)  # contact mode far above the step limit
    with pytest.raises(SignalError, match="diverged at 122880 Hz"):
        simulate_record(2e-3, params=stiff, n_samples=256, oversample=8)


def test_importing_bearing_does_not_load_numba():
    code = (
        "import sys, spall_core.bearing, simulator; "
        "assert 'numba' not in sys.modules and 'scipy' not in sys.modules, sorted(sys.modules); "
        "print(simulator.ModelParameters().load_n)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "1000.0"
