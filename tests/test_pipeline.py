"""Pipeline end to end on simulator output (cached records, few seeds)."""

from __future__ import annotations

from functools import lru_cache

import pytest

from diagnostics.pipeline import DiagnosisConfig, DiagnosisPipeline, diagnose

KEYS = {"file", "fs_hz", "n_samples", "shaft_speed_hz", "bearing", "fault_type", "fault_frequency_hz",
        "expected_frequency_hz", "band_hz", "n_passages", "t_ab_s", "t_ab_ci_s", "width_mm", "width_ci_mm",
        "resolvable", "min_resolvable_width_mm", "passages"}


@lru_cache(maxsize=16)
def _sim(width_mm, snr_db=None, slip=0.0, resonance_hz=None, seed=0):
    from simulator import simulate_record

    return simulate_record(width_mm * 1e-3, snr_db=snr_db, slip=slip, resonance_hz=resonance_hz, seed=seed)


@lru_cache(maxsize=16)
def _diag(*key):
    rec = _sim(*key)
    return DiagnosisPipeline().run(rec.signal, rec.fs_hz, shaft_speed_hz=25.0, bearing="6307", warn=False)


def test_json_keys_and_outer_race():
    d = _diag(2.0)
    out = d.to_dict()
    assert KEYS <= set(out)
    assert out["fault_type"] == "outer_race"
    assert out["fault_frequency_hz"] == pytest.approx(_sim(2.0).bpfo_hz, rel=2e-3)
    assert out["n_passages"] == len(out["passages"])
    assert {"validation", "prewhitened", "band", "fault", "events", "width"} <= set(d.stages.ran())
    assert d.stages.fault.ses.size == d.stages.fault.ses_frequencies_hz.size > 0


def test_small_spall_within_15_percent_and_interval_contains_truth():
    d = _diag(1.0)
    assert d.resolvable
    assert d.width_mm == pytest.approx(1.0, rel=0.15)
    assert d.width_ci_mm[0] <= 1.0 <= d.width_ci_mm[1]


def test_half_millimetre_is_below_the_two_event_floor_with_a_true_bound():
    # 0.5 mm at 1500 rpm is 3.3 samples: below the 6-sample floor at which two events can be told
    # from one merged pulse, so a bound, not a width; the bound holds the truth
    d = _diag(0.5)
    assert d.width_mm is None and d.verdict_code == "below_resolution"
    assert d.width_upper_bound_mm >= 0.5


def test_healthy_bearing_reports_no_width():
    d = _diag(0.0, 10.0)
    assert d.width_mm is None and not d.resolvable


def test_diagnose_function_equals_pipeline():
    rec = _sim(0.5)
    d = diagnose(rec.signal, rec.fs_hz, shaft_speed_hz=25.0, bearing="6307",
                 config=DiagnosisConfig())
    assert d.t_ab_s == pytest.approx(_diag(0.5).t_ab_s, rel=1e-12)


@pytest.mark.parametrize("width_mm", [1.0, 1.3, 2.0, 2.7, 3.5, 5.0])
def test_noise_free_widths_within_1_percent(width_mm):
    # issue 3: noise-free 1-5 mm within 1 % at 15,360 Hz / 8192 points, interval containing the truth
    d = _diag(width_mm)
    assert d.resolvable, d.verdict
    assert d.width_mm == pytest.approx(width_mm, rel=0.01)
    assert d.width_ci_mm[0] <= width_mm <= d.width_ci_mm[1]


@pytest.mark.parametrize("width_mm", [2.0, 2.7, 3.5, 5.0])
def test_snr0_slip1_within_3_percent(width_mm):
    # issue 3: SNR 0 dB with 1 % cage slip, 2-5 mm within 3 %, interval containing the truth
    d = _diag(width_mm, 0.0, 0.01)
    assert d.resolvable, d.verdict
    assert d.width_mm == pytest.approx(width_mm, rel=0.03)
    assert d.width_ci_mm[0] <= width_mm <= d.width_ci_mm[1]


@pytest.mark.parametrize(("width_mm", "snr_db"), [(1.3, None), (2.7, 10.0)])
def test_in_band_resonance_is_inverted(width_mm, snr_db):
    # a 3.5 kHz resonance inside the band turns A and B into ringing bursts; inverted before timing
    d = _diag(width_mm, snr_db, 0.0 if snr_db is None else 0.01, 3500.0)
    assert d.resolvable, d.verdict
    assert d.width_mm == pytest.approx(width_mm, rel=0.03)
    assert d.width_ci_mm[0] <= width_mm <= d.width_ci_mm[1]


@pytest.mark.parametrize(("width_mm", "snr_db", "resonance_hz"),
                         [(1.0, -5.0, None), (2.0, -5.0, None), (3.5, -5.0, None), (5.0, -5.0, None),
                          (2.0, 0.0, 3500.0), (3.5, 0.0, 3500.0), (5.0, 0.0, 3500.0)])
def test_no_confident_wrong_width_where_the_evidence_is_weak(width_mm, snr_db, resonance_hz):
    # -5 dB, or 0 dB with an in-band resonance: either no width, or one whose interval holds the truth
    d = _diag(width_mm, snr_db, 0.01, resonance_hz)
    if d.resolvable:
        assert d.width_ci_mm[0] <= width_mm <= d.width_ci_mm[1]
    else:
        assert d.width_mm is None and d.verdict


def test_below_the_floor_is_reported_as_below_resolution():
    d = _diag(0.25)  # T_AB = 1.8 samples at 15,360 Hz
    assert not d.resolvable and d.width_mm is None
    assert d.verdict_code == "below_resolution" and d.width_upper_bound_mm is not None
    assert "below_resolution" in {r.code for r in d.reasons}
    assert "below_resolution" in [r["code"] for r in d.to_dict()["reasons"]]
    assert d.min_resolvable_width_mm == pytest.approx(0.8297, rel=0.01)  # 6 samples at 1500 rpm


@pytest.mark.parametrize("cfg", [{"deconvolution": "med"}, {"denoise": "sure"}])
def test_optional_conditioning_runs_and_is_kept(cfg):
    # MED / wavelet denoising before the event stage are options (off by default: they reshape the
    # step pulse); when on, their output is kept with the other stages
    rec = _sim(2.0)
    d = DiagnosisPipeline(DiagnosisConfig(**cfg)).run(rec.signal, rec.fs_hz, shaft_speed_hz=25.0,
                                                     bearing="6307", warn=False)
    assert ("med" if "deconvolution" in cfg else "denoised") in d.stages.ran()
    assert d.fault_type == "outer_race"


def test_unknown_deconvolution_is_a_parameter_error():
    from spall_core.errors import ParameterError

    with pytest.raises(ParameterError, match="deconvolution='wiener'; choose None or 'med'"):
        DiagnosisConfig(deconvolution="wiener")
    with pytest.raises(ParameterError, match="denoise='median'; choose None or one of bayes, sure"):
        DiagnosisConfig(denoise="median")


def test_no_step_fit_and_no_envelope_events_is_an_answer_not_a_crash(monkeypatch):
    # the step fit fails (as on honesty record r00071, a healthy 6307 at 1800 rpm, 20 dB) and the
    # envelope path sees no events: the diagnosis still answers (it crashed once building passages
    # from no located events)
    import diagnostics.pipeline as pipeline
    from diagnostics.detection import DetectionSettings
    from spall_core.errors import SignalError

    def no_steps(*args, **kwargs):
        raise SignalError("no step fits")

    monkeypatch.setattr(pipeline, "locate_events", no_steps)
    from simulator import simulate_record

    rec = simulate_record(0.0, snr_db=20.0, slip=0.01, seed=0, film_m=0.0)
    # the detection's VC part would (rightly) call this healthy record "none" before the event
    # stage: without it the record — with the paper's dry Hertz onset, whose load-zone entries
    # burst at BPFO — is called outer race and reaches the paths under test
    config = pipeline.DiagnosisConfig(detection=DetectionSettings(vc_test=False))
    d = DiagnosisPipeline(config).run(rec.signal, rec.fs_hz, shaft_speed_hz=25.0, bearing="6307", warn=False)
    imp = d.stages.impacts
    assert d.width_mm is None and imp is not None and d.event_method == "impact_envelope"
    # passages only where the path located events (none at all when it found no events)
    assert len(d.passages) == (0 if imp.t_ab_s is None else imp.t_exit_s.size)
    d.to_dict()


@pytest.mark.parametrize("case", [
    # 2 mm at 450 N, 1500 rpm, 20 dB: the narrow band chosen for every comb at once (1440–1920 Hz)
    # scores the inner-race comb (its 3rd harmonic within 2 % of 5·BPFO); the detection passes it
    # (1.45) and finds the outer race far stronger (9.6)
    (2.0, 450.0, 1500.0, 15000.0, 20.0, 1),
    # 2 mm at 991 N, 1465 rpm, 20 dB (inner race 1.62 against outer race 9.94)
    (2.0, 991.2142991247869, 1465.0463779913853, 15000.0, 20.0, 335),
])
def test_a_comb_the_detection_finds_far_stronger_is_identified_in_its_own_band(case):
    """The fault type follows the calibrated detection when it passes the type the identification's
    first band named and finds an impact comb far stronger: that comb is identified again in a band
    chosen for it, and the spall is then sized as any other."""
    from diagnostics.faults import identify_fault
    from diagnostics.kurtogram import select_band
    from diagnostics.prewhiten import cepstrum_prewhiten
    from simulator import simulate_record
    from spall_core.bearing import get_bearing

    width_mm, load_n, rpm, resonance_hz, snr_db, seed = case
    rec = simulate_record(width_mm * 1e-3, shaft_speed_hz=rpm / 60, load_n=load_n, resonance_hz=resonance_hz,
                          snr_db=snr_db, seed=seed)
    d = diagnose(rec.signal, rec.fs_hz, shaft_speed_hz=rpm / 60, bearing="6307")
    # what the identification alone says, in the band chosen for all combs (the case is what it says)
    ff = get_bearing("6307").fault_frequencies_hz(rpm / 60)
    pw = cepstrum_prewhiten(rec.signal)
    band = select_band(pw, rec.fs_hz, fault_frequencies_hz=ff)
    alone = identify_fault(pw, rec.fs_hz, fault_frequencies_hz=ff, band_hz=band.band_hz,
                           shaft_speed_hz=rpm / 60)
    det = d.stages.detection
    assert alone.fault_type == "inner_race" and det.is_detected("inner_race")
    assert det.statistics["outer_race"] >= DiagnosisConfig().type_margin * det.statistics["inner_race"]
    assert d.fault_type == "outer_race"
    assert any("identified in a band chosen for its comb" in n for n in d.notes)
    assert d.width_mm == pytest.approx(width_mm, rel=0.01)
    assert d.width_ci_mm[0] <= width_mm <= d.width_ci_mm[1]

