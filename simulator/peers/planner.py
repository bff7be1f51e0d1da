"""GR-ConvNet as a trial planner (``--planner grconvnet``), in the simulator process.

Each frame goes to :func:`fuzzygrasp.simulator.peers.grconvnet.plan` as the repository's
live-camera code would send it (no background frame: the network never sees one), with
the robot's believed calibration for its top-down approach and the gripper's largest
opening. Its grasps are executed verbatim like the service's; the finger tips go
:data:`PEER_TIP_DEPTH_M` below the surface point at the rectangle's centre (the peer knows
no support: deep enough to grip a low object, and the controller's force-guarded descent
stops the tips on the table under a flat one, shallow enough that the hand stays clear of
the table under a flat object, where IK refuses deeper targets).
"""

from __future__ import annotations

import time

from fuzzygrasp.simulator.executor import CameraGrasp
from fuzzygrasp.simulator.peers import grconvnet
from fuzzygrasp.simulator.trial import Candidate, PlanOutput, PlanRequest
from fuzzygrasp.simulator.world import MAX_OPENING_M

__all__ = ["PEER_TIP_DEPTH_M", "PEER_MAX_GRASPS", "plan_grconvnet"]

PEER_TIP_DEPTH_M = 0.015
PEER_MAX_GRASPS = 5


def plan_grconvnet(req: PlanRequest) -> PlanOutput:
    """Ranked camera-frame grasps of GR-ConvNet for one trial frame (module doc)."""
    t0 = time.perf_counter()
    net = grconvnet.default_model()
    grasps = net.plan(
        req.rgb,
        req.depth_m,
        req.intrinsics,
        req.T_base_camera_est,
        max_grasps=PEER_MAX_GRASPS,
        max_opening_m=MAX_OPENING_M,
        tip_depth_m=PEER_TIP_DEPTH_M,
    )
    cands = [
        Candidate(
            CameraGrasp(g.position_m, g.quaternion_xyzw, g.width_m),
            g.rect.center_px,
            g.rect.angle_rad,
            g.rect.width_px,
            g.rect.height_px,
            float(g.quality or 0.0),  # the peer's q, always set
            0,
            "grconvnet",
        )
        for g in grasps
    ]
    message = "" if cands else f"GR-ConvNet: no peak with q > {grconvnet.Q_THRESHOLD} and valid depth"
    return PlanOutput(
        cands,
        plan_ms=net.last_timings_ms.get("plan"),
        roundtrip_ms=(time.perf_counter() - t0) * 1000,
        message=message,
    )
