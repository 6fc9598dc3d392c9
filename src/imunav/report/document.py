"""The one markdown / HTML renderer of imunav's reports: tables, headings, lists, figures.

:func:`markdown_table` and :func:`html_table` render a header and rows of already formatted cells;
every table imunav writes (demo, real-data suite, ``imunav evaluate``, reproduction report,
accuracy table) goes through them. :class:`Document` is a list of blocks rendered both to markdown
(``report.md``) and to the same content as one self-contained HTML page (figures embedded as
base64 PNG). Only two inline markups are understood in HTML: ```code``` and ``**bold**``.
"""

from __future__ import annotations

import base64
import html
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A GitHub-flavoured markdown table (no trailing newline).

    Parameters
    ----------
    header : sequence of str
        Column titles.
    rows : sequence of sequence of str
        Formatted cells, one sequence per row (a row may be shorter or longer than the header;
        it is written as given). A ``|`` inside a cell is escaped (``\\|``) so it cannot split it.
    """

    def line(cells: Sequence[str]) -> str:
        return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"

    return "\n".join([line(header), "|" + "---|" * len(header), *(line(r) for r in rows)])


def inline_html(text: str) -> str:
    """Markdown inline ```code``` and ``**bold**`` to HTML (after escaping)."""
    out = html.escape(text, quote=False)
    out = re.sub(r"`([^`]+)`", r"<code>\1</code>", out)
    return re.sub(r"\*\*([^*]+)\*\*", r"<b>\1</b>", out)


def html_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """The same table as :func:`markdown_table`, as one HTML ``<table>`` (cells via :func:`inline_html`)."""
    head = "".join(f"<th>{inline_html(x)}</th>" for x in header)
    trs = "".join("<tr>" + "".join(f"<td>{inline_html(x)}</td>" for x in r) + "</tr>" for r in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{trs}</tbody></table>"


@dataclass(frozen=True)
class _H:
    level: int
    text: str


@dataclass(frozen=True)
class _P:
    text: str


@dataclass(frozen=True)
class _Ul:
    items: tuple[str, ...]


@dataclass(frozen=True)
class _Table:
    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]


@dataclass(frozen=True)
class _Img:
    path: Path
    caption: str


_Block = _H | _P | _Ul | _Table | _Img

_STYLE = (
    "body{font-family:sans-serif;max-width:1150px;margin:2em auto;padding:0 1em;line-height:1.45}"
    "table{border-collapse:collapse;margin:1em 0;font-size:0.9em}"
    "th,td{border:1px solid #bbb;padding:3px 7px;text-align:right}"
    "th{background:#eee}td:first-child,th:first-child{text-align:left}"
    "code{background:#f3f3f3;padding:0 3px}img{max-width:100%}figcaption{font-style:italic}"
)


@dataclass
class Document:
    """A list of blocks rendered to markdown and to the same content as standalone HTML."""

    blocks: list[_Block] = field(default_factory=list)

    def h(self, level: int, text: str) -> None:
        """A heading of ``level`` (1 = title)."""
        self.blocks.append(_H(level, text))

    def p(self, text: str) -> None:
        """A paragraph."""
        self.blocks.append(_P(text))

    def ul(self, items: Sequence[str]) -> None:
        """A bulleted list."""
        self.blocks.append(_Ul(tuple(items)))

    def table(self, header: Sequence[str], rows: Sequence[Sequence[str]]) -> None:
        """A table of formatted cells."""
        self.blocks.append(_Table(tuple(header), tuple(tuple(r) for r in rows)))

    def img(self, path: Path, caption: str) -> None:
        """A PNG figure: linked by file name in markdown, embedded in HTML."""
        self.blocks.append(_Img(path, caption))

    def markdown(self) -> str:
        """The document as markdown (blocks separated by a blank line, final newline)."""
        out: list[str] = []
        for b in self.blocks:
            if isinstance(b, _H):
                out.append(f"{'#' * b.level} {b.text}")
            elif isinstance(b, _P):
                out.append(b.text)
            elif isinstance(b, _Ul):
                out.append("\n".join(f"- {item}" for item in b.items))
            elif isinstance(b, _Table):
                out.append(markdown_table(b.header, b.rows))
            else:
                out.append(f"![{b.caption}]({b.path.name})\n\n*{b.caption}*")
        return "\n\n".join(out) + "\n"

    def html(self, title: str) -> str:
        """The document as one self-contained HTML page titled ``title``."""
        body: list[str] = []
        for b in self.blocks:
            if isinstance(b, _H):
                body.append(f"<h{b.level}>{inline_html(b.text)}</h{b.level}>")
            elif isinstance(b, _P):
                body.append(f"<p>{inline_html(b.text)}</p>")
            elif isinstance(b, _Ul):
                body.append("<ul>" + "".join(f"<li>{inline_html(i)}</li>" for i in b.items) + "</ul>")
            elif isinstance(b, _Table):
                body.append(html_table(b.header, b.rows))
            else:
                b64 = base64.b64encode(b.path.read_bytes()).decode("ascii")
                body.append(
                    f'<figure><img alt="{html.escape(b.caption)}" src="data:image/png;base64,{b64}">'
                    f"<figcaption>{inline_html(b.caption)}</figcaption></figure>"
                )
        return (
            '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
            f"<title>{html.escape(title)}</title><style>{_STYLE}</style></head><body>\n"
            + "\n".join(body)
            + "\n</body></html>\n"
        )


__all__ = ["Document", "html_table", "inline_html", "markdown_table"]
