"""Render the comparison report: one document model, two outputs (Markdown and self-contained HTML).

The report is built as a list of blocks — :class:`Heading`, :class:`Para`, :class:`Table`,
:class:`Figure`, :class:`Notice` — so that report.md and report.html cannot drift apart. The HTML
embeds every figure as a ``data:image/png;base64`` URI and carries its own CSS: it opens offline
from a single file. Inline markup is limited to ``**bold**`` and ``code`` (backquotes), which
both renderers understand.
"""

from __future__ import annotations

import base64
import html
import re
from dataclasses import dataclass, field
from pathlib import Path

__all__ = [
    "Figure", "Heading", "Notice", "Para", "Table", "numeric_columns", "render_html", "render_markdown",
]


@dataclass(frozen=True, kw_only=True)
class Heading:
    text: str
    level: int = 2
    anchor: str = ""


@dataclass(frozen=True, kw_only=True)
class Para:
    text: str


@dataclass(frozen=True, kw_only=True)
class Notice:
    """A highlighted statement (a caveat, or a section that could not be produced)."""

    text: str
    kind: str = "note"  # "note" | "missing"


@dataclass(frozen=True, kw_only=True)
class Table:
    headers: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    caption: str = ""
    table_id: str = ""
    #: optional per-row ids (HTML ``data-row``), e.g. "table2-1495.97-2"
    row_ids: tuple[str, ...] = field(default_factory=tuple)


@dataclass(frozen=True, kw_only=True)
class Figure:
    file: str  # PNG file name inside the report folder
    caption: str


_BOLD = re.compile(r"\*\*(.+?)\*\*")
#: a number, a signed number, a number range or a number with a bracketed interval ("0.53 (0.41–0.66)")
_NUMERIC = re.compile(r"^[<>≈]?\s*[+\-−]?\d[\d,]*(\.\d+)?(e[+\-]?\d+)?"
                      r"(\s*[–-]\s*[+\-−]?\d[\d,]*(\.\d+)?)?(\s*\([^)]*\))?$")


def numeric_columns(table: Table) -> tuple[bool, ...]:
    """Per column: True when every cell is a number (or ``—``), so it is right-aligned; text is left."""
    n = len(table.headers)
    flags = []
    for j in range(n):
        cells = [row[j].strip() for row in table.rows if j < len(row)]
        filled = [c for c in cells if c not in ("", "—", "-")]
        flags.append(bool(filled) and all(_NUMERIC.match(c) for c in filled))
    return tuple(flags)
_CODE = re.compile(r"`([^`]+)`")


def _inline_html(text: str) -> str:
    out = html.escape(text, quote=False)
    out = _CODE.sub(r"<code>\1</code>", out)
    return _BOLD.sub(r"<strong>\1</strong>", out)


def _md_cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def render_markdown(title: str, blocks) -> str:
    """Markdown (GitHub flavour) of the report; figures are linked as sibling PNG files."""
    lines = [f"# {title}", ""]
    for b in blocks:
        if isinstance(b, Heading):
            lines += ["#" * b.level + " " + b.text, ""]
        elif isinstance(b, Para):
            lines += [b.text, ""]
        elif isinstance(b, Notice):
            tag = "**Not available.** " if b.kind == "missing" else ""
            lines += ["> " + tag + b.text, ""]
        elif isinstance(b, Table):
            if b.caption:
                lines += [b.caption, ""]
            lines.append("| " + " | ".join(_md_cell(h) for h in b.headers) + " |")
            lines.append("|" + "|".join("---:" if num else ":---" for num in numeric_columns(b)) + "|")
            lines += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in b.rows]
            lines.append("")
        elif isinstance(b, Figure):
            lines += [f"![{b.caption}]({b.file})", "", f"*{b.caption}*", ""]
        else:  # pragma: no cover - programming error
            raise TypeError(f"unknown block {b!r}")
    return "\n".join(lines).rstrip() + "\n"


_CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;max-width:1100px;margin:2em auto;
padding:0 1em;color:#222;line-height:1.45}
h1{font-size:1.6em;border-bottom:2px solid #444;padding-bottom:.2em}
h2{font-size:1.3em;margin-top:2em;border-bottom:1px solid #bbb}
h3{font-size:1.1em}
table{border-collapse:collapse;margin:.6em 0 1.2em;font-size:.86em}
th,td{border:1px solid #ccc;padding:.25em .5em;text-align:left;vertical-align:top}
th{background:#f0f0f0} .num{text-align:right;font-variant-numeric:tabular-nums}
caption{caption-side:top;text-align:left;font-weight:600;padding-bottom:.3em}
figure{margin:1em 0} figure img{max-width:100%;border:1px solid #ddd}
figcaption{font-size:.88em;color:#444}
.note{background:#fff8e1;border-left:4px solid #f0b400;padding:.4em .8em}
.missing{background:#fdecea;border-left:4px solid #d93025;padding:.4em .8em}
code{background:#f4f4f4;padding:0 .2em}
"""


def render_html(title: str, blocks, *, folder) -> str:
    """Self-contained HTML: CSS inline, every figure embedded as a base64 PNG data URI.

    Parameters
    ----------
    folder : path
        Folder holding the PNG files named by the :class:`Figure` blocks.
    """
    folder = Path(folder)
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{html.escape(title)}</title><style>{_CSS}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
    ]
    for b in blocks:
        if isinstance(b, Heading):
            anchor = f' id="{html.escape(b.anchor)}"' if b.anchor else ""
            parts.append(f"<h{b.level}{anchor}>{_inline_html(b.text)}</h{b.level}>")
        elif isinstance(b, Para):
            parts.append(f"<p>{_inline_html(b.text)}</p>")
        elif isinstance(b, Notice):
            tag = "<strong>Not available.</strong> " if b.kind == "missing" else ""
            parts.append(f'<p class="{b.kind}">{tag}{_inline_html(b.text)}</p>')
        elif isinstance(b, Table):
            tid = f' id="{html.escape(b.table_id)}"' if b.table_id else ""
            parts.append(f"<table{tid}>")
            if b.caption:
                parts.append(f"<caption>{_inline_html(b.caption)}</caption>")
            num = numeric_columns(b)
            cls = [' class="num"' if f else "" for f in num]
            parts.append("<thead><tr>" + "".join(f"<th{cls[j]}>{_inline_html(h)}</th>"
                                                 for j, h in enumerate(b.headers))
                         + "</tr></thead><tbody>")
            for i, row in enumerate(b.rows):
                rid = f' data-row="{html.escape(b.row_ids[i])}"' if i < len(b.row_ids) else ""
                cells = "".join(f"<td{cls[j] if j < len(cls) else ''}>{_inline_html(c)}</td>"
                                for j, c in enumerate(row))
                parts.append(f"<tr{rid}>{cells}</tr>")
            parts.append("</tbody></table>")
        elif isinstance(b, Figure):
            data = base64.b64encode((folder / b.file).read_bytes()).decode("ascii")
            parts.append(
                f'<figure><img alt="{html.escape(b.caption)}" data-file="{html.escape(b.file)}" '
                f'src="data:image/png;base64,{data}"><figcaption>{_inline_html(b.caption)}</figcaption>'
                "</figure>"
            )
        else:  # pragma: no cover - programming error
            raise TypeError(f"unknown block {b!r}")
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"
