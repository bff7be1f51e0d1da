"""Segmentation of the objects to grasp (Eq. 2-3 and what the paper leaves open).

Three ways in, one result type (:class:`Segmentation`): a given ``mask`` -- its
8-connected components (:mod:`.components`); a ``background`` frame -- Eq. 3
background subtraction, with the empty table's plane for heights (:mod:`.background`);
neither -- the objects standing on the dominant support plane of the single frame
(:mod:`.table`); the objects of the last two are then cut into the touching objects they hold
(:mod:`.split`). Both planes come from one fit (:mod:`.plane`); :mod:`.reachable`
gives what a top-down gripper reaches of an object. See docs/decisions.md, "Segmentation".
"""

from __future__ import annotations

import numpy as np

from ..types import CameraIntrinsics, PlannerInputError, PlannerParams, RGBDFrame
from .background import SupportModel, background_support, fit_table_plane, segment_background
from .components import Segmentation, components, segment_mask
from .reachable import reachable_top, reachable_top_pixels
from .split import split_touching
from .table import segment_plane

__all__ = [
    "Segmentation",
    "SupportModel",
    "background_support",
    "fit_table_plane",
    "segment",
    "segment_plane",
    "components",
    "reachable_top",
    "reachable_top_pixels",
    "split_touching",
]


def segment(
    frame: RGBDFrame,
    intrinsics: CameraIntrinsics,
    params: PlannerParams,
    background: RGBDFrame | None = None,
    mask: np.ndarray | None = None,
) -> Segmentation:
    """Find the objects of ``frame`` (see the module docstring for the three ways).

    A given ``mask`` wins over a ``background``. An empty result is not an
    error: it has no objects and says why in ``message``.
    """
    if not isinstance(frame, RGBDFrame):
        raise PlannerInputError("frame", f"must be an RGBDFrame, got {type(frame).__name__}")
    frame.check_matches(intrinsics)
    if mask is not None:
        return segment_mask(frame, mask, params)
    if background is not None:
        seg = segment_background(frame, intrinsics, params, background)
    else:
        seg = segment_plane(frame, intrinsics, params)
    return split_touching(seg, frame, intrinsics, params) if params.split_touching else seg
