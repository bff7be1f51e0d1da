"""Prometheus metrics of one service process (its own registry, so tests can run several).

* ``grasp_requests_total{transport, outcome}``: outcome is ``ok`` or the ErrorInfo code.
* ``grasp_request_seconds{transport}``: time from receipt to the reply being handed back.
* ``grasp_stage_seconds{stage}``: the worker's stages (queue, decode, plan, encode) and the
  planner's own stages, from the worker's reply (``WorkerReply.timings_ms``).
* ``grasp_worker_restarts_total``, ``grasp_worker_timeouts_total``: counters (since start).
* ``grasp_in_flight``, ``grasp_ready``: gauges.
"""

from __future__ import annotations

from prometheus_client import CollectorRegistry, Counter, Gauge, Histogram, generate_latest
from prometheus_client.exposition import CONTENT_TYPE_LATEST

__all__ = ["Metrics", "CONTENT_TYPE_LATEST"]

_BUCKETS = (0.0005, 0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 30.0)
_MAX_STAGES = 32  # a bound on label cardinality: planner stage names come from code, not clients


class Metrics:
    """The replica's counters, histograms and gauges in a registry of their own; :meth:`render` exposes them."""

    def __init__(self) -> None:
        self.registry = CollectorRegistry(auto_describe=True)
        r = self.registry
        self.requests = Counter(
            "grasp_requests", "Plan requests by transport and outcome", ("transport", "outcome"), registry=r
        )
        self.latency = Histogram(
            "grasp_request_seconds",
            "Service-side latency of a plan request",
            ("transport",),
            buckets=_BUCKETS,
            registry=r,
        )
        self.stage = Histogram(
            "grasp_stage_seconds", "Per-stage time inside a planner worker", ("stage",), buckets=_BUCKETS, registry=r
        )
        self.in_flight = Gauge("grasp_in_flight", "Plan requests received and not yet answered", registry=r)
        self.restarts = Counter("grasp_worker_restarts", "Planner worker processes restarted after dying", registry=r)
        self.timeouts = Counter(
            "grasp_worker_timeouts", "Plans stopped by the watchdog at request_timeout_s", registry=r
        )
        self._pool_seen = [0, 0]  # the pool's restart and timeout counts already added to the counters
        self.ready = Gauge("grasp_ready", "1 when the replica accepts requests", registry=r)
        self._stages: set[str] = set()

    def observe(self, transport: str, outcome: str, seconds: float, timings_ms: dict[str, float] | None = None) -> None:
        self.requests.labels(transport, outcome).inc()
        self.latency.labels(transport).observe(max(0.0, seconds))
        for stage, ms in (timings_ms or {}).items():
            if stage not in self._stages:
                if len(self._stages) >= _MAX_STAGES:
                    continue
                self._stages.add(stage)
            self.stage.labels(stage).observe(max(0.0, ms) / 1e3)

    def sync_pool(self, restarts: int, timeouts: int) -> None:
        """Add what the worker pool counted since the last call (its counts only grow)."""
        for counter, i, now in ((self.restarts, 0, restarts), (self.timeouts, 1, timeouts)):
            if now > self._pool_seen[i]:
                counter.inc(now - self._pool_seen[i])
                self._pool_seen[i] = now

    def render(self) -> bytes:
        return generate_latest(self.registry)
