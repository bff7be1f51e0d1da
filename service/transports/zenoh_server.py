"""The Zenoh side of a replica: queryables and liveliness tokens, in the I/O process and in the workers.

Keys:

* ``grasp/v1/plan`` -- any replica may answer (Zenoh picks one); I/O process.
* ``grasp/v1/replica/<replica_id>/plan`` -- this replica only; I/O process
  -> the worker pool's central queue (:class:`ZenohServer`).
* ``grasp/v1/replica/<replica_id>/w<i>/plan`` -- planner worker ``i`` itself
  (``--zenoh-direct``, the default; :class:`WorkerZenoh`, in the worker
  process): no hop through the I/O process.
* ``grasp/v1/alive/<replica_id>`` -- the replica's liveliness token, and
  ``grasp/v1/alive/<replica_id>/w<i>`` each worker's; withdrawn first thing
  on shutdown so clients stop choosing them. ``grasp/v1/alive/*`` (what older
  clients subscribe to) sees only replicas.

The query payload is the encoded request; its content type is the query's
encoding (or, if that is the default ``zenoh/bytes``, the attachment as a
string; neither -> the binary magic is sniffed). Replies: ``reply`` with the
encoded PlanResponse (encoding = its content type) or ``reply_err`` with the
encoded ErrorInfo (JSON, encoding ``application/json``).

Where the time went (eclipse-zenoh 1.10.2, 2-core host shared with other
jobs, load ~1.5; 4.3 MB request = rgb8 + 32FC1 + background, 1.5 MB = rgb8 +
16UC1; per-hop time stamps, medians):

* through the I/O process (before ``--zenoh-direct``): client ``get`` with
  the bytes 1.5 / 0.6 ms (``ZBytes`` copy, zenoh's SHM copy), delivery to
  the callback 0.25, ``to_bytes`` 0.6-0.9 / 0.3, copy into the worker's slot
  + pipe 0.66 / 0.30, worker wake-up 0.08, decode + checks 0.5-0.6, encode
  0.2, reply over the pipe 0.23-0.31, ``query.reply`` to the client 0.35-0.43:
  overhead 3.4-5.4 ms (4.3 MB), 2.6-3.6 ms (1.5 MB).
* a bare zenoh echo (no planning, reply right after ``to_bytes``) costs
  1.6-2.3 ms (4.3 MB) and 1.0-1.4 ms (1.5 MB) round trip: the floor for any
  design that moves the bytes through zenoh with this binding (``ZBytes`` has
  no buffer protocol, so the receiver must copy; ``ZShm`` neither).
* the worker's own key removes the slot copy, the pipe both ways and the
  I/O process's GIL (-0.7 to -1.0 ms); a shared-memory reference from a
  same-host SDK (:class:`ShmRefReader`) removes the frame's zenoh transfer
  and the ``to_bytes`` copy as well: the query is ~100 bytes, the worker
  decodes straight from the mapped segment. Left: the SDK's copy into its
  segment 0.1-0.35, ``get`` 0.11, delivery + hand-off to the executor
  thread 0.25, map 0.07, decode + checks 0.35-0.6, encode 0.15-0.2, reply
  0.3 ms.
* after a long plan (a 640×480 frame without background plans ~19 ms, with
  one ~3 ms) every hop is slower, ~1.2 ms in all on this 2-vCPU VM: code and
  data are cold and the vCPU runs slower for a while after ~20 ms of anything
  else, even of a busy loop (a bare zenoh echo: 0.2-0.5 ms back to back,
  0.8-1.3 ms 19 ms apart). Not GC, not the response size (one grasp, ~1.1 KB),
  not release(). What helps is doing less: the worker's "busy" notice goes
  from its planning thread, not zenoh's (see :class:`WorkerZenoh`), the SDK
  waits on zenoh's channel instead of a callback + Event, and the codec and
  the 16UC1 conversion do less work (Kinect frame through the SDK, side by
  side: 2.62 -> 2.08 ms).
* Zenoh knobs tried: ``express`` on the query and the reply (no gain, ~0.05 ms
  worse), one tokio thread per runtime (no gain); ``transport/shared_memory``
  on (default) halves the transfer against TCP (4.3 MB: ~5.4 ms overhead
  without); ``lowlatency``
  mode drops messages larger than a batch (unusable for frames); QoS off
  made no difference beyond noise. The config is left at zenoh's defaults
  apart from mode, endpoints and scouting.

In the I/O process the Zenoh callback only copies the payload and hands it
to the worker pool; the reply is sent from the pool's completion (a reader
thread), so a slow plan never blocks the delivery of other queries.
Configuration: the mode and endpoints come from :class:`Settings`;
multicast scouting is off unless asked for; a ``--zenoh-config`` json5 file
is the starting point when given (the workers' sessions too, see
:func:`worker_config`).
"""

from __future__ import annotations

import json
import logging
import threading
import time
from concurrent.futures import Future
from typing import Any, Callable

import zenoh

from fuzzygrasp.client.schema import (
    CONTENT_TYPE_BINARY,
    CONTENT_TYPE_JSON,
    REQUEST_MEDIA_TYPES,
    SHM_REF_CONTENT_TYPE,
    SHM_REF_NAME_RE,
    ErrorInfo,
    encode_error,
    media_type,
)

from fuzzygrasp.service.runtime.log import log_event
from fuzzygrasp.service.runtime.metrics import Metrics
from fuzzygrasp.service.runtime.settings import Settings
from fuzzygrasp.service.runtime.pool import JobTimeout, PoolUnavailable, WorkerPool, WorkerReply

__all__ = ["ZenohServer", "build_config", "PLAN_KEY", "replica_key", "alive_key"]

log = logging.getLogger("service.zenoh")

PLAN_KEY = "grasp/v1/plan"


def _dispose(x: Any, method: str) -> None:
    """``x.<method>()`` if there is an ``x`` (undeclare a token or queryable, close a session, drop a
    query), ignoring errors: the session may already be gone. Returns None, to clear the attribute."""
    if x is not None:
        try:
            getattr(x, method)()
        except Exception:
            pass
    return None


def _answer(query: Any, key: str, ok: bool, body: bytes, content_type: str, request_id: str = "") -> None:
    """Reply (``ok``: the encoded response; else ``reply_err`` with the error body), then drop the query.

    Never raises (a client that went away is logged, not an error of ours).
    """
    try:
        if ok:
            query.reply(key, body, encoding=content_type)
        else:
            query.reply_err(body, encoding=CONTENT_TYPE_JSON)
    except Exception as exc:
        log_event(log, logging.WARNING, "zenoh reply failed", request_id=request_id, error=repr(exc))
    finally:
        _dispose(query, "drop")


def _check_query(query: Any, max_bytes: int, accepted: tuple[str, ...] = REQUEST_MEDIA_TYPES) -> tuple[ErrorInfo | None, str]:
    """(why to refuse ``query`` before reading its body -- no payload, over ``max_bytes``, a media type
    not in ``accepted`` -- or None; its content type, "" when it states none)."""
    payload = query.payload
    if payload is None:
        return ErrorInfo("bad_request", "the query has no payload; send an encoded PlanRequest", "body"), ""
    n = len(payload)
    if n > max_bytes:
        return ErrorInfo("too_large", f"request is {n} bytes; the limit is {max_bytes}", "body"), ""
    ct = _content_type(query) or ""
    mt = media_type(ct) if ct else None
    if mt is not None and mt not in accepted:
        return ErrorInfo("bad_request", f"unsupported content type; use {CONTENT_TYPE_BINARY} or "
                                        f"{CONTENT_TYPE_JSON}", "content_type"), ct
    return None, ct


def _reply_err(query: Any, info: ErrorInfo) -> None:
    """``reply_err`` with the error body, then drop the query; never raises."""
    _answer(query, "", False, encode_error(info), CONTENT_TYPE_JSON)


def replica_key(replica_id: str) -> str:
    return f"grasp/v1/replica/{replica_id}/plan"


def alive_key(replica_id: str) -> str:
    return f"grasp/v1/alive/{replica_id}"


def build_config(settings: Settings) -> zenoh.Config:
    """The session config: the config file (if any), then mode/endpoints/scouting from settings."""
    conf = zenoh.Config.from_file(settings.zenoh_config) if settings.zenoh_config else zenoh.Config()
    mode = settings.effective_zenoh_mode
    if mode is not None:
        conf.insert_json5("mode", json.dumps(mode))
    listen = settings.effective_zenoh_listen
    if listen is not None:
        conf.insert_json5("listen/endpoints", json.dumps(list(listen)))
    if settings.zenoh_connect:
        conf.insert_json5("connect/endpoints", json.dumps(list(settings.zenoh_connect)))
    conf.insert_json5("scouting/multicast/enabled", json.dumps(bool(settings.zenoh_multicast)))
    return conf


def _content_type(query: zenoh.Query) -> str | None:
    enc = query.encoding
    ct = str(enc) if enc is not None else ""
    if ct and not ct.startswith("zenoh/"):
        return ct
    att = query.attachment
    if att is not None:
        try:
            s = att.to_string().strip()
        except Exception:
            s = ""
        if s:
            return s
    return None


def _direct(fn: Callable[[zenoh.Query], None]) -> Any:
    """Run ``fn`` on zenoh's own thread (no hand-off to a Python thread); fall back where unsupported.

    ``indirect=False`` is marked unstable in eclipse-zenoh 1.x; without it a
    plain function gets a Python thread fed through a channel.
    """
    try:
        return zenoh.handlers.Callback(fn, None, indirect=False)
    except (TypeError, AttributeError):  # pragma: no cover - older/newer eclipse-zenoh
        return fn


class ZenohServer:
    """Serve plan queries of one replica over Zenoh (see the module docstring)."""

    def __init__(self, settings: Settings, pool: WorkerPool, metrics: Metrics, is_closing: Callable[[], bool]) -> None:
        self.settings = settings
        self.pool = pool
        self.metrics = metrics
        self.is_closing = is_closing
        self.session: zenoh.Session | None = None
        self._queryables: list[Any] = []
        self._token: Any = None
        self._lock = threading.Lock()
        self._in_flight = 0
        self._idle = threading.Condition(self._lock)

    # ---------------------------------------------------------------- life
    def start(self) -> None:
        self.session = zenoh.open(build_config(self.settings))
        rid = self.settings.replica_id
        for key in (PLAN_KEY, replica_key(rid)):
            self._queryables.append(self.session.declare_queryable(key, self._make_callback(key), complete=False))
        self._token = self.session.liveliness().declare_token(alive_key(rid))

    def withdraw(self) -> None:
        """Stop advertising this replica (liveliness token first, then the shared key)."""
        self._token = _dispose(self._token, "undeclare")

    def wait_idle(self, timeout: float) -> bool:
        end = time.monotonic() + timeout
        with self._lock:
            while self._in_flight:
                left = end - time.monotonic()
                if left <= 0:
                    return False
                self._idle.wait(min(left, 0.1))
        return True

    def close(self) -> None:
        self.withdraw()
        for q in self._queryables:
            _dispose(q, "undeclare")
        self._queryables.clear()
        self.session = _dispose(self.session, "close")

    # ------------------------------------------------------------- queries
    def _make_callback(self, key: str) -> Callable[[zenoh.Query], None]:
        def on_query(query: zenoh.Query) -> None:
            try:
                self._on_query(key, query)
            except Exception:  # a callback must never raise into zenoh
                log.exception("zenoh query handling failed")
                _reply_err(query, ErrorInfo("internal", "internal error receiving the query; the service logged it"))

        return on_query

    def _on_query(self, key: str, query: zenoh.Query) -> None:
        t0 = time.perf_counter()
        with self._lock:
            self._in_flight += 1
        self.metrics.in_flight.inc()

        def finish(outcome: str, timings: dict[str, float] | None = None, request_id: str = "") -> None:
            dt = time.perf_counter() - t0
            self.metrics.observe("zenoh", outcome, dt, timings)
            self.metrics.in_flight.dec()
            level = logging.INFO if outcome == "ok" else logging.WARNING
            log_event(log, level, "plan", transport="zenoh", request_id=request_id, outcome=outcome, ms=round(dt * 1e3, 3), key=key)
            with self._lock:
                self._in_flight -= 1
                self._idle.notify_all()

        def refuse(info: ErrorInfo) -> None:
            _reply_err(query, info)
            finish(info.code)

        if self.is_closing():
            return refuse(ErrorInfo("unavailable", "replica is shutting down; retry on another replica"))
        refusal, ct = _check_query(query, self.settings.max_body_bytes)
        if refusal is not None:
            return refuse(refusal)
        try:
            fut = self.pool.submit(query.payload.to_bytes(), ct, None)
        except PoolUnavailable as exc:
            return refuse(ErrorInfo("unavailable", exc.reason))

        def done(f: Future) -> None:
            exc = f.exception()
            if exc is not None:
                if isinstance(exc, PoolUnavailable):
                    code, msg = "unavailable", exc.reason
                elif isinstance(exc, JobTimeout):
                    code, msg = "deadline_exceeded", str(exc)
                else:
                    code, msg = "internal", "a planner worker failed on this request; retry"
                _reply_err(query, ErrorInfo(code, msg))
                finish(code)
                return
            r: WorkerReply = f.result()
            _answer(query, key, r.ok, r.body, r.content_type, r.request_id)
            finish(r.code, r.timings_ms, r.request_id)

        fut.add_done_callback(done)


# ---------------------------------------------------------------------------
# The direct path: inside a planner worker process (see WorkerZenoh).

def worker_key(replica_id: str, index: int) -> str:
    return f"grasp/v1/replica/{replica_id}/w{index}/plan"


def worker_alive_key(replica_id: str, index: int) -> str:
    return f"grasp/v1/alive/{replica_id}/w{index}"


def _port_zero(ep: str) -> str | None:
    """``tcp/HOST:PORT`` -> ``tcp/HOST:0`` (a worker listens next to the replica, on a free port)."""
    proto, _, addr = ep.partition("/")
    host, sep, _port = addr.rpartition(":")
    if proto != "tcp" or not sep:
        return None
    return f"tcp/{host}:0"


def _endpoints(conf: zenoh.Config, path: str, mode: str) -> list[str]:
    """A config's endpoint list (zenoh also allows a per-mode object ``{router: [...], peer: [...]}``)."""
    v = json.loads(conf.get_json(path))
    if isinstance(v, dict):
        v = v.get(mode, [])
    return [e for e in v if isinstance(e, str)] if isinstance(v, list) else []


def worker_config(settings: Settings) -> zenoh.Config:
    """A worker's session: the replica's config (flags or ``--zenoh-config``), with its own listen port.

    Client mode (e.g. behind a router): the same router(s), no listener.
    Peer mode: listen on port 0 of each of the replica's TCP listen hosts (so
    a client can connect to the worker directly: zenoh's gossip tells it the
    worker's locator through the replica) and connect to the replica's own
    listen endpoints (0.0.0.0/[::] read as loopback) on top of its connect
    list. A ``router``-mode config makes the worker a peer of that router.
    """
    conf = build_config(settings)
    mode = json.loads(conf.get_json("mode")) or "peer"
    if mode == "client":
        conf.insert_json5("listen/endpoints", "[]")
        return conf
    listen = _endpoints(conf, "listen/endpoints", mode)
    connect = _endpoints(conf, "connect/endpoints", mode)
    conf.insert_json5("mode", '"peer"')
    own = list(dict.fromkeys(p for p in (_port_zero(ep) for ep in listen) if p)) or ["tcp/127.0.0.1:0"]
    conf.insert_json5("listen/endpoints", json.dumps(own))
    local = [ep.replace("/0.0.0.0:", "/127.0.0.1:").replace("/[::]:", "/[::1]:") for ep in listen if _port_zero(ep)]
    conf.insert_json5("connect/endpoints", json.dumps(list(dict.fromkeys(local + connect))))
    return conf


class ShmRefError(ValueError):
    """A shared-memory reference that cannot be read (message says why)."""


class ShmRefReader:
    """Read a request that a same-host SDK left in a POSIX shared-memory segment (see :mod:`client._zenoh`).

    The query's payload is then a small JSON reference ``{"name", "offset",
    "length", "content_type"}`` and its encoding ``application/x-grasp-shmref-v1``;
    the worker maps ``/dev/shm/<name>`` read-only and decodes straight from
    the mapping -- no zenoh transfer of the frame, no ``to_bytes`` copy. Same
    host only. Decided here (hardening, ``docs/decisions.md``):

    * The name must match ``grasp-[A-Za-z0-9_.-]+`` (no path). The file is
      opened relative to the shm directory with ``O_NOFOLLOW | O_NONBLOCK``
      (no symlink is followed, a FIFO cannot block the worker), and the open
      descriptor must be a regular file owned by this service's user with a
      single link (no hard link to another file), as large as the reference
      says. Anything else is a typed ``bad_request`` with ``field="shm"``
      (the SDK then sends the bytes); no message names the file or repeats
      a byte of it.
    * Mappings are cached (``cache`` segments, the SDK reuses a few), keyed by
      name and checked against the open file's device, inode and size on every
      request, so a re-created segment is re-mapped. Pages stay mapped between
      requests: a fresh mapping costs a page fault per 4 KiB on first read.
    * Mapped read-only (``PROT_READ``) with ``os.open``/``mmap``:
      ``multiprocessing.shared_memory`` would register the client's segment
      with this service's resource tracker, which unlinks it at exit.
    * The client owns the segment and must not rewrite it until it has the
      reply; if it does anyway, the decoder's checks still hold (garbage in is
      a typed error, never a crash). Only a process of the service's own user
      can own such a segment, and such a process could stop the worker anyway.
    """

    def __init__(self, cache: int = 8, shm_dir: str = "/dev/shm") -> None:
        self.cache = cache
        self.shm_dir = shm_dir
        self._dir_fd: int | None = None
        self._maps: dict[str, tuple[Any, tuple[int, int, int]]] = {}  # name -> (mmap, (dev, ino, size)), oldest first

    def close(self) -> None:
        self._maps.clear()
        if self._dir_fd is not None:
            import os

            os.close(self._dir_fd)
            self._dir_fd = None

    def _open(self, name: str) -> int:
        import errno
        import os

        if self._dir_fd is None:
            try:
                self._dir_fd = os.open(self.shm_dir, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
            except OSError:
                raise ShmRefError("this host has no shared-memory directory") from None
        try:
            return os.open(name, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC, dir_fd=self._dir_fd)
        except FileNotFoundError:
            raise ShmRefError("no such segment on this host (is the client on another machine?)") from None
        except OSError as e:
            if e.errno == errno.ELOOP:
                raise ShmRefError("the segment is a symbolic link; only plain segments are read") from None
            raise ShmRefError("the segment cannot be opened") from None

    def view(self, ref_bytes: bytes, max_bytes: int) -> tuple[memoryview, str]:
        import mmap
        import os
        import stat

        try:
            ref = json.loads(ref_bytes)
            name, off, n, ct = ref["name"], ref["offset"], ref["length"], ref.get("content_type", CONTENT_TYPE_BINARY)
        except (ValueError, TypeError, KeyError) as e:
            raise ShmRefError(f"not a JSON object with name/offset/length ({type(e).__name__})") from None
        if not isinstance(name, str) or not SHM_REF_NAME_RE.match(name):
            raise ShmRefError("the segment name must match grasp-[A-Za-z0-9_.-]+")
        if not all(isinstance(x, int) and not isinstance(x, bool) and x >= 0 for x in (off, n)):
            raise ShmRefError("offset and length must be integers >= 0")
        if not isinstance(ct, str) or media_type(ct) not in (CONTENT_TYPE_BINARY, CONTENT_TYPE_JSON):
            raise ShmRefError(f"content_type must be {CONTENT_TYPE_BINARY} or {CONTENT_TYPE_JSON}")
        if n > max_bytes:
            raise ShmRefError(f"length {n} is over the limit of {max_bytes} bytes")
        fd = self._open(name)
        try:
            st = os.fstat(fd)
            if not stat.S_ISREG(st.st_mode):
                raise ShmRefError("the segment is not a regular file")
            if st.st_uid != os.geteuid():
                # only a segment of this service's own user: another user's client could shrink its segment
                # while the worker reads it (SIGBUS), or point at a file it may not read itself
                raise ShmRefError("the segment belongs to another user; send the bytes")
            if st.st_nlink != 1:
                raise ShmRefError("the segment has other links; only plain segments are read")
            if st.st_size <= 0:
                raise ShmRefError("the segment is empty")
            if off + n > st.st_size:
                raise ShmRefError(f"offset {off} + length {n} is past the end of the segment ({st.st_size} bytes)")
            key = (st.st_dev, st.st_ino, st.st_size)
            hit = self._maps.get(name)
            if hit is None or hit[1] != key:
                try:
                    mm = mmap.mmap(fd, st.st_size, prot=mmap.PROT_READ)
                except (OSError, ValueError):
                    raise ShmRefError("the segment cannot be mapped") from None
                self._maps.pop(name, None)
                while len(self._maps) >= self.cache:  # drop the oldest; views still alive keep it mapped
                    self._maps.pop(next(iter(self._maps)))
                hit = self._maps[name] = (mm, key)
        finally:
            os.close(fd)
        return memoryview(hit[0])[off:off + n], ct


class WorkerZenoh:
    """One planner worker's own Zenoh queryable (``--zenoh-direct``), run inside the worker process.

    * Key ``grasp/v1/replica/<id>/w<i>/plan`` (``complete``), liveliness
      token ``grasp/v1/alive/<id>/w<i>``. Only this worker matches its key,
      so zenoh routing never has to choose between workers: the client does
      (the SDK picks a worker it has nothing in flight on, see
      :mod:`client._zenoh`). The replica's shared and per-replica keys stay
      on the I/O process (the pool's central queue): old clients, ``z_get``
      and the SDK's fall-back use them.
    * One job at a time per worker, shared with the pool (``gate``): a query
      that finds the worker busy (with another client's query or a pool job)
      is answered at once, on zenoh's thread, with ``reply_err``
      ``unavailable`` and ``field="worker"``; the SDK then sends it to the
      replica key, which queues it centrally. A slow request therefore never
      holds up another one behind it on this worker.
    * Planning runs on this object's executor thread, never on zenoh's.
    * ``send`` reports to the I/O process: ``("dbusy", t0, seq)`` when a
      query is taken, ``("ddone", seq, code, seconds, timings_ms, request_id)``
      once it is answered (metrics, the pool's idle list, the watchdog). Both
      are sent off the reply's path by the executor thread: "dbusy" as it
      takes the query (sent from zenoh's thread, its pipe write held up the
      executor), "ddone" right after the reply (before it, 0.2-0.3 ms of the
      round trip). The gate opens before the reply. Holding "ddone" back to
      ride on the next query's "dbusy" saved ~0.1 ms of the round trip but
      starved the pool's queue: under a steady stream of direct queries the
      pool never saw the worker idle, and with one worker and four clients a
      queued request waited up to 1.5 s (p99 0.95 s; 0.11 s with "ddone"
      sent at once). Not done.
    * A query still planning after ``timeout_s`` is answered
      ``deadline_exceeded`` and the process exits (code 70): the pool
      restarts it, as its watchdog does for pool jobs.
    """

    EXIT_TIMEOUT = 70

    def __init__(self, settings: Settings, index: int, gate: Any, send: Callable[[tuple], None],
                 handle: Callable[..., Any], release: Callable[[], None] | None, context: dict[str, Any],
                 timeout_s: float) -> None:
        import queue

        self.settings, self.index, self.gate, self.send = settings, index, gate, send
        self.handle, self.release, self.context, self.timeout_s = handle, release, context, timeout_s
        self.key = worker_key(settings.replica_id, index)
        self.session: zenoh.Session | None = None
        self._queryable: Any = None
        self._token: Any = None
        self._jobs: "queue.SimpleQueue[tuple[Any, float, int] | None]" = queue.SimpleQueue()
        self.shm_refs = ShmRefReader() if settings.zenoh_shm_ref else None
        self._seq = 0  # numbers the direct queries, so the pool can match a late "ddone" to its "dbusy"
        self.closing = False
        self._current: tuple[Any, float] | None = None
        self._stop = threading.Event()

    def start(self) -> None:
        self.session = zenoh.open(worker_config(self.settings))
        threading.Thread(target=self._run, name=f"grasp-direct-{self.index}", daemon=True).start()
        threading.Thread(target=self._watch, name=f"grasp-direct-watch-{self.index}", daemon=True).start()
        self._queryable = self.session.declare_queryable(self.key, _direct(self._on_query), complete=True)
        self._token = self.session.liveliness().declare_token(worker_alive_key(self.settings.replica_id, self.index))

    def withdraw(self) -> None:
        """Shutdown has begun: stop advertising; new queries are refused ``unavailable``."""
        self.closing = True
        self._token = _dispose(self._token, "undeclare")

    def close(self) -> None:
        self.withdraw()
        self._stop.set()
        self._jobs.put(None)
        self._queryable = _dispose(self._queryable, "undeclare")
        self.session = _dispose(self.session, "close")

    # ------------------------------------------------------------ queries
    def _on_query(self, query: Any) -> None:
        """On zenoh's thread: take the query if this worker is idle, else refuse it at once."""
        try:
            if self.closing:
                return _reply_err(query, ErrorInfo("unavailable", "replica is shutting down; retry on another replica"))
            t0 = time.perf_counter()
            with self.gate.lock:
                busy = self.gate.busy
                if not busy:
                    self.gate.busy = True
                    self._seq += 1
                    seq = self._seq
            if busy:
                return _reply_err(query, ErrorInfo(
                    "unavailable", f"planner worker {self.index} is busy; send the request to "
                    f"{replica_key(self.settings.replica_id)} (queued) or to another worker", "worker"))
            self._jobs.put((query, t0, seq))  # the executor reports it (see _run)
        except Exception:  # never raise into zenoh
            log.exception("direct zenoh query handling failed")

    def _run(self) -> None:
        while True:
            item = self._jobs.get()
            if item is None:
                return
            query, t0, seq = item
            self._current = (query, t0)
            # "dbusy" from here rather than from zenoh's thread, whose pipe write held the GIL while this
            # thread woke
            self.send(("dbusy", t0, seq))
            try:
                ok, body, ct, code, timings, rid = self._plan(query)
            except Exception:
                log.exception("direct zenoh query failed")
                info = ErrorInfo("internal", "internal error; the service logged it")
                ok, body, ct, code, timings, rid = False, encode_error(info), CONTENT_TYPE_JSON, info.code, None, ""
            self._current = None
            dt = time.perf_counter() - t0
            # Idle again *before* the reply goes out: the client may send its next
            # request the moment it has this answer, and must not find us "busy".
            # The I/O process hears of it after the reply (off the critical path);
            # ``seq`` tells it which query a late "ddone" belongs to.
            with self.gate.lock:
                self.gate.busy = False
            _answer(query, self.key, ok, body, ct, rid)
            self.send(("ddone", seq, code, dt, timings, rid))
            if self.release is not None:
                self.release()

    def _plan(self, query: Any) -> tuple[bool, bytes, str, str, dict[str, float] | None, str]:
        """(ok, body, content type, code, timings_ms, request_id) for one query; never replies itself."""
        def refuse(info: ErrorInfo) -> tuple[bool, bytes, str, str, None, str]:
            return False, encode_error(info), CONTENT_TYPE_JSON, info.code, None, ""

        refusal, ct = _check_query(query, self.settings.max_body_bytes, REQUEST_MEDIA_TYPES + (SHM_REF_CONTENT_TYPE,))
        if refusal is not None:
            return refuse(refusal)
        payload = query.payload
        if ct and media_type(ct) == SHM_REF_CONTENT_TYPE:
            if self.shm_refs is None:
                return refuse(ErrorInfo("bad_request", "this replica takes no shared-memory references "
                                                       "(--no-zenoh-shm-ref); send the request bytes", "shm"))
            try:
                view, inner = self.shm_refs.view(payload.to_bytes(), self.settings.max_body_bytes)
            except ShmRefError as e:
                return refuse(ErrorInfo("bad_request", f"shared-memory reference: {e}; send the request bytes instead", "shm"))
            r = self.handle(view, inner, None, self.context, 0.0)
        else:
            r = self.handle(payload.to_bytes(), ct, None, self.context, 0.0)
        return r.ok, r.body, r.content_type, r.code, r.timings_ms, r.request_id

    def _watch(self) -> None:
        import os

        while not self._stop.wait(0.1):
            cur = self._current
            if cur is not None and time.perf_counter() - cur[1] > self.timeout_s:
                self.withdraw()
                _reply_err(cur[0], ErrorInfo("deadline_exceeded", f"planning took longer than the service's limit of "
                                                                 f"{self.timeout_s:g} s; the planner was stopped"))
                try:
                    self.send(("dtimeout",))
                    time.sleep(0.3)  # zenoh sends from its own threads: let the reply leave before we exit
                finally:
                    os._exit(self.EXIT_TIMEOUT)
