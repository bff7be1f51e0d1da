"""The service's answer to the request golden -> tests/data/golden/plan_response_64x48.json.

Regenerate (when the planner changes on purpose)::

    .venv/bin/python -m tests.service.golden_response

Timings and the replica id are zeroed/blanked so the file only changes when the plan does.
"""

from __future__ import annotations

import dataclasses

from fuzzygrasp.client.schema import CONTENT_TYPE_BINARY, decode_response, encode_response
from fuzzygrasp.service.request.handler import plan_bytes
from tests.service.e2e_helpers import GOLDEN, golden_bytes

PATH = GOLDEN / "plan_response_64x48.json"


def make() -> bytes:
    r = plan_bytes(golden_bytes("bin"), CONTENT_TYPE_BINARY, False, {"replica_id": ""})
    if not r.ok:
        raise RuntimeError(r.body.decode())
    resp = decode_response(r.body, r.content_type)
    resp = dataclasses.replace(resp, timings_ms={}, replica_id="")
    return encode_response(resp, binary=False)


if __name__ == "__main__":
    PATH.write_bytes(make())
    print(f"wrote {PATH}")
