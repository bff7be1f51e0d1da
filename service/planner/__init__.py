"""The paper's grasp planner as a pure library (numpy and OpenCV only).

One module per step: segment (Eq. 2-3), mixture (Eq. 5-20), rectangles
(Eq. 21-22 and the width/collision rules), quality (Eq. 23-24), pose (Eq. 1
and the 7-D grasp), pipeline (the adaptive K loop of Sect. 4.3 -> ``plan``),
overlay (the Fig. 6/8 picture).
"""

from .pipeline import plan
from .types import (
    CameraIntrinsics,
    Candidate,
    FitTrace,
    Grasp,
    GraspRectangle,
    GripperSpec,
    ObjectTrace,
    PlannerError,
    PlannerInputError,
    PlannerParams,
    PlanResult,
    RGBDFrame,
    RuleFailure,
)

__all__ = [
    "plan",
    "PlannerError",
    "PlannerInputError",
    "CameraIntrinsics",
    "RGBDFrame",
    "GripperSpec",
    "PlannerParams",
    "GraspRectangle",
    "RuleFailure",
    "Candidate",
    "Grasp",
    "PlanResult",
    "FitTrace",
    "ObjectTrace",
]
