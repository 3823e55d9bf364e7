"""What a user reads and sees (issue 13): words and units, one palette, the summary, one speed per file."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from conftest import data_dir
from matplotlib.colors import to_hex

from spall.plots import palette
from spall.plots.labels import band_label, fault_label, si_frequency, si_time
from spall.report_base import PathScrubber, display_path
from spall.report_render import Table, numeric_columns

ROOT = Path(__file__).resolve().parents[1]


# -- words and units -------------------------------------------------------------------------------
def test_si_time_and_frequency():
    assert si_time(9.440849e-5) == "94.41 µs"
    assert si_time(1.3254e-3) == "1.325 ms"
    assert si_time(0.5333) == "0.5333 s" or si_time(0.5333) == "533.3 ms"
    assert si_time(2.5e-9) == "2.500 ns" and si_time(0) == "0 ns"
    assert si_time(None) == "—" and si_time(math.nan) == "—"
    assert si_frequency(7680) == "7.68 kHz" and si_frequency(75.45) == "75.5 Hz"


def test_band_and_fault_labels():
    assert band_label((0.0, 7680.0)) == "0–7.68 kHz"
    assert band_label((2100.0, 4500.0)) == "2.1–4.5 kHz"
    assert band_label((150.0, 900.0)) == "150–900 Hz"
    assert band_label(None) == "whole record"
    assert fault_label("outer_race") == "outer race" and fault_label("inner_race") == "inner race"
    assert fault_label("none") == "no fault" and fault_label(None) == "—"


def test_numeric_columns_are_right_aligned_text_left():
    t = Table(headers=("file", "fs (kHz)", "width (mm, 95 %)", "verdict", "error (%)"),
              rows=(("a.npz", "12", "0.53 (0.41–0.66)", "outer race", "+1.20"),
                    ("b.mat", "48.8", "—", "no fault", "—")))
    assert numeric_columns(t) == (False, True, True, False, True)


def test_paths_are_shown_relative_or_by_name(tmp_path):
    assert display_path(ROOT / "datasets" / "table3") == "datasets/table3"
    assert display_path("datasets/x") == "datasets/x"
    assert display_path(tmp_path / "a" / "b") == "a/b"
    scrub = PathScrubber([(tmp_path / "data", "$SPALL_DATA_DIR"), (tmp_path, "$TMPDIR"), (ROOT, "")])
    got = scrub({"k": [f"{tmp_path}/data/cwru/x.npz", f"see {ROOT}/datasets/t3", (f"{tmp_path}/y",)]})
    assert got == {"k": ["$SPALL_DATA_DIR/cwru/x.npz", "see datasets/t3", ("$TMPDIR/y",)]}


# -- one palette -----------------------------------------------------------------------------------
def _line_colours(fig) -> set[str]:
    return {to_hex(line.get_color()) for ax in fig.axes for line in ax.get_lines()}


def test_a_and_b_have_the_same_colours_in_the_simulate_and_diagnose_figures():
    from diagnostics.pipeline import diagnose
    from simulator import simulate_record
    from spall.plots.diagnosis import passage_figure, render_figures
    from spall.plots.record import plot_record

    rec = simulate_record(2e-3, shaft_speed_hz=25.0, fs=15360.0, n_samples=8192, oversample=16,
                          snr_db=20.0, seed=3)
    sim = _line_colours(plot_record(rec))
    diag = diagnose(rec.signal, rec.fs_hz, shaft_speed_hz=25.0, bearing="6307")
    assert diag.passages, diag.verdict
    dia = _line_colours(passage_figure(diag, rec.signal))
    a, b = to_hex(palette.A), to_hex(palette.B)
    assert {a, b} <= sim and {a, b} <= dia
    pngs = render_figures(diag, rec.signal)
    assert set(pngs) == {"passage", "envelope", "kurtogram", "t_ab"}
    # ≥ 110 dpi: a 9-inch-wide figure is at least 990 px wide
    import struct

    width = struct.unpack(">I", pngs["passage"][16:20])[0]
    assert width >= 9 * 110


def test_diagnose_figure_titles_carry_units_and_the_histogram_has_labels():
    from diagnostics.pipeline import diagnose
    from simulator import simulate_record
    from spall.plots.diagnosis import envelope_figure, t_ab_figure

    rec = simulate_record(3.5e-3, shaft_speed_hz=25.0, fs=15360.0, n_samples=8192, oversample=16,
                          snr_db=20.0, seed=4)
    diag = diagnose(rec.signal, rec.fs_hz, shaft_speed_hz=25.0, bearing="6307")
    env = envelope_figure(diag, rec.signal).axes[0]
    assert "analysis band" in env.get_title() and "Hz" in env.get_title() and "(" not in env.get_title()[:3]
    assert env.get_xlabel() == "frequency (Hz)" and env.get_ylabel()
    hist = t_ab_figure(diag).axes[0]
    assert hist.get_ylabel() == "number of passages" and "µs" in hist.get_xlabel()
    assert hist.get_legend() is not None


def test_plot_averaged_passage_marks_a_b_and_the_documented_extent():
    from matplotlib.figure import Figure

    from spall.plots.passage import plot_averaged_passage

    t = np.linspace(-1e-3, 5e-3, 600)
    level = np.exp(-((t - 3e-3) / 2e-4) ** 2) + 0.2 * np.exp(-((t - 0.5e-3) / 2e-4) ** 2)
    ax = Figure().subplots()
    plot_averaged_passage(ax, t, level, t_entry_s=0.5e-3, t_exit_s=3.0e-3, t_documented_s=2.325e-3,
                          title="OR5_900.mat")
    colours = _line_colours(ax.figure)
    assert {to_hex(palette.A), to_hex(palette.B)} <= colours
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any("documented extent" in s and "2.325 ms" in s for s in labels)
    assert any("measured T_AB 2.500 ms" in t.get_text() for t in ax.texts)
    assert ax.get_xlabel() == "time in the passage (ms)"
    with pytest.raises(ValueError, match="same length"):
        plot_averaged_passage(ax, t, level[:-1], t_entry_s=None, t_exit_s=None)
    # the echo estimator's entry, dashed, one echo delay before B
    ax = Figure().subplots()
    plot_averaged_passage(ax, t, level, t_entry_s=0.5e-3, t_exit_s=3.0e-3, t_echo_entry_s=0.62e-3)
    dashed = [ln for ln in ax.lines if ln.get_linestyle() == "--"]
    assert len(dashed) == 1 and dashed[0].get_xdata()[0] == pytest.approx(0.62)
    assert any("echo entry 0.620 ms" in s.get_text() for s in ax.get_legend().get_texts())
    # B timed in faster bands than the drawn one: its label says where from
    ax = Figure().subplots()
    plot_averaged_passage(ax, t, level, t_entry_s=0.5e-3, t_exit_s=3.0e-3, exit_from_hz=11250.0)
    assert any("B (exit, bands ≥ 11.2 kHz) 3.000 ms" in s.get_text() for s in ax.get_legend().get_texts())
    # a refused reading (no width): A and B dotted grey, labelled refused, no measured-T_AB arrow
    ax = Figure().subplots()
    plot_averaged_passage(ax, t, level, t_entry_s=0.5e-3, t_exit_s=3.0e-3, sized=False)
    dotted = [ln for ln in ax.lines if ln.get_linestyle() == ":"]
    assert len(dotted) == 2 and {to_hex(ln.get_color()) for ln in dotted} == {to_hex(palette.REFUSED)}
    assert any("refused" in s.get_text() for s in ax.get_legend().get_texts())
    assert not any("measured T_AB" in t.get_text() for t in ax.texts)
    # the echo carries the width, the onset reading was refused: that A dotted grey, T_AB the echo's
    ax = Figure().subplots()
    plot_averaged_passage(ax, t, level, t_entry_s=0.3e-3, t_exit_s=3.0e-3, t_echo_entry_s=0.5e-3,
                          echo_carries=True)
    dotted = [ln for ln in ax.lines if ln.get_linestyle() == ":"]
    assert len(dotted) == 1 and dotted[0].get_xdata()[0] == pytest.approx(0.3)
    labels = [s.get_text() for s in ax.get_legend().get_texts()]
    assert any("A (entry onset, refused) 0.300 ms" in s for s in labels)
    assert any("echo entry (carries the width) 0.500 ms" in s for s in labels)
    assert any("measured T_AB 2.500 ms" in t.get_text() for t in ax.texts)


# -- the summary -----------------------------------------------------------------------------------
def test_summary_leads_with_the_answer_and_explains_the_band_and_the_speed(tmp_path, capsys):
    from spall.cli import main

    rig = tmp_path / "rig.csv"
    assert main(["simulate", "--width-mm", "3.5", "--snr-db", "20", "--oversample", "16",
                 "--out", str(rig)]) == 0
    capsys.readouterr()
    assert main(["diagnose", str(rig)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith(f"{rig}: ") and ("mm" in out[0] or "no " in out[0] or "fault" in out[0])
    speed = next(line for line in out if line.strip().startswith("speed:"))
    assert "1500 rpm" in speed and "sidecar" in speed  # which speed, and where it came from
    band = next(line for line in out if line.strip().startswith("band:"))
    assert "kHz" in band and "frequency range the analysis listened to" in band
    assert main(["diagnose", str(rig), "--rpm", "1500", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["shaft_speed_source"] == "given (--rpm)"


# -- one speed per file ----------------------------------------------------------------------------
def test_identify_needs_the_same_name_and_content(tmp_path):
    from spall.realdata import identify

    fake = tmp_path / "1730_OR@6_14_DE12.npz"
    np.savez(fake, DE=np.zeros((10, 1)))
    assert identify(fake) is None  # a known name is not enough
    assert identify(tmp_path / "absent.npz") is None


@pytest.mark.realdata
def test_diagnose_and_benchmark_real_give_one_answer_for_a_cwru_file(tmp_path, capsys):
    """1730_OR@6_14_DE12: CWRU stored 1723 rpm; the file name says 1730. Both commands use 1723."""
    from spall.benchmark_real import run_real_benchmark
    from spall.cli import main
    from spall.realdata import RECORDINGS

    r = next(r for r in RECORDINGS if r.name == "cwru-200")
    path = data_dir() / r.path
    if not path.is_file():
        pytest.skip("CWRU recordings not available")
    assert main(["diagnose", str(path), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["shaft_speed_hz"] == pytest.approx(1723 / 60) and "X200RPM = 1723 rpm" in d["shaft_speed_source"]
    res = run_real_benchmark(data_dir=data_dir(), out_dir=tmp_path / "real", names=["cwru-200"], workers=1)
    (e,) = res["files"]
    assert e["shaft_speed_hz"] == pytest.approx(d["shaft_speed_hz"])
    assert e["fault_type"] == d["fault_type"]
    assert (e["fault_frequency_hz"] or 0) == pytest.approx(d["fault_frequency_hz"] or 0, rel=1e-9)
    assert e["width_mm"] == d["width_mm"] or (e["width_mm"] is None and d["width_mm"] is None) or (
        math.isnan(e["width_mm"]) and d["width_mm"] is None)


def test_path_scrubber_reaches_into_report_blocks(tmp_path):
    from spall.report_render import Para

    scrub = PathScrubber([(tmp_path, "$TMPDIR")])
    blocks = [Para(text=f"made by `spall report --out {tmp_path}/rep`"),
              Table(headers=("item", "value"), rows=(("command", f"{tmp_path}/x"),))]
    para, table = scrub(blocks)
    assert para.text == "made by `spall report --out $TMPDIR/rep`"
    assert table.rows == (("command", "$TMPDIR/x"),)
