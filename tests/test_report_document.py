"""The one markdown / HTML renderer (imunav.report.document): tables read back cell by cell."""

from __future__ import annotations

import re
from pathlib import Path

from imunav.report.document import Document, html_table, markdown_table

HEADER = ["method", "end error [m]", "reason"]
ROWS = [["kf-zvc", "0.123", ""], ["raw", "-", "ReaderError: expected a|b, got `x|y`"]]


def _cells(line: str) -> list[str]:
    """A markdown table row split on unescaped pipes, unescaped again."""
    inner = line.strip()[1:-1]
    return [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", inner)]


def test_markdown_table_reads_back_cell_by_cell() -> None:
    lines = markdown_table(HEADER, ROWS).splitlines()
    assert len(lines) == 2 + len(ROWS)
    assert _cells(lines[0]) == HEADER
    assert lines[1] == "|---|---|---|"
    # a pipe inside a cell (an error message) must not add a column
    assert [_cells(line) for line in lines[2:]] == ROWS


def test_html_table_escapes_and_keeps_inline_code() -> None:
    page = html_table(["a<b", "**bold**"], [["`code`", "x & y"]])
    assert page.startswith("<table><thead><tr><th>a&lt;b</th><th><b>bold</b></th></tr></thead>")
    assert "<td><code>code</code></td><td>x &amp; y</td>" in page


def test_document_renders_the_same_blocks_to_both(tmp_path: Path) -> None:
    png = tmp_path / "f.png"
    png.write_bytes(b"\x89PNG\r\n\x1a\nfake")
    d = Document()
    d.h(1, "Title")
    d.p("A `code` paragraph.")
    d.ul(["one", "two"])
    d.table(HEADER, ROWS)
    d.img(png, "a figure")
    md = d.markdown()
    assert md.startswith("# Title\n\nA `code` paragraph.\n\n- one\n- two\n\n")
    assert markdown_table(HEADER, ROWS) in md
    assert md.endswith("![a figure](f.png)\n\n*a figure*\n")
    page = d.html("t")
    assert "<h1>Title</h1>" in page
    assert "<ul><li>one</li><li>two</li></ul>" in page
    assert html_table(HEADER, ROWS) in page
    assert 'src="data:image/png;base64,iVBORw0KGgpmYWtl"' in page
