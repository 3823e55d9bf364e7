"""The comparison report (issue 5): paper tables, rendering, provenance, the quick build end to end,
and the committed reference report.

Oracles: the paper's printed Tables 2 and 3 (Cui et al., J. Sound Vib. 364 (2016) 67–76), kept
verbatim in :mod:`spall.report_paper`; the report's own results.json for the numbers its tables show.
"""

from __future__ import annotations

import base64
import html.parser
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from spall.report import (
    REPORT_KIND,
    build_report,
    fmt_paper,
    fmt_pct,
    fmt_s,
    source_files,
    source_tree_hash,
)
from spall.report_paper import (
    PAPER_IMPLIED_RPM,
    PAPER_TABLE2,
    PAPER_TABLE3,
    paper_implied_rpm,
    reproduce_table2,
)
from spall.report_render import Figure, Heading, Notice, Para, Table, render_html, render_markdown
from spall_core import __version__
from spall_core.errors import OutputError

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "reports" / "reference"


# -- the paper's numbers -------------------------------------------------------------------------
def test_paper_implied_speed():
    # To = 13.254 ms (Cui et al. Eq. 12) -> ωc = 59.257 rad/s -> 1495.97 rpm for the 6307 (model spec)
    assert paper_implied_rpm() == pytest.approx(PAPER_IMPLIED_RPM, abs=0.005)


def test_paper_tables_are_as_printed():
    assert [r["width_mm"] for r in PAPER_TABLE2] == [0.2, 0.4, 0.5, 2.0, 3.5, 5.0]
    assert [r["ab_error_pct"] for r in PAPER_TABLE2] == [0.212, 0.529, 0.423, 0.212, 0.181, 0.169]
    assert [r["bc_s"] for r in PAPER_TABLE2] == [0.001119, 0.001001, 0.001030, 0.001855, 0.000824, 0.001531]
    assert [r["experiment_s"] for r in PAPER_TABLE3] == [None, 0.00097656, 0.00175781, 0.00208333]
    # the simulation column is L·3π/20000 s/mm except the 0.5 mm misprint (1.25× that law)
    for r in PAPER_TABLE3:
        law = r["width_mm"] * 3 * math.pi / 20000
        ratio = 1.25 if r["width_mm"] == 0.5 else 1.0
        assert r["simulation_s"] == pytest.approx(ratio * law, rel=2e-5)
    # the experimental values are whole samples at 15,360 Hz (15, 27, 32)
    assert [round(r["experiment_s"] * 15360, 3) for r in PAPER_TABLE3[1:]] == [15.0, 27.0, 32.0]


def test_table2_reproduction_two_rows():
    rows, extra = reproduce_table2(rpm=PAPER_IMPLIED_RPM, widths_mm=[0.5, 5.0], keep_signals=True)
    for r in rows:
        # the paper's theory column to its last printed digit (small-angle 2L/(D·ωc))
        printed = fmt_paper(r.paper["theory_s"])
        half_unit = 0.5 * 10.0 ** -len(printed.split(".")[1])
        assert abs(r.theory_small_angle_s - r.paper["theory_s"]) <= half_unit
        assert abs(r.ab_error_pct) < 0.3  # A–B found in the signal (simulator's acceptance bar)
        assert r.n_passages >= 2
        assert r.bc_error_pct < -2.0  # B–C is not the passage time
    assert set(extra["records"]) == {0.5, 5.0}


# -- rendering -----------------------------------------------------------------------------------
class _Collect(html.parser.HTMLParser):
    """Tables (rows of cell texts, with their data-row ids) and img sources of an HTML page."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.rows: dict[str, list[str]] = {}
        self.tables: dict[str, list[list[str]]] = {}
        self.imgs: list[dict] = []
        self._table = None
        self._row = None
        self._cells = None
        self._cell = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "table":
            self._table = a.get("id", "")
            self.tables.setdefault(self._table, [])
        elif tag == "tr":
            self._row, self._cells = a.get("data-row"), []
        elif tag in ("td", "th"):
            self._cell = []
        elif tag == "img":
            self.imgs.append(a)

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            self._cells.append("".join(self._cell).strip())
            self._cell = None
        elif tag == "tr" and self._cells is not None:
            if self._table is not None:
                self.tables[self._table].append(self._cells)
            if self._row:
                self.rows[self._row] = self._cells
            self._cells = None
        elif tag == "table":
            self._table = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)


def _parse(text: str) -> _Collect:
    p = _Collect()
    p.feed(text)
    p.close()
    return p


def test_render_markdown_and_self_contained_html(tmp_path):
    from matplotlib.figure import Figure as MplFigure

    from spall.plots.paper import save_png

    fig = MplFigure(figsize=(2, 1))
    fig.subplots().plot([0, 1], [1, 0])
    save_png(fig, tmp_path / "f.png", dpi=40)
    blocks = [
        Heading(text="Sec <1>", anchor="s1"),
        Para(text="a **bold** and `code` & more"),
        Notice(text="nothing here", kind="missing"),
        Table(headers=("a", "b|c"), rows=(("1", "x|y"),), table_id="t", row_ids=("t-1",), caption="cap"),
        Figure(file="f.png", caption="the figure"),
    ]
    md = render_markdown("Title", blocks)
    assert md.startswith("# Title\n")
    assert "| a | b\\|c |" in md and "| 1 | x\\|y |" in md
    assert "![the figure](f.png)" in md and "> **Not available.** nothing here" in md
    page = render_html("Title", blocks, folder=tmp_path)
    assert "<strong>bold</strong>" in page and "<code>code</code>" in page and "&amp; more" in page
    assert "Sec &lt;1&gt;" in page
    p = _parse(page)
    assert p.rows["t-1"] == ["1", "x|y"]
    (img,) = p.imgs
    assert img["data-file"] == "f.png"
    assert base64.b64decode(img["src"].split(",", 1)[1]) == (tmp_path / "f.png").read_bytes()
    assert "src=\"f.png\"" not in page  # nothing refers to an external file


def test_formatting():
    assert fmt_s(0.000944208) == "0.000944208"
    assert fmt_s(9.440861e-05) == "0.00009440861"
    assert fmt_s(None) == "—" and fmt_s(math.nan) == "—"
    assert fmt_paper(0.0000944) == "0.0000944" and fmt_paper(1085.0) == "1085" and fmt_paper(None) == "—"
    assert fmt_pct(-0.0254) == "-0.025" and fmt_pct(0.1) == "+0.100"


# -- provenance ----------------------------------------------------------------------------------
def test_source_tree_hash_identifies_the_code(tmp_path):
    src = tmp_path / "repo"
    for rel in ("spall/a.py", "simulator/b.py", "diagnostics/c.py", "datasets/x.toml", "pyproject.toml"):
        (src / rel).parent.mkdir(parents=True, exist_ok=True)
        (src / rel).write_text(rel, encoding="utf-8")
    (src / "spall" / "__pycache__").mkdir()
    (src / "spall" / "__pycache__" / "a.cpython-311.py").write_text("junk", encoding="utf-8")
    (src / "tests").mkdir()
    (src / "tests" / "t.py").write_text("not hashed", encoding="utf-8")
    h0 = source_tree_hash(src)
    assert [p.as_posix() for p in source_files(src)] == [
        "datasets/x.toml", "diagnostics/c.py", "pyproject.toml", "simulator/b.py", "spall/a.py"]
    copy = tmp_path / "clone"
    shutil.copytree(src, copy)
    assert source_tree_hash(copy) == h0  # independent of the location
    (copy / "tests" / "t.py").write_text("changed", encoding="utf-8")
    assert source_tree_hash(copy) == h0  # tests do not make the report
    (copy / "simulator" / "b.py").write_text("changed", encoding="utf-8")
    assert source_tree_hash(copy) != h0


def test_reference_report_was_made_by_this_code():
    """The committed reports/reference/ must come from the current code.

    A report committed in the same commit as its code cannot name that commit, so the check is
    the hash of the source tree the report recorded (spall.report.source_tree_hash), plus the
    version; the recorded commit (HEAD when it was made) must be an ancestor of HEAD when git and
    that commit are available. Regenerate with: .venv/bin/spall report --out reports/reference
    """
    res = json.loads((REFERENCE / "results.json").read_text(encoding="utf-8"))
    prov = res["provenance"]
    assert res["kind"] == REPORT_KIND
    assert prov["spall_version"] == __version__
    assert not prov["quick"], "the reference report must be the full report (no --quick)"
    assert prov["source_sha256"] == source_tree_hash(ROOT), (
        "reports/reference is stale: the code changed since it was made; regenerate it with "
        "`.venv/bin/spall report --out reports/reference` and commit it with the code"
    )
    commit = prov.get("git_commit")
    if commit and shutil.which("git") and (ROOT / ".git").exists():
        known = subprocess.run(["git", "cat-file", "-e", f"{commit}^{{commit}}"], cwd=ROOT,
                               capture_output=True, check=False).returncode == 0
        if known:  # a shallow clone may not hold it; the source hash above is the real check
            anc = subprocess.run(["git", "merge-base", "--is-ancestor", commit, "HEAD"], cwd=ROOT,
                                 capture_output=True, check=False)
            assert anc.returncode == 0, f"recorded commit {commit} is not an ancestor of HEAD"
    for name in res["figures"]:
        assert (REFERENCE / name).is_file()
    assert (REFERENCE / "report.html").stat().st_size < 3_000_000


# -- output safety -------------------------------------------------------------------------------
def test_refuses_a_folder_that_is_not_a_report(tmp_path):
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "thesis.tex").write_text("precious", encoding="utf-8")
    with pytest.raises(OutputError, match="holds no spall report"):
        build_report(out_dir=tmp_path / "mine")
    assert (tmp_path / "mine" / "thesis.tex").read_text(encoding="utf-8") == "precious"


def test_failed_build_leaves_the_old_report_and_no_temporaries(tmp_path, monkeypatch):
    import spall.report as report

    out = tmp_path / "rep"
    out.mkdir()
    (out / "results.json").write_text(json.dumps({"kind": REPORT_KIND}), encoding="utf-8")

    def boom(*args, **kwargs):
        raise RuntimeError("boom")

    monkeypatch.setattr(report, "section_table2", boom)
    with pytest.raises(RuntimeError, match="boom"):
        build_report(out_dir=out)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep"]
    assert sorted(p.name for p in out.iterdir()) == ["results.json"]


def test_cli_help_in_a_subprocess():
    res = subprocess.run([sys.executable, "-m", "spall", "report", "--help"], capture_output=True, text=True,
                         check=False, cwd=ROOT)
    assert res.returncode == 0
    assert "--quick" in res.stdout and "reports/latest" in res.stdout and "examples:" in res.stdout
