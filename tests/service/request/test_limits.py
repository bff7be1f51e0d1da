"""The per-request work budget: the defaults fit with room, each cap and each total is refused by name."""

from __future__ import annotations

import dataclasses

import pytest

from fuzzygrasp.service.planner.types import PlannerInputError, PlannerParams
from fuzzygrasp.service.request import limits
from fuzzygrasp.service.request.convert import params_from_overrides
from tests.service.e2e_helpers import RUNAWAY_BUDGET, RUNAWAY_PARAMS


def test_defaults_fit_with_headroom():
    p = PlannerParams()
    assert limits.em_point_iterations(p) * 20 <= limits.MAX_EM_POINT_ITERATIONS
    assert limits.quality_lines(p) * 10 <= limits.MAX_QUALITY_LINES
    limits.check_work(p)


@pytest.mark.parametrize("name", sorted(limits.PARAM_CAPS))
def test_each_cap_is_refused_naming_the_parameter(name):
    cap = limits.PARAM_CAPS[name]
    ok = dataclasses.replace(
        PlannerParams(),
        **{name: cap, "max_objects": 1, "k_max": 2, "n_pairs": 10}
        if name not in ("max_objects", "k_max", "n_pairs")
        else {name: cap},
    )
    if name in ("n_points", "em_max_iters"):
        limits.check_work(ok)
    with pytest.raises(PlannerInputError) as e:
        limits.check_work(dataclasses.replace(ok, **{name: cap + 1}))
    assert e.value.field == f"params.{name}" and str(cap) in e.value.message


def test_totals_are_refused_and_scale_with_the_budget():
    with pytest.raises(PlannerInputError) as e:
        params_from_overrides(RUNAWAY_PARAMS)
    assert e.value.field == "params" and "EM point-iterations" in e.value.message and "limit" in e.value.message
    assert params_from_overrides(RUNAWAY_PARAMS, RUNAWAY_BUDGET).k_max == 16
    with pytest.raises(PlannerInputError) as e:
        params_from_overrides({"n_pairs": 2000, "k_max": 6})
    assert e.value.field == "params" and "S(R) lines" in e.value.message
    assert params_from_overrides({"n_points": 4000, "k_max": 12}).k_max == 12  # a heavy but sane request fits
