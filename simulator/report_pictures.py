"""The pictures of the simulator's reports: what the planner saw, drawn by the SDK from the service's answer.

:class:`DiagnosingClient` wraps the SDK client a run plans with and remembers the first ``plan()``
after each :meth:`~DiagnosingClient.take` (the trial's or step's own planner; not the standard-EM
re-send a trial makes for Table 1). ``take()`` sends that request again asking for the
diagnostics (labels and every fit's Gaussians): the planner is seeded, so the answer is the same
plan, and the call the trial timed stays the plain one. :func:`picture_bgr` draws the answer with
:func:`fuzzygrasp.client.overlay.render_plan` (the paper's Fig. 6/8 style), the grasp the robot
executed drawn as the chosen one. A client-side planner has no answer: its candidates are drawn
as one (proper rectangles with the K and S(R) it reported), so every picture has one style.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from fuzzygrasp.client import GraspError, GraspInfo, PlanResponse, RectPx, build_request
from fuzzygrasp.client.schema import CandidateInfo, DiagnosticsOptions
from fuzzygrasp.simulator.trial import Candidate

__all__ = ["DiagnosingClient", "candidates_response", "picture_bgr"]


class DiagnosingClient:
    """A :class:`fuzzygrasp.client.GraspClient` that remembers the first plan after each :meth:`take`
    and, at ``take()``, asks for it again with diagnostics; everything else is the wrapped client's."""

    def __init__(self, client: Any) -> None:
        self._client = client
        self._first: tuple[tuple[Any, ...], dict[str, Any]] | None = None

    def plan(self, rgb: np.ndarray, depth_m: np.ndarray, intrinsics: Any, **kw: Any) -> PlanResponse:
        """``GraspClient.plan`` with the same arguments (remembered when it is the first since :meth:`take`)."""
        resp = self._client.plan(rgb, depth_m, intrinsics, **kw)
        if self._first is None:
            self._first = ((rgb, depth_m, intrinsics), dict(kw))
        return resp

    def take(self) -> PlanResponse | None:
        """The first plan since the last call, planned again with diagnostics (None: there was none,
        or the service refused it again); then the next plan is the first."""
        first, self._first = self._first, None
        if first is None:
            return None
        args, kw = first
        kw["deadline_s"] = kw.get("deadline_s") or self._client.timeout_s
        try:
            req = replace(build_request(*args, **kw), diagnostics=DiagnosticsOptions())
            return self._client.plan_request(req)
        except GraspError:  # the picture falls back to the candidates the trial kept
            return None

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
