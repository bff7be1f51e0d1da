"""The paper's Fig. 6/8-style picture of a :class:`PlanResponse`, drawn from the wire alone.

For a client that has only the SDK (the simulator's reports): the RGB frame cropped to the objects
and scaled up, the segmentation (``diagnostics.labels``) tinted and outlined, the Gaussians of the
chosen K as ellipses (axes ``width_factor * sqrt(lambda)``; the largest K tried when none is
proper), every candidate in the colour of the first rule it broke, the chosen grasps with green
opening edges and yellow plates, and a key under the picture. Each label (``K.component S(R)``)
goes to the free spot nearest its rectangle, off the objects, the chosen rectangles and the other
labels, tied to it by a thin line; a label with no room is listed in the key.

The colours are the service picture's (:mod:`fuzzygrasp.service.planner.overlay`) and the viewer's
(``draw2d.js``): the planner imports nothing outside itself and the SDK nothing of the service, so
each keeps its table and tests hold them equal. OpenCV is imported on the first drawing, so
``import fuzzygrasp.client`` stays light.
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol, TypeVar

import numpy as np

from fuzzygrasp.client.errors import InvalidRequest
from fuzzygrasp.client.schema import CandidateInfo, GaussianInfo, PlanResponse

__all__ = [
    "ELLIPSE",
    "HALO",
    "INK",
    "LABEL_BOX",
    "OBJECT_TINTS",
    "OPENING",
    "PANEL",
    "PLATES",
    "POINTS",
    "REFERENCE",
    "RULE_COLOURS",
    "PictureStyle",
    "PlanPicture",
    "draw_plan",
    "labels_of",
    "render_plan",
    "shown_gaussians",
]

RGB = tuple[int, int, int]
_F = TypeVar("_F", float, np.ndarray)
#: colour of a candidate by the first rule it broke ("proper": none), RGB
RULE_COLOURS: dict[str, RGB] = {
    "proper": (255, 255, 255),
    "width": (255, 140, 0),
    "collision": (230, 0, 200),
    "quality": (230, 40, 40),
    "depth": (154, 154, 154),
}
OPENING, PLATES, ELLIPSE, POINTS = (0, 220, 0), (255, 230, 0), (0, 220, 220), (0, 90, 255)
REFERENCE, HALO = (30, 30, 30), (255, 255, 255)  # a reference: dark lines edged in white
#: object i's tint is ``OBJECT_TINTS[(i - 1) % len(OBJECT_TINTS)]``
OBJECT_TINTS: tuple[RGB, ...] = (
    (0, 150, 255),
    (255, 80, 80),
    (80, 220, 80),
    (255, 200, 0),
    (200, 90, 255),
    (0, 220, 200),
)
PANEL, LABEL_BOX, INK = (24, 27, 31), (16, 18, 20), (235, 235, 235)
_SUB = 16  # OpenCV draws to 1/16 px (4 fractional bits)
_FONT, _TEXT_SCALE, _ROW_PX = 0, 0.5, 20  # cv2.FONT_HERSHEY_SIMPLEX
_UNKNOWN_RULE = (255, 255, 0)


def _cv() -> Any:
    return importlib.import_module("cv2")


class RectLike(Protocol):
    """Anything with a grasp rectangle's four numbers (a :class:`RectPx`, the simulator's candidates)."""

    @property
    def center_px(self) -> tuple[float, float]: ...
    @property
    def angle_rad(self) -> float: ...
    @property
    def width_px(self) -> float: ...
    @property
    def height_px(self) -> float: ...


@dataclass(frozen=True)
class PictureStyle:
    """``crop``: to the objects (else the whole frame); ``long_side_px``: the picture's longer side;
    ``max_scale``: the most a frame pixel is enlarged; ``margin``: around the crop, a fraction of
    its longer side; ``key``: the panel under the picture; ``min_width_px``: the picture is padded to
    at least this width; ``width_factor``: the planner's f (ellipse axes f * sqrt(lambda))."""

    crop: bool = True
    long_side_px: int = 960
    max_scale: float = 8.0
    margin: float = 0.15
    key: bool = True
    min_width_px: int = 560
    width_factor: float = 2.5

    def __post_init__(self) -> None:
        for name in ("long_side_px", "min_width_px"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or not 16 <= v <= 8192:
                raise InvalidRequest(f"style.{name}", f"an int in [16, 8192], got {v!r}")
        for name, lo, hi in (("max_scale", 0.0, 1e3), ("margin", 0.0, 2.0), ("width_factor", 0.0, 100.0)):
            v = getattr(self, name)
            ok = isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
            if not (ok and lo <= v <= hi and (v > 0 or name == "margin")):
                raise InvalidRequest(
                    f"style.{name}", f"a number in {'[' if name == 'margin' else '('}{lo}, {hi}], got {v!r}"
                )


@dataclass(frozen=True, eq=False)
class PlanPicture:
    """The picture (``image``, H x W x 3 uint8 RGB: ``picture_height_px`` rows of the frame, then
    the key), the frame's ``crop_px`` (u0, v0, u1, v1; u1, v1 exclusive), its ``scale``, the
    padding ``offset_px`` (left, top), each placed label's box (x0, y0, x1, y1) and the labels left out."""

    image: np.ndarray
    crop_px: tuple[int, int, int, int]
    scale: float
    offset_px: tuple[int, int]
    picture_height_px: int
    label_boxes_px: tuple[tuple[int, int, int, int], ...]
    unplaced_labels: tuple[str, ...]

    def to_picture_px(self, u: _F, v: _F) -> tuple[_F, _F]:
        """Frame pixel (u, v) -> picture pixel (x, y); pixel centres at integers in both (floats or arrays)."""
        s, (u0, v0), (ox, oy) = self.scale, self.crop_px[:2], self.offset_px
        return (u - u0 + 0.5) * s - 0.5 + ox, (v - v0 + 0.5) * s - 0.5 + oy


def labels_of(response: PlanResponse) -> np.ndarray | None:
    """The segmentation the response carries (uint8 H x W, 0 = none, i = object i), or None."""
    img = response.diagnostics.labels if response.diagnostics is not None else None
    if img is None:
        return None
    if img.encoding == "mono8":
        return np.asarray(img.to_array(), np.uint8)
    lab = _cv().imdecode(np.frombuffer(bytes(img.data), np.uint8), -1)  # IMREAD_UNCHANGED
    if lab is None or lab.ndim != 2 or lab.dtype != np.uint8 or lab.shape != (img.height, img.width):
        raise InvalidRequest("response.diagnostics.labels", f"is not a {img.width}x{img.height} mono8 PNG")
    return lab


def shown_gaussians(response: PlanResponse) -> list[GaussianInfo]:
    """The components drawn: per object those of its chosen K, else of the largest K it tried."""
    gs = response.diagnostics.gaussians if response.diagnostics is not None else ()
    k_of: dict[int, int] = {}
    for g in gs:
        k_of[g.object_id] = max(k_of.get(g.object_id, 0), g.k)
    k_of.update({o: k for o, k in response.k_chosen.items() if o in k_of})
    return [g for g in gs if g.k == k_of[g.object_id]]


def draw_plan(
    rgb: np.ndarray,
    response: PlanResponse,
    *,
    chosen: Sequence[RectLike] | None = None,
    notes: Sequence[str] = (),
    style: PictureStyle = PictureStyle(),
) -> np.ndarray:
    """The picture of :func:`render_plan`, as an RGB uint8 image."""
    return render_plan(rgb, response, chosen=chosen, notes=notes, style=style).image


def render_plan(
    rgb: np.ndarray,
    response: PlanResponse,
    *,
    chosen: Sequence[RectLike] | None = None,
    notes: Sequence[str] = (),
    style: PictureStyle = PictureStyle(),
) -> PlanPicture:
    """Draw ``response`` over the frame ``rgb`` (H x W x 3 uint8, RGB) as the module doc says.

    ``chosen``: the rectangles drawn as the grasp taken (e.g. the one a robot executed); None: the
    best viable grasp of each object. ``notes``: lines added to the key (an outcome, a trial's name).
    """
    cv2 = _cv()
    if not isinstance(rgb, np.ndarray) or rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
        raise InvalidRequest("rgb", "must be a uint8 H x W x 3 RGB image")
    if not isinstance(response, PlanResponse):
        raise InvalidRequest("response", f"must be a PlanResponse, got {type(response).__name__}")
    height, width = rgb.shape[:2]
    labels = labels_of(response)
    if labels is not None and labels.shape != (height, width):
        raise InvalidRequest(
            "response.diagnostics.labels", f"is {labels.shape[1]}x{labels.shape[0]}, the frame {width}x{height}"
        )
    picks = _chosen_rects(response, chosen)
    gaussians = shown_gaussians(response)
    box = (
        _crop(labels, response.candidates, picks, gaussians, style, width, height)
        if style.crop
        else (0, 0, width, height)
    )
    u0, v0, u1, v1 = box
    scale = min(style.max_scale, style.long_side_px / max(u1 - u0, v1 - v0))
    pw, ph = max(1, round((u1 - u0) * scale)), max(1, round((v1 - v0) * scale))
    shown = cv2.resize(
        np.ascontiguousarray(rgb[v0:v1, u0:u1]),
        (pw, ph),
        interpolation=cv2.INTER_CUBIC if scale > 1 else cv2.INTER_AREA,
    )
    ox = max(0, (style.min_width_px - pw) // 2)
    img = np.empty((ph, max(pw, style.min_width_px), 3), np.uint8)
    img[:] = PANEL
    img[:, ox : ox + pw] = shown
    pic = PlanPicture(img, box, scale, (ox, 0), ph, (), ())
    blocked = np.zeros(img.shape[:2], np.uint8)
    if labels is not None:
        lab = cv2.resize(labels[v0:v1, u0:u1], (pw, ph), interpolation=cv2.INTER_NEAREST)
        _tint(img[:, ox : ox + pw], lab)
        blocked[:, ox : ox + pw] = lab > 0
    for g in gaussians:
        _ellipse(img, pic, g, style.width_factor)
    texts: list[tuple[str, tuple[float, float], RGB]] = []
    for c in response.candidates:
        if any(_same(c.rect, p) for p in picks):
            continue
        col = RULE_COLOURS.get(c.failures[0].rule, _UNKNOWN_RULE) if c.failures else RULE_COLOURS["proper"]
        _polyline(img, _picture_corners(pic, c.rect), col, 2)
        texts.append((_label(c), pic.to_picture_px(*c.rect.center_px), col))
    texts.sort(key=lambda t: t[0])
    for p in picks:
        q = _picture_corners(pic, p)
        for a, b, col in ((0, 1, OPENING), (2, 3, OPENING), (1, 2, PLATES), (3, 0, PLATES)):
            _polyline(img, q[[a, b]], col, 3, closed=False)
        cv2.fillPoly(blocked, [np.rint(q).astype(np.int32)], 1)
        texts.insert(0, (_pick_label(response, p), pic.to_picture_px(*p.center_px), PLATES))
    boxes, unplaced = _write_labels(img, blocked, texts)
    if style.key:
        img = np.concatenate([img, _key(img.shape[1], response, notes, unplaced, box, scale)], axis=0)
    return PlanPicture(img, box, scale, (ox, 0), ph, tuple(boxes), tuple(unplaced))


# --------------------------------------------------------------------------- geometry
def _corners(r: RectLike) -> np.ndarray:
    """4 x 2 (u, v): p0 -> p1 and p2 -> p3 run along the opening, p1 -> p2 and p3 -> p0 are the plates."""
    (u, v), c, s = r.center_px, math.cos(r.angle_rad), math.sin(r.angle_rad)
    a = np.array([c, s]) * (r.width_px / 2)
    b = np.array([-s, c]) * (r.height_px / 2)
    return np.array([u, v]) + np.array([-a - b, a - b, a + b, b - a])


def _picture_corners(pic: PlanPicture, r: RectLike) -> np.ndarray:
    p = _corners(r)
    x, y = pic.to_picture_px(p[:, 0], p[:, 1])
    return np.stack([x, y], axis=1)


def _same(a: RectLike, b: RectLike) -> bool:
    pa = (*a.center_px, a.angle_rad, a.width_px, a.height_px)
    pb = (*b.center_px, b.angle_rad, b.width_px, b.height_px)
    return all(math.isclose(x, y, rel_tol=1e-9, abs_tol=1e-6) for x, y in zip(pa, pb))


def _chosen_rects(response: PlanResponse, chosen: Sequence[RectLike] | None) -> list[RectLike]:
    if chosen is not None:
        for i, r in enumerate(chosen):
            if not all(hasattr(r, n) for n in ("center_px", "angle_rad", "width_px", "height_px")):
                raise InvalidRequest(f"chosen[{i}]", "must have center_px, angle_rad, width_px and height_px")
        return list(chosen)
    first: dict[int, RectLike] = {}
    for g in response.grasps:
        if g.viable:
            first.setdefault(g.object_id, g.rect)
    return list(first.values())


def _eig2(s_uu: float, s_uv: float, s_vv: float) -> tuple[float, float, float]:
    """Major and minor variance of [[s_uu, s_uv], [s_uv, s_vv]] and the major axis' angle (rad)."""
    mid, rad = (s_uu + s_vv) / 2, math.hypot((s_uu - s_vv) / 2, s_uv)
    return max(mid + rad, 0.0), max(mid - rad, 0.0), 0.5 * math.atan2(2 * s_uv, s_uu - s_vv)


def _crop(
    labels: np.ndarray | None,
    candidates: Sequence[CandidateInfo],
    picks: Sequence[RectLike],
    gaussians: Sequence[GaussianInfo],
    style: PictureStyle,
    width: int,
    height: int,
) -> tuple[int, int, int, int]:
    """(u0, v0, u1, v1): every object pixel, rectangle corner and ellipse's box, grown by ``margin``
    of the longer side (>= 16 px; >= 64 px a side), within the frame; the frame when there is nothing."""
    pts = [_corners(c.rect) for c in candidates] + [_corners(p) for p in picks]
    for g in gaussians:
        reach = style.width_factor * np.sqrt(np.maximum([g.covariance_px2[0], g.covariance_px2[2]], 0.0))
        pts.append(np.array([np.subtract(g.mean_px, reach), np.add(g.mean_px, reach)]))
    if labels is not None and labels.any():
        vs, us = np.nonzero(labels)
        pts.append(np.array([[us.min(), vs.min()], [us.max(), vs.max()]], float))
    if not pts:
        return 0, 0, width, height
    allp = np.concatenate(pts)
    lo, hi = allp.min(axis=0), allp.max(axis=0) + 1
    grow = max(style.margin * float((hi - lo).max()), 16.0)
    pad = np.maximum(64.0 - (hi - lo) - 2 * grow, 0.0) / 2 + grow
    lo, hi = np.floor(lo - pad), np.ceil(hi + pad)
    u0, v0 = int(max(0, lo[0])), int(max(0, lo[1]))
    u1, v1 = int(min(width, hi[0])), int(min(height, hi[1]))
    return (u0, v0, u1, v1) if u1 > u0 and v1 > v0 else (0, 0, width, height)


# --------------------------------------------------------------------------- drawing
def _fixed(p: np.ndarray | Sequence[float]) -> np.ndarray:
    return np.rint(np.asarray(p, float) * _SUB).astype(np.int32)


def _polyline(img: np.ndarray, pts: np.ndarray, col: RGB, thick: int, closed: bool = True) -> None:
    cv2 = _cv()
    cv2.polylines(img, [_fixed(pts)], closed, col, thick, cv2.LINE_AA, 4)


def _tint(view: np.ndarray, lab: np.ndarray) -> None:
    """Blend each object's tint over its pixels (38 %) and outline it, in place."""
    cv2 = _cv()
    lut = np.zeros((256, 3), np.float32)
    for i in range(1, 256):
        lut[i] = OBJECT_TINTS[(i - 1) % len(OBJECT_TINTS)]
    on = lab > 0
    view[on] = np.rint(0.62 * view[on] + 0.38 * lut[lab[on]]).astype(np.uint8)
    for i in np.unique(lab[on]):
        contours, _ = cv2.findContours((lab == i).astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        cv2.drawContours(view, contours, -1, tuple(int(x) for x in lut[i]), 1, cv2.LINE_AA)


def _ellipse(img: np.ndarray, pic: PlanPicture, g: GaussianInfo, f: float) -> None:
    cv2 = _cv()
    lmax, lmin, ang = _eig2(*g.covariance_px2)
    centre = _fixed(pic.to_picture_px(*g.mean_px))
    axes = _fixed((f * math.sqrt(lmax) * pic.scale, f * math.sqrt(lmin) * pic.scale))
    cv2.ellipse(img, tuple(centre), tuple(axes), math.degrees(ang), 0, 360, ELLIPSE, 2, cv2.LINE_AA, 4)
    cv2.circle(img, tuple(centre), 3 * _SUB, ELLIPSE, -1, cv2.LINE_AA, 4)


def _quality(q: float | None) -> str:
    return "-" if q is None else f"{q:.2f}"


def _label(c: CandidateInfo) -> str:
    return f"K{c.k}.{c.component} S={_quality(c.quality)}"


def _pick_label(response: PlanResponse, p: RectLike) -> str:
    for c in response.candidates:
        if _same(c.rect, p):
            return _label(c)
    for g in response.grasps:
        if _same(g.rect, p):
            return f"K{g.k}.{g.component} S={_quality(g.quality)}"
    return "chosen"


def _nearest_free(integral: np.ndarray, w: int, h: int, at: tuple[float, float], gap_px: float = 12.0):
    """Top-left (x, y) of the free w x h box whose centre is nearest ``at`` (and >= ``gap_px`` away), or None."""
    H, W = integral.shape[0] - 1, integral.shape[1] - 1
    if w > W or h > H:
        return None
    y, x = np.arange(0, H - h + 1, 2)[:, None], np.arange(0, W - w + 1, 2)[None, :]
    used = integral[y + h, x + w] - integral[y, x + w] - integral[y + h, x] + integral[y, x]
    d2 = (x + w / 2 - at[0]) ** 2 + (y + h / 2 - at[1]) ** 2
    d2 = np.where((used == 0) & (d2 >= gap_px**2), d2, np.inf)
    i, j = np.unravel_index(int(np.argmin(d2)), d2.shape)
    return None if not np.isfinite(d2[i, j]) else (int(x[0, j]), int(y[i, 0]))


def _write_labels(img: np.ndarray, blocked: np.ndarray, texts: Sequence[tuple[str, tuple[float, float], RGB]]):
    """Each text in its box at the nearest free spot, tied to its anchor; returns (boxes, texts without room)."""
    cv2 = _cv()
    blocked = cv2.dilate(blocked, np.ones((7, 7), np.uint8))
    boxes: list[tuple[int, int, int, int]] = []
    unplaced: list[str] = []
    for text, (ax, ay), col in texts:
        (tw, th), base = cv2.getTextSize(text, _FONT, _TEXT_SCALE, 1)
        w, h = tw + 8, th + base + 6
        spot = _nearest_free(cv2.integral(blocked), w, h, (ax, ay))
        if spot is None:
            unplaced.append(text)
            continue
        x0, y0 = spot
        tip = np.array([[ax, ay], [min(max(ax, x0), x0 + w), min(max(ay, y0), y0 + h)]])
        _polyline(img, tip, col, 1, closed=False)
        cv2.rectangle(img, (x0, y0), (x0 + w - 1, y0 + h - 1), LABEL_BOX, -1)
        cv2.rectangle(img, (x0, y0), (x0 + w - 1, y0 + h - 1), col, 1)
        cv2.putText(img, text, (x0 + 4, y0 + 3 + th), _FONT, _TEXT_SCALE, col, 1, cv2.LINE_AA)
        blocked[max(0, y0 - 2) : y0 + h + 2, max(0, x0 - 2) : x0 + w + 2] = 1
        boxes.append((x0, y0, x0 + w, y0 + h))
    return boxes, unplaced


# --------------------------------------------------------------------------- the key
_LEGEND: tuple[tuple[str, RGB, str], ...] = (
    *((r if r == "proper" else f"broke {r}", c, "box") for r, c in RULE_COLOURS.items()),
    ("chosen: opening", OPENING, "bar"),
    ("chosen: plates", PLATES, "bar"),
    ("Gaussians of the chosen K", ELLIPSE, "ring"),
)


def _key_lines(response: PlanResponse, notes: Sequence[str], unplaced: Sequence[str], box, scale: float) -> list[str]:
    tried: dict[int, set[int]] = {}
    for c in response.candidates:
        tried.setdefault(c.object_id, set()).add(c.k)
    for o, per in response.em_iterations.items():
        tried.setdefault(o, set()).update(per)
    for o in response.k_chosen:
        tried.setdefault(o, set())
    lines = list(notes)
    for o in sorted(tried):
        k = f"K = {response.k_chosen[o]} chosen" if o in response.k_chosen else "no proper K"
        lines.append(f"object {o}: {k} (K tried: {', '.join(map(str, sorted(tried[o]))) or 'none'})")
    if response.message:
        lines.append(f"planner: {response.message}")
    lines += [f"label without room: {t}" for t in unplaced]
    u0, v0, u1, v1 = box
    return [*lines, f"frame u {u0}-{u1}, v {v0}-{v1} px, shown x{scale:.2f}"]


def _fit(text: str, width_px: int) -> list[str]:
    """``text`` broken at spaces into lines that fit ``width_px`` (a word longer than that stays whole)."""
    cv2 = _cv()
    out: list[str] = []
    for word in text.split():
        if out and cv2.getTextSize(f"{out[-1]} {word}", _FONT, _TEXT_SCALE, 1)[0][0] <= width_px:
            out[-1] = f"{out[-1]} {word}"
        else:
            out.append(word)
    return out


def _key(width: int, response: PlanResponse, notes, unplaced, box, scale: float) -> np.ndarray:
    """The panel under the picture: the colour key, then the notes, each object's K, the message, the crop."""
    cv2 = _cv()
    spans = [30 + cv2.getTextSize(name, _FONT, _TEXT_SCALE, 1)[0][0] + 16 for name, _, _ in _LEGEND]
    places: list[tuple[int, int]] = []  # (row, x) of each legend entry
    row, x = 0, 10
    for span in spans:
        if x + span > width and x > 10:
            row, x = row + 1, 10
        places.append((row, x))
        x += span
    lines = [ln for t in _key_lines(response, notes, unplaced, box, scale) for ln in _fit(t, width - 20)]
    panel = np.empty(((row + 1 + len(lines)) * _ROW_PX + 12, width, 3), np.uint8)
    panel[:] = PANEL
    for (name, col, mark), (r, x) in zip(_LEGEND, places):
        y = 6 + _ROW_PX // 2 + r * _ROW_PX
        if mark == "box":
            cv2.rectangle(panel, (x, y - 5), (x + 20, y + 5), col, 2)
        elif mark == "ring":
            cv2.ellipse(panel, (x + 10, y), (10, 5), 0, 0, 360, col, 2, cv2.LINE_AA)
        else:
            cv2.line(panel, (x, y), (x + 20, y), col, 3)
        cv2.putText(panel, name, (x + 28, y + 5), _FONT, _TEXT_SCALE, INK, 1, cv2.LINE_AA)
    for i, text in enumerate(lines):
        y = 6 + _ROW_PX // 2 + (row + 1 + i) * _ROW_PX
        cv2.putText(panel, text, (10, y + 5), _FONT, _TEXT_SCALE, INK, 1, cv2.LINE_AA)
    return panel
