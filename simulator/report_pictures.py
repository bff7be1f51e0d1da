"""The pictures of the simulator's reports: what the planner saw, drawn by the SDK from the service's answer.

:class:`DiagnosingClient` wraps the SDK client a run plans with: the first ``plan()`` after each
:meth:`~DiagnosingClient.take` (the trial's or step's own planner; not the standard-EM re-send a
trial makes for Table 1) also asks for the diagnostics (labels and every fit's Gaussians) and is
kept; ``take()`` hands it over. :func:`picture_bgr` draws it with
:func:`fuzzygrasp.client.overlay.render_plan` (the paper's Fig. 6/8 style), the grasp the robot
executed drawn as the chosen one. A client-side planner has no answer: its candidates are drawn
as one (proper rectangles with the K and S(R) it reported), so every picture has one style.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from fuzzygrasp.client import GraspInfo, PlanResponse, RectPx, build_request
from fuzzygrasp.client.schema import CandidateInfo, DiagnosticsOptions
from fuzzygrasp.simulator.trial import Candidate

__all__ = ["DiagnosingClient", "candidates_response", "picture_bgr"]


class DiagnosingClient:
    """A :class:`fuzzygrasp.client.GraspClient` whose first plan after each :meth:`take` carries the
    diagnostics; everything else is the wrapped client's."""

    def __init__(self, client: Any) -> None:
        self._client = client
        self._kept: PlanResponse | None = None
        self._ask = True

    def plan(self, rgb: np.ndarray, depth_m: np.ndarray, intrinsics: Any, **kw: Any) -> PlanResponse:
        """``GraspClient.plan`` with the same arguments; the first call after :meth:`take` asks for diagnostics."""
        if not self._ask:
            return self._client.plan(rgb, depth_m, intrinsics, **kw)
        deadline_s = kw.pop("deadline_s", None)
        kw["deadline_s"] = deadline_s if deadline_s is not None else self._client.timeout_s
        req = replace(build_request(rgb, depth_m, intrinsics, **kw), diagnostics=DiagnosticsOptions())
        resp = self._client.plan_request(req)
        self._kept, self._ask = resp, False
        return resp

    def take(self) -> PlanResponse | None:
        """The answer with diagnostics since the last call (None: no service plan since), and re-arm."""
        resp, self._kept, self._ask = self._kept, None, True
        return resp

    def close(self) -> None:
        self._client.close()

    def __getattr__(self, name: str) -> Any:
        return getattr(self._client, name)


def _rect(c: Candidate) -> RectPx:
    return RectPx(
        (float(c.center_px[0]), float(c.center_px[1])), float(c.angle_rad), float(c.width_px), float(c.height_px)
    )


def candidates_response(candidates: Sequence[Candidate], message: str = "") -> PlanResponse:
    """A client-side planner's ranked candidates as a response: each a viable grasp and a proper
    candidate of object 1 (component = its rank)."""
    grasps, cands = [], []
    for i, c in enumerate(candidates):
        q = float(c.quality) if c.quality is not None and np.isfinite(c.quality) else None
        k = max(1, int(c.k))
        pos, quat = c.grasp.position_m, c.grasp.quaternion_xyzw
        grasps.append(GraspInfo(pos, quat, float(c.grasp.width_m), q, 1, True, _rect(c), k, i))
        cands.append(CandidateInfo(_rect(c), q, k, i, 1, float(c.grasp.width_m)))
    return PlanResponse("", grasps=tuple(grasps), candidates=tuple(cands), message=message)


def picture_bgr(
    rgb: np.ndarray | None,
    response: PlanResponse | None,
    candidates: Sequence[Candidate] = (),
    executed: Candidate | None = None,
    notes: Sequence[str] = (),
) -> np.ndarray:
    """The report picture (BGR uint8, for ``cv2.imwrite``) of one trial or step: ``response`` (else
    ``candidates`` as :func:`candidates_response` makes them) over ``rgb`` (a black 640 x 480 frame
    when None), ``executed`` drawn as the chosen grasp (none drawn when nothing ran), ``notes`` in the key."""
    from fuzzygrasp.client.overlay import render_plan

    frame = rgb if rgb is not None else np.zeros((480, 640, 3), np.uint8)
    resp = response if response is not None else candidates_response(candidates)
    chosen = [_rect(executed)] if executed is not None else []
    return np.ascontiguousarray(render_plan(frame, resp, chosen=chosen, notes=notes).image[:, :, ::-1])
