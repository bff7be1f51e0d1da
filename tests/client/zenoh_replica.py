"""A tiny stand-in replica for the client's zenoh tests: a real zenoh session answering canned responses.

Run: python -m tests.client.zenoh_replica --listen tcp/127.0.0.1:PORT --id A --behaviour ok|die|hang|unavailable
Prints "ready" once its queryables and liveliness token are declared. Behaviours:
ok — decode the request, answer PlanResponse(replica_id=id); bad input → reply_err with an ErrorInfo.
die — exit the process (code 3) inside the first query, before replying (a replica vanishing mid-call).
hang — never answer. unavailable — answer reply_err code "unavailable".
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import threading

import zenoh

from fuzzygrasp.client.errors import SchemaError
from fuzzygrasp.client.schema import (
    CONTENT_TYPE_BINARY,
    ErrorInfo,
    GraspInfo,
    PlanResponse,
    RectPx,
    decode_request,
    encode_error,
    encode_response,
)


def canned(request_id: str, replica_id: str, message: str = "") -> PlanResponse:
    rect = RectPx((32.0, 24.0), 0.5, 10.0, 5.0)
    g = GraspInfo((0.0, 0.0, 0.65), (0.0, 0.0, 0.0, 1.0), 0.04, 0.95, 1, True, rect, 1, 0)
    return PlanResponse(
        request_id,
        grasps=(g,),
        k_chosen={1: 1},
        em_iterations={1: {1: 0}},
        timings_ms={"plan": 1.25},
        n_objects=1,
        replica_id=replica_id,
        message=message,
    )


def make_handler(replica_id: str, behaviour: str):
    held: list[zenoh.Query] = []  # a dropped Query finalizes itself (= "no reply"); hanging means keeping it

    def on_query(q: zenoh.Query) -> None:
        if behaviour == "die":
            os._exit(3)
        if behaviour == "hang":
            held.append(q)
            return
        if behaviour == "unavailable":
            q.reply_err(encode_error(ErrorInfo("unavailable", "shutting down")), encoding="application/json")
            return
        ct = str(q.encoding) if q.encoding is not None else None
        try:
            req = decode_request(q.payload.to_bytes() if q.payload is not None else b"", ct)
        except SchemaError as e:
            q.reply_err(encode_error(ErrorInfo("invalid_field", e.message, e.field)), encoding="application/json")
            return
        if req.params.get("fail") == "invalid":
            q.reply_err(
                encode_error(ErrorInfo("invalid_field", "k_max must be >= 1", "params.k_max")),
                encoding="application/json",
            )
            return
        binary = ct == CONTENT_TYPE_BINARY
        q.reply(
            q.key_expr,
            encode_response(canned(req.request_id, replica_id, f"deadline_ms={req.deadline_ms}"), binary),
            encoding=CONTENT_TYPE_BINARY if binary else "application/json",
        )

    return on_query


def serve(listen: list[str], replica_id: str, behaviour: str, connect: list[str] = ()) -> tuple:
    cfg = zenoh.Config()
    cfg.insert_json5("mode", '"peer"')
    cfg.insert_json5("listen/endpoints", json.dumps(listen))
    cfg.insert_json5("connect/endpoints", json.dumps(list(connect)))
    cfg.insert_json5("scouting/multicast/enabled", "false")
    s = zenoh.open(cfg)
    h = make_handler(replica_id, behaviour)
    qs = [
        s.declare_queryable("grasp/v1/plan", h, complete=True),
        s.declare_queryable(f"grasp/v1/replica/{replica_id}/plan", h, complete=True),
    ]
    tok = s.liveliness().declare_token(f"grasp/v1/alive/{replica_id}")
    return s, qs, tok


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--listen", required=True)
    ap.add_argument("--id", required=True)
    ap.add_argument("--behaviour", default="ok", choices=["ok", "die", "hang", "unavailable"])
    ap.add_argument("--lifetime-s", type=float, default=60.0)
    a = ap.parse_args()
    held = serve([a.listen], a.id, a.behaviour)
    print("ready", flush=True)
    stop = threading.Event()
    threading.Thread(target=lambda: (sys.stdin.read(), stop.set()), daemon=True).start()
    stop.wait(a.lifetime_s)  # bounded: exits when stdin closes or the lifetime ends
    held[0].close()


if __name__ == "__main__":
    main()
