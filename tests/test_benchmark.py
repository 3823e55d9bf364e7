"""spall benchmark: indicators, scoring, summaries, learned baseline, figures, real-data manifest."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from spall.benchmark import (
    FEATURES,
    condition_indicators,
    learned_baseline,
    score_record,
    summarize,
)
from spall.cli import main
from spall.plots.benchmark import plot_error_vs_snr, plot_error_vs_width, save_figure
from spall.realdata import RECORDINGS, data_dir, find_recordings
from spall_core.bearing import get_bearing


# -- condition indicators ----------------------------------------------------------------------
def test_indicators_of_a_sine_are_the_textbook_values():
    fs, n = 8192.0, 8192
    t = np.arange(n) / fs
    x = 3.0 * np.sin(2 * np.pi * 64.0 * t) + 5.0  # DC offset must not matter
    f = condition_indicators(x, fs, bpfo_hz=100.0, shaft_speed_hz=25.0)
    assert set(f) == set(FEATURES)
    assert f["rms"] == pytest.approx(3.0 / math.sqrt(2), rel=1e-9)
    assert f["crest_factor"] == pytest.approx(math.sqrt(2), rel=1e-6)
    assert f["kurtosis"] == pytest.approx(1.5, rel=1e-6)  # E[sin^4]/E[sin^2]^2 = 3/8 / (1/4)
    # mean|x| of 128 samples per period differs from 2/π by O(1/128²)
    assert f["shape_factor"] == pytest.approx(math.pi / (2 * math.sqrt(2)), rel=1e-3)
    assert f["impulse_factor"] == pytest.approx(math.pi / 2, rel=1e-3)
    assert f["skewness"] == pytest.approx(0.0, abs=1e-9)
    assert f["peak_to_peak"] == pytest.approx(6.0, rel=1e-9)
    assert f["band_energy_0"] == pytest.approx(1.0, abs=1e-9)  # 64 Hz lies in the lowest quarter
    assert f["shaft_speed_hz"] == 25.0


def test_envelope_indicator_finds_the_modulation_at_bpfo():
    # AM: (1 + m cos 2π fm t) cos 2π fc t; envelope line of amplitude m at fm, Hann coherent gain 1/2
    fs, n, fm, fc, m = 8192.0, 8192, 100.0, 2000.0, 0.5
    t = np.arange(n) / fs
    x = (1 + m * np.cos(2 * np.pi * fm * t)) * np.cos(2 * np.pi * fc * t)
    f = condition_indicators(x, fs, bpfo_hz=fm, shaft_speed_hz=25.0)
    assert f["env_bpfo_h1"] == pytest.approx(m / 4, rel=1e-3)
    assert f["env_bpfo_h2"] < 1e-3 * f["env_bpfo_h1"]
    assert f["env_bpfo_h1_ratio"] > 1e3
    # slip: the line 1.5 % off the nominal BPFO is still found within the ±2 % window
    f2 = condition_indicators(x, fs, bpfo_hz=fm / 1.015, shaft_speed_hz=25.0)
    assert f2["env_bpfo_h1"] == pytest.approx(m / 4, rel=1e-3)


# -- scoring -----------------------------------------------------------------------------------
TRUTH = {
    "id": "r00001",
    "cell": "3",
    "bearing": "6307",
    "width_mm": "2.0",
    "snr_db": "inf",
    "slip": "0.01",
    "rpm": "1500.0",
    "resonance_hz": "15000.0",
    "fs_hz": "15360.0",
    "fault_type": "outer_race",
    "t_ab_s": "0.00094167",
    "t_ab_samples": "14.46",
    "bpfo_hz": "75.652",
}


def diag(width=2.05, lo=1.98, hi=2.1, resolvable=True, fault="outer_race"):
    return {
        "status": "ok",
        "time_s": 0.05,
        "diagnosis": {
            "fault_type": fault,
            "fault_frequency_hz": 75.70,
            "band_hz": [100.0, 7000.0],
            "n_passages": 39,
            "t_ab_s": 0.00096,
            "t_ab_ci_s": [0.00094, 0.00098],
            "width_mm": width,
            "width_ci_mm": [lo, hi],
            "resolvable": resolvable,
            "min_resolvable_width_mm": 0.3,
        },
    }


def test_score_record_errors_coverage_and_type():
    r = score_record(TRUTH, diag())
    assert r["error_pct"] == pytest.approx(2.5) and r["abs_error_pct"] == pytest.approx(2.5)
    assert r["covered"] is True and r["type_correct"] is True and r["resolvable"] is True
    assert r["bpfo_error_pct"] == pytest.approx(100 * (75.70 - 75.652) / 75.652)
    assert r["snr_db"] == math.inf and r["width_mm_true"] == 2.0
    miss = score_record(TRUTH, diag(width=1.9, lo=1.85, hi=1.95))
    assert miss["error_pct"] == pytest.approx(-5.0) and miss["covered"] is False
    unres = score_record(TRUTH, diag(width=None, lo=None, hi=None, resolvable=False))
    assert math.isnan(unres["error_pct"]) and math.isnan(unres["covered"]) and unres["resolvable"] is False
    wrong = score_record(TRUTH, diag(width=None, lo=None, hi=None, resolvable=False, fault="inner_race"))
    assert wrong["type_correct"] is False and math.isnan(wrong["bpfo_error_pct"])
    failed = score_record(TRUTH, {"status": "error", "message": "SignalError: constant"})
    assert failed["status"] == "error" and failed["type_correct"] is False and math.isnan(failed["width_mm"])


def test_summaries_median_p90_bias_coverage_and_shares():
    widths = [2.0 * (1 + e / 100) for e in (-4.0, -1.0, 1.0, 2.0, 3.0, 10.0)]
    rows = [score_record(TRUTH, diag(width=w, lo=w - 0.05, hi=w + 0.05)) for w in widths]
    rows.append(score_record(TRUTH, diag(width=None, lo=None, hi=None, resolvable=False)))
    rows.append(score_record(TRUTH, {"status": "error", "message": "x"}))
    (s,) = summarize(rows, by=("width_mm_true", "snr_db"))
    errs = np.array([-4.0, -1.0, 1.0, 2.0, 3.0, 10.0])
    assert s["n"] == 8 and s["n_with_width"] == 6
    assert s["median_abs_error_pct"] == pytest.approx(np.median(np.abs(errs)))
    assert s["p90_abs_error_pct"] == pytest.approx(np.percentile(np.abs(errs), 90))
    assert s["bias_pct"] == pytest.approx(1.5)
    # the true 2 mm lies within ±0.05 mm of the estimate only for errors within ±2.5 %
    assert s["coverage"] == pytest.approx(3 / 6)
    assert s["share_unresolvable"] == pytest.approx(1 / 7)  # of the diagnosed records
    assert s["share_failed"] == pytest.approx(1 / 8)
    assert s["fault_type_accuracy"] == pytest.approx(7 / 8)


def test_summaries_sort_snr_from_noise_free_down_and_widths_up():
    rows = [
        score_record(dict(TRUTH, snr_db=snr, width_mm=w), diag())
        for snr in ("-5.0", "10.0", "inf", "0.0")
        for w in ("2.0", "0.5")
    ]
    out = summarize(rows, by=("width_mm_true", "snr_db"))
    assert [(o["width_mm_true"], o["snr_db"]) for o in out[:4]] == [
        (0.5, math.inf),
        (0.5, 10.0),
        (0.5, 0.0),
        (0.5, -5.0),
    ]
    assert [o["snr_db"] for o in summarize(rows, by=("snr_db",))] == [math.inf, 10.0, 0.0, -5.0]


# -- learned baseline --------------------------------------------------------------------------
def _dataset(rng, informative: bool):
    n_cells, per = 40, 3
    width = np.repeat(rng.uniform(0.5, 5.0, n_cells), per)
    groups = np.repeat(np.arange(n_cells), per)
    x = rng.normal(size=(width.size, len(FEATURES)))
    if informative:
        x[:, 0] = np.log(width) + 0.01 * rng.normal(size=width.size)
    else:
        # a per-cell fingerprint that identifies the group but says nothing about other groups
        x[:, 0] = np.repeat(rng.normal(size=n_cells), per)
    return x, width, groups


def test_learned_baseline_learns_an_informative_feature():
    x, w, g = _dataset(np.random.default_rng(0), informative=True)
    pred, info = learned_baseline(x, w, g)
    err = np.abs(pred - w) / w
    assert np.isfinite(pred).all() and np.median(err) < 0.05
    assert info["split"] == "GroupKFold by grid cell" and info["n_splits"] == 5 and info["n_groups"] == 40


def test_learned_baseline_never_tests_on_a_training_group():
    # if a cell's replicates leaked into training, the per-cell fingerprint would predict its width
    # almost exactly; with group folds it cannot (widths are independent across cells)
    x, w, g = _dataset(np.random.default_rng(1), informative=False)
    pred, _ = learned_baseline(x, w, g)
    assert np.median(np.abs(pred - w) / w) > 0.2


def test_learned_baseline_skips_with_a_reason_when_there_is_one_group():
    x = np.ones((12, len(FEATURES)))
    pred, info = learned_baseline(x, np.full(12, 2.0), np.zeros(12, int))
    assert np.isnan(pred).all() and "needs >= 2 record groups" in info["skipped"]


# -- figures -----------------------------------------------------------------------------------
def test_figures_are_written_atomically_as_png(tmp_path):
    rows = []
    for snr in ("inf", "0.0"):
        for w, e in ((1.0, 1.0), (2.0, -2.0), (5.0, 0.5)):
            t = dict(TRUTH, width_mm=str(w), snr_db=snr)
            r = score_record(t, diag(width=w * (1 + e / 100), lo=w * 0.9, hi=w * 1.1))
            r["ml_error_pct"], r["ml_abs_error_pct"] = 20.0, 20.0
            rows.append(r)
    by_ws = summarize(rows, by=("width_mm_true", "snr_db"))
    by_rs = summarize(rows, by=("resonance_hz", "snr_db"))
    fig = plot_error_vs_width(by_ws)
    assert len(fig.axes[0].lines) == 2  # physics for each SNR (no held-out-width estimates given here)
    p = save_figure(fig, tmp_path / "w.png")
    assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    fig2 = plot_error_vs_snr(by_rs)
    assert [t.get_text() for t in fig2.axes[0].get_xticklabels()] == ["0", "∞"]
    save_figure(fig2, tmp_path / "s.png")
    assert sorted(q.name for q in tmp_path.iterdir()) == ["s.png", "w.png"]


# -- CLI usage ---------------------------------------------------------------------------------
def test_cli_needs_a_dataset_or_real(capsys):
    assert main(["benchmark"]) == 2
    assert "give a dataset DIR or --real" in capsys.readouterr().err


def test_cli_missing_dataset_is_one_line(tmp_path, capsys):
    assert main(["benchmark", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert "manifest.csv: no manifest.csv: not a dataset written by spall generate" in err
    assert err.count("\n") == 1


# -- the built-in real-data manifest -----------------------------------------------------------
def test_real_manifest_matches_the_source_tables(real_data_dir):
    for name in ("cwru", "mfpt"):
        text = (real_data_dir / name / "SOURCE.md").read_text()
        listed = dict(re.findall(r"^([0-9a-f]{64})  (\S+)$", text, flags=re.M))
        for r in (r for r in RECORDINGS if r.dataset == name):
            rel = r.path.split("/", 1)[1]
            assert listed[r.sha256] == rel, r.name
    found = find_recordings(real_data_dir)
    assert len(found) == 20 and all(p.is_file() for _, p in found)  # 12 CWRU npz + 8 MFPT
    assert len(find_recordings(real_data_dir, benchmark_only=False)) == 22
    mfpt_or = [r for r in RECORDINGS if r.dataset == "mfpt" and r.fault_type == "outer_race"]
    assert [r.load for r in mfpt_or] == [
        "25 lbs",
        "50 lbs",
        "100 lbs",
        "150 lbs",
        "200 lbs",
        "250 lbs",
        "300 lbs",
    ]


def test_real_manifest_bpfo_agrees_with_the_bearing_catalogue():
    for r in RECORDINGS:
        if r.expected_bpfo_hz is None:
            continue
        bpfo = float(get_bearing(r.bearing).bpfo_hz(r.shaft_speed_hz))
        # SOURCE.md rounds to 0.01 Hz and MFPT's 81.12 uses the stored geometry
        assert bpfo == pytest.approx(r.expected_bpfo_hz, abs=0.011), r.name
    cwru_021 = next(r for r in RECORDINGS if r.name == "cwru-234")
    assert cwru_021.width_m == pytest.approx(0.533e-3, abs=1e-6) and cwru_021.column == "DE"


def test_data_dir_resolution(monkeypatch, tmp_path):
    monkeypatch.setenv("SPALL_DATA_DIR", str(tmp_path))
    assert data_dir() == tmp_path
    assert data_dir(tmp_path / "x") == tmp_path / "x"
    monkeypatch.delenv("SPALL_DATA_DIR")
    assert data_dir().parts[-2:] == ("shared", "data")
