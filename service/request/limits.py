"""What one request may cost a planner worker: decoded image bytes and planner work.

Decision (hardening): every request's work is bounded before it starts, so a few
requests cannot take a replica down (the watchdog at ``request_timeout_s`` stays
as the backstop): single caps (:data:`PARAM_CAPS`), all images decoded at most
:data:`MAX_DECODED_BYTES`, and two worst-case totals, EM point-iterations
(:func:`em_point_iterations`, at most :data:`MAX_EM_POINT_ITERATIONS`) and S(R)
lines (:func:`quality_lines`, at most :data:`MAX_QUALITY_LINES`). A request past
a limit is refused ``invalid_field`` (HTTP 422) naming the parameter and the
limit. See docs/decisions.md, "A work budget per request".
"""

from __future__ import annotations

from fuzzygrasp.service.planner.types import PlannerInputError, PlannerParams

__all__ = [
    "MAX_DECODED_BYTES",
    "MAX_EM_POINT_ITERATIONS",
    "MAX_QUALITY_LINES",
    "PARAM_CAPS",
    "check_work",
    "em_point_iterations",
    "quality_lines",
]

MAX_DECODED_BYTES = 128 * 1024 * 1024
MAX_EM_POINT_ITERATIONS = 1_000_000_000
MAX_QUALITY_LINES = 200_000
PARAM_CAPS = {"k_max": 16, "n_points": 20_000, "em_max_iters": 2_000, "n_pairs": 5_000, "max_objects": 32}


def em_point_iterations(p: PlannerParams) -> int:
    """The EM work a request may ask for in the worst case (every fit running to ``em_max_iters``)."""
    return p.max_objects * p.em_max_iters * sum(range(2, p.k_max + 1)) * max(p.n_points, 1000)


def quality_lines(p: PlannerParams) -> int:
    """The S(R) lines a request may ask for in the worst case (every candidate scored)."""
    return p.max_objects * p.n_pairs * sum(range(1, p.k_max + 1))


def check_work(p: PlannerParams, scale: float = 1.0) -> None:
    """Raise :class:`PlannerInputError` when ``p`` asks for more work than one request may.

    ``scale`` (the service's ``work_budget`` setting) multiplies the two totals; the single caps stay.
    """
    for name, cap in PARAM_CAPS.items():
        v = getattr(p, name)
        if v > cap:
            raise PlannerInputError(
                f"params.{name}", f"is {v}; this service plans with at most {cap} (a bound on one request's work)"
            )
    em = em_point_iterations(p)
    em_cap = MAX_EM_POINT_ITERATIONS * scale
    if em > em_cap:
        raise PlannerInputError(
            "params",
            f"asks for up to {em:.3g} EM point-iterations (max_objects x em_max_iters x "
            f"sum of K over 2..k_max x max(n_points, 1000)); the limit is {em_cap:.3g}: "
            "lower k_max, n_points, em_max_iters or max_objects",
        )
    lines = quality_lines(p)
    lines_cap = int(MAX_QUALITY_LINES * scale)
    if lines > lines_cap:
        raise PlannerInputError(
            "params",
            f"asks for up to {lines} S(R) lines (max_objects x n_pairs x sum of K over 1..k_max); "
            f"the limit is {lines_cap}: lower n_pairs, k_max or max_objects",
        )
