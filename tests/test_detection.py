"""The calibrated fault-detection test (diagnostics.detection) and its stored null table."""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from diagnostics import detection_null
from diagnostics.detection import (
    DetectionSettings,
    comb_statistics,
    detect_fault,
    noise_p_value,
    quantile_p_value,
    quantile_threshold,
    score_threshold,
)
from diagnostics.pipeline import DiagnosisPipeline
from spall_core.errors import ParameterError

FS = 15360.0


@lru_cache(maxsize=8)
def _sim(width_mm, snr_db=None, resonance_hz=None, rpm=1500.0, seed=1, film_m=None):
    from simulator import simulate_record

    return simulate_record(width_mm * 1e-3, shaft_speed_hz=rpm / 60, snr_db=snr_db, resonance_hz=resonance_hz,
                           slip=0.01, seed=seed, oversample=16, film_m=film_m)


def _diag(*key, detection=None, film_m=None):
    from diagnostics.pipeline import DiagnosisConfig

    rec = _sim(*key, film_m=film_m)
    config = DiagnosisConfig() if detection is None else DiagnosisConfig(detection=detection)
    return DiagnosisPipeline(config).run(rec.signal, rec.fs_hz, shaft_speed_hz=rec.shaft_speed_hz,
                                         bearing="6307", warn=False)


@pytest.mark.parametrize("kw, word", [
    ({"false_alarm": 0.0}, "false_alarm=0.0"), ({"false_alarm": 0.001}, "[0.003, 0.5]"),
    ({"n_harmonics": 1}, "n_harmonics=1"), ({"slip_tolerance": 0.5}, "slip_tolerance=0.5"),
    ({"min_order": 1.0}, "min_order=1.0"), ({"vc_harmonics": 0}, "vc_harmonics=0"),
    ({"vc_test": "yes"}, "vc_test='yes'"),
])
def test_settings_are_checked_with_the_value_in_the_message(kw, word):
    with pytest.raises(ParameterError, match=word.replace("[", r"\[").replace("]", r"\]")):
        DetectionSettings(**kw)


def test_null_table_has_provenance_and_monotone_quantiles():
    prov = detection_null.PROVENANCE
    assert prov["script"] == "bench/calibrate_detection.py" and isinstance(prov["master_seed"], int)
    # calibrated with the default settings (the Z_vc part on)
    assert prov["settings"] == DetectionSettings().to_dict()
    exc = np.asarray(detection_null.EXCEEDANCE)
    assert exc[0] == 1.0 and np.all(np.diff(exc) < 0)
    for table in (detection_null.NOISE_LOG10_ZTOT, detection_null.HEALTHY_LOG10_ZVC):
        for q in table.values():
            assert len(q) == exc.size and np.all(np.diff(q) >= 0)


@pytest.mark.parametrize("kind", ["outer_race", "inner_race", "ball", "cage"])
def test_thresholds_and_p_values_are_consistent(kind):
    # the score threshold is where the search-corrected noise p-value equals alpha
    for a in (0.005, 0.01, 0.05):
        assert noise_p_value(score_threshold(kind, a), kind) == pytest.approx(a, rel=1e-6)
    # a stricter false-alarm level never lowers a threshold
    for name in ("NOISE_LOG10_ZTOT", "HEALTHY_LOG10_ZVC"):
        t = [quantile_threshold(name, kind, a) for a in (0.2, 0.05, 0.01, 0.005)]
        assert t == sorted(t)
        assert quantile_p_value(0.0, name, kind) == 1.0


def test_modulated_share_is_the_line_amplitude_of_an_am_band():
    # x = A(1 + m cos 2πft) cos 2πf_c t: squared envelope A²(1 + 2m cos + m²/2 + m²/2 cos 2·) / 2, so the
    # SES lines at f and 2f are A²m/2·2 and A²m²/8·2 and the record's power is A²(1 + m²/2)/2:
    # Z_tot = (m + m²/4 + 0) / 3 / ((1 + m²/2)/2) for three harmonics
    n, m = 16384, 0.5
    f = 54 * FS / n  # on the bin grid: no leakage
    t = np.arange(n) / FS
    x = 3.0 * (1 + m * np.cos(2 * np.pi * f * t)) * np.cos(2 * np.pi * 5000.0 * t)
    c = comb_statistics(x, FS, fault_frequencies_hz={"outer_race": f})["outer_race"]
    expected = (m + m * m / 4) / 3 / ((1 + m * m / 2) / 2)
    assert c.effect_total == pytest.approx(expected, rel=0.03)
    assert c.band_hz[0] <= 5000.0 <= c.band_hz[1]


@pytest.mark.parametrize("gain", [1e-6, 1.0, 1e6])
def test_statistics_do_not_depend_on_the_gain(gain):
    x = np.asarray(_sim(0.1, 10.0).signal)
    ff = {"outer_race": _sim(0.1, 10.0).bpfo_hz}
    ref = comb_statistics(x, FS, fault_frequencies_hz=ff)["outer_race"]
    c = comb_statistics(gain * x, FS, fault_frequencies_hz=ff)["outer_race"]
    assert c.effect_total == pytest.approx(ref.effect_total, rel=1e-6)
    assert c.effect_vc == pytest.approx(ref.effect_vc, rel=1e-6)
    assert c.score == pytest.approx(ref.score, rel=1e-6)


def test_white_noise_is_not_a_fault():
    from spall_core.bearing import get_bearing

    ff = get_bearing("6307").fault_frequencies_hz(25.0)
    rng = np.random.default_rng(20261216)
    detected = [detect_fault(rng.standard_normal(8192), FS, fault_frequencies_hz=ff).detected
                for _ in range(20)]
    assert sum(bool(d) for d in detected) <= 1  # 1 % per record and type: 20 records, at most one


@pytest.mark.parametrize("key", [(0.0,), (0.0, 10.0), (0.0, None, 3500.0), (0.0, 0.0, None, 1200.0)])
def test_healthy_bearing_is_none_with_the_candidate_named(key):
    # the varying-compliance vibration at BPFO is not a fault, noise-free included (default settings)
    d = _diag(*key)
    assert d.fault_type == "none" and d.width_mm is None
    out = d.to_dict()
    assert out["fault_threshold"] == 1.0 and out["fault_statistic"] < 1.0
    assert 0.0 < out["fault_p_value"] <= 1.0
    assert any(n.startswith("strongest candidate:") and "not significant" in n for n in d.notes)


@pytest.mark.parametrize("key", [(2.0, 10.0), (0.5, 0.0), (0.1, 0.0, 3500.0), (2.0, None, 3500.0, 1200.0)])
def test_spalls_are_detected_as_outer_race(key):
    d = _diag(*key)
    assert d.fault_type == "outer_race"
    assert d.fault_statistic > d.fault_threshold and d.fault_p_value <= 0.01
    assert d.stages.detection.is_detected("outer_race")


def test_without_the_vc_part_the_dry_contact_healthy_bearing_is_called_faulty():
    # what the Z_vc part is for: S and Z_tot alone call a healthy bearing with the paper's dry Hertz
    # onset outer race (each load-zone entry drives the resonances with a BPFO-periodic burst, a
    # fully modulated band); the film onset (the simulator's default) has no such bursts
    no_vc = DetectionSettings(vc_test=False)
    assert _diag(0.0, 10.0, detection=no_vc, film_m=0.0).fault_type == "outer_race"
    assert _diag(0.0, 10.0, detection=no_vc).fault_type == "none"
    assert _diag(0.0, 10.0, film_m=0.0).fault_type == "none"


def _lines(amps, f, n, fs, sigma, seed):
    t = np.arange(n) / fs
    x = sum(a * np.cos(2 * np.pi * (k + 1) * f * t + 0.3 * k) for k, a in enumerate(amps))
    return x + sigma * np.random.default_rng(seed).standard_normal(n)


def test_vc_power_is_the_velocity_weighted_line_power():
    from diagnostics.detection import _periodogram, _vc_power

    n = 16384
    f = 40 * FS / n  # on the bin grid
    x = _lines([1.0, 0.5, 2.0], f, n, FS, 0.05, 1)
    p = _periodogram(x - x.mean())
    # Σ (a_k²/2)/k² = 0.5 + 0.125/4 + 2/9
    assert _vc_power(p, FS / n, f, 3.5 * f, 0.02) == pytest.approx(0.5 + 0.125 / 4 + 2.0 / 9.0, rel=0.01)
    # only the lines below f_max count
    assert _vc_power(p, FS / n, f, 1.5 * f, 0.02) == pytest.approx(0.5, rel=0.01)


def test_vc_power_is_unbiased_in_noise_and_bounded_below():
    from diagnostics.detection import _periodogram, _vc_power

    n, f = 8192, 37.3
    amps = [0.08, 0.05, 0.06]  # Σ (a_k²/2)/k² = 0.0032 + 0.0003125 + 0.0002 = 0.0037125
    vals, noise_only = [], []
    for seed in range(200):
        x = _lines(amps, f, n, FS, 1.0, seed)  # unit white noise: ~2.4e-4 per bin, ~6 bins per line
        vals.append(_vc_power(_periodogram(x - x.mean()), FS / n, f, 6.5 * f, 0.02))
        z = np.random.default_rng(1000 + seed).standard_normal(n)
        noise_only.append(_vc_power(_periodogram(z), FS / n, f, 6.5 * f, 0.02))
    # unbiased: the mean is the line power within ~2 standard errors (3.6 % each, measured -4 %); the
    # per-line clipping and the median floor it replaced gave +21 % here
    assert np.mean(vals) == pytest.approx(0.0037125, rel=0.08)
    assert np.all(np.asarray(noise_only) > 0)  # the lower bound: never a division by zero
    # noise alone: the median is the lower bound, a tenth of the noise error (~6e-5); the replaced
    # estimator's median was 6e-4
    assert np.median(noise_only) < 1e-4


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(0.0, 2.0), min_size=6, max_size=6), st.floats(1e-3, 1e3))
def test_vc_power_property_weights_and_gain(amps, gain):
    from diagnostics.detection import _periodogram, _vc_power

    n = 8192
    f = 25 * FS / n
    x = gain * _lines(amps, f, n, FS, 0.02, 7)
    got = _vc_power(_periodogram(x - x.mean()), FS / n, f, 6.5 * f, 0.02)
    want = gain**2 * sum(a * a / 2 / (k + 1) ** 2 for k, a in enumerate(amps))
    assert got == pytest.approx(want, rel=0.02, abs=gain**2 * 2e-4)


def test_healthy_quantiles_count_only_records_passing_the_other_parts():
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
    import calibrate_detection as cal

    # 100 records: Z_vc = 1..100; those with odd Z_vc fail Z_tot everywhere, all pass S
    rows = [({"outer_race": float(v)}, {"outer_race": 1.0 if v % 2 == 0 else 1e-9}, {"outer_race": 1e6}, {})
            for v in range(1, 101)]
    q_tot = (-3.0,) * len(cal.EXCEEDANCE)  # Z_tot threshold 1e-3: the odd records fail it
    q = cal.conditional_quantiles(rows, "outer_race", 10.0, q_tot)
    assert len(q) == len(cal.EXCEEDANCE) and list(q) == sorted(q)
    # the median of {0 ×50, 2, 4, …, 100}: half-way between the 1e-12 floor and 2 in log10
    i50 = cal.EXCEEDANCE.index(0.5)
    kept = np.log10(np.maximum([v if v % 2 == 0 else 0 for v in range(1, 101)], 1e-12))
    assert q[i50] == pytest.approx(np.quantile(kept, 0.5), abs=1e-4)
    # the 99 % quantile: between 98 and 100
    i1 = cal.EXCEEDANCE.index(0.01)
    assert 98.0 <= 10 ** q[i1] <= 100.0


def test_detection_can_be_switched_off():
    from diagnostics.pipeline import DiagnosisConfig

    rec = _sim(0.0, 10.0)
    d = DiagnosisPipeline(DiagnosisConfig(detection=None)).run(rec.signal, rec.fs_hz, shaft_speed_hz=25.0,
                                                                bearing="6307", warn=False)
    assert d.fault_statistic is None and d.stages.detection is None


def test_calibration_jobs_are_reproducible():
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
    import calibrate_detection as cal

    seed = np.random.SeedSequence(5)
    cond = cal._healthy_condition(np.random.default_rng(3))
    a, b = cal._healthy_job((cond, seed)), cal._healthy_job((cond, seed))
    assert a[0] == b[0] and a[1] == b[1]
    n1 = cal._noise_job(("ar2", FS, 4096, 25.0, "6307", seed))
    assert n1 == cal._noise_job(("ar2", FS, 4096, 25.0, "6307", seed))
    assert all(math.isfinite(v) for v in n1[1].values())


def test_fresh_simulated_healthy_bearings_are_not_called_outer_race():
    # held out: conditions drawn like the calibration's, from another seed (the calibration's master
    # seed is 20261216); at 1 % per record, 24 records give at most one call (P(>= 2) = 2.4 %).
    # Measured with this seed: 1 call; S and Z_tot alone call 16 of the 24
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
    import calibrate_detection as cal

    k = "outer_race"
    s_thr, z_thr = score_threshold(k, 0.01), quantile_threshold("NOISE_LOG10_ZTOT", k, 0.01)
    vc_thr = quantile_threshold("HEALTHY_LOG10_ZVC", k, 0.01)
    ss = np.random.SeedSequence(31337)
    cond_rng = np.random.default_rng(ss.spawn(1)[0])
    called = 0
    for child in ss.spawn(25)[1:]:
        zvc, ztot, score, _ = cal._healthy_job((cal._healthy_condition(cond_rng), child))
        called += bool(score[k] > s_thr and ztot[k] > z_thr and zvc[k] > vc_thr)
    assert called <= 1


@pytest.mark.parametrize("kind", ["wander", "settling"])
def test_content_below_the_searched_bands_does_not_dilute_the_share(kind):
    # sensor drift, cable motion or an ICP settling transient carry no bearing impacts: Z_tot is the
    # modulated share of the power above f_vc, so a 2 Hz wander or a decaying offset ten times the
    # vibration's RMS leaves all three statistics where they were, and the spall is still found
    rec = _sim(2.0, 10.0)
    x = np.asarray(rec.signal)
    ff = {"outer_race": rec.bpfo_hz}
    t = np.arange(x.size) / FS
    low = np.sin(2 * np.pi * 2.0 * t) if kind == "wander" else np.exp(-t / 0.05)
    y = x + 10.0 * x.std() * low
    ref = comb_statistics(x, FS, fault_frequencies_hz=ff)["outer_race"]
    c = comb_statistics(y, FS, fault_frequencies_hz=ff)["outer_race"]
    assert c.effect_total == pytest.approx(ref.effect_total, rel=0.02)
    # the VC lines' noise floor is a median of the bins below 6.5·BPFO: the low content's leakage
    # moves it a little
    assert c.effect_vc == pytest.approx(ref.effect_vc, rel=0.1)
    from spall_core.bearing import get_bearing

    d = detect_fault(y, FS, fault_frequencies_hz=get_bearing("6307").fault_frequencies_hz(rec.shaft_speed_hz))
    assert d.is_detected("outer_race")


def test_a_passed_comb_nobody_named_is_not_reported_as_no_fault():
    """A white-noise record is "no bearing fault found"; the same diagnosis whose verdict is the
    unnamed-comb one (the test passes a comb the band analysis did not name) says so in its headline."""
    import dataclasses

    from diagnostics.results import UNNAMED_COMB_VERDICT

    x = np.random.default_rng(5).standard_normal(8192)
    d = DiagnosisPipeline().run(x, FS, shaft_speed_hz=25.0, bearing="6307", warn=False)
    assert d.fault_type == "none" and d.headline() == "no bearing fault found"
    assert d.stages.detection.detected == () and d.verdict != UNNAMED_COMB_VERDICT
    unnamed = dataclasses.replace(d, verdict=UNNAMED_COMB_VERDICT)
    assert unnamed.headline().startswith("no bearing fault type confirmed — a fault comb is significant")
