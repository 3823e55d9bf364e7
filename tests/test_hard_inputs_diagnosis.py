"""Issue 6 at the diagnosis level: two defects, clipping, integer counts, and a failed --out write."""

from __future__ import annotations

import json

import numpy as np
import pytest
from test_hard_inputs import FS, SHAFT_HZ, _one_column

from spall.cli import main


@pytest.fixture(scope="module")
def spall_2mm():
    from simulator import simulate_record

    return simulate_record(2e-3, shaft_speed_hz=SHAFT_HZ, bearing="6307", fs_hz=FS, n_samples=8192, seed=0)


def test_two_defects_give_no_outer_race_width():
    # two 2 mm spalls 0.3 rad apart: today "width 11.156 mm (95 % interval 11.129–11.183 mm)",
    # resolvable=True — A of the first defect paired with B of the second, a confident wrong number.
    from diagnostics import diagnose
    from simulator import simulate_record

    a = simulate_record(2e-3, defect_position_rad=np.pi / 2, seed=0)
    b = simulate_record(2e-3, defect_position_rad=np.pi / 2 + 0.3, seed=0)
    d = diagnose(np.asarray(a.signal) + np.asarray(b.signal), FS, shaft_speed_hz=SHAFT_HZ, bearing="6307")
    assert d.fault_type == "outer_race"
    assert d.width_mm is None and not d.resolvable
    assert any("two defects" in w for w in d.warnings)


@pytest.mark.filterwarnings("ignore::spall_core.errors.ClippingWarning")
def test_clipped_record_does_not_claim_a_width_bound_it_cannot_support(spall_2mm):
    # 2 mm spall clipped at 30 % of its peak: today "below resolution: L < 0.56 mm" — an upper bound
    # 3.6x below the truth. Near clipped samples A/B timing is unreliable, so no bound may be stated.
    from diagnostics import diagnose

    x = np.asarray(spall_2mm.signal)
    lim = 0.3 * np.max(np.abs(x))
    d = diagnose(np.clip(x, -lim, lim), FS, shaft_speed_hz=SHAFT_HZ, bearing="6307")
    assert d.width_mm is None
    assert d.width_upper_bound_mm is None and d.verdict_code in ("no_width", "events_not_found")
    if d.verdict_code == "no_width":
        assert "clipping" in {r.code for r in d.reasons}


def test_integer_counts_note_reaches_the_user(tmp_path, capsys, spall_2mm):
    # integer ADC counts without a scale: issue 6 says "timing still works; say so". Today the
    # pipeline calls validate_record(scale_known=True) and the CLI passes only rec.signal, so the
    # note never appears in Diagnosis.notes; the human summary prints no notes at all.
    x = np.asarray(spall_2mm.signal)
    p = tmp_path / "counts.csv"
    p.write_text(_one_column(np.round(x / np.max(np.abs(x)) * 2**15)))
    argv = ["diagnose", str(p), "--fs", str(FS), "--rpm", "1500", "--bearing", "6307"]
    assert main([*argv, "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert any("timing" in n and "still works" in n for n in got["notes"])
    assert main(argv) == 0
    assert "still works" in capsys.readouterr().out


def test_diagnose_out_failed_json_leaves_no_orphan_figures(tmp_path, capsys, monkeypatch):
    # disk full on one file of the --out set: nothing of this file's set may be left behind
    import contextlib

    import spall_io.fileio as fio
    from simulator import simulate_record
    from spall_io.records import write_record

    rec = simulate_record(2e-3, seed=0)
    data, _ = write_record(rec, tmp_path / "rig.csv")
    real = fio.atomic_path

    @contextlib.contextmanager
    def full(path, **kw):
        if str(path).endswith("_t_ab.png"):
            raise fio.OutputError(f"cannot write {path}: No space left on device")
        with real(path, **kw) as tmp:
            yield tmp

    monkeypatch.setattr(fio, "atomic_path", full)
    out = tmp_path / "res"
    assert main(["diagnose", str(data), "--out", str(out)]) == 1
    assert "No space left on device" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == []


def test_clipping_near_events_rule():
    from diagnostics.validation import clipping_near_events

    mask = np.zeros(1000, bool)
    assert clipping_near_events(mask, [0.01, 0.02], 1000.0) is None
    mask[500:503] = True
    assert clipping_near_events(mask, [0.1, 0.2], 1000.0) is None  # far from every event
    msg = clipping_near_events(mask, [0.1, 0.504], 1000.0)  # an exit 1 sample after a flat top
    assert "1 of 2 entry/exit events next to one" in msg and "unreliable" in msg
    mask[:50] = True  # 5 % of the record clipped: too clipped wherever the events are
    assert "5.3 % of samples" in clipping_near_events(mask, [0.3], 1000.0)
