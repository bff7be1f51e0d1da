"""index.html of the reports: the markdown's tables, escaped text, thumbnails linking to pictures; the
pictures' client: diagnostics on the first plan after each take."""

from __future__ import annotations

from html.parser import HTMLParser

import numpy as np
import pytest

from fuzzygrasp.simulator.report_html import Gallery, ReportInputError, Thumb, markdown_html, render_index, write_index

MD = """# grasp-sim report

Config: `{"a": "<b>"}`

| object | success |
|---|---|
| box <x> | **3/4** |
| mug & co | 1/4 |

Paper: 90.00% overall.
Second line.
"""


class _Page(HTMLParser):
    """Collects the tags, table cells, links and image sources of a page."""

    def __init__(self) -> None:
        super().__init__()
        self.tags: list[str] = []
        self.cells: list[str] = []
        self.links: list[str] = []
        self.images: list[str] = []
        self._cell: list[str] | None = None

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        a = dict(attrs)
        if tag in ("td", "th"):
            self._cell = []
        elif tag == "a":
            self.links.append(a["href"])
        elif tag == "img":
            self.images.append(a["src"])

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            self.cells.append("".join(self._cell))
            self._cell = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)


def _parse(text: str) -> _Page:
    p = _Page()
    p.feed(text)
    return p


def test_the_markdown_becomes_headings_a_table_and_paragraphs():
    page = _parse(markdown_html(MD))
    assert page.tags.count("h1") == 1 and page.tags.count("table") == 1 and page.tags.count("p") == 2
    assert page.cells == ["object", "success", "box <x>", "3/4", "mug & co", "1/4"]
    out = markdown_html(MD)
    assert "<strong>3/4</strong>" in out and "<code>{&quot;a&quot;: &quot;&lt;b&gt;&quot;}</code>" in out
    assert "<b>" not in out.replace("<code>", "")


def test_galleries_link_each_thumbnail_to_its_picture(tmp_path):
    thumbs = [Thumb("overlays/fuzzy_box_00.png", "#0 OK"), Thumb("overlays/fuzzy box 01.png", "#1 <slip>")]
    galleries = [Gallery("fuzzy / box <1>", thumbs, text="a & b")]
    path = write_index(tmp_path, "report <x>", MD, galleries, images=["success.png"])
    text = path.read_text()
    page = _parse(text)
    assert page.links == ["success.png", "overlays/fuzzy_box_00.png", "overlays/fuzzy%20box%2001.png"]
    assert page.images == page.links
    assert "<title>report &lt;x&gt;</title>" in text and "fuzzy / box &lt;1&gt;" in text
    assert "#1 &lt;slip&gt;" in text and "<slip>" not in text and "a &amp; b" in text


@pytest.mark.parametrize(
    "kw, field",
    [
        ({"images": ["/etc/passwd"]}, "images[0]"),
        ({"images": ["../up.png"]}, "images[0]"),
        ({"galleries": [Gallery("g", [Thumb("javascript:alert(1)")])]}, "galleries[0].thumbs[0].href"),
        ({"galleries": [Gallery("g", [Thumb("")])]}, "galleries[0].thumbs[0].href"),
        ({"galleries": [Gallery("g", level=7)]}, "galleries[0].level"),
    ],
)
def test_bad_inputs_name_their_field(kw, field):
    with pytest.raises(ReportInputError) as e:
        render_index("t", "", **kw)
    assert e.value.field == field


def test_the_diagnosing_client_replans_the_first_plan_with_diagnostics_at_take():
    """Against a real service: take() answers the first plan since the last take() again, with
    diagnostics and the same grasps; the plans themselves go out as they are."""
    from fuzzygrasp.client import GraspClient
    from fuzzygrasp.client.synthetic import synthetic_scene
    from fuzzygrasp.client.testing import ServiceProcess
    from fuzzygrasp.simulator.report_pictures import DiagnosingClient, picture_bgr

    s = synthetic_scene(160, 120, fx=150.0, fy=150.0)
    kw = {"background_rgb": s.background_rgb, "background_depth_m": s.background_depth_m}
    with ServiceProcess(workers=1) as svc:
        dc = DiagnosingClient(GraspClient(svc.http_url, timeout_s=30.0))
        try:
            assert dc.take() is None, "nothing planned yet"
            first = dc.plan(s.rgb, s.depth_m, s.intrinsics, **kw)
            second = dc.plan(s.rgb, s.depth_m, s.intrinsics, params={"em_variant": "standard"}, **kw)
            assert first.diagnostics is None and second.diagnostics is None
            again = dc.take()
            assert again is not None and again.diagnostics is not None and again.diagnostics.labels is not None
            assert again.grasps == first.grasps and again.candidates == first.candidates
            assert dc.take() is None
        finally:
            dc.close()
    img = picture_bgr(s.rgb, again, notes=["a note"])
    assert img.dtype == np.uint8 and img.shape[1] >= 560
    assert np.all(img == (0, 220, 0), axis=2).sum() > 60, "the best grasp's opening edges (and the key's swatch)"
