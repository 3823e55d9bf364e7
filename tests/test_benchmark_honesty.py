"""Honesty metrics of the benchmark (spall.benchmark_honesty) and the honesty recipes."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from spall.benchmark_honesty import clopper_pearson, honesty_markdown, honesty_metrics, is_confident_wrong
from spall.dataset import expand_recipe, generate_dataset, load_recipe

ROOT = Path(__file__).resolve().parents[1]


def _row(width, fault="outer_race", w=math.nan, lo=math.nan, hi=math.nan, bound=math.nan, res=15000.0,
         snr=10.0):
    return {"width_mm_true": width, "fault_type": fault, "width_mm": w, "width_lo_mm": lo, "width_hi_mm": hi,
            "width_upper_bound_mm": bound, "status": "ok", "resonance_hz": res, "snr_db": snr}


def test_clopper_pearson_reference_values():
    lo, hi = clopper_pearson(0, 90)
    assert lo == 0.0 and hi == pytest.approx(0.0402, abs=2e-4)  # "0/90" is "at most 4 %"
    lo, hi = clopper_pearson(5, 10)
    assert lo == pytest.approx(0.1871, abs=1e-3) and hi == pytest.approx(0.8129, abs=1e-3)
    assert all(math.isnan(v) for v in clopper_pearson(0, 0))


def test_confident_wrong_width_is_an_interval_50_percent_off():
    assert is_confident_wrong(_row(0.1, w=1.57, lo=1.53, hi=1.61))  # the example
    assert not is_confident_wrong(_row(0.1, w=0.13, lo=0.12, hi=0.16))  # 50 % off at most
    assert is_confident_wrong(_row(1.0, w=0.5, lo=0.45, hi=0.6))  # too small by more than 1.5x
    assert not is_confident_wrong(_row(1.0))  # no width, no claim
    assert is_confident_wrong(_row(0.0, w=0.89, lo=0.8, hi=1.0))  # a width on a healthy bearing


def test_metrics_count_false_alarms_misses_and_bounds():
    rows = [
        _row(0.0, fault="none"), _row(0.0, fault="none"), _row(0.0, fault="outer_race"),
        _row(0.1, fault="none"), _row(0.1, bound=0.3), _row(0.3, bound=0.2), _row(2.0, w=2.0, lo=1.9, hi=2.1),
        _row(0.1, w=1.5, lo=1.4, hi=1.6, snr=0.0),
    ]
    h = honesty_metrics(rows)["overall"]
    assert (h["false_alarm"]["count"], h["false_alarm"]["n"]) == (1, 3)
    assert (h["miss"]["count"], h["miss"]["n"]) == (1, 5)
    assert h["confident_wrong_widths"] == 1 and h["n_with_width"] == 2
    assert (h["bound_coverage"]["count"], h["bound_coverage"]["n"]) == (1, 2)
    md = honesty_markdown(honesty_metrics(rows))
    assert "False-alarm rate" in md and "| 15 kHz | 0 dB |" in md


def test_honesty_recipes_hold_healthy_and_tiny_spalls():
    for name, n in (("honesty.toml", 630), ("honesty_smoke.toml", 12)):
        specs = expand_recipe(load_recipe(ROOT / "datasets" / name))
        widths = [s.params["width_mm"] for s in specs]
        assert len(specs) == n
        assert 0.0 in widths and max(widths) <= 0.45 and min(w for w in widths if w > 0) <= 0.05


def test_benchmark_reports_honesty_on_the_smoke_recipe(tmp_path):
    from spall.cli import main

    ds = tmp_path / "hs"
    generate_dataset(load_recipe(ROOT / "datasets" / "honesty_smoke.toml"), ds, workers=1)
    labels = [json.loads(p.read_text()) for p in sorted((ds / "records").glob("*.json"))]
    assert sum(lab.get("condition") == "healthy" for lab in labels) == 4
    out = tmp_path / "bench"
    assert main(["benchmark", str(ds), "--out", str(out), "--workers", "1", "--no-baseline", "--quiet"]) == 0
    s = json.loads((out / "summary.json").read_text())["honesty"]["overall"]
    assert s["false_alarm"]["n"] == 4 and s["miss"]["n"] == 8
    # the count is the healthy records called faulty in the per-record results (the default detection
    # calls some of the simulator's healthy bearings faulty: see test_detection's xfail)
    import csv

    rows = list(csv.DictReader((out / "results.csv").open()))
    healthy = [r for r in rows if float(r["width_mm_true"]) == 0.0]
    assert s["false_alarm"]["count"] == sum(r["fault_type"] not in ("none", "") for r in healthy)
    assert "Honesty" in (out / "summary.md").read_text()
