"""``index.html`` of a simulator report: its markdown, then galleries of thumbnails, each linking to its picture.

The page is made from the report's own ``report.md`` text (headings, ``|`` tables, paragraphs,
`` `code` `` and ``**bold**``: the subset the reports write), so the tables exist once, in the
markdown, and the page cannot disagree with it. Every string is escaped; a picture's path must be
relative and inside the report folder (no ``..``, no scheme, no leading ``/``). The page needs
nothing but the files next to it.
"""

from __future__ import annotations

import html
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from urllib.parse import quote

__all__ = ["Gallery", "ReportInputError", "Thumb", "markdown_html", "render_index", "write_index"]

_STYLE = (
    "body{font-family:sans-serif;margin:1.5em;color:#222}table{border-collapse:collapse;margin:.5em 0}"
    "td,th{border:1px solid #ccc;padding:3px 6px;text-align:left}th{background:#f3f3f3}"
    "figure{display:inline-block;margin:3px;vertical-align:top;font-size:12px;max-width:260px}"
    "figure img{height:160px;border:1px solid #ccc}img.full{max-width:100%}code{background:#f3f3f3}"
)


class ReportInputError(ValueError):
    """A bad input to the page; ``field`` names it."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field


@dataclass(frozen=True)
class Thumb:
    """A picture in the report folder (``href``, relative, '/'-separated) and its caption."""

    href: str
    caption: str = ""


@dataclass(frozen=True)
class Gallery:
    """A heading (``title``, at ``level`` 2-4), a line of ``text`` under it, and its thumbnails."""

    title: str
    thumbs: Sequence[Thumb] = ()
    text: str = ""
    level: int = 3


def _inline(text: str) -> str:
    out = html.escape(text, quote=True)
    out = re.sub(r"`([^`]+)`", r"<code>\1</code>", out)
    return re.sub(r"\*\*([^*]+)\*\*", r"<strong>\1</strong>", out)


def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def markdown_html(markdown: str) -> str:
    """The HTML of ``markdown``: ``#`` headings, ``|`` tables (first row the header, the ``---`` row
    skipped), paragraphs of the other lines, inline code and bold."""
    out: list[str] = []
    para: list[str] = []
    table: list[list[str]] = []

    def flush() -> None:
        if para:
            out.append("<p>" + " ".join(_inline(p) for p in para) + "</p>")
            para.clear()
        if table:
            head, *rows = table
            out.append("<table><tr>" + "".join(f"<th>{_inline(c)}</th>" for c in head) + "</tr>")
            out.extend("<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in r) + "</tr>" for r in rows)
            out.append("</table>")
            table.clear()

    for line in markdown.splitlines():
        s = line.strip()
        heading = re.match(r"(#{1,6})\s+(.*)", s)
        if s.startswith("|"):
            if para:
                flush()
            if not re.fullmatch(r"\|?[\s:|-]+\|?", s):
                table.append(_cells(s))
        elif heading:
            flush()
            n = len(heading.group(1))
            out.append(f"<h{n}>{_inline(heading.group(2))}</h{n}>")
        elif not s:
            flush()
        else:
            if table:
                flush()
            para.append(s)
    flush()
    return "\n".join(out)


def _href(path: str, field: str) -> str:
    if not isinstance(path, str) or not path:
        raise ReportInputError(field, f"a relative path to a picture in the report folder, got {path!r}")
    p = PurePosixPath(path)
    if p.is_absolute() or ".." in p.parts or ":" in path or "\\" in path:
        raise ReportInputError(field, f"must be relative and inside the report folder, got {path!r}")
    return html.escape(quote(path), quote=True)


def render_index(title: str, markdown: str, galleries: Sequence[Gallery] = (), images: Sequence[str] = ()) -> str:
    """The page: ``title``, ``markdown`` (see :func:`markdown_html`), the ``images`` (relative paths)
    full width, then each gallery's heading, text and thumbnails."""
    if not isinstance(title, str):
        raise ReportInputError("title", f"a string, got {type(title).__name__}")
    out = [
        "<!doctype html>",
        f"<html lang='en'><head><meta charset='utf-8'><title>{html.escape(title)}</title>",
        f"<style>{_STYLE}</style></head><body>",
        markdown_html(markdown),
    ]
    for i, src in enumerate(images):
        h = _href(src, f"images[{i}]")
        out.append(f"<p><a href='{h}'><img class='full' src='{h}' alt='{html.escape(src, quote=True)}'></a></p>")
    for i, g in enumerate(galleries):
        if not isinstance(g.level, int) or not 2 <= g.level <= 4:
            raise ReportInputError(f"galleries[{i}].level", f"an int in [2, 4], got {g.level!r}")
        out.append(f"<h{g.level}>{html.escape(g.title)}</h{g.level}>")
        if g.text:
            out.append(f"<p>{html.escape(g.text)}</p>")
        for j, t in enumerate(g.thumbs):
            h, cap = _href(t.href, f"galleries[{i}].thumbs[{j}].href"), html.escape(t.caption, quote=True)
            out.append(
                f"<figure><a href='{h}'><img src='{h}' alt='{cap or h}' loading='lazy'></a>"
                f"<figcaption>{cap}</figcaption></figure>"
            )
    out.append("</body></html>")
    return "\n".join(out) + "\n"


def write_index(
    report_dir: Path, title: str, markdown: str, galleries: Sequence[Gallery] = (), images: Sequence[str] = ()
) -> Path:
    """Write :func:`render_index` to ``report_dir/index.html``; returns its path."""
    path = Path(report_dir) / "index.html"
    path.write_text(render_index(title, markdown, galleries, images), encoding="utf-8")
    return path
