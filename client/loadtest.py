"""Load test of a running service: ``grasp-loadtest --transport zenoh|http ...``.

::

    grasp-loadtest --transport zenoh --clients 4 --duration 10 --json out/zenoh.json
    grasp-loadtest --transport http --requests 200 --frames synthetic --json out/http.json
    grasp-loadtest --transport zenoh --service tcp/127.0.0.1:7447,tcp/127.0.0.1:7448 --duration 20

Bounded: it stops after ``--requests`` answers or ``--duration`` seconds
(whichever comes first; with ``--requests`` alone the time cap is
``--max-duration``, 300 s), then lets the in-flight requests finish within
their deadline. Loopback only unless ``--allow-remote``. ``--clients N``
asyncio tasks share one AsyncGraspClient, each with one request in flight.
Frames: ``synthetic`` (:mod:`fuzzygrasp.client.synthetic`) or a directory of
``.npz`` files (:func:`load_frames`). The report: :func:`run_load`.
"""

from __future__ import annotations

import argparse
import asyncio
import collections
import dataclasses
import ipaddress
import json
import re
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from fuzzygrasp.client._client import AsyncGraspClient, build_request
from fuzzygrasp.client.errors import GraspError, PlanningError
from fuzzygrasp.client.schema import Intrinsics, PlanRequest, PlanResponse
from fuzzygrasp.client.synthetic import synthetic_scene
from fuzzygrasp.client.testing import percentile

__all__ = ["main", "run_load", "load_frames", "is_loopback"]

DEFAULT_ZENOH = "tcp/127.0.0.1:7447"
DEFAULT_HTTP = "http://127.0.0.1:8000"
MAX_DURATION_S = 3600.0
MAX_REQUESTS = 10_000_000


def is_loopback(host: str) -> bool:
    """True for localhost / 127.0.0.0/8 / ::1 (no DNS lookups)."""
    h = host.strip("[]").lower()
    if h == "localhost":
        return True
    try:
        return ipaddress.ip_address(h).is_loopback
    except ValueError:
        return False


def _hosts(transport: str, service: str) -> list[str]:
    if transport == "http":
        rest = service.split("://", 1)[-1].split("/", 1)[0]
        host = rest.rsplit(":", 1)[0] if not rest.startswith("[") else rest.split("]")[0] + "]"
        return [host]
    hosts = []
    for ep in service.removeprefix("zenoh://").split("?")[0].split(","):
        addr = ep.split("/", 1)[-1]
        hosts.append(addr.rsplit(":", 1)[0] if ":" in addr else addr)
    return hosts


def load_frames(spec: str, size: tuple[int, int] = (640, 480), use_background: bool = True) -> list[PlanRequest]:
    """``synthetic`` or a directory of .npz frames -> ready requests (ids are replaced per call).

    ``synthetic``: four table + bar scenes of ``size`` made in numpy, with their
    background frames. A directory: every ``.npz`` file holding ``rgb`` (HxWx3
    uint8, RGB), ``depth_m`` (HxW float32 metres, 0/NaN invalid), scalars ``fx, fy,
    cx, cy`` (pixels) and optionally ``background_rgb``, ``background_depth_m``,
    ``mask`` (HxW bool/uint8).
    """
    reqs: list[PlanRequest] = []
    if spec == "synthetic":
        w, h = size
        for i, (angle, cx_m, cy_m) in enumerate(
            [(0.35, 0.0, 0.0), (-0.6, 0.03, -0.02), (1.2, -0.04, 0.01), (0.0, 0.0, 0.03)]
        ):
            s = synthetic_scene(w, h, box_angle_rad=angle, box_center_m=(cx_m, cy_m), noise_m=0.0005, seed=i)
            reqs.append(
                build_request(
                    s.rgb,
                    s.depth_m,
                    s.intrinsics,
                    request_id=f"synthetic-{i}",
                    background_rgb=s.background_rgb if use_background else None,
                    background_depth_m=s.background_depth_m if use_background else None,
                )
            )
        return reqs
    d = Path(spec)
    if not d.is_dir():
        raise SystemExit(f"--frames: {spec!r} is neither 'synthetic' nor a directory of .npz frames")
    files = sorted(d.glob("*.npz"))
    if not files:
        raise SystemExit(f"--frames: no .npz files in {d}")
    for f in files:
        try:
            with np.load(f, allow_pickle=False) as z:
                rgb, depth = z["rgb"], z["depth_m"]
                intr = Intrinsics(
                    float(z["fx"]), float(z["fy"]), float(z["cx"]), float(z["cy"]), int(rgb.shape[1]), int(rgb.shape[0])
                )
                opt = {k: z[k] for k in ("background_rgb", "background_depth_m", "mask") if k in z.files}
                if not use_background:
                    opt.pop("background_rgb", None)
                    opt.pop("background_depth_m", None)
                reqs.append(
                    build_request(
                        rgb,
                        np.ascontiguousarray(depth, np.float32),
                        intr,
                        request_id=re.sub(r"[^\x21-\x7e]", "_", f.stem)[:200] or "frame",
                        **opt,
                    )
                )
        except (KeyError, ValueError, GraspError) as e:
            raise SystemExit(f"--frames: {f}: {e} (need rgb, depth_m, fx, fy, cx, cy)") from None
    return reqs


@dataclasses.dataclass
class _Stats:
    latencies_ms: list[float] = dataclasses.field(default_factory=list)
    plan_ms: list[float] = dataclasses.field(default_factory=list)
    overhead_ms: list[float] = dataclasses.field(default_factory=list)
    stages: dict[str, list[float]] = dataclasses.field(default_factory=lambda: collections.defaultdict(list))
    errors: collections.Counter[str] = dataclasses.field(default_factory=collections.Counter)
    replicas: collections.Counter[str] = dataclasses.field(default_factory=collections.Counter)
    viable: int = 0
    overruns: int = 0

    @property
    def done(self) -> int:
        return len(self.latencies_ms) + sum(self.errors.values())

    def ok(self, resp: PlanResponse, ms: float) -> None:
        self.latencies_ms.append(ms)
        self.replicas[resp.replica_id or "?"] += 1
        self.viable += resp.viable
        t = resp.timings_ms
        plan = t.get("plan", t.get("total"))
        if plan is not None:
            self.plan_ms.append(plan)
            self.overhead_ms.append(ms - plan)
        for k, v in t.items():
            self.stages[k].append(v)

    def fail(self, e: BaseException) -> None:
        kind = type(e).__name__
        if isinstance(e, PlanningError):
            kind += f":{e.error.code}"
        self.errors[kind] += 1


def _pct(xs: list[float], q: float) -> float | None:
    return round(percentile(xs, q), 3) if xs else None


class _Progress:
    def __init__(self, total: int | None, duration: float, quiet: bool) -> None:
        self.quiet, self.total, self.duration = quiet, total, duration
        self.bar: Any = None
        self.last = 0
        self.t_print = 0.0
        if quiet:
            return
        try:
            from tqdm import tqdm  # noqa: PLC0415 - optional
        except ImportError:
            return
        self.bar = tqdm(total=total, unit="req", desc="loadtest", file=sys.stderr, dynamic_ncols=True)

    def update(self, st: _Stats, elapsed: float) -> None:
        if self.quiet:
            return
        n = st.done
        if self.bar is not None:
            self.bar.update(n - self.last)
            self.bar.set_postfix(err=sum(st.errors.values()), rps=f"{len(st.latencies_ms) / max(elapsed, 1e-9):.1f}")
        elif elapsed - self.t_print >= 1.0:
            self.t_print = elapsed
            of = f"/{self.total}" if self.total else ""
            print(
                f"[{elapsed:6.1f}s/{self.duration:.1f}s] {n}{of} requests, {sum(st.errors.values())} errors",
                file=sys.stderr,
                flush=True,
            )
        self.last = n

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


async def _run(
    url: str,
    binary: bool,
    clients: int,
    duration_s: float,
    requests: int | None,
    frames: list[PlanRequest],
    deadline_s: float,
    warmup: int,
    quiet: bool,
) -> tuple[_Stats, float]:
    st = _Stats()
    async with AsyncGraspClient(url, binary=binary, timeout_s=deadline_s) as gc:
        for i in range(warmup):  # connections, discovery, planner caches; not counted
            try:
                await gc.plan_request(dataclasses.replace(frames[i % len(frames)], request_id=f"warmup-{i}"))
            except GraspError:
                pass
        counter = iter(range(requests if requests is not None else MAX_REQUESTS))
        t0 = time.perf_counter()
        stop_at = t0 + duration_s
        prog = _Progress(requests, duration_s, quiet)

        async def worker(w: int) -> None:
            for i in counter:
                if time.perf_counter() >= stop_at:
                    return
                req = dataclasses.replace(frames[i % len(frames)], request_id=f"lt-{w}-{i}")
                t = time.perf_counter()
                try:
                    resp = await gc.plan_request(req, deadline_s=deadline_s)
                except GraspError as e:
                    st.fail(e)
                else:
                    st.ok(resp, (time.perf_counter() - t) * 1e3)
                if time.perf_counter() - t > deadline_s + 0.25:
                    st.overruns += 1

        tasks = [asyncio.create_task(worker(w)) for w in range(clients)]
        while not all(t.done() for t in tasks):
            await asyncio.sleep(0.1)
            prog.update(st, time.perf_counter() - t0)
        elapsed = time.perf_counter() - t0
        prog.update(st, elapsed)
        prog.close()
        for t in tasks:
            t.result()  # surface bugs in the tool itself
    return st, elapsed


def run_load(
    transport: str = "zenoh",
    *,
    clients: int = 1,
    duration_s: float | None = None,
    requests: int | None = None,
    frames: str = "synthetic",
    service: str | None = None,
    deadline_s: float = 5.0,
    binary: bool = True,
    allow_remote: bool = False,
    warmup: int = 2,
    size: tuple[int, int] = (640, 480),
    use_background: bool = True,
    max_duration_s: float = 300.0,
    quiet: bool = True,
) -> dict[str, Any]:
    """Run a bounded load test and return its report.

    Returns
    -------
    dict
        ``transport``, ``encoding``, ``service``, ``clients``, ``frames``,
        ``frame_size``; ``requests`` (answered or failed, warm-up excluded),
        ``ok``, ``errors`` and ``errors_by_kind``; ``duration_s`` and
        ``throughput_rps`` (successful answers per second); ``latency_ms``
        {p50, p95, p99, mean, max} over successful calls; ``plan_ms_p50`` (the
        service's own ``timings_ms["plan"]``, else ``"total"``),
        ``overhead_ms_p50`` (per-call latency minus that plan time),
        ``stages_ms_p50``; ``replicas`` (answers per ``replica_id``),
        ``viable_rate``, ``deadline_s`` and ``deadline_overruns``.
    """
    if transport not in ("zenoh", "http"):
        raise SystemExit(f"--transport must be zenoh or http, got {transport!r}")
    if not 1 <= clients <= 256:
        raise SystemExit("--clients must be in 1..256")
    if requests is not None and not 1 <= requests <= MAX_REQUESTS:
        raise SystemExit(f"--requests must be in 1..{MAX_REQUESTS}")
    if duration_s is None:
        duration_s = max_duration_s if requests is not None else 10.0
    if not 0 < duration_s <= MAX_DURATION_S:
        raise SystemExit(f"--duration must be in (0, {MAX_DURATION_S:.0f}] s")
    if not 0 < deadline_s <= 600:
        raise SystemExit("--deadline-s must be in (0, 600]")
    service = service or (DEFAULT_ZENOH if transport == "zenoh" else DEFAULT_HTTP)
    if transport == "http" and not service.startswith(("http://", "https://")):
        service = "http://" + service
    bad = [h for h in _hosts(transport, service) if not is_loopback(h)]
    if bad and not allow_remote:
        raise SystemExit(f"refusing non-loopback address(es) {bad}; pass --allow-remote if you mean it")
    url = service if transport == "http" else ("zenoh://" + service.removeprefix("zenoh://"))
    reqs = load_frames(frames, size, use_background)
    st, elapsed = asyncio.run(_run(url, binary, clients, duration_s, requests, reqs, deadline_s, warmup, quiet))
    lat = st.latencies_ms
    return {
        "transport": transport,
        "encoding": "binary" if binary else "json",
        "service": service,
        "clients": clients,
        "frames": frames,
        "frame_size": [reqs[0].intrinsics.width, reqs[0].intrinsics.height],
        "requests": st.done,
        "ok": len(lat),
        "errors": sum(st.errors.values()),
        "errors_by_kind": dict(st.errors),
        "duration_s": round(elapsed, 3),
        "throughput_rps": round(len(lat) / elapsed, 3) if elapsed > 0 else 0.0,
        "latency_ms": {
            "p50": _pct(lat, 50),
            "p95": _pct(lat, 95),
            "p99": _pct(lat, 99),
            "mean": round(float(np.mean(lat)), 3) if lat else None,
            "max": round(max(lat), 3) if lat else None,
        },
        "plan_ms_p50": _pct(st.plan_ms, 50),
        "overhead_ms_p50": _pct(st.overhead_ms, 50),
        "stages_ms_p50": {k: _pct(v, 50) for k, v in sorted(st.stages.items())},
        "replicas": dict(sorted(st.replicas.items())),
        "viable_rate": round(st.viable / len(lat), 4) if lat else None,
        "deadline_s": deadline_s,
        "deadline_overruns": st.overruns,
    }


def _size(s: str) -> tuple[int, int]:
    try:
        w, h = (int(x) for x in s.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError("--size is WxH, e.g. 640x480") from None
    if not (8 <= w <= 4096 and 8 <= h <= 4096):
        raise argparse.ArgumentTypeError("--size sides must be in 8..4096")
    return w, h


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="grasp-loadtest",
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("--transport", choices=["zenoh", "http"], default="zenoh")
    ap.add_argument("--clients", type=int, default=1, help="concurrent requests in flight (default 1)")
    ap.add_argument(
        "--duration", type=float, default=None, help="seconds to run (default 10, or the cap with --requests)"
    )
    ap.add_argument("--requests", type=int, default=None, help="stop after this many requests")
    ap.add_argument("--max-duration", type=float, default=300.0, help="time cap when only --requests is given")
    ap.add_argument("--frames", default="synthetic", help="'synthetic' or a directory of .npz frames")
    ap.add_argument("--size", type=_size, default=(640, 480), help="synthetic frame size WxH (default 640x480)")
    ap.add_argument("--no-background", action="store_true", help="do not send the background frames")
    ap.add_argument(
        "--service",
        default=None,
        help=f"zenoh endpoint(s) (comma list, default {DEFAULT_ZENOH}) or HTTP URL (default {DEFAULT_HTTP})",
    )
    ap.add_argument("--deadline-s", type=float, default=5.0, help="per-call deadline (default 5)")
    ap.add_argument("--encoding", choices=["binary", "json"], default="binary")
    ap.add_argument("--warmup", type=int, default=2, help="uncounted requests first (default 2)")
    ap.add_argument("--allow-remote", action="store_true", help="allow non-loopback service addresses")
    ap.add_argument("--json", dest="json_out", default=None, help="write the report here")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    a = ap.parse_args(argv)
    report = run_load(
        a.transport,
        clients=a.clients,
        duration_s=a.duration,
        requests=a.requests,
        frames=a.frames,
        service=a.service,
        deadline_s=a.deadline_s,
        binary=a.encoding == "binary",
        allow_remote=a.allow_remote,
        warmup=max(0, a.warmup),
        size=a.size,
        use_background=not a.no_background,
        max_duration_s=a.max_duration,
        quiet=a.quiet,
    )
    lat = report["latency_ms"]
    print(
        f"{report['transport']}/{report['encoding']}: {report['ok']}/{report['requests']} ok in "
        f"{report['duration_s']} s, {report['throughput_rps']} req/s; latency p50 {lat['p50']} p95 {lat['p95']} "
        f"p99 {lat['p99']} ms; plan p50 {report['plan_ms_p50']} ms; overhead p50 {report['overhead_ms_p50']} ms; "
        f"errors {report['errors_by_kind'] or 0}; replicas {report['replicas']}"
    )
    if a.json_out:
        out = Path(a.json_out)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(report, indent=2, allow_nan=False) + "\n")
    return 0 if report["ok"] > 0 else 1


if __name__ == "__main__":
    sys.exit(main())
