"""Transport overhead and worker scaling of the service (``python -m service.transport_bench``).

Starts real replicas (subprocesses, loopback, free ports) and measures, for a
640×480 synthetic frame (colour + depth + background, the Eq. 2-3 path):

* ``in_process``: :func:`service.handler.plan_bytes` in this process (decode +
  plan + encode), and the planner's own ``plan`` time;
* ``zenoh`` / ``http_binary`` / ``http_json``: sequential round trips with one
  worker; overhead = round trip − the ``plan`` time the service reported for
  that same request (paired, then the median);
* ``zenoh_shm``: as ``zenoh`` but the request bytes go into a zenoh SHM
  buffer first (the SDK's opt-in ``zenoh_shm=True``; its copy into SHM is
  inside the timed round trip). Measured alternating request by request with
  ``zenoh`` (same session, same service) so both see the same machine load.
  Note: plain ``zenoh`` already travels over shared memory on loopback
  (zenoh's default ``transport_optimization``);
* ``throughput``: requests/s with 1 and 2 workers under 4 concurrent Zenoh
  clients, on the heavier no-background frame (plane fit) so that planning,
  not the load generator, is what is measured; with ``worker_ms_p50`` (the
  workers' decode+plan+encode per request: it grows when other jobs take a
  core) and ``main_cpu_ms_per_req`` (CPU of the service's I/O process per
  request, from /proc: it must stay small next to the plan for 2 workers to
  scale).

Bounded: fixed request counts, timeouts on everything. Prints JSON.
Note the machine is shared; re-run for figures to quote.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import threading
import time
from typing import Any, Callable

import numpy as np

from client.schema import (
    CONTENT_TYPE_BINARY,
    CONTENT_TYPE_JSON,
    Image,
    PlanRequest,
    decode_response,
    encode_request,
)
from client.synthetic import synthetic_scene

from .launch import ServiceProcess


def _request(background: bool = True, rid: str = "bench") -> PlanRequest:
    s = synthetic_scene(640, 480)
    kw: dict[str, Any] = {}
    if background:
        kw = {"background_rgb": Image.from_array(s.background_rgb), "background_depth": Image.from_array(s.background_depth_m)}
    return PlanRequest(rid, Image.from_array(s.rgb), Image.from_array(s.depth_m), s.intrinsics, **kw)


def _pct(xs: list[float], q: float) -> float:
    return float(np.percentile(np.asarray(xs), q)) if xs else float("nan")


def _zenoh_session(endpoint: str):
    import zenoh

    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    conf.insert_json5("listen/endpoints", "[]")
    conf.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(conf)


def _zenoh_call(session, key: str, body: Any, ct: str) -> tuple[bytes, str]:
    for r in session.get(key, payload=body, encoding=ct, timeout=10):
        if r.ok is not None:
            return r.ok.payload.to_bytes(), str(r.ok.encoding)
        raise RuntimeError(r.err.payload.to_bytes().decode())
    raise TimeoutError("no zenoh reply")


def _series(call: Callable[[], tuple[bytes, str]], n: int) -> dict[str, float]:
    return _alternating({"x": call}, n)["x"]


def _alternating(calls: dict[str, Callable[[], tuple[bytes, str]]], n: int) -> dict[str, dict[str, float]]:
    """``n`` timed round trips of each call (after 3 warm-ups), interleaved request by request."""
    acc: dict[str, tuple[list[float], list[float], list[float]]] = {k: ([], [], []) for k in calls}
    for i in range(n + 3):
        for name, call in calls.items():
            t = time.perf_counter()
            body, ct = call()
            dt = (time.perf_counter() - t) * 1e3
            resp = decode_response(body, ct)
            if i < 3:
                continue  # warm-up
            p = resp.timings_ms.get("plan", float("nan"))
            rtt, plan, over = acc[name]
            rtt.append(dt)
            plan.append(p)
            over.append(dt - p)
    return {k: {"n": n, "rtt_ms_p50": _pct(rtt, 50), "plan_ms_p50": _pct(plan, 50), "overhead_ms_p50": _pct(over, 50),
                "overhead_ms_p90": _pct(over, 90)} for k, (rtt, plan, over) in acc.items()}


def measure_latency(n: int = 60, background: bool = True) -> dict[str, Any]:
    import httpx

    from .handler import plan_bytes

    req = _request(background)
    b_bin, b_json = encode_request(req, True), encode_request(req, False)
    frame = "640x480 rgb8+32FC1" + (" + background" if background else "")
    out: dict[str, Any] = {"frame": frame, "bytes_binary": len(b_bin), "bytes_json": len(b_json)}
    tot, pl = [], []
    for i in range(n + 3):
        t = time.perf_counter()
        r = plan_bytes(b_bin, CONTENT_TYPE_BINARY, None, {})
        if i >= 3:
            tot.append((time.perf_counter() - t) * 1e3)
            pl.append(r.timings_ms["plan"])
    out["in_process"] = {"handler_ms_p50": _pct(tot, 50), "plan_ms_p50": _pct(pl, 50)}
    with ServiceProcess(workers=1) as svc:
        import zenoh

        from client._zenoh import ShmWriter

        zs = _zenoh_session(svc.zenoh_endpoint)
        shm = ShmWriter(zenoh)
        try:
            time.sleep(0.5)
            res = _alternating({
                "zenoh": lambda: _zenoh_call(zs, "grasp/v1/plan", b_bin, CONTENT_TYPE_BINARY),
                "zenoh_shm": lambda: _zenoh_call(zs, "grasp/v1/plan", shm.payload(b_bin), CONTENT_TYPE_BINARY),
            }, n)
            out["zenoh"] = res["zenoh"]
            out["zenoh_shm"] = {**res["zenoh_shm"], "shm_used": shm.used, "shm_fallbacks": shm.fallbacks,
                                "shm_reason": shm.reason}
        finally:
            zs.close()
        with httpx.Client(base_url=svc.http_url, timeout=10) as hc:
            def http(body: bytes, ct: str) -> Callable[[], tuple[bytes, str]]:
                def call() -> tuple[bytes, str]:
                    r = hc.post("/v1/plan", content=body, headers={"content-type": ct})
                    r.raise_for_status()
                    return r.content, r.headers["content-type"]
                return call
            out["http_binary"] = _series(http(b_bin, CONTENT_TYPE_BINARY), n)
            out["http_json"] = _series(http(b_json, CONTENT_TYPE_JSON), max(10, n // 3))
    return out


def _cpu_s(pid: int) -> float:
    """utime + stime of one process (all its threads), seconds; 0 when unreadable."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return 0.0


def measure_throughput(workers: int, requests: int = 80, clients: int = 4, background: bool = False) -> dict[str, Any]:
    """Requests/s under ``clients`` concurrent Zenoh clients, plus where the CPU went.

    ``main_cpu_ms_per_req``: CPU of the service's I/O process (Zenoh threads,
    dispatcher, reply path) per request -- it must stay far below the plan
    time or it, not the planners, caps the throughput. ``worker_busy``: the
    fraction of the wall time the workers spent in decode+plan+encode.
    """
    from .launch import _children

    body = encode_request(_request(background), True)
    with ServiceProcess(workers=workers, http=False) as svc:
        sessions = [_zenoh_session(svc.zenoh_endpoint) for _ in range(clients)]
        try:
            time.sleep(0.5)
            for s in sessions:
                _zenoh_call(s, "grasp/v1/plan", body, CONTENT_TYPE_BINARY)
            left = [requests]
            lock = threading.Lock()
            errors = [0]
            work: list[float] = []

            def run(s) -> None:
                while True:
                    with lock:
                        if left[0] <= 0:
                            return
                        left[0] -= 1
                    try:
                        b, ct = _zenoh_call(s, "grasp/v1/plan", body, CONTENT_TYPE_BINARY)
                        tm = decode_response(b, ct).timings_ms
                        with lock:
                            work.append(tm.get("decode", 0.0) + tm.get("plan", 0.0) + tm.get("encode", 0.0))
                    except Exception:
                        errors[0] += 1

            pid = svc.proc.pid
            kids = _children(pid)
            c_main, c_kids = _cpu_s(pid), sum(_cpu_s(k) for k in kids)
            t = time.perf_counter()
            th = [threading.Thread(target=run, args=(s,)) for s in sessions]
            for x in th:
                x.start()
            for x in th:
                x.join(300)
            dt = time.perf_counter() - t
            main_cpu = _cpu_s(pid) - c_main
            kids_cpu = sum(_cpu_s(k) for k in kids) - c_kids
        finally:
            for s in sessions:
                s.close()
    return {"workers": workers, "requests": requests, "clients": clients, "seconds": dt, "throughput_rps": requests / dt,
            "errors": errors[0], "frame": "640x480 " + ("with" if background else "no") + " background",
            "worker_ms_p50": _pct(work, 50), "worker_busy": sum(work) / 1e3 / dt / workers,
            "main_cpu_ms_per_req": main_cpu * 1e3 / requests, "workers_cpu_ms_per_req": kids_cpu * 1e3 / requests}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m service.transport_bench")
    ap.add_argument("--n", type=int, default=60, help="sequential requests per transport")
    ap.add_argument("--throughput-requests", type=int, default=60)
    ap.add_argument("--skip-latency", action="store_true")
    ap.add_argument("--skip-throughput", action="store_true")
    ap.add_argument("--no-background", action="store_true", help="latency: colour + depth only (2.1 MB)")
    ap.add_argument("--json", help="write the results here too")
    a = ap.parse_args(argv)
    res: dict[str, Any] = {"loadavg_before": list(os.getloadavg())}
    if not a.skip_latency:
        res["latency"] = measure_latency(a.n, background=not a.no_background)
    if not a.skip_throughput:
        one = measure_throughput(1, a.throughput_requests)
        two = measure_throughput(2, a.throughput_requests)
        res["throughput"] = {"one": one, "two": two, "speedup": two["throughput_rps"] / one["throughput_rps"]}
    res["loadavg_after"] = list(os.getloadavg())  # other jobs on the 2 cores: scaling needs a quiet machine
    text = json.dumps(res, indent=2)
    print(text)
    if a.json:
        with open(a.json, "w") as f:
            f.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())

