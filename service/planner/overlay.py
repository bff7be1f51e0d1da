"""The paper's Fig. 6/8-style picture of one plan: cropped to the object(s), scaled up, with a key.

The frame is cropped to the objects' masks and every candidate rectangle (plus a margin) and scaled
so the crop's long side is ``OverlayStyle.long_side_px``. On it: the masks (tinted, outlined), the
sampled points, the Gaussians of the chosen K as ellipses (axes ``f * sqrt(lambda)``, so an
ellipse's minor diameter is its rectangle's width; the last K tried when none is proper), every
candidate rectangle in the colour of the first rule it broke (:data:`RULE_COLOURS`, the viewer's
too), the best viable grasp of each object with green opening edges and yellow plates, and any
reference rectangles (a dataset's ground truth: dark lines edged in white). Text never lies on an
object: each label (``K.component S(R)``) goes to the nearest free place off the masks and the
other labels, tied to its rectangle by a thin line; one with no free place is listed in the key, a
panel under the picture that also gives the colours, the chosen K per object and the planner's
message.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TypeVar

import numpy as np

from .rectangles import eig2
from .types import Candidate, FitTrace, PlannerParams, PlanResult, RGBDFrame

__all__ = ["RULE_COLOURS", "Overlay", "OverlayStyle", "crop_box_px", "draw_overlay", "render_overlay"]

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
_TINTS: tuple[RGB, ...] = ((0, 150, 255), (255, 80, 80), (80, 220, 80), (255, 200, 0), (200, 90, 255), (0, 220, 200))
_PANEL, _BOX, _INK = (24, 27, 31), (16, 18, 20), (235, 235, 235)
_SHIFT = 4  # OpenCV's fixed-point bits: shapes are drawn to 1/16 px
_FONT, _FONT_SCALE = 0, 0.5  # cv2.FONT_HERSHEY_SIMPLEX
_LINE_H = 20


@dataclass(frozen=True)
class OverlayStyle:
    """``crop``: to the objects (else the whole frame); ``long_side_px``: the picture's longer side;
    ``max_scale``: the most a frame pixel is enlarged; ``margin``: around the crop, as a fraction of
    its longer side; ``key``: draw the panel under the picture; ``min_width_px``: the picture is
    padded to at least this width (room for labels and the key)."""

    crop: bool = True
    long_side_px: int = 960
    max_scale: float = 8.0
    margin: float = 0.15
    key: bool = True
    min_width_px: int = 560

    def __post_init__(self) -> None:
        for name in ("long_side_px", "min_width_px"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or not 16 <= v <= 8192:
                raise ValueError(f"overlay.{name}: an int in [16, 8192], got {v!r}")
        if not (isinstance(self.max_scale, int | float) and math.isfinite(self.max_scale) and self.max_scale > 0):
            raise ValueError(f"overlay.max_scale: a finite number > 0, got {self.max_scale!r}")
        if not (isinstance(self.margin, int | float) and 0 <= self.margin <= 2):
            raise ValueError(f"overlay.margin: a number in [0, 2], got {self.margin!r}")


@dataclass(frozen=True, eq=False)
class Overlay:
    """The picture (``image``, H x W x 3 uint8 RGB: ``picture_height_px`` rows of the frame, then the
    key), the frame's ``crop_px`` (u0, v0, u1, v1; u1, v1 exclusive), its ``scale`` and ``offset_px``
    (the picture's padding left and top), and each placed label's box (x0, y0, x1, y1) in the picture."""

    image: np.ndarray
    crop_px: tuple[int, int, int, int]
    scale: float
    offset_px: tuple[int, int]
    picture_height_px: int
    label_boxes_px: tuple[tuple[int, int, int, int], ...]
    unplaced_labels: tuple[str, ...]

    def to_picture_px(self, u: _F, v: _F) -> tuple[_F, _F]:
        """Frame pixel (u, v) -> picture pixel (x, y), pixel centres at integers in both (floats or arrays)."""
        return (
            (u - self.crop_px[0] + 0.5) * self.scale - 0.5 + self.offset_px[0],
            (v - self.crop_px[1] + 0.5) * self.scale - 0.5 + self.offset_px[1],
        )


def rule_of(c: Candidate) -> str:
    """The key of :data:`RULE_COLOURS` for ``c``: its first broken rule, or ``"proper"``."""
    return c.failures[0].rule if c.failures else "proper"


def crop_box_px(
    result: PlanResult,
    width: int,
    height: int,
    references: Sequence[np.ndarray] = (),
    margin: float = 0.15,
    params: PlannerParams = PlannerParams(),
) -> tuple[int, int, int, int]:
    """(u0, v0, u1, v1): the box of every object pixel, candidate corner, reference corner and drawn
    ellipse, grown by ``margin`` of its longer side (at least 16 px, at least 64 px a side), within
    the frame; the whole frame when there is nothing."""
    lo, hi = np.array([np.inf, np.inf]), np.array([-np.inf, -np.inf])
    import cv2

    for m in result.object_masks:
        x, y, w, h = cv2.boundingRect(m.astype(np.uint8))
        if w and h:
            lo, hi = np.minimum(lo, (x, y)), np.maximum(hi, (x + w - 1, y + h - 1))
    corners = [c.rect.corners_px() for c in result.candidates] + [np.asarray(r, float) for r in references]
    for fit in _shown_fits(result):
        reach = params.width_factor * np.sqrt(np.maximum(fit.covariances_px2[:, [0, 1], [0, 1]], 0.0))
        corners += [fit.means_px - reach, fit.means_px + reach]  # each ellipse's bounding box
    for p in corners:
        lo, hi = np.minimum(lo, p.min(axis=0)), np.maximum(hi, p.max(axis=0))
    if not np.isfinite(lo).all():
        return 0, 0, width, height
    grow = max(margin * float((hi - lo).max()), 16.0)
    lo, hi = lo - grow, hi + 1 + grow
    short = np.maximum(64.0 - (hi - lo), 0.0) / 2
    lo, hi = lo - short, hi + short
    u0, v0 = (int(max(0, math.floor(x))) for x in lo)
    u1, v1 = int(min(width, math.ceil(hi[0]))), int(min(height, math.ceil(hi[1])))
    if u1 <= u0 or v1 <= v0:
        return 0, 0, width, height
    return u0, v0, u1, v1


def draw_overlay(
    frame: RGBDFrame,
    result: PlanResult,
    params: PlannerParams = PlannerParams(),
    *,
    references: Sequence[np.ndarray] = (),
    style: OverlayStyle = OverlayStyle(),
) -> np.ndarray:
    """The picture of :func:`render_overlay`, as an RGB uint8 image."""
    return render_overlay(frame, result, params, references=references, style=style).image


def render_overlay(
    frame: RGBDFrame,
    result: PlanResult,
    params: PlannerParams = PlannerParams(),
    *,
    references: Sequence[np.ndarray] = (),
    style: OverlayStyle = OverlayStyle(),
) -> Overlay:
    """The Fig. 6/8-style picture of ``result`` on ``frame`` (see the module doc); ``references``:
    4 x 2 corner arrays (u, v) in the Cornell order, drawn in magenta with the opening edge thicker."""
    import cv2

    rgb = np.asarray(frame.rgb)
    height, width = rgb.shape[:2]
    box = (0, 0, width, height)
    if style.crop:
        box = crop_box_px(result, width, height, references, style.margin, params)
    u0, v0, u1, v1 = box
    scale = min(style.max_scale, style.long_side_px / max(u1 - u0, v1 - v0))
    pw, ph = max(1, round((u1 - u0) * scale)), max(1, round((v1 - v0) * scale))
    crop = np.ascontiguousarray(rgb[v0:v1, u0:u1])
    pic = cv2.resize(crop, (pw, ph), interpolation=cv2.INTER_CUBIC if scale > 1 else cv2.INTER_AREA)
    ox = max(0, (style.min_width_px - pw) // 2)
    img = _filled(ph, max(pw, style.min_width_px))
    img[:, ox : ox + pw] = pic
    over = Overlay(img, box, scale, (ox, 0), ph, (), ())

    def P(u: float, v: float) -> tuple[float, float]:
        return over.to_picture_px(u, v)

    occupied = _draw_masks(img, result, box, (ox, 0), (pw, ph))
    _draw_points_and_ellipses(img, result, params, P, scale)
    for r in references:  # under the planner's drawing
        corners = [P(u, v) for u, v in np.asarray(r, float)]
        for col, extra in ((HALO, 2), (REFERENCE, 0)):
            _poly(img, corners, col, 2 + extra)
            _line(img, corners[0], corners[1], col, 3 + extra)
    best = _best_candidates(result)
    for c in sorted(result.candidates, key=lambda c: id(c) in best):
        corners = [P(u, v) for u, v in c.rect.corners_px()]
        if id(c) in best:  # p0->p1 and p2->p3 are the opening edges, p1->p2 and p3->p0 the plates
            for a, b, col in ((0, 1, OPENING), (2, 3, OPENING), (1, 2, PLATES), (3, 0, PLATES)):
                _line(img, corners[a], corners[b], col, 3)
        else:
            _poly(img, corners, RULE_COLOURS[rule_of(c)], 2)
    boxes, unplaced = _place_labels(img, result, best, P, occupied)
    if style.key:
        img = np.concatenate([img, _key(img.shape[1], result, references, unplaced, box, scale)], axis=0)
    return Overlay(img, box, scale, (ox, 0), ph, tuple(boxes), tuple(unplaced))


def _filled(height: int, width: int, colour: RGB = _PANEL) -> np.ndarray:
    import cv2

    img = np.empty((height, width, 3), np.uint8)
    cv2.rectangle(img, (0, 0), (width - 1, height - 1), colour, -1)
    return img


def _shown_fits(result: PlanResult) -> list[FitTrace]:
    """Per object the fit whose ellipses are drawn: the chosen K's, else the last K tried."""
    out = []
    for ob in result.objects:
        out += [f for f in ob.fits if f.k == ob.k_chosen] or list(ob.fits[-1:])
    return out


def _best_candidates(result: PlanResult) -> dict[int, Candidate]:
    best: dict[int, Candidate] = {}
    objects: set[int] = set()
    for g in result.grasps:
        if g.viable and g.object_id not in objects:
            objects.add(g.object_id)
            best[id(g.candidate)] = g.candidate
    return best


def _fp(p: tuple[float, float]) -> tuple[int, int]:
    return round(p[0] * (1 << _SHIFT)), round(p[1] * (1 << _SHIFT))


def _line(img: np.ndarray, a: tuple[float, float], b: tuple[float, float], col: RGB, w: int) -> None:
    import cv2

    cv2.line(img, _fp(a), _fp(b), col, w, cv2.LINE_AA, _SHIFT)


def _poly(img: np.ndarray, pts: list[tuple[float, float]], col: RGB, w: int) -> None:
    import cv2

    cv2.polylines(img, [np.array([_fp(p) for p in pts], np.int32)], True, col, w, cv2.LINE_AA, _SHIFT)


def _draw_masks(
    img: np.ndarray, result: PlanResult, box: tuple[int, int, int, int], off: tuple[int, int], size: tuple[int, int]
) -> np.ndarray:
    """Tint and outline each object's mask; returns the picture's bool map of object pixels."""
    import cv2

    u0, v0, u1, v1 = box
    lab = np.zeros((v1 - v0, u1 - u0), np.uint8)
    for i, m in enumerate(result.object_masks, start=1):
        lab[np.asarray(m)[v0:v1, u0:u1]] = min(i, 255)
    up = cv2.resize(lab, size, interpolation=cv2.INTER_NEAREST)
    view = img[off[1] : off[1] + size[1], off[0] : off[0] + size[0]]
    for i in range(1, int(up.max()) + 1):
        region = (up == i).astype(np.uint8)
        tint = _TINTS[(i - 1) % len(_TINTS)]
        cv2.copyTo(
            cv2.addWeighted(view, 0.62, _filled(region.shape[0], region.shape[1], tint), 0.38, 0.0), region, view
        )
        contours, _ = cv2.findContours(region, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        cv2.drawContours(view, contours, -1, tint, 1, cv2.LINE_AA)
    occupied = np.zeros(img.shape[:2], bool)
    occupied[off[1] : off[1] + size[1], off[0] : off[0] + size[0]] = up > 0
    return occupied


def _draw_points_and_ellipses(img: np.ndarray, result: PlanResult, params: PlannerParams, P, scale: float) -> None:
    import cv2

    r = max(1, round(0.45 * scale))
    for ob in result.objects:
        pts = np.asarray(ob.points_px, float).reshape(-1, 2)
        x, y = P(pts[:, 0], pts[:, 1])
        for fx, fy in np.rint(np.stack([x, y], axis=1) * (1 << _SHIFT)).astype(int).tolist():
            cv2.circle(img, (fx, fy), r << _SHIFT, POINTS, -1, cv2.LINE_AA, _SHIFT)
    for fit in _shown_fits(result):
        for mu, cov in zip(fit.means_px, fit.covariances_px2):
            lmax, lmin, ang = eig2(cov)
            axes = (params.width_factor * math.sqrt(lmax) * scale, params.width_factor * math.sqrt(lmin) * scale)
            centre = P(float(mu[0]), float(mu[1]))
            cv2.ellipse(img, _fp(centre), _fp(axes), math.degrees(ang), 0, 360, ELLIPSE, 2, cv2.LINE_AA, _SHIFT)
            cv2.circle(img, _fp(centre), 3 << _SHIFT, ELLIPSE, -1, cv2.LINE_AA, _SHIFT)


def _label(c: Candidate) -> str:
    q = "-" if c.quality != c.quality else f"{c.quality:.2f}"
    return f"K{c.k}.{c.component} S={q}"


def _place_labels(img: np.ndarray, result: PlanResult, best: dict[int, Candidate], P, occupied: np.ndarray):
    """Write each candidate's label at the nearest free spot off the objects (the best grasps first,
    then by K); returns the boxes placed and the labels that found no room."""
    import cv2

    H, W = img.shape[:2]
    blocked = cv2.dilate(occupied.astype(np.uint8), np.ones((7, 7), np.uint8))
    order = sorted(result.candidates, key=lambda c: (id(c) not in best, c.object_id, c.k, c.component))
    boxes, unplaced = [], []
    directions = [(math.cos(a), math.sin(a)) for a in np.linspace(-math.pi / 4, 7 * math.pi / 4, 16, endpoint=False)]
    for c in order:
        text = _label(c)
        col = PLATES if id(c) in best else RULE_COLOURS[rule_of(c)]
        (tw, th), base = cv2.getTextSize(text, _FONT, _FONT_SCALE, 1)
        w, h = tw + 8, th + base + 6
        ax, ay = P(*c.rect.center_px)
        integral = cv2.integral(blocked)
        spot = None
        for radius in range(12, max(H, W), 6):
            for dx, dy in directions:
                x0, y0 = round(ax + radius * dx - w / 2), round(ay + radius * dy - h / 2)
                if x0 < 0 or y0 < 0 or x0 + w > W or y0 + h > H:
                    continue
                area = integral[y0 + h, x0 + w] - integral[y0, x0 + w] - integral[y0 + h, x0] + integral[y0, x0]
                if area == 0:
                    spot = (x0, y0)
                    break
            if spot is not None:
                break
        if spot is None:
            unplaced.append(f"object {c.object_id} {text}")
            continue
        x0, y0 = spot
        near = (min(max(ax, x0), x0 + w), min(max(ay, y0), y0 + h))
        _line(img, (ax, ay), near, col, 1)
        cv2.rectangle(img, (x0, y0), (x0 + w - 1, y0 + h - 1), _BOX, -1)
        cv2.rectangle(img, (x0, y0), (x0 + w - 1, y0 + h - 1), col, 1)
        cv2.putText(img, text, (x0 + 4, y0 + 3 + th), _FONT, _FONT_SCALE, col, 1, cv2.LINE_AA)
        blocked[max(0, y0 - 2) : y0 + h + 2, max(0, x0 - 2) : x0 + w + 2] = 1
        boxes.append((x0, y0, x0 + w, y0 + h))
    return boxes, unplaced


def _key(
    width: int,
    result: PlanResult,
    references: Sequence[np.ndarray],
    unplaced: list[str],
    box: tuple[int, int, int, int],
    scale: float,
) -> np.ndarray:
    """The panel under the picture: the colour key, then per object its K, the message, the crop."""
    import cv2

    items: list[tuple[str, RGB, str]] = [
        (f"broke {r}" if r != "proper" else r, c, "rect") for r, c in RULE_COLOURS.items()
    ]
    items += [("chosen: opening", OPENING, "line"), ("chosen: plates", PLATES, "line")]
    items += [("Gaussians of the chosen K", ELLIPSE, "ellipse"), ("sampled points", POINTS, "dot")]
    if references:
        items.append(("reference (ground truth)", REFERENCE, "halo"))
    rows: list[list[tuple[str, RGB, str]]] = [[]]
    x = 10
    for it in items:
        w = 30 + cv2.getTextSize(it[0], _FONT, _FONT_SCALE, 1)[0][0] + 16
        if x + w > width and rows[-1]:
            rows.append([])
            x = 10
        rows[-1].append(it)
        x += w
    lines = []
    for ob in result.objects:
        tried = sorted({f.k for f in ob.fits})
        k = f"K = {ob.k_chosen} chosen" if ob.k_chosen is not None else "no proper K"
        lines.append(f"object {ob.object_id}: {k} (K tried: {', '.join(map(str, tried)) or 'none'})")
    lines += _wrap(f"planner: {result.message}", width) if result.message else []
    lines += [f"label without room: {t}" for t in unplaced]
    u0, v0, u1, v1 = box
    lines.append(f"frame u {u0}-{u1}, v {v0}-{v1} px, shown x{scale:.2f}")
    panel = _filled((len(rows) + len(lines)) * _LINE_H + 12, width)
    y = 6 + _LINE_H // 2
    for row in rows:
        x = 10
        for name, col, mark in row:
            if mark == "rect":
                cv2.rectangle(panel, (x, y - 5), (x + 20, y + 5), col, 2)
            elif mark == "ellipse":
                cv2.ellipse(panel, (x + 10, y), (10, 5), 0, 0, 360, col, 2, cv2.LINE_AA)
            elif mark == "dot":
                cv2.circle(panel, (x + 10, y), 3, col, -1, cv2.LINE_AA)
            elif mark == "halo":
                cv2.line(panel, (x, y), (x + 20, y), HALO, 5)
                cv2.line(panel, (x, y), (x + 20, y), col, 3)
            else:
                cv2.line(panel, (x, y), (x + 20, y), col, 3)
            cv2.putText(panel, name, (x + 28, y + 5), _FONT, _FONT_SCALE, _INK, 1, cv2.LINE_AA)
            x += 30 + cv2.getTextSize(name, _FONT, _FONT_SCALE, 1)[0][0] + 16
        y += _LINE_H
    for text in lines:
        cv2.putText(panel, text, (10, y + 5), _FONT, _FONT_SCALE, _INK, 1, cv2.LINE_AA)
        y += _LINE_H
    return panel


def _wrap(text: str, width: int) -> list[str]:
    import cv2

    out, line = [], ""
    for word in text.split():
        trial = f"{line} {word}".strip()
        if line and cv2.getTextSize(trial, _FONT, _FONT_SCALE, 1)[0][0] > width - 20:
            out.append(line)
            trial = word
        line = trial
    return out + ([line] if line else [])
