"""Load test of a running service: ``grasp-loadtest --transport zenoh|http ...``.

::

    grasp-loadtest --transport zenoh --clients 4 --duration 10 --json out/zenoh.json
    grasp-loadtest --transport http --requests 200 --frames synthetic --json out/http.json
    grasp-loadtest --transport zenoh --service tcp/127.0.0.1:7447,tcp/127.0.0.1:7448 --duration 20
    grasp-loadtest --stream --rate 30 --duration 30 --json out/stream.json

Bounded: it stops after ``--requests`` answers or ``--duration`` seconds
(whichever comes first; with ``--requests`` alone the time cap is
``--max-duration``, 300 s), then lets the in-flight requests finish within
their deadline. Loopback only unless ``--allow-remote``. ``--clients N``
asyncio tasks share one AsyncGraspClient, each with one request in flight.
``--stream``: one frame stream (:meth:`AsyncGraspClient.stream`) fed at
``--rate`` Hz for ``--duration`` seconds, its results read as they come
(:func:`run_stream`). Frames: ``synthetic`` (:mod:`fuzzygrasp.client.synthetic`)
or a directory of ``.npz`` files (:func:`load_frames`). The report: :func:`run_load`.
"""

from __future__ import annotations

import argparse
import asyncio
import collections
import dataclasses
import ipaddress
import json
import os
import re
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from fuzzygrasp.client._client import AsyncGraspClient, _with_deadline, build_request
from fuzzygrasp.client.errors import GraspError, PlanningError, Timeout
from fuzzygrasp.client.schema import Intrinsics, PlanRequest, PlanResponse
from fuzzygrasp.client.synthetic import synthetic_scene
from fuzzygrasp.client.testing import percentile

__all__ = ["main", "run_load", "run_stream", "load_frames", "is_loopback"]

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


@dataclasses.dataclass
class _StreamStats:
    latencies_ms: list[float] = dataclasses.field(default_factory=list)
    plan_ms: list[float] = dataclasses.field(default_factory=list)
    held_ms: list[float] = dataclasses.field(default_factory=list)
    planned_at: list[float] = dataclasses.field(default_factory=list)  # seconds into the window of each result
    errors: collections.Counter[str] = dataclasses.field(default_factory=collections.Counter)
    replicas: collections.Counter[str] = dataclasses.field(default_factory=collections.Counter)
    dropped_reported: int = 0
    sent: int = 0
    late_slots: int = 0  # send times skipped because the sender itself fell a period behind
    last_seq: int = -1


async def _stream(
    url: str,
    binary: bool,
    rate_hz: float,
    duration_s: float,
    frames: list[PlanRequest],
    camera: str,
    deadline_s: float,
    warmup: int,
    quiet: bool,
) -> tuple[_StreamStats, float]:
    st = _StreamStats()
    reqs = [_with_deadline(r, deadline_s * 1000.0) for r in frames]
    async with AsyncGraspClient(url, binary=binary, timeout_s=deadline_s) as gc:
        async with gc.stream(camera, reqs[0].intrinsics, deadline_s=deadline_s) as s:
            if not await s.wait_taken(10.0):
                raise SystemExit(f"no replica took the stream {camera!r} within 10 s; is grasp-service running?")
            for i in range(warmup):  # planner caches, the result path; not counted
                s.send_request(reqs[i % len(reqs)])
                try:
                    await s.result()
                except GraspError:
                    pass
            first = s.send_request(reqs[0])  # the measured frames start here
            st.sent, last_sent = 1, first
            t0 = time.perf_counter()
            stop_at = t0 + duration_s
            period = 1.0 / rate_hz

            async def sender() -> None:
                nonlocal last_sent
                slot = 1
                while True:
                    target = t0 + slot * period
                    now = time.perf_counter()
                    if target >= stop_at:
                        return
                    if target > now:
                        await asyncio.sleep(target - now)
                    elif now - target > period:  # a period behind: skip to the current slot, no burst
                        skip = int((now - target) / period)
                        st.late_slots += skip
                        slot += skip
                    last_sent = s.send_request(reqs[slot % len(reqs)])
                    st.sent += 1
                    slot += 1

            async def receiver() -> None:
                t_print = t0
                while True:
                    sending = not send_task.done()
                    try:
                        r = await s.result(timeout_s=deadline_s if sending else min(deadline_s, 1.0))
                    except Timeout:
                        if sending:
                            continue
                        return  # the tail got no answer: those frames count as dropped
                    if r.sequence < first:
                        continue
                    st.dropped_reported += r.dropped
                    st.last_seq = r.sequence
                    if r.ok and r.response is not None:
                        st.latencies_ms.append(r.latency_ms)
                        st.held_ms.append(r.held_ms)
                        st.planned_at.append(time.perf_counter() - t0)
                        st.replicas[r.replica_id or "?"] += 1
                        plan = r.response.timings_ms.get("plan")
                        if plan is not None:
                            st.plan_ms.append(plan)
                    else:
                        st.errors[f"PlanningError:{r.error.code if r.error else 'internal'}"] += 1
                    if not quiet and time.perf_counter() - t_print >= 1.0:
                        t_print = time.perf_counter()
                        print(
                            f"[{t_print - t0:6.1f}s/{duration_s:.1f}s] {st.sent} sent, "
                            f"{len(st.latencies_ms)} planned, {sum(st.errors.values())} errors",
                            file=sys.stderr,
                            flush=True,
                        )
                    if not sending and r.sequence >= last_sent:
                        return

            send_task = asyncio.create_task(sender())
            recv_task = asyncio.create_task(receiver())
            await send_task
            elapsed = time.perf_counter() - t0
            await recv_task
    return st, elapsed


def _worst_second(times: list[float], window_s: float) -> int | None:
    """The fewest of ``times`` (seconds into the window) in any whole second of it (None: shorter than a second)."""
    n = int(window_s)
    if n < 1:
        return None
    counts = [0] * n
    for t in times:
        k = int(t)
        if 0 <= k < n:
            counts[k] += 1
    return min(counts)


def run_stream(
    *,
    rate_hz: float = 30.0,
    duration_s: float = 10.0,
    frames: str = "synthetic",
    service: str | None = None,
    camera: str = "loadtest",
    deadline_s: float = 1.0,
    binary: bool = True,
    allow_remote: bool = False,
    warmup: int = 3,
    size: tuple[int, int] = (640, 480),
    use_background: bool = True,
    quiet: bool = True,
) -> dict[str, Any]:
    """Feed one frame stream at ``rate_hz`` for ``duration_s`` seconds and report what came back.

    Returns
    -------
    dict
        ``rate_hz_sent`` / ``rate_hz_planned`` (frames sent / results with grasps, per second of the
        sending window), ``frames_sent``, ``frames_planned``, ``dropped`` (sent frames that got no
        result: superseded while the planners were busy, or lost), ``errors``, ``latency_ms``
        {p50, p99, mean, max} from each frame's stamp (taken before it is encoded) to its result's
        arrival; also ``worst_second_planned`` (the fewest results in any whole second),
        ``dropped_reported`` (the sum of the results' ``dropped``), ``late_slots`` (send times the
        sender itself missed), ``plan_ms_p50``, ``held_ms_p50``, ``errors_by_kind``, ``replicas``,
        ``frame_size``, ``background`` and ``loadavg`` (1, 5, 15 min, after the run).
    """
    if not 0 < rate_hz <= 1000:
        raise SystemExit("--rate must be in (0, 1000] Hz")
    if not 0 < duration_s <= MAX_DURATION_S:
        raise SystemExit(f"--duration must be in (0, {MAX_DURATION_S:.0f}] s")
    if not 0 < deadline_s <= 600:
        raise SystemExit("--deadline-s must be in (0, 600]")
    service = service or DEFAULT_ZENOH
    bad = [h for h in _hosts("zenoh", service) if not is_loopback(h)]
    if bad and not allow_remote:
        raise SystemExit(f"refusing non-loopback address(es) {bad}; pass --allow-remote if you mean it")
    reqs = load_frames(frames, size, use_background)
    url = "zenoh://" + service.removeprefix("zenoh://")
    st, elapsed = asyncio.run(_stream(url, binary, rate_hz, duration_s, reqs, camera, deadline_s, warmup, quiet))
    lat, planned, errors = st.latencies_ms, len(st.latencies_ms), sum(st.errors.values())
    return {
        "mode": "stream",
        "camera": camera,
        "service": service,
        "encoding": "binary" if binary else "json",
        "frames": frames,
        "frame_size": [reqs[0].intrinsics.width, reqs[0].intrinsics.height],
        "background": reqs[0].background_rgb is not None,
        "duration_s": round(elapsed, 3),
        "rate_hz_target": rate_hz,
        "rate_hz_sent": round(st.sent / elapsed, 3) if elapsed > 0 else 0.0,
        "rate_hz_planned": round(planned / elapsed, 3) if elapsed > 0 else 0.0,
        "frames_sent": st.sent,
        "frames_planned": planned,
        "dropped": st.sent - planned - errors,
        "errors": errors,
        "latency_ms": {
            "p50": _pct(lat, 50),
            "p99": _pct(lat, 99),
            "mean": round(float(np.mean(lat)), 3) if lat else None,
            "max": round(max(lat), 3) if lat else None,
        },
        "worst_second_planned": _worst_second(st.planned_at, elapsed),
        "dropped_reported": st.dropped_reported,
        "late_slots": st.late_slots,
        "plan_ms_p50": _pct(st.plan_ms, 50),
        "held_ms_p50": _pct(st.held_ms, 50),
        "errors_by_kind": dict(st.errors),
        "replicas": dict(sorted(st.replicas.items())),
        "deadline_s": deadline_s,
        "loadavg": [round(x, 2) for x in os.getloadavg()],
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
    ap.add_argument("--stream", action="store_true", help="one frame stream at --rate Hz (zenoh) instead of requests")
    ap.add_argument("--rate", type=float, default=30.0, help="--stream: frames per second sent (default 30)")
    ap.add_argument("--camera", default="loadtest", help="--stream: the stream's camera name (default loadtest)")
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
    ap.add_argument(
        "--deadline-s", type=float, default=None, help="per-call deadline (default 5; --stream: per frame, default 1)"
    )
    ap.add_argument("--encoding", choices=["binary", "json"], default="binary")
    ap.add_argument("--warmup", type=int, default=2, help="uncounted requests first (default 2)")
    ap.add_argument("--allow-remote", action="store_true", help="allow non-loopback service addresses")
    ap.add_argument("--json", dest="json_out", default=None, help="write the report here")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    a = ap.parse_args(argv)
    if a.stream:
        if a.transport != "zenoh":
            ap.error("--stream needs --transport zenoh")
        report = run_stream(
            rate_hz=a.rate,
            duration_s=a.duration if a.duration is not None else 10.0,
            frames=a.frames,
            service=a.service,
            camera=a.camera,
            deadline_s=a.deadline_s if a.deadline_s is not None else 1.0,
            binary=a.encoding == "binary",
            allow_remote=a.allow_remote,
            warmup=max(0, a.warmup),
            size=a.size,
            use_background=not a.no_background,
            quiet=a.quiet,
        )
        lat = report["latency_ms"]
        print(
            f"stream {report['camera']}: sent {report['frames_sent']} ({report['rate_hz_sent']} Hz), planned "
            f"{report['frames_planned']} ({report['rate_hz_planned']} Hz, worst second "
            f"{report['worst_second_planned']}), dropped {report['dropped']}, errors {report['errors_by_kind'] or 0}; "
            f"latency p50 {lat['p50']} p99 {lat['p99']} ms; plan p50 {report['plan_ms_p50']} ms"
        )
        _write(a.json_out, report)
        return 0 if report["frames_planned"] > 0 else 1
    report = run_load(
        a.transport,
        clients=a.clients,
        duration_s=a.duration,
        requests=a.requests,
        frames=a.frames,
        service=a.service,
        deadline_s=a.deadline_s if a.deadline_s is not None else 5.0,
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
    _write(a.json_out, report)
    return 0 if report["ok"] > 0 else 1


def _write(path: str | None, report: dict[str, Any]) -> None:
    if path:
        out = Path(path)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(report, indent=2, allow_nan=False) + "\n")


if __name__ == "__main__":
    sys.exit(main())
