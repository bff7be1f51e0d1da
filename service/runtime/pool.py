"""The worker pool, in the I/O process: planner processes behind one bounded FIFO queue.

Decided here:

* The transports do only I/O; everything CPU-bound (decoding, planning,
  encoding) runs in ``workers`` processes (:mod:`.worker`), so the cores
  plan in parallel and the I/O process's GIL never holds up a request.
* Each worker owns a shared-memory slot: a request's bytes are copied into
  an idle worker's slot and the pipe carries only a :class:`~.protocol.Job`;
  a request bigger than the slot travels inline over the pipe (slower, not lost).
  A body already read into an upload slot (:mod:`.uploads`, every worker maps
  them all) is handed over by the slot's index, with no copy.
* One job per worker at a time, fed from one FIFO queue: a slow request
  never waits on a busy worker while another idles. Past ``max_queue``
  queued requests, :class:`PoolUnavailable` instead of work past its deadline.
* A worker that dies fails only its in-flight job and is restarted; a
  watchdog kills one whose job runs past ``job_timeout_s`` (:class:`JobTimeout`).
* Each worker's thread pools get ``threads`` threads (default: usable cores
  // workers), set in the environment it is spawned with; its BLAS threads
  spin briefly after a call, then sleep (:data:`BLAS_SPIN`), so a finished
  plan leaves no thread busy-waiting on a core the reply needs.
* :meth:`WorkerPool.close` refuses new jobs, lets queued and in-flight ones
  finish within the grace period, stops the workers, unlinks the slots.
* Workers that serve their own Zenoh key (:meth:`WorkerPool.enable_direct`)
  report each direct query, so the idle list, the in-flight count, the
  metrics, shutdown and the watchdog cover those too.
* The worker is spawned by name (:data:`WORKER_MAIN`): this module never
  imports the worker's code, the two share only :mod:`.protocol`.
"""

from __future__ import annotations

import dataclasses
import itertools
import logging
import multiprocessing as mp
import os
import socket
import threading
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import dataclass
from multiprocessing import reduction
from multiprocessing.connection import Connection
from multiprocessing.shared_memory import SharedMemory
from typing import Any

from fuzzygrasp.service.runtime.log import log_event
from fuzzygrasp.service.runtime.malloc import tune_malloc
from fuzzygrasp.service.runtime.protocol import (
    Bounce,
    Closing,
    DirectBusy,
    DirectDone,
    DirectFailed,
    DirectReady,
    DirectTimeout,
    Done,
    Job,
    Ready,
    ServeDirect,
    Stop,
    ToWorker,
    Uploads,
    WorkerReply,
    decode,
    encode,
    resolve,
)
from fuzzygrasp.service.runtime.uploads import Upload, UploadSlots

__all__ = [
    "BLAS_SPIN",
    "DEFAULT_HANDLER",
    "WORKER_MAIN",
    "JobTimeout",
    "PoolUnavailable",
    "WorkerPool",
    "default_threads",
    "usable_cores",
]

log = logging.getLogger("service.workers")

DEFAULT_HANDLER = "fuzzygrasp.service.request.handler:handle"
WORKER_MAIN = "fuzzygrasp.service.runtime.worker:main"  # (index, shm_name, conn, handler_spec, context)
DEFAULT_SLOT_BYTES = 8 * 1024 * 1024  # a 1280×720 rgb8+32FC1 request is ~6.5 MB
# the variables native thread pools read when their library loads (OpenMP: OpenCV, Open3D; the BLAS)
THREAD_ENV_VARS = (
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
    "BLIS_NUM_THREADS",
    "VECLIB_MAXIMUM_THREADS",
    "NUMEXPR_NUM_THREADS",
)
# OpenBLAS's threads busy-wait 2**N cycles after each threaded call before they sleep (N = 28 by default,
# ~0.1 s): after a plan such a thread keeps a core that the reply, zenoh's threads and the next request
# need. 2**18 cycles (~0.1 ms) still bridges back-to-back calls within a plan. An operator's own
# OPENBLAS_THREAD_TIMEOUT is kept.
BLAS_SPIN = ("OPENBLAS_THREAD_TIMEOUT", "18")
_SPAWN_ENV_LOCK = threading.Lock()  # workers are (re)started from several threads; the env is process-wide


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def default_threads(workers: int) -> int:
    """Threads per worker's pools when not set: the usable cores shared out, at least 1."""
    return max(1, usable_cores() // max(1, workers))


class JobTimeout(Exception):
    """A job ran past ``job_timeout_s``; its worker was killed and is being restarted."""

    def __init__(self, seconds: float) -> None:
        super().__init__(f"planning took longer than the service's limit of {seconds:g} s; the planner was stopped")
        self.seconds = seconds


class PoolUnavailable(Exception):
    """The pool refuses the job (shutting down, or queue full). ``reason`` says which."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


ByteBuf = bytes | bytearray | memoryview
Payload = ByteBuf | list[bytes] | Upload


def _flat(p: ByteBuf) -> ByteBuf:
    """A 1-D byte view (so that len() counts bytes)."""
    if isinstance(p, memoryview) and (p.format != "B" or p.ndim != 1):
        return p.cast("B")
    return p


@dataclass
class _Job:
    job_id: int
    payload: ByteBuf | list[ByteBuf] | Upload
    nbytes: int
    content_type: str
    want_binary: bool | None
    submitted: float
    future: Future
    dispatched: float = 0.0


class _Worker:
    def __init__(self, pool: WorkerPool, index: int) -> None:
        self.pool = pool
        self.index = index
        self.shm = SharedMemory(create=True, size=pool.slot_bytes)
        self.shm_unlinked = False  # the slot's name is removed once its worker has mapped it (see start)
        self.conn: Connection | None = None
        self.proc: mp.process.BaseProcess | None = None
        self.job: _Job | None = None
        self.ready = threading.Event()
        self.reader: threading.Thread | None = None
        self.pid = 0
        self.failed = False
        self.deaths: list[float] = []
        self.watchdog_kill = False
        self.direct_since: float | None = None  # planning a query from its own Zenoh key since (perf_counter)
        self.direct_seq = 0  # the latest direct query it reported busy with
        self.direct_done_seq = 0  # the latest one it reported answered (DirectDone may overtake DirectBusy)
        self.direct_key = ""
        self.send_lock = threading.Lock()  # jobs, ServeDirect and Closing are sent from different threads
        self.has_uploads = False  # this worker process has mapped the pool's upload slots
        self.pools: dict[str, Any] = {}  # the thread-pool sizes the worker reported when ready

    def start(self) -> None:
        """Spawn the worker process on this slot (a fresh slot if the last one's name is gone).

        The slot's name is unlinked as soon as the worker reports ready, i.e.
        has mapped it: the memory lives on while the two mappings do, and a
        service killed with SIGKILL (no ``close``, no resource tracker) leaves
        nothing in /dev/shm. A restarted worker needs a name to attach to, so
        it gets a new slot.
        """
        if self.shm_unlinked:
            old = self.shm
            self.shm = SharedMemory(create=True, size=self.pool.slot_bytes)
            self.shm_unlinked = False
            try:
                old.close()
            except BufferError:  # a view of it is still alive somewhere: the mapping goes with it
                pass
        parent, child = self.pool._ctx.Pipe(duplex=True)
        self.conn = parent
        self.ready.clear()
        self.failed = False
        self.proc = self.pool._ctx.Process(  # type: ignore[attr-defined]  # typeshed's BaseContext lacks Process
            target=resolve(WORKER_MAIN),
            args=(self.index, self.shm.name, child, self.pool.handler_spec, self.pool.context),
            name=f"grasp-worker-{self.index}",
            daemon=True,
        )
        with _SPAWN_ENV_LOCK:  # the child inherits the environment as it is at this moment
            saved = {k: os.environ.get(k) for k in self.pool.spawn_env}
            os.environ.update(self.pool.spawn_env)
            try:
                self.proc.start()
            finally:
                for k, v in saved.items():
                    if v is None:
                        os.environ.pop(k, None)
                    else:
                        os.environ[k] = v
        child.close()
        self.reader = threading.Thread(target=self._read_loop, name=f"grasp-worker-{self.index}-reader", daemon=True)
        self.reader.start()

    def _read_loop(self) -> None:
        conn = self.conn
        assert conn is not None
        while True:
            try:
                msg = decode(conn.recv())
            except (EOFError, OSError):
                self.pool._worker_died(self)
                return
            match msg:
                case Done():
                    self.pool._job_done(self, msg.job_id, msg.reply)
                case DirectBusy():
                    self.pool._direct_busy(self, msg.started_s, msg.seq)
                case DirectDone():
                    self.pool._direct_done(self, msg.seq, msg.code, msg.elapsed_s, msg.timings_ms, msg.request_id)
                case Bounce():
                    self.pool._bounce(self, msg.job_id)
                case Ready():
                    self._unlink_slot()  # the worker has mapped it: the name is no longer needed (see start)
                    self.pid = msg.pid
                    self.pools = msg.pools
                    self.direct_since, self.direct_key, self.direct_seq, self.direct_done_seq = None, "", 0, 0
                    self.has_uploads = self._send_uploads()
                    if self.pool._direct is not None:
                        self.send(self.pool._direct)
                    self.ready.set()
                    self.pool._worker_idle(self)
                case DirectTimeout():
                    self.watchdog_kill = True
                    self.pool.timeouts += 1
                case DirectReady():
                    self.direct_key = msg.key
                case DirectFailed():
                    log_event(
                        log,
                        logging.WARNING,
                        "worker could not serve zenoh directly; the pool path still serves",
                        worker=self.index,
                        error=msg.error,
                    )

    def send(self, msg: ToWorker) -> None:
        try:
            if self.conn is not None:
                wire = encode(msg)
                with self.send_lock:
                    self.conn.send(wire)
        except (OSError, BrokenPipeError, ValueError):
            pass

    def _send_uploads(self) -> bool:
        """Hand the pool's upload slots to this (new) worker process: an :class:`Uploads`, then the descriptors."""
        slots = self.pool.uploads
        if slots is None or not slots.fds or self.conn is None:
            return False
        try:
            with self.send_lock, socket.fromfd(self.conn.fileno(), socket.AF_UNIX, socket.SOCK_STREAM) as sock:
                self.conn.send(encode(Uploads(len(slots.fds))))
                reduction.sendfds(sock, slots.fds)
        except (OSError, ValueError) as exc:
            log_event(log, logging.WARNING, "upload slots not handed to a worker", worker=self.index, error=repr(exc))
            return False
        return True

    def send_job(self, job: _Job) -> None:
        n = job.nbytes
        job.dispatched = time.perf_counter()
        queued_ms = (job.dispatched - job.submitted) * 1e3
        if isinstance(job.payload, Upload) and self.has_uploads:
            wire = encode(Job(job.job_id, n, None, job.content_type, job.want_binary, queued_ms, job.payload.index))
            with self.send_lock:
                assert self.conn is not None
                self.conn.send(wire)
            return
        if isinstance(job.payload, Upload):  # a worker without the upload slots: copy, as for any body
            job.payload = [job.payload.view()]
        if n <= self.pool.slot_bytes:
            buf = self.shm.buf
            assert buf is not None  # None only after close(); the slot is open while its worker lives
            if isinstance(job.payload, list):  # scatter: the HTTP body as received, chunk by chunk
                pos = 0
                for part in job.payload:
                    m = len(part)
                    buf[pos : pos + m] = part
                    pos += m
            else:
                buf[:n] = job.payload
            inline = None
        else:
            inline = b"".join(job.payload) if isinstance(job.payload, list) else bytes(job.payload)
        assert self.conn is not None
        wire = encode(Job(job.job_id, n, inline, job.content_type, job.want_binary, queued_ms))
        with self.send_lock:
            self.conn.send(wire)

    def stop(self, timeout: float) -> None:
        try:
            if self.conn is not None:
                self.conn.send(encode(Stop()))
        except (OSError, BrokenPipeError):
            pass
        if self.proc is not None:
            self.proc.join(timeout)
            if self.proc.is_alive():
                self.proc.terminate()
                self.proc.join(2.0)
            if self.proc.is_alive():
                self.proc.kill()
                self.proc.join(2.0)
        if self.conn is not None:
            self.conn.close()
        if self.reader is not None:
            self.reader.join(2.0)

    def _unlink_slot(self) -> None:
        if not self.shm_unlinked:
            self.shm_unlinked = True
            try:
                self.shm.unlink()
            except FileNotFoundError:
                pass

    def release(self) -> None:
        try:
            self.shm.close()
        finally:
            self._unlink_slot()


class WorkerPool:
    """N planner processes behind a bounded FIFO queue.

    :meth:`submit` returns a :class:`concurrent.futures.Future` of
    :class:`WorkerReply`; it never raises except :class:`PoolUnavailable`.
    Futures complete on a reader thread: Zenoh replies straight from there,
    asyncio wraps them with ``asyncio.wrap_future``.
    """

    def __init__(
        self,
        workers: int = 2,
        *,
        handler: str = DEFAULT_HANDLER,
        context: dict[str, Any] | None = None,
        slot_bytes: int = DEFAULT_SLOT_BYTES,
        max_queue: int = 64,
        job_timeout_s: float = 30.0,
        start_method: str = "spawn",
        threads: int = 0,
        upload_slots: int | None = None,
    ) -> None:
        self.n = workers
        self.handler_spec = handler
        self.threads = threads or default_threads(workers)
        self.context = {**(context or {}), "threads": self.threads}
        # What each worker is spawned with: its pools' sizes, how long its BLAS threads spin (BLAS_SPIN),
        # and OpenCV's cap on the pixels of an image it decodes (a second guard behind the header checks
        # of service.imageheader).
        from fuzzygrasp.service.request.limits import MAX_DECODED_BYTES

        self.spawn_env = {
            **{k: str(self.threads) for k in THREAD_ENV_VARS},
            BLAS_SPIN[0]: os.environ.get(BLAS_SPIN[0], BLAS_SPIN[1]),
            "OPENCV_IO_MAX_IMAGE_PIXELS": str(MAX_DECODED_BYTES),
        }
        self.slot_bytes = slot_bytes
        self.upload_count = 2 * workers if upload_slots is None else upload_slots
        self.uploads: UploadSlots | None = None  # made by start()
        self.max_queue = max_queue
        self._ctx = mp.get_context(start_method)
        self._lock = threading.Lock()
        self._idle: deque[_Worker] = deque()
        self._pending: deque[_Job] = deque()
        self._ids = itertools.count(1)
        self._closing = False
        self._closed = False
        self._drained = threading.Condition(self._lock)
        self._workers = [_Worker(self, i) for i in range(workers)]
        self.restarts = 0
        self.timeouts = 0
        self.job_timeout_s = job_timeout_s
        self.on_reply: Callable[[WorkerReply], None] | None = None
        # Direct Zenoh queries (see enable_direct): on_direct("start", t0) / on_direct("done", code, seconds,
        # timings_ms, request_id), called on a reader thread -- metrics of the requests the pool never saw.
        self.on_direct: Callable[..., None] | None = None
        self._direct: ServeDirect | None = None  # what every worker is sent once ready (see enable_direct)
        self._watchdog = threading.Thread(target=self._watch, name="grasp-worker-watchdog", daemon=True)

    # ----------------------------------------------------------------- life
    def start(self, timeout: float = 120.0) -> None:
        """Start the workers and wait until each has imported and warmed the planner."""
        tune_malloc()  # this (I/O) process too: multi-MB request buffers every request
        if self.upload_count > 0:
            self.uploads = UploadSlots(self.upload_count, self.slot_bytes)
            if self.uploads.disabled:
                log_event(log, logging.WARNING, "no upload slots; bodies are copied", error=self.uploads.disabled)
        for w in self._workers:
            w.start()
        self._watchdog.start()
        deadline = time.monotonic() + timeout
        for w in self._workers:
            while not w.ready.wait(0.05):
                if w.failed:
                    raise RuntimeError(
                        f"planner worker {w.index} exited during start-up (exit code {w.proc.exitcode if w.proc else None}); see its stderr"
                    )
                if time.monotonic() > deadline:
                    raise RuntimeError(f"planner worker {w.index} did not start within {timeout} s")

    @property
    def ready(self) -> bool:
        return not self._closing and all(w.ready.is_set() for w in self._workers)

    @property
    def closing(self) -> bool:
        return self._closing

    def in_flight(self) -> int:
        with self._lock:
            return len(self._pending) + sum(1 for w in self._workers if w.job is not None or w.direct_since is not None)

    def enable_direct(self, settings: Any) -> None:
        """Let every worker (and every restarted one) serve its own Zenoh key (:mod:`.worker_zenoh`).

        Call it once the I/O process's Zenoh session is up: a worker's session
        connects to it so that clients learn the worker's locator by gossip.
        """
        from fuzzygrasp.service.transports.zenoh_common import ZenohSettings

        self._direct = ServeDirect(ZenohSettings.of(settings), self.job_timeout_s)
        for w in self._workers:
            if w.ready.is_set():
                w.send(self._direct)

    def direct_keys(self) -> list[str]:
        """The Zenoh keys the workers serve themselves now (empty until their sessions are up)."""
        return [w.direct_key for w in self._workers if w.direct_key and w.ready.is_set()]

    def worker_pids(self) -> list[int]:
        return [w.pid for w in self._workers]

    @property
    def pool_sizes(self) -> list[dict[str, Any]]:
        """Per worker, the thread-pool sizes it reported when it became ready (library -> threads)."""
        return [dict(w.pools) for w in self._workers]

    def begin_shutdown(self) -> None:
        """Refuse new jobs from now on; queued and running ones still finish."""
        with self._lock:
            self._closing = True
        for w in self._workers:
            w.send(Closing())  # a worker's own Zenoh key: token withdrawn, new queries refused

    def close(self, grace_s: float = 20.0) -> None:
        """Refuse new jobs, let the queued/in-flight ones finish (≤ ``grace_s``), stop the workers."""
        with self._lock:
            if self._closed:
                return
            self._closing = True
            end = time.monotonic() + grace_s
            while self._pending or any(
                w.job is not None or (w.direct_since is not None and w.ready.is_set()) for w in self._workers
            ):
                left = end - time.monotonic()
                if left <= 0:
                    break
                self._drained.wait(min(left, 0.1))
            self._closed = True
            leftovers = list(self._pending)
            self._pending.clear()
        for job in leftovers:
            job.future.set_exception(PoolUnavailable("service shut down before this request was planned"))
        for w in self._workers:
            w.stop(timeout=5.0)
        with self._lock:
            stuck = [w.job for w in self._workers if w.job is not None]
            for w in self._workers:
                w.job = None
        for job in stuck:
            if job is not None and not job.future.done():
                job.future.set_exception(PoolUnavailable("service shut down while planning this request"))
        for w in self._workers:
            w.release()
        if self.uploads is not None:
            self.uploads.close()

    def _watch(self) -> None:
        """Kill a worker whose job runs past ``job_timeout_s`` (a request can ask for minutes of EM)."""
        while not self._closed:
            time.sleep(0.2)
            now = time.perf_counter()
            with self._lock:
                late = [
                    (w, w.job)
                    for w in self._workers
                    if w.job is not None and w.job.dispatched and now - w.job.dispatched > self.job_timeout_s
                ]
                # A direct query is stopped by the worker itself at job_timeout_s (it answers first);
                # this is the backstop for a worker too stuck to do even that.
                hung = [
                    w
                    for w in self._workers
                    if w.direct_since is not None and now - w.direct_since > self.job_timeout_s + 5.0
                ]
            for w in hung:
                self.timeouts += 1
                w.watchdog_kill = True
                log_event(log, logging.WARNING, "worker stuck on a direct query; restarting it", worker=w.index)
                if w.proc is not None and w.proc.is_alive():
                    w.proc.kill()
            for w, job in late:
                if job.future.done():
                    continue
                self.timeouts += 1
                log_event(
                    log,
                    logging.WARNING,
                    "planning ran past the limit; restarting the worker",
                    worker=w.index,
                    limit_s=self.job_timeout_s,
                )
                w.watchdog_kill = True
                try:
                    job.future.set_exception(JobTimeout(self.job_timeout_s))
                except Exception:  # it completed in the meantime
                    pass
                if w.proc is not None and w.proc.is_alive():
                    w.proc.kill()

    # --------------------------------------------------------------- submit
    def take_upload(self, nbytes: int) -> Upload | None:
        """An upload slot for a body of ``nbytes`` (write it, then :meth:`submit` it), or None: copy instead."""
        if self.uploads is None or self._closing:
            return None
        return self.uploads.take(nbytes)

    def submit(self, payload: Payload, content_type: str, want_binary: bool | None = None) -> Future:
        """Queue one encoded request; the future yields a :class:`WorkerReply`.

        ``payload``: one bytes-like, a list of them whose concatenation is
        the request (written into the worker's slot one after the other, so
        the caller never joins them), or an :class:`Upload` (handed over by
        index; the pool owns it from here and frees it when the future is done,
        or at once if this raises).
        """
        fut: Future = Future()
        parts: ByteBuf | list[ByteBuf] | Upload
        if isinstance(payload, Upload):
            parts, n = payload, payload.nbytes
            fut.add_done_callback(payload.done_with)
        elif isinstance(payload, (list, tuple)):
            parts = [_flat(p) for p in payload]
            n = sum(len(p) for p in parts)
        else:
            parts = _flat(payload)
            n = len(parts)
        job = _Job(next(self._ids), parts, n, content_type, want_binary, time.perf_counter(), fut)
        with self._lock:
            refusal = None
            if self._closing:
                refusal = PoolUnavailable("service is shutting down; retry on another replica")
            elif len(self._pending) >= self.max_queue:
                refusal = PoolUnavailable(
                    f"service is overloaded ({len(self._pending)} requests queued); retry later or on another replica"
                )
            if refusal is not None:
                if isinstance(payload, Upload):
                    payload.release()
                raise refusal
            worker = self._idle.popleft() if self._idle else None
            if worker is None:
                self._pending.append(job)
                return fut
            worker.job = job
        self._dispatch(worker, job)
        return fut

    def _dispatch(self, worker: _Worker, job: _Job) -> None:
        try:
            worker.send_job(job)
        except Exception as exc:  # pipe broken: the reader thread will restart the worker
            log_event(log, logging.WARNING, "worker pipe broken on dispatch", worker=worker.index, error=repr(exc))

    # ------------------------------------------------------------ callbacks
    def _next_for(self, worker: _Worker) -> _Job | None:
        """Under the lock: give ``worker`` the next queued job, or mark it idle."""
        if worker.direct_since is not None:  # planning a direct query: it goes idle on DirectDone
            worker.job = None
            self._drained.notify_all()
            return None
        if self._pending and not self._closed:
            job = self._pending.popleft()
            worker.job = job
            return job
        worker.job = None
        if worker not in self._idle:
            self._idle.append(worker)
        self._drained.notify_all()
        return None

    def _worker_idle(self, worker: _Worker) -> None:
        with self._lock:
            job = self._next_for(worker)
        if job is not None:
            self._dispatch(worker, job)

    def _job_done(self, worker: _Worker, job_id: int, reply: WorkerReply) -> None:
        with self._lock:
            job = worker.job
        # Complete the future *before* the worker counts as idle, so that when
        # close() sees no busy worker every reply has been handed to its
        # transport (Zenoh replies are sent inside this call).
        if job is not None and job.job_id == job_id and not job.future.done():
            reply = dataclasses.replace(reply, worker=worker.index)
            if self.on_reply is not None:
                try:
                    self.on_reply(reply)
                except Exception:
                    log.exception("on_reply hook failed")
            try:
                job.future.set_result(reply)
            except Exception:  # a done-callback failing must not kill the reader thread
                log.exception("completing a request failed")
        with self._lock:
            # A worker the watchdog is killing gets no new job (it would die with it).
            nxt = None if worker.watchdog_kill else self._next_for(worker)
        if nxt is not None:
            self._dispatch(worker, nxt)

    def _notify_direct(self, *event: Any) -> None:
        """``on_direct(*event)`` if set; a failing hook is logged, never raised into a reader thread."""
        if self.on_direct is not None:
            try:
                self.on_direct(*event)
            except Exception:
                log.exception("on_direct hook failed")

    def _direct_busy(self, worker: _Worker, t0: float, seq: int) -> None:
        """A worker took query ``seq`` on its own key (two of its threads send DirectBusy/DirectDone: either may come first)."""
        self._notify_direct("start", t0)
        with self._lock:
            if seq <= worker.direct_done_seq:  # answered already (a quick refusal): nothing to mark
                return
            worker.direct_since = t0
            worker.direct_seq = seq
            if worker in self._idle:
                self._idle.remove(worker)

    def _direct_done(
        self, worker: _Worker, seq: int, code: str, seconds: float, timings: dict[str, float] | None, request_id: str
    ) -> None:
        self._notify_direct("done", code, seconds, timings, request_id)
        with self._lock:
            worker.direct_done_seq = max(worker.direct_done_seq, seq)
            if seq != worker.direct_seq:  # its DirectBusy is yet to come, or a later query's came first
                return
            worker.direct_since = None
            nxt = None
            if worker.job is None and not worker.watchdog_kill and worker.ready.is_set():
                nxt = self._next_for(worker)
            else:
                self._drained.notify_all()
        if nxt is not None:
            self._dispatch(worker, nxt)

    def _bounce(self, worker: _Worker, job_id: int) -> None:
        """The worker had just taken a direct query: give its job to another idle worker (or queue it first)."""
        with self._lock:
            job = worker.job
            if job is None or job.job_id != job_id:
                return
            worker.job = None
            other = self._idle.popleft() if self._idle and not self._closed else None
            if other is not None:
                other.job = job
            else:
                self._pending.appendleft(job)
        if other is not None:
            self._dispatch(other, job)

    def _worker_died(self, worker: _Worker) -> None:
        was_ready = worker.ready.is_set()
        worker.ready.clear()
        if was_ready and not self._closed:
            self.restarts += 1
        with self._lock:
            job = worker.job
            worker.job = None
            if worker in self._idle:
                self._idle.remove(worker)
            closed = self._closed
            self._drained.notify_all()
        if job is not None and not job.future.done():
            job.future.set_exception(RuntimeError(f"planner worker {worker.index} died while planning this request"))
        if closed:
            return
        if worker.proc is not None:
            worker.proc.join(1.0)
        code = worker.proc.exitcode if worker.proc is not None else None
        if worker.direct_since is not None:  # its direct query died with it (answered first if timed out)
            dt = time.perf_counter() - worker.direct_since
            worker.direct_since = None
            self._notify_direct("done", "deadline_exceeded" if worker.watchdog_kill else "internal", dt, None, "")
        if not was_ready:
            # Died before it was ever ready: a broken install, not a bad request.
            # Restarting would crash-loop; start() reports it instead.
            worker.failed = True
            log_event(log, logging.ERROR, "planner worker failed to start", worker=worker.index, exitcode=code)
            return
        now = time.monotonic()
        deliberate = worker.watchdog_kill
        if deliberate:  # killed on purpose: not a crash, always restart
            worker.watchdog_kill = False
        else:
            worker.deaths = [t for t in worker.deaths if now - t < 60.0] + [now]
        if len(worker.deaths) > 5:
            worker.failed = True
            log_event(
                log, logging.ERROR, "planner worker keeps dying; not restarting", worker=worker.index, exitcode=code
            )
            return
        log_event(
            log,
            logging.WARNING if code == -9 or deliberate else logging.ERROR,
            "planner worker stopped by the watchdog; restarting" if deliberate else "planner worker died; restarting",
            worker=worker.index,
            exitcode=code,
        )
        try:
            worker.start()
        except Exception:
            log.exception("could not restart planner worker %d", worker.index)
