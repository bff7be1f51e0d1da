"""One planner worker process: warm up, then plan the jobs the pool sends over the pipe, one at a time.

Decided here:

* SIGINT/SIGTERM are ignored: the I/O process stops its workers in order,
  so a Ctrl-C to the process group never kills one in the middle of a request.
* The thread pools (OpenCV, BLAS/OpenMP) run at the size the pool gave
  (``context["threads"]``), applied after warm-up and reported in :class:`Ready`.
* What warm-up loaded is frozen out of the collector's sight
  (:func:`gc.freeze`): a collection walks only what requests allocate.
* One job at a time, whether from the pipe or from the worker's own Zenoh
  key (:class:`_Gate`): a pool job that finds the worker taken is bounced.
* The pool's upload slots (:mod:`.uploads`) come as descriptors on the pipe
  and are mapped read-only; a job names the slot its request is in.
* The worker is idle again in the same breath as its reply, and the
  request's memory is released only after the reply is sent.
"""

from __future__ import annotations

import gc
import importlib
import mmap
import os
import signal
import socket
import threading
from collections.abc import Callable
from multiprocessing import reduction
from multiprocessing.connection import Connection
from multiprocessing.shared_memory import SharedMemory
from typing import Any

from fuzzygrasp.service.runtime.malloc import tune_malloc
from fuzzygrasp.service.runtime.protocol import (
    Bounce,
    Closing,
    DirectFailed,
    DirectReady,
    Done,
    Job,
    Message,
    Ready,
    ServeDirect,
    Stop,
    Uploads,
    WorkerReply,
    decode,
    encode,
    resolve,
)

__all__ = ["limit_pools", "main"]


def limit_pools(threads: int) -> dict[str, Any]:
    """Run OpenCV's and the BLAS/OpenMP pools at ``threads``; return the sizes in effect (library -> threads)."""
    sizes: dict[str, Any] = {}
    try:
        import cv2

        cv2.setNumThreads(threads)
        sizes["opencv"] = cv2.getNumThreads()
    except ImportError:  # a handler without the planner
        pass
    try:
        from threadpoolctl import threadpool_info, threadpool_limits

        threadpool_limits(threads)
        for info in threadpool_info():
            sizes[f"{info.get('user_api')}:{info.get('internal_api')}"] = info.get("num_threads")
    except ImportError:  # pragma: no cover - threadpoolctl is a service dependency
        pass
    return sizes


class _Gate:
    """One job at a time in a worker, whether it came from the pool's pipe or from its own Zenoh key."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.busy = False


def main(index: int, shm_name: str, conn: Connection, handler_spec: str, context: dict[str, Any]) -> None:
    """Body of one worker process: warm up, say :class:`Ready`, serve jobs until :class:`Stop` or EOF."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    tune_malloc()
    threads = int(context.get("threads", 1))
    # The resource tracker is shared with the parent (spawn hands it down), so
    # attaching here adds nothing to unlink: the parent owns and unlinks the slot.
    shm = SharedMemory(name=shm_name, create=False)
    handler = resolve(handler_spec)
    module = importlib.import_module(handler_spec.partition(":")[0])
    warm = getattr(module, "warm_up", None)
    release = getattr(module, "release", None)  # frees the last request's memory, after its reply is sent
    if warm is not None:
        warm(context)
    pools = limit_pools(threads)  # after warm-up: every library whose pool matters is loaded
    gc.collect()
    gc.freeze()
    send_lock = threading.Lock()

    def send(msg: Message) -> None:
        wire = encode(msg)
        with send_lock:
            conn.send(wire)

    gate = _Gate()
    direct: Any = None
    uploads: list[mmap.mmap] | None = []
    send(Ready(index, os.getpid(), pools))
    while True:
        try:
            msg = decode(conn.recv())
        except (EOFError, OSError):
            break
        match msg:
            case Job():
                _run_job(msg, shm, uploads, gate, send, handler, release, context)
            case Uploads():
                uploads = _map_uploads(conn, msg.count)
            case Stop():
                break
            case ServeDirect():  # open this worker's own Zenoh session (the I/O process's is up by now)
                try:
                    # zenoh loads only in a worker that serves its own key
                    from fuzzygrasp.service.runtime.worker_zenoh import WorkerZenoh

                    direct = WorkerZenoh(msg.settings, index, gate, send, handler, release, context, msg.timeout_s)
                    direct.start()
                    send(DirectReady(direct.key))
                except Exception as exc:  # the pool path still serves; say why once
                    direct = None
                    send(DirectFailed(repr(exc)))
            case Closing():
                if direct is not None:
                    direct.withdraw()
    if direct is not None:
        direct.close()
    try:
        shm.close()
    except BufferError:
        pass


def _map_uploads(conn: Connection, count: int) -> list[mmap.mmap] | None:
    """Receive the ``count`` upload-slot descriptors that follow :class:`Uploads` and map them read-only.

    None when they cannot be mapped: a job in an upload slot is then answered ``internal``.
    """
    with socket.fromfd(conn.fileno(), socket.AF_UNIX, socket.SOCK_STREAM) as sock:
        fds = reduction.recvfds(sock, count)
    try:
        return [mmap.mmap(fd, 0, prot=mmap.PROT_READ) for fd in fds]
    except (OSError, ValueError):
        return None
    finally:
        for fd in fds:
            os.close(fd)


def _no_upload(job: Job) -> WorkerReply:
    """The reply to a job whose upload slot this worker could not map (it never plans unread bytes)."""
    from fuzzygrasp.client.schema import CONTENT_TYPE_JSON, ErrorInfo, encode_error

    info = ErrorInfo("internal", "a planner worker could not read this request; retry")
    return WorkerReply(False, encode_error(info), CONTENT_TYPE_JSON, info.code, message=info.message)


def _run_job(
    job: Job,
    shm: SharedMemory,
    uploads: list[mmap.mmap] | None,
    gate: _Gate,
    send: Callable[[Message], None],
    handler: Callable[..., WorkerReply],
    release: Callable[[], None] | None,
    context: dict[str, Any],
) -> None:
    """Plan one pool job and send its :class:`Done` (or :class:`Bounce` it if a direct query has the worker)."""
    with gate.lock:
        bounce = gate.busy
        gate.busy = True
    if bounce:
        send(Bounce(job.job_id))
        return
    if job.upload >= 0 and (uploads is None or job.upload >= len(uploads)):
        with gate.lock:
            gate.busy = False
            send(Done(job.job_id, _no_upload(job)))
        return
    if job.upload >= 0:
        assert uploads is not None
        view = memoryview(uploads[job.upload])[: job.nbytes]
    elif job.inline is None:
        assert shm.buf is not None  # main() closes the segment only after its loop
        view = shm.buf[: job.nbytes]
    else:
        view = memoryview(job.inline)
    reply = None
    try:
        reply = handler(view, job.content_type, job.want_binary, context, job.queued_ms)
    finally:
        # Idle again in the same breath as Done: opening the gate after the send lost races
        # against a client whose next query came as soon as it had this answer.
        with gate.lock:
            gate.busy = False
            if reply is not None:
                send(Done(job.job_id, reply))
        if release is not None:
            release()
        view.release()
