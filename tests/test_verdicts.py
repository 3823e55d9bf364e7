"""The verdict policy: each rule gives its own code at its own threshold, the kinds of verdict follow
from the codes, and every threshold lives in VerdictPolicy (issue 9)."""

from __future__ import annotations

import dataclasses
from functools import lru_cache

import numpy as np
import pytest

from diagnostics.events import locate_events
from diagnostics.verdicts import MODEL_CODES, SEPARATION_CODES, Reason, VerdictPolicy, judge
from diagnostics.width import estimate_width
from spall_core.errors import ParameterError


@lru_cache(maxsize=1)
def _ev():
    from simulator import simulate_record

    rec = simulate_record(2e-3, seed=0, snr_db=10.0, slip=0.01)
    return locate_events(rec.signal, rec.fs_hz, fault_frequency_hz=rec.bpfo_hz)


def _codes(ev, policy=None, **kw):
    w = estimate_width(ev, bearing="6307", fault_frequency_hz=ev.fault_frequency_hz, policy=policy, **kw)
    return w, [r.code for r in w.reasons]


def test_the_clean_record_has_no_reason():
    w, codes = _codes(_ev())
    assert codes == [] and w.verdict_code == "width" and w.width_m is not None


def _with(**change):
    return dataclasses.replace(_ev(), **change)


@pytest.mark.parametrize(
    ("change", "code", "kind"),
    [
        (lambda ev: {"evidence_a": 1.0}, "too_noisy", "not_separable"),
        (lambda ev: {"evidence_b": 5.0}, "too_noisy", "not_separable"),
        (lambda ev: {"onset_offset_samples": 2.0}, "entry_off_onset", "not_separable"),
        (lambda ev: {"template_jump_b": 0.5 * abs(ev.template_jump_a)}, "exit_not_larger", "not_separable"),
        (lambda ev: {"template_jump_b": 8.0 * abs(ev.template_jump_a)}, "entry_too_weak", "not_separable"),
        (lambda ev: {"entry_activity": 3.0}, "no_entry_event", "not_separable"),
        (lambda ev: {"entry_activity": float("nan")}, "no_entry_event", "not_separable"),
        (lambda ev: {"resonance": {"frequency_hz": 1000.0, "q": 20.0}}, "resonance_overlap", "not_separable"),
        (lambda ev: {"t_ab_bootstrap_s": ev.template_t_ab_s * np.linspace(0.5, 1.5, 200)}, "too_uncertain",
         "not_separable"),
        (lambda ev: {"inliers": np.arange(ev.inliers.size) < 0.5 * ev.inliers.size}, "passages_disagree",
         "no_width"),
        (lambda ev: {"fit_residual": 0.2}, "model_misfit", "no_width"),
        (lambda ev: {"secondary_events": 2}, "second_defect", "no_width"),
        (lambda ev: {"resonance_candidate": {"frequency_hz": 3500.0, "q": 10.0, "ratio": 20.0},
                     "alternative_t_ab_s": ev.template_t_ab_s * 1.5,
                     "alternative_fit_residual": ev.fit_residual},
         "resonance_dependence", "no_width"),
    ],
)
def test_each_rule_gives_its_code(change, code, kind):
    ev = _ev()
    w, codes = _codes(_with(**change(ev)))
    assert code in codes
    assert w.verdict_code == kind and w.width_m is None
    assert (code in SEPARATION_CODES) == (kind != "no_width")


def test_below_resolution_reason_and_bound():
    ev = _ev()
    fs = ev.fs_hz
    w, codes = _codes(_with(template_t_ab_s=1.5 / fs, t_ab_bootstrap_s=np.full(200, 1.5 / fs)))
    assert "below_resolution" in codes and w.verdict_code == "below_resolution"
    (r,) = [r for r in w.reasons if r.code == "below_resolution"]
    assert r.value == pytest.approx(1.5) and r.limit == VerdictPolicy().min_samples
    assert w.width_bound_m is not None and w.width_bound_m >= w.min_resolvable_width_m


def test_thresholds_come_from_the_policy():
    # the same events pass or fail by the policy's limit alone
    ev = _with(fit_residual=0.05)
    assert "model_misfit" in _codes(ev)[1]
    assert "model_misfit" not in _codes(ev, VerdictPolicy(max_fit_residual=0.1))[1]
    ev = _with(evidence_b=5.0)
    assert "too_noisy" in _codes(ev)[1]
    assert "too_noisy" not in _codes(ev, VerdictPolicy(min_evidence=(2.0, 4.0)))[1]
    w, _ = _codes(_ev(), VerdictPolicy(min_samples=1e6))
    assert w.verdict_code in ("below_resolution", "not_separable")


def test_a_model_reason_withholds_the_bound_too():
    ev = _ev()
    fs = ev.fs_hz
    short = _with(template_t_ab_s=1.5 / fs, t_ab_bootstrap_s=np.full(200, 1.5 / fs), secondary_events=1)
    w, codes = _codes(short)
    assert {"below_resolution", "second_defect"} <= set(codes)
    assert w.verdict_code == "no_width" and w.width_bound_m is None


def test_reason_json_and_codes():
    r = Reason(code="model_misfit", value=0.64, limit=0.03, detail="64 % of the passage unexplained")
    assert r.to_dict() == {"code": "model_misfit", "value": 0.64, "limit": 0.03}
    assert Reason(code="too_noisy", value=float("inf"), limit=1.0, detail="").to_dict()["value"] == "inf"
    with pytest.raises(ParameterError, match="unknown reason code"):
        Reason(code="bad_luck", value=None, limit=None, detail="")
    assert not set(SEPARATION_CODES) & set(MODEL_CODES)


@pytest.mark.parametrize("change", [{"min_samples": 0.0}, {"max_fit_residual": -1.0},
                                    {"min_evidence": (2.0,)}, {"min_evidence": (2.0, float("nan"))},
                                    {"bound_max_factor": "2"}])
def test_policy_is_validated(change):
    with pytest.raises(ParameterError, match=r"VerdictPolicy|min_evidence"):
        VerdictPolicy(**change)


def test_judge_orders_separation_before_model_reasons():
    ev = _with(fit_residual=0.2, evidence_a=1.0)
    reasons = judge(ev, t_ab_s=ev.template_t_ab_s, ci_s=(0.9 * ev.template_t_ab_s, 1.1 * ev.template_t_ab_s),
                    policy=VerdictPolicy())
    assert [r.code for r in reasons] == ["too_noisy", "model_misfit"]


def test_diagnosis_json_has_the_code_and_the_reasons():
    from diagnostics import diagnose
    from simulator import simulate_record

    rec = simulate_record(0.25e-3, seed=0)
    d = diagnose(rec.signal, rec.fs_hz, shaft_speed_hz=rec.shaft_speed_hz, bearing=rec.bearing).to_dict()
    assert d["verdict_code"] == "below_resolution" and d["verdict"]
    assert {"code": "below_resolution"}.items() <= d["reasons"][0].items()
    assert set(d["reasons"][0]) == {"code", "value", "limit"}
    x = np.random.default_rng(1).standard_normal(8192)
    d = diagnose(x, 15360.0, shaft_speed_hz=25.0, bearing="6307").to_dict()
    assert d["verdict_code"] == "no_fault" and d["reasons"] == []


def test_no_entry_event_withholds_the_bound_but_only_with_room_before_b():
    ev = _ev()
    fs = ev.fs_hz

    def short(t_samples, activity):
        return _with(template_t_ab_s=t_samples / fs, t_ab_bootstrap_s=np.full(200, t_samples / fs),
                     entry_activity=activity)

    # A four samples before B in a quiet stretch: one event, whose entry is not located -> no bound
    w, codes = _codes(short(4.0, 1.0))
    assert {"below_resolution", "no_entry_event"} <= set(codes)
    assert w.verdict_code == "not_separable" and w.width_bound_m is None
    # the same interval with an active entry window: a bound
    w, codes = _codes(short(4.0, 50.0))
    assert "no_entry_event" not in codes and w.verdict_code == "below_resolution"
    # 1.5 samples: the entry window reaches B, the rule is not applied and the bound stands
    w, codes = _codes(short(1.5, 1.0))
    assert "no_entry_event" not in codes and w.verdict_code == "below_resolution" and w.width_bound_m


def test_a_non_positive_t_ab_is_told_in_samples_not_as_a_percentage():
    # MFPT vload_6 read T_AB = -1.5 samples: its "too uncertain" detail printed a 300-digit percentage
    ev = _ev()
    fs = ev.fs_hz
    w, codes = _codes(_with(template_t_ab_s=-1.5 / fs, t_ab_bootstrap_s=np.linspace(-4, 1, 200) / fs))
    assert "too_uncertain" in codes and w.width_m is None
    (r,) = [r for r in w.reasons if r.code == "too_uncertain"]
    assert "not positive" in r.detail and "%" not in r.detail and len(r.detail) < 100
