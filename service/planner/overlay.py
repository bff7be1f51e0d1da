"""The paper's Fig. 6/8-style picture of one plan.

Drawn on the RGB frame: the sampled points (blue dots), the ellipses of the
last fit tried per object (cyan; axes ``f * sqrt(lambda)``, so each ellipse's
minor diameter equals its rectangle's width), every candidate rectangle
(red when it broke a rule, white when proper but not chosen) with its S(R)
and K written beside it, and the best viable grasp of each object with yellow plates
(its short sides) and green opening edges (its long sides).
"""

from __future__ import annotations

import math

import numpy as np

from .rectangles import eig2
from .types import PlannerParams, PlanResult, RGBDFrame

__all__ = ["draw_overlay"]

_BLUE, _CYAN, _RED, _WHITE = (0, 90, 255), (0, 220, 220), (230, 40, 40), (255, 255, 255)
_YELLOW, _GREEN = (255, 230, 0), (0, 220, 0)


def _pts(c: np.ndarray) -> np.ndarray:
    return np.rint(c).astype(np.int32).reshape(-1, 1, 2)


def draw_overlay(frame: RGBDFrame, result: PlanResult, params: PlannerParams = PlannerParams()) -> np.ndarray:
    """An H×W×3 uint8 RGB image of the plan (see the module doc)."""
    import cv2

    img = np.ascontiguousarray(frame.rgb.copy())
    for ob in result.objects:
        for u, v in np.rint(ob.points_px).astype(int):
            cv2.circle(img, (int(u), int(v)), 1, _BLUE, -1, cv2.LINE_AA)
        if ob.fits:
            fit = ob.fits[-1]
            for mu, cov in zip(fit.means_px, fit.covariances_px2):
                lmax, lmin, ang = eig2(cov)
                axes = (
                    int(round(params.width_factor * math.sqrt(lmax))),
                    int(round(params.width_factor * math.sqrt(lmin))),
                )
                cv2.ellipse(
                    img, (int(round(mu[0])), int(round(mu[1]))), axes, math.degrees(ang), 0, 360, _CYAN, 1, cv2.LINE_AA
                )
    best = {}
    for g in result.grasps:
        if g.viable and g.object_id not in best:
            best[g.object_id] = g.candidate
    chosen = {id(c) for c in best.values()}
    for c in result.candidates:
        if id(c) in chosen:
            continue
        cv2.polylines(img, [_pts(c.rect.corners_px())], True, _RED if c.failures else _WHITE, 1, cv2.LINE_AA)
        cu, cv_ = c.rect.center_px
        qtxt = "-" if c.quality != c.quality else f"{c.quality:.2f}"
        cv2.putText(
            img,
            f"K{c.k} {qtxt}",
            (int(cu) + 4, int(cv_) - 4),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.35,
            _RED if c.failures else _WHITE,
            1,
            cv2.LINE_AA,
        )
    for c in best.values():
        p = c.rect.corners_px()  # p0->p1 along the opening, p1->p2 along the plates
        for a, b, col in ((0, 1, _GREEN), (2, 3, _GREEN), (1, 2, _YELLOW), (3, 0, _YELLOW)):
            cv2.line(
                img, tuple(int(x) for x in np.rint(p[a])), tuple(int(x) for x in np.rint(p[b])), col, 2, cv2.LINE_AA
            )
        cu, cv_ = c.rect.center_px
        cv2.putText(
            img,
            f"S={c.quality:.2f} K={c.k}",
            (int(cu) + 6, int(cv_) + 14),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.45,
            _YELLOW,
            1,
            cv2.LINE_AA,
        )
    if result.message:
        cv2.putText(
            img, result.message[:90], (6, img.shape[0] - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.4, _WHITE, 1, cv2.LINE_AA
        )
    return img
