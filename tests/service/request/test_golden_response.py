"""The planner's answer to the request golden still matches tests/data/golden/plan_response_64x48.json.

Tolerant on purpose (5 mm, 0.05 in S(R)): it catches a broken conversion or a
changed plan, not the last float digit. Regenerate with
``python -m tests.service.golden_response`` when the planner changes on purpose.
"""

from __future__ import annotations

import numpy as np

from fuzzygrasp.client.schema import CONTENT_TYPE_JSON, decode_response
from tests.service.request.golden_response import PATH, make


def test_service_answer_matches_golden_response():
    want = decode_response(PATH.read_bytes(), CONTENT_TYPE_JSON)
    got = decode_response(make(), CONTENT_TYPE_JSON)
    assert got.request_id == want.request_id == "golden-64x48"
    assert got.n_objects == want.n_objects and want.n_objects >= 1
    assert sum(g.viable for g in got.grasps) == sum(g.viable for g in want.grasps) >= 1
    gb, wb = got.best, want.best
    assert np.allclose(gb.position_m, wb.position_m, atol=0.005)
    assert abs(gb.width_m - wb.width_m) < 0.005 and abs(gb.quality - wb.quality) < 0.05
    assert got.k_chosen == want.k_chosen
