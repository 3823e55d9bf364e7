"""The report builds end to end through ``spall report`` (the real code path, small inputs).

The Table 3 and accuracy datasets are tiny recipes written to tmp_path; the real-data section reads a
two-file subset of SPALL_DATA_DIR (symlinked into tmp_path). Everything else — Table 2, the figures,
the diagnosis, the benchmark, the rendering, the atomic write — is what ``spall report --quick`` runs.
"""

from __future__ import annotations

import base64
import json
import os
import re
from pathlib import Path

import pytest
from conftest import data_dir
from test_report import _parse

from spall.cli import main
from spall.report import REPORT_KIND, fmt_paper, fmt_paper_us, fmt_pct, fmt_us, source_tree_hash
from spall.report_paper import PAPER_TABLE2, PAPER_TABLE3
from spall_core import __version__

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]

TABLE3_RECIPE = """\
[dataset]
name = "t3-test"
description = "tiny Table 3 recipe for tests"
master_seed = 7
seeds_per_cell = 1
format = "npz"

[parameters]
bearing = "6307"
width_mm = [2.0, 5.0]
snr_db = [inf, 10]
slip = 0.01
rpm = 1500
fs_hz = 15360
n_samples = 8192
oversample = 16
"""

ACCURACY_RECIPE = """\
[dataset]
name = "acc-test"
description = "tiny accuracy recipe for tests"
master_seed = 8
seeds_per_cell = 1
format = "npz"

[parameters]
bearing = "6307"
width_mm = [2.0, 3.5]
snr_db = [inf, 0]
rpm = 1500
fs_hz = 15360
n_samples = 8192
oversample = 16
"""



def _real_subset(tmp: Path) -> Path:
    """A data folder with the CWRU 12 kHz 0.021 in file and the MFPT inner-race file (symlinks)."""
    from spall.realdata import RECORDINGS

    src = data_dir()
    dst = tmp / "real"
    dst.mkdir()
    for r in RECORDINGS:
        if r.name in ("cwru-234", "mfpt-ir-1") and (src / r.path).is_file():
            (dst / r.path).parent.mkdir(parents=True, exist_ok=True)
            os.symlink((src / r.path).resolve(), dst / r.path)
    return dst


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("report")
    (tmp / "t3.toml").write_text(TABLE3_RECIPE, encoding="utf-8")
    (tmp / "acc.toml").write_text(ACCURACY_RECIPE, encoding="utf-8")
    real = _real_subset(tmp)
    out = tmp / "out" / "rep"
    code = main(["report", "--quick", "--out", str(out), "--recipe", str(tmp / "t3.toml"),
                 "--accuracy-recipe", str(tmp / "acc.toml"), "--data-dir", str(tmp / "data"),
                 "--real-data-dir", str(real), "--workers", "1", "--dpi", "40"])
    assert code == 0
    res = json.loads((out / "results.json").read_text(encoding="utf-8"))
    page = (out / "report.html").read_text(encoding="utf-8")
    md = (out / "report.md").read_text(encoding="utf-8")
    return {"out": out, "res": res, "html": page, "parsed": _parse(page), "md": md, "real": real}


def test_the_folder_holds_the_report_and_nothing_else(built):
    out = built["out"]
    names = sorted(p.name for p in out.iterdir())
    assert {"report.md", "report.html", "results.json"} <= set(names)
    pngs = sorted(n for n in names if n.endswith(".png"))
    assert pngs == sorted(built["res"]["figures"])
    assert {"fig3_responses.png", "fig4_6_passages.png", "fig8_9_rig.png", "table2_errors.png",
            "table3_errors.png", "kurtogram.png", "ses.png", "accuracy.png"} <= set(pngs)
    # built beside the destination and renamed: no temporary folder is left
    assert sorted(p.name for p in out.parent.iterdir()) == ["rep"]


def test_html_embeds_every_figure(built):
    imgs = {i["data-file"]: i["src"] for i in built["parsed"].imgs}
    for name in built["res"]["figures"]:
        src = imgs[name]
        assert src.startswith("data:image/png;base64,")
        assert base64.b64decode(src.split(",", 1)[1]) == (built["out"] / name).read_bytes()
    # self-contained: no external resource of any kind
    assert not re.search(r'(src|href)="(?!data:|#)', built["html"])


def test_table2_rows_hold_the_papers_values_and_ours(built):
    rows = built["parsed"].rows
    t2 = built["res"]["table2"]
    assert t2["status"] == "complete"
    for key, table_id in (("rows_paper_rpm", "table2-paper-rpm"), ("rows_1500rpm", "table2-1500rpm")):
        assert [r["width_mm"] for r in t2[key]] == [p["width_mm"] for p in PAPER_TABLE2]
        for r in t2[key]:
            p = r["paper"]
            cells = rows[f"{table_id}-{r['width_mm']:g}"]
            assert cells[0] == f"{r['width_mm']:g}"
            # the paper's printed values ...
            assert [cells[i] for i in (1, 4, 8)] == [fmt_paper_us(p[k]) for k in ("theory_s", "ab_s", "bc_s")]
            assert [cells[i] for i in (6, 10)] == [fmt_paper(p[k]) for k in ("ab_error_pct", "bc_error_pct")]
            # ... beside ours, exactly as results.json holds them
            assert cells[2] == fmt_us(r["theory_small_angle_s"]) and cells[3] == fmt_us(r["theory_exact_s"])
            assert cells[5] == fmt_us(r["ab_s"]) and cells[7] == fmt_pct(r["ab_error_pct"])
            assert cells[9] == fmt_us(r["bc_s"]) and cells[11] == fmt_pct(r["bc_error_pct"], digits=1)
            assert abs(r["ab_error_pct"]) < 0.3
    assert rows["table2-paper-rpm-0.2"][1] == "94.4" and rows["table2-paper-rpm-0.2"][10] == "1085"
    assert t2["paper_implied_rpm"] == pytest.approx(1495.97, abs=0.005)


def test_table3_rows_hold_the_papers_values_and_ours(built):
    rows = built["parsed"].rows
    for p in PAPER_TABLE3:
        cells = rows[f"table3-paper-{p['width_mm']:g}"]
        assert cells[:4] == [f"{p['width_mm']:g}", fmt_paper_us(p["simulation_s"]),
                             fmt_paper_us(p["experiment_s"]), fmt_paper(p["error_pct"])]
    assert rows["table3-paper-0.5"][1] == "294.52" and rows["table3-paper-5"][3] == "11"
    t3 = built["res"]["table3"]
    assert t3["status"] == "complete", t3.get("reason")
    assert t3["resolution_s"] == pytest.approx(65.1e-6, abs=0.05e-6)
    assert len(t3["rows"]) == 4  # 2 widths × (noise-free, 10 dB)
    for r in t3["rows"]:
        cells = rows[f"table3-{r['id']}"]
        assert cells[0] == f"{r['width_mm']:g}" and cells[1] == r["condition"]
        assert cells[2:5] == [fmt_paper_us(r["paper"]["simulation_s"]),
                              fmt_paper_us(r["paper"]["experiment_s"]), fmt_paper(r["paper"]["error_pct"])]
        assert cells[5] == fmt_us(r["truth_t_ab_s"], digits=1) and cells[6] == fmt_us(r["t_ab_s"], digits=1)
        assert cells[8] == fmt_pct(r["t_ab_error_pct"], digits=2)
        assert r["fault_type"] == "outer_race"
        # the truth is the simulator's own kinematics at 1500 rpm
        assert r["truth_t_ab_samples"] == pytest.approx(r["truth_t_ab_s"] * 15360)
    # the paper's subtleties are stated in so many words
    text = built["html"]
    assert "misprint" in text and "1495.97 rpm" in text and "1 sample = 65.1 µs" in text


def test_markdown_has_the_same_tables(built):
    md = built["md"]
    assert "| 0.2 | 94.4 |" in md
    assert "| 5 | 2356.22 | 2083.33 | 11 |" in md
    for name in built["res"]["figures"]:
        assert f"]({name})" in md


def test_accuracy_and_real_sections(built):
    res = built["res"]
    acc = res["accuracy"]
    assert acc["status"] == "complete", acc.get("reason")
    assert acc["summary"]["n_records"] == 4 and acc["recipe"]["name"] == "acc-test"
    cells = built["parsed"].tables["accuracy-width-snr"][1:]
    assert len(cells) == len(acc["summary"]["by_width_snr"]) == 4
    real = res["real"]
    if any(built["real"].rglob("*.mat")) or any(built["real"].rglob("*.npz")):
        assert real["status"] == "complete", real.get("reason")
        names = {f["name"] for f in real["files"]}
        assert names == {"cwru-234", "mfpt-ir-1"}
        table = {row[0]: row for row in built["parsed"].tables["real-files"][1:]}
        assert set(table) == names
    else:  # no real data on this machine: the report says so instead of showing numbers
        assert real["status"] == "not_available"


def test_provenance(built):
    prov = built["res"]["provenance"]
    assert built["res"]["kind"] == REPORT_KIND
    assert prov["spall_version"] == __version__
    assert prov["source_sha256"] == source_tree_hash()
    assert prov["quick"] is True
    assert set(prov["recipes"]) == {"table3", "accuracy"}
    assert prov["recipes"]["table3"]["master_seed"] == 7
    assert prov["timings_s"]["total"] > 0
    assert "--recipe" in prov["command"] and prov["command"].startswith("spall report")


def test_rebuild_replaces_the_report_and_reuses_the_datasets(built, capsys):
    out = built["out"]
    tmp = out.parents[1]
    old_html = (out / "report.html").read_bytes()
    code = main(["report", "--out", str(out), "--recipe", str(tmp / "t3.toml"),
                 "--accuracy-recipe", str(tmp / "acc.toml"), "--data-dir", str(tmp / "data"),
                 "--no-real", "--workers", "1", "--dpi", "40"])
    assert code == 0
    assert "report written to" in capsys.readouterr().out
    res = json.loads((out / "results.json").read_text(encoding="utf-8"))
    assert res["table3"]["recipe"]["generated_now"] == 0  # reused
    assert res["real"]["status"] == "not_available" and "--no-real" in res["real"]["reason"]
    assert (out / "report.html").read_bytes() != old_html
    assert sorted(p.name for p in out.parent.iterdir()) == ["rep"]


def test_bad_recipe_is_a_user_error_before_any_work(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[dataset]\nname='x'\n[parameters]\nwidth_mm = 2\nfrobnicate = 1\n", encoding="utf-8")
    code = main(["report", "--out", str(tmp_path / "rep"), "--recipe", str(bad), "--no-real"])
    assert code == 1
    err = capsys.readouterr().err
    assert err.startswith("spall report: error:") and "frobnicate" in err
    assert not (tmp_path / "rep").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]


# -- what a reader gets (issue 13) ----------------------------------------------------------------
def test_html_is_self_contained(built):
    page = built["html"]
    # no reference to anything outside the file: no URL, no linked stylesheet or script, no file src
    assert not re.search(r"https?://", page)
    assert not re.search(r"<(link|script|iframe|object|embed)\b", page, flags=re.I)
    assert not re.search(r'\b(src|href|data)\s*=\s*"(?!data:|#)', page.replace('data-file="', 'file="'))
    assert not re.search(r"url\((?!data:)", page)
    srcs = re.findall(r'\bsrc="([^"]*)"', page)
    assert srcs and all(s.startswith("data:image/png;base64,") for s in srcs)
    assert len(srcs) == len(built["res"]["figures"])


def _absolute_paths(text: str) -> list[str]:
    # an absolute POSIX path of a few components (not a ratio like "1/2", not a unit like "m/s²")
    return re.findall(r"(?<![\w.$~)\]])/(?:[\w.@-]+/){1,}[\w.@-]+", text)


def test_report_holds_no_absolute_paths(built):
    out = built["out"]
    tmp = out.parents[1]
    html_text = re.sub(r"data:image/png;base64,[A-Za-z0-9+/=]+", "data:", built["html"])
    for name, text in (("report.md", built["md"]), ("report.html", html_text),
                       ("results.json", (out / "results.json").read_text(encoding="utf-8"))):
        for folder in (tmp, ROOT, data_dir(), Path.home()):
            assert str(folder) not in text, f"{name} names {folder}"
        found = [p for p in _absolute_paths(text) if not p.startswith(("/s", "/min", "/L"))]
        assert not found, f"{name}: {found[:5]}"


def test_report_reads_as_words(built):
    md = built["md"]
    assert "outer_race" not in md and "inner_race" not in md  # labels in words
    assert "issue 3" not in md and "({'" not in md  # no raw dicts, no tracker references
    page = re.sub(r"data:image/png;base64,[A-Za-z0-9+/=]+", "data:", built["html"])
    assert not re.search(r"\*[A-Za-z]|[A-Za-z]\*", page), "literal asterisks in the HTML"
    assert "section 2, where they belong" not in md
    assert not re.search(r"0\.0000\d{4,}", md)  # times with SI prefixes, not 0.00009440849 s
    summary = md.split("## 1.")[0]
    if any(p.is_symlink() for p in built["real"].rglob("*")):
        assert "widths given for" in summary and "real outer-race recordings" in summary
    else:  # a machine without the shared recordings: the summary says so, with no numbers
        assert "widths given for" not in summary and "no numbers rather than made-up ones" in summary
