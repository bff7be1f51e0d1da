"""A bounded background load made of real SDK clients, with per-call accounting.

Each of ``clients`` threads owns one GraspClient (one zenoh session, client mode through the
router) and sends plans back to back until ``stop()`` or ``max_calls``. Every call is recorded
with its start/end (monotonic seconds), the replica that answered or the exception it raised,
so a test can check "answered or failed explicitly within its deadline" call by call.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

from fuzzygrasp.client import GraspClient, GraspError

from .conftest import make_request


@dataclass(frozen=True)
class Call:
    start_s: float
    end_s: float
    replica_id: str | None  # None when it failed
    error: str | None  # exception class name and message when it failed

    @property
    def elapsed_s(self) -> float:
        return self.end_s - self.start_s


class Load:
    def __init__(self, url: str, clients: int = 3, deadline_s: float = 3.0, max_calls: int = 5000) -> None:
        self.url = url
        self.n = clients
        self.deadline_s = deadline_s
        self.max_calls = max_calls
        self.calls: list[Call] = []
        self.unexpected: list[BaseException] = []
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._threads = [threading.Thread(target=self._run, args=(i,), daemon=True) for i in range(clients)]

    def __enter__(self) -> Load:
        for t in self._threads:
            t.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def stop(self, join_s: float = 15.0) -> None:
        self._stop.set()
        for t in self._threads:
            t.join(join_s)

    def _run(self, i: int) -> None:
        req = make_request(self.deadline_s, seed=i)
        try:
            with GraspClient(self.url, timeout_s=self.deadline_s) as c:
                while not self._stop.is_set() and len(self.calls) < self.max_calls:
                    t0 = time.monotonic()
                    try:
                        resp = c.plan_request(req)
                        call = Call(t0, time.monotonic(), resp.replica_id, None)
                    except GraspError as e:  # explicit, typed failure
                        call = Call(t0, time.monotonic(), None, f"{type(e).__name__}: {e}")
                    with self._lock:
                        self.calls.append(call)
        except BaseException as e:  # anything untyped is a test failure
            self.unexpected.append(e)

    def wait_for(self, n_calls: int, timeout_s: float) -> None:
        end = time.monotonic() + timeout_s
        while len(self.calls) < n_calls and time.monotonic() < end:
            time.sleep(0.05)

    def answered_by(self, since_s: float = 0.0) -> dict[str, int]:
        out: dict[str, int] = {}
        for c in list(self.calls):
            if c.replica_id and c.start_s >= since_s:
                out[c.replica_id] = out.get(c.replica_id, 0) + 1
        return out
