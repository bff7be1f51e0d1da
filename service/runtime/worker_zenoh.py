"""A planner worker's own Zenoh key (``--zenoh-direct``), run inside the worker process.

Decided here: each worker serves ``grasp/v1/replica/<id>/w<i>/plan``
(``complete``, only this worker matches it, so zenoh never chooses between
workers: the client does) and its liveliness token, on a session of its own
that listens next to the replica's. No hop through the I/O process, no slot
copy, no pipe on a request's path. A same-host SDK may send a reference to
a shared-memory segment instead of the bytes (:class:`ShmRefReader`).
"""

from __future__ import annotations

import errno
import json
import logging
import mmap
import os
import stat
import threading
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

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
from fuzzygrasp.service.runtime.protocol import (
    DirectBusy,
    DirectDone,
    DirectTimeout,
    Message,
)
from fuzzygrasp.service.transports.zenoh_common import (
    answer,
    build_config,
    check_query,
    dispose,
    replica_key,
    reply_err,
    worker_alive_key,
    worker_key,
)

if TYPE_CHECKING:
    from fuzzygrasp.service.transports.zenoh_common import ZenohSettings

__all__ = ["ShmRefError", "ShmRefReader", "WorkerZenoh", "worker_config"]

log = logging.getLogger("service.zenoh")

RECEIVERS = 2  # threads reading the worker's query channel: one may plan while another refuses
QUERY_QUEUE = 64  # queries zenoh may queue for them before its thread waits (each is answered at once)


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


def worker_config(settings: ZenohSettings) -> zenoh.Config:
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
      name and checked against the name's device, inode and size on every
      request (an ``lstat``: no link followed, no open), so a re-created
      segment is re-mapped. Pages stay mapped between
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
            os.close(self._dir_fd)
            self._dir_fd = None

    def _open(self, name: str) -> int:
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

    def _mapped(self, name: str, end: int) -> Any:
        """The cached mapping of ``name`` if the name still is that file and passes every check, else None.

        One ``lstat`` (no link followed) instead of open, fstat and close: the
        mapping is of the inode it was made from, so an unchanged (device,
        inode, size) of a single-linked regular file of ours is the same file.
        Anything else goes the long way (:meth:`view`), which says what is wrong.
        """
        hit = self._maps.get(name)
        if hit is None or self._dir_fd is None:
            return None
        try:
            st = os.stat(name, dir_fd=self._dir_fd, follow_symlinks=False)
        except OSError:
            return None
        if (
            (st.st_dev, st.st_ino, st.st_size) != hit[1]
            or not stat.S_ISREG(st.st_mode)
            or st.st_uid != os.geteuid()
            or st.st_nlink != 1
            or end > st.st_size
        ):
            return None
        return hit[0]

    def view(self, ref_bytes: bytes, max_bytes: int) -> tuple[memoryview, str]:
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
        mm = self._mapped(name, off + n)
        if mm is not None:
            return memoryview(mm)[off : off + n], ct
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
        return memoryview(hit[0])[off : off + n], ct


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
      is answered at once, by a receiving thread, with ``reply_err``
      ``unavailable`` and ``field="worker"``; the SDK then sends it to the
      replica key, which queues it centrally. A slow request therefore never
      holds up another one behind it on this worker.
    * Queries arrive through a zenoh channel read by :data:`RECEIVERS`
      threads of this object, never a callback on zenoh's own thread: the
      thread zenoh wakes takes the worker and plans, while another one is
      free to refuse a query at once. No thread hand-off on a request's
      path, and zenoh's threads never take the GIL for a query.
    * ``send`` reports to the pool (metrics, its idle list, the watchdog):
      :class:`DirectBusy` as a receiving thread takes a query, :class:`DirectDone`
      right after its reply, each at once. The gate opens before the reply.
    * A query still planning after ``timeout_s`` is answered
      ``deadline_exceeded`` and the process exits (code 70): the pool
      restarts it, as its watchdog does for pool jobs.
    """

    EXIT_TIMEOUT = 70

    def __init__(
        self,
        settings: ZenohSettings,
        index: int,
        gate: Any,
        send: Callable[[Message], None],
        handle: Callable[..., Any],
        release: Callable[[], None] | None,
        context: dict[str, Any],
        timeout_s: float,
    ) -> None:
        self.settings, self.index, self.gate, self.send = settings, index, gate, send
        self.handle, self.release, self.context, self.timeout_s = handle, release, context, timeout_s
        self.key = worker_key(settings.replica_id, index)
        self.session: zenoh.Session | None = None
        self._queryable: Any = None
        self._token: Any = None
        self.shm_refs = ShmRefReader() if settings.zenoh_shm_ref else None
        self._seq = 0  # numbers the direct queries, so the pool can match a late DirectDone to its DirectBusy
        self.closing = False
        self._current: tuple[Any, float] | None = None
        self._stop = threading.Event()

    def start(self) -> None:
        self.session = zenoh.open(worker_config(self.settings))
        threading.Thread(target=self._watch, name=f"grasp-direct-watch-{self.index}", daemon=True).start()
        self._queryable = self.session.declare_queryable(
            self.key, zenoh.handlers.FifoChannel(QUERY_QUEUE), complete=True
        )
        for i in range(RECEIVERS):
            name = f"grasp-direct-{self.index}-{i}"
            threading.Thread(target=self._receive, args=(self._queryable.handler,), name=name, daemon=True).start()
        self._token = self.session.liveliness().declare_token(worker_alive_key(self.settings.replica_id, self.index))

    def withdraw(self) -> None:
        """Shutdown has begun: stop advertising; new queries are refused ``unavailable``."""
        self.closing = True
        dispose(self._token, "undeclare")
        self._token = None

    def close(self) -> None:
        self.withdraw()
        self._stop.set()
        dispose(self._queryable, "undeclare")  # closes the channel: the receiving threads return
        self._queryable = None
        dispose(self.session, "close")
        self.session = None

    # ------------------------------------------------------------ queries
    def _receive(self, channel: Any) -> None:
        """One receiving thread: take each query it is woken for, until the channel closes."""
        while True:
            try:
                query = channel.recv()  # GIL released while waiting; raises once the queryable is undeclared
            except Exception:
                return
            try:
                self._on_query(query)
            except Exception:  # never let a query end the thread
                log.exception("direct zenoh query handling failed")

    def _on_query(self, query: Any) -> None:
        """Plan ``query`` on this thread if the worker is idle, else refuse it at once."""
        if self.closing:
            return reply_err(query, ErrorInfo("unavailable", "replica is shutting down; retry on another replica"))
        t0 = time.perf_counter()
        with self.gate.lock:
            busy = self.gate.busy
            if not busy:
                self.gate.busy = True
                self._seq += 1
                seq = self._seq
        if busy:
            return reply_err(
                query,
                ErrorInfo(
                    "unavailable",
                    f"planner worker {self.index} is busy; send the request to "
                    f"{replica_key(self.settings.replica_id)} (queued) or to another worker",
                    "worker",
                ),
            )
        self._run(query, t0, seq)

    def _run(self, query: Any, t0: float, seq: int) -> None:
        """Plan one query this thread took (the gate is ours), reply, report, release."""
        self._current = (query, t0)
        self.send(DirectBusy(t0, seq))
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
        # ``seq`` tells it which query a late DirectDone belongs to.
        with self.gate.lock:
            self.gate.busy = False
        answer(query, self.key, ok, body, ct, rid)
        self.send(DirectDone(seq, code, dt, timings, rid))
        if self.release is not None:
            self.release()

    def _plan(self, query: Any) -> tuple[bool, bytes, str, str, dict[str, float] | None, str]:
        """(ok, body, content type, code, timings_ms, request_id) for one query; never replies itself."""

        def refuse(info: ErrorInfo) -> tuple[bool, bytes, str, str, None, str]:
            return False, encode_error(info), CONTENT_TYPE_JSON, info.code, None, ""

        refusal, ct = check_query(query, self.settings.max_body_bytes, REQUEST_MEDIA_TYPES + (SHM_REF_CONTENT_TYPE,))
        if refusal is not None:
            return refuse(refusal)
        payload = query.payload
        if ct and media_type(ct) == SHM_REF_CONTENT_TYPE:
            if self.shm_refs is None:
                return refuse(
                    ErrorInfo(
                        "bad_request",
                        "this replica takes no shared-memory references (--no-zenoh-shm-ref); send the request bytes",
                        "shm",
                    )
                )
            try:
                view, inner = self.shm_refs.view(payload.to_bytes(), self.settings.max_body_bytes)
            except ShmRefError as e:
                return refuse(
                    ErrorInfo("bad_request", f"shared-memory reference: {e}; send the request bytes instead", "shm")
                )
            r = self.handle(view, inner, None, self.context, 0.0)
        else:
            r = self.handle(payload.to_bytes(), ct, None, self.context, 0.0)
        return r.ok, r.body, r.content_type, r.code, r.timings_ms, r.request_id

    def _watch(self) -> None:
        while not self._stop.wait(0.1):
            cur = self._current
            if cur is not None and time.perf_counter() - cur[1] > self.timeout_s:
                self.withdraw()
                reply_err(
                    cur[0],
                    ErrorInfo(
                        "deadline_exceeded",
                        f"planning took longer than the service's limit of "
                        f"{self.timeout_s:g} s; the planner was stopped",
                    ),
                )
                try:
                    self.send(DirectTimeout())
                    time.sleep(0.3)  # zenoh sends from its own threads: let the reply leave before we exit
                finally:
                    os._exit(self.EXIT_TIMEOUT)
