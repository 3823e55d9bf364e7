"""spall benchmark end to end on the smoke dataset and on two real recordings (needs the diagnosis)."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pytest

pipeline = pytest.importorskip("diagnostics.pipeline", reason="diagnostics.pipeline not built yet")

from spall.benchmark import run_real_benchmark  # noqa: E402
from spall.cli import main  # noqa: E402
from spall.dataset import generate_dataset, load_recipe  # noqa: E402
from spall_io.reading import load_recording  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def smoke_dataset(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("smoke") / "ds"
    generate_dataset(load_recipe(ROOT / "datasets" / "smoke.toml"), out, workers=1)
    return out


def test_benchmark_on_the_smoke_dataset_writes_every_output(smoke_dataset, tmp_path, capsys):
    out = tmp_path / "bench"
    assert main(["benchmark", str(smoke_dataset), "--out", str(out), "--workers", "2"]) == 0
    err = capsys.readouterr().err
    assert "6/6 records diagnosed" in err or "records diagnosed" in err
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(
        [
            "results.csv",
            "summary_cells.csv",
            "summary.json",
            "summary.md",
            "error_vs_width.png",
            "error_vs_snr.png",
        ]
    )
    with open(out / "results.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["id"] for r in rows] == [f"r{i:05d}" for i in range(6)]
    summary = json.loads((out / "summary.json").read_text())
    for key in ("overall", "by_snr", "by_width_snr", "targets", "learned_baseline", "timing", "healthy"):
        assert key in summary
    assert summary["n_records"] == 6 and summary["healthy"]["n"] == 2
    with open(out / "summary_cells.csv", newline="") as fh:
        cells = list(csv.DictReader(fh))
    assert len(cells) == 4  # the 4 faulty cells (2 widths × 2 SNR)
    assert (out / "error_vs_width.png").read_bytes()[:4] == b"\x89PNG"
    # the results are the diagnosis of each record (same call as spall diagnose would make)
    r2 = next(r for r in rows if float(r["width_mm_true"]) == 2.0 and r["snr_db"] == "inf")
    rec = load_recording(smoke_dataset / "records" / f"{r2['id']}.npz")
    d = pipeline.diagnose(rec.signal, rec.fs_hz, shaft_speed_hz=rec.shaft_speed_hz, bearing=rec.bearing)
    assert r2["fault_type"] == d.fault_type, (r2["status"], r2["message"])
    w = d.to_dict()["width_mm"]
    assert (r2["width_mm"] == "" and w is None) or float(r2["width_mm"]) == pytest.approx(w, rel=1e-12)
    if w is not None:
        assert float(r2["error_pct"]) == pytest.approx(100 * (w - 2.0) / 2.0, rel=1e-9)
    # outputs exist now: a second run is refused unless --force
    assert main(["benchmark", str(smoke_dataset), "--out", str(out), "--workers", "1"]) == 1
    assert "exists; use --force" in capsys.readouterr().err
    assert (
        main(["benchmark", str(smoke_dataset), "--out", str(out), "--workers", "1", "--force", "--quiet"])
        == 0
    )


def test_real_benchmark_on_two_recordings(real_data_dir, tmp_path):
    res = run_real_benchmark(
        data_dir=real_data_dir, out_dir=tmp_path, workers=1, names=["cwru-130", "mfpt-ir-1"]
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["real_results.json", "real_summary.md"]
    by = {e["name"]: e for e in res["files"]}
    assert set(by) == {"cwru-130", "mfpt-ir-1"}
    assert all(e["sha256_ok"] for e in by.values())
    cwru = by["cwru-130"]
    assert cwru["status"] == "ok", cwru["message"]
    if cwru["fault_type"] == "outer_race":
        assert abs(cwru["bpfo_error_pct"]) < 1.0
    assert by["mfpt-ir-1"]["fault_type"] != "outer_race" or by["mfpt-ir-1"]["status"] != "ok"
    assert math.isnan(by["mfpt-ir-1"]["width_mm"]) or by["mfpt-ir-1"]["fault_type"] != "outer_race"
    doc = json.loads((tmp_path / "real_results.json").read_text())
    assert doc["n_files"] == 2 and "mfpt_width_spread" in doc


def test_cli_real_on_a_data_folder_with_two_recordings(real_data_dir, tmp_path, capsys):
    data = tmp_path / "data"
    for rel in ("cwru/npz/1797_Normal.npz", "mfpt/OuterRaceFault_vload_7.mat"):
        (data / rel).parent.mkdir(parents=True, exist_ok=True)
        (data / rel).symlink_to(real_data_dir / rel)
    out = tmp_path / "out"
    assert main(["benchmark", "--real", "--data-dir", str(data), "--out", str(out), "--quiet"]) == 0
    err = capsys.readouterr().err
    assert "cwru/npz/1797_Normal.npz: " in err and "mfpt/OuterRaceFault_vload_7.mat: " in err
    doc = json.loads((out / "real_results.json").read_text())
    assert [e["name"] for e in doc["files"]] == ["cwru-97", "mfpt-or-7"]
    assert doc["files"][0]["fault_type_true"] == "none" and doc["files"][0]["width_mm_nominal"] is None
    assert doc["mfpt_width_spread"]["n_files"] == 1
    md = (out / "real_summary.md").read_text()
    assert "| cwru/npz/1797_Normal.npz | 0 hp | none |" in md
    # outputs exist: refused without --force
    assert main(["benchmark", "--real", "--data-dir", str(data), "--out", str(out), "--quiet"]) == 1
    assert main(["benchmark", "--real", "--data-dir", str(tmp_path / "nowhere"), "--out", str(out)]) == 1
    assert "real-data folder not found; set SPALL_DATA_DIR" in capsys.readouterr().err
