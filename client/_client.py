"""GraspClient (sync) and AsyncGraspClient: plan from numpy arrays over Zenoh or HTTP.

Inputs are checked before anything is sent; one per-call deadline bounds the
whole call, retries included, and travels in the request as ``deadline_ms`` so
the service can give up too. Example::

    from fuzzygrasp.client import GraspClient, Intrinsics

    with GraspClient("zenoh") as gc:                       # or "http://127.0.0.1:8000"
        resp = gc.plan(rgb, depth_m, Intrinsics(615.0, 615.0, 319.5, 239.5, 640, 480), deadline_s=2.0)
        if resp.best is not None and resp.best.viable:
            print(resp.best.position_m, resp.best.quaternion_xyzw, resp.best.width_m)
"""

from __future__ import annotations

import dataclasses
import time
import uuid
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any
from urllib.parse import parse_qs

import numpy as np

from fuzzygrasp.client.errors import InvalidRequest, SchemaError
from fuzzygrasp.client.schema import (
    CONTENT_TYPE_BINARY,
    CONTENT_TYPE_JSON,
    GripperSpec,
    Image,
    Intrinsics,
    ParamValue,
    PlanRequest,
    PlanResponse,
    check_request,
    encode_request,
    encode_request_parts,
)

if TYPE_CHECKING:
    from fuzzygrasp.client._framestream import AsyncFrameStream, FrameStream

__all__ = ["GraspClient", "AsyncGraspClient", "build_request"]

DEFAULT_ZENOH_ENDPOINT = "tcp/127.0.0.1:7447"


def _image(name: str, arr: Any, encoding: str | None, hint: str) -> Image:
    if isinstance(arr, Image):
        return arr
    if not isinstance(arr, np.ndarray):
        raise InvalidRequest(name, f"must be a numpy array, got {type(arr).__name__}; {hint}")
    try:
        return Image.from_array(arr, encoding, copy=False)
    except SchemaError as e:
        raise InvalidRequest(name, f"{e.message}; {hint}") from None


def _depth(name: str, arr: Any) -> Image:
    if isinstance(arr, np.ndarray) and arr.dtype.kind in "ui":
        raise InvalidRequest(
            name,
            f"must be float metres, got {arr.dtype}; convert millimetres with depth_mm * 0.001 "
            "(or send a 16UC1 Image with depth_scale_m through plan_request)",
        )
    return _image(name, arr, "32FC1", "pass float32 HxW metres, invalid pixels 0 or NaN")


def build_request(
    rgb: np.ndarray,
    depth_m: np.ndarray,
    intrinsics: Intrinsics,
    *,
    background_rgb: np.ndarray | Image | None = None,
    background_depth_m: np.ndarray | Image | None = None,
    mask: np.ndarray | None = None,
    gripper: GripperSpec | None = None,
    params: Mapping[str, ParamValue] | None = None,
    deadline_s: float | None = None,
    request_id: str | None = None,
    check_pixels: bool = True,
) -> PlanRequest:
    """Validate numpy inputs and build a :class:`PlanRequest` (shares their memory); raises InvalidRequest.

    An :class:`Image` is taken as it is for any image (a frame stream converts its background once).
    ``check_pixels=False`` skips the pixel-level depth checks (:func:`check_request`), which read
    every depth pixel; :class:`GraspClient` leaves them to the service, which always runs them.
    """
    if not isinstance(intrinsics, Intrinsics):
        raise InvalidRequest("intrinsics", f"must be a client.Intrinsics, got {type(intrinsics).__name__}")
    rgb_img = _image("rgb", rgb, "rgb8", "pass uint8 HxWx3 in RGB order")
    depth_img = _depth("depth_m", depth_m)
    bg_rgb = None if background_rgb is None else _image("background_rgb", background_rgb, "rgb8", "pass uint8 HxWx3")
    bg_depth = None if background_depth_m is None else _depth("background_depth_m", background_depth_m)
    mask_img = None
    if mask is not None:
        m = mask
        if isinstance(m, np.ndarray) and m.dtype == np.bool_:
            m = m.view(np.uint8) * np.uint8(255)
        mask_img = _image("mask", m, "mono8", "pass a bool or uint8 HxW mask (nonzero = object)")
    if deadline_s is not None and (
        isinstance(deadline_s, bool)
        or not isinstance(deadline_s, (int, float))
        or not deadline_s > 0
        or deadline_s == float("inf")
    ):
        raise InvalidRequest("deadline_s", f"must be a finite number of seconds > 0, got {deadline_s!r}")
    try:
        req = PlanRequest(
            request_id=request_id if request_id is not None else uuid.uuid4().hex[:16],
            rgb=rgb_img,
            depth=depth_img,
            intrinsics=intrinsics,
            background_rgb=bg_rgb,
            background_depth=bg_depth,
            mask=mask_img,
            gripper=gripper,
            params=dict(params or {}),
            deadline_ms=None if deadline_s is None else float(deadline_s) * 1000.0,
        )
        if check_pixels:
            check_request(req)
    except SchemaError as e:
        field = {"depth": "depth_m", "background_depth": "background_depth_m"}.get(e.field, e.field)
        raise InvalidRequest(field, e.message) from None
    return req


def _with_deadline(req: PlanRequest, deadline_ms: float) -> PlanRequest:
    """``dataclasses.replace(req, deadline_ms=...)`` without validating every field again.

    Only for a ``deadline_ms`` in (0, 3.6e6) (checked by the caller); the rest of
    ``req`` was validated when it was built, and ``replace`` would re-run
    ``__post_init__`` on every call.
    """
    new = object.__new__(PlanRequest)
    new.__dict__.update(req.__dict__)
    new.__dict__["deadline_ms"] = deadline_ms
    return new


def _parse_url(url: str) -> tuple[str, dict[str, Any]]:
    if not isinstance(url, str) or not url:
        raise InvalidRequest(
            "url", f"must be 'zenoh', 'zenoh://<endpoint>[,<endpoint>]' or 'http://host:port', got {url!r}"
        )
    if url.startswith(("http://", "https://")):
        return "http", {"base_url": url}
    if url == "zenoh" or url.startswith("zenoh:"):
        rest = url[len("zenoh") :].removeprefix(":").removeprefix("//")
        rest, _, query = rest.partition("?")
        q = {k: v[-1] for k, v in parse_qs(query).items()}
        unknown = set(q) - {"mode", "config", "shm", "direct", "shm_ref"}
        if unknown:
            raise InvalidRequest(
                "url",
                f"unknown zenoh URL option(s) {sorted(unknown)}; use mode=peer|client, "
                "config=PATH, shm=0|1, direct=0|1, shm_ref=0|1",
            )
        for flag in ("shm", "direct", "shm_ref"):
            if q.get(flag, "0") not in ("0", "1"):
                raise InvalidRequest("url", f"zenoh URL option {flag} must be 0 or 1, got {q[flag]!r}")
        endpoints = tuple(e for e in rest.split(",") if e) or (DEFAULT_ZENOH_ENDPOINT,)
        for e in endpoints:
            if "/" not in e:
                raise InvalidRequest("url", f"zenoh endpoint {e!r} needs a protocol, e.g. tcp/127.0.0.1:7447")
        opts: dict[str, Any] = {"endpoints": endpoints, "mode": q.get("mode", "peer"), "config_path": q.get("config")}
        for flag in ("shm", "direct", "shm_ref"):
            if flag in q:
                opts[flag] = q[flag] == "1"
        return "zenoh", opts
    raise InvalidRequest(
        "url", f"unsupported URL {url!r}; use 'zenoh', 'zenoh://tcp/127.0.0.1:7447' or 'http://127.0.0.1:8000'"
    )


class _Base:
    def __init__(
        self,
        url: str = "zenoh",
        binary: bool = True,
        token: str | None = None,
        timeout_s: float = 5.0,
        *,
        http_transport: Any = None,
        http_async_transport: Any = None,
        zenoh_shm: bool = False,
    ) -> None:
        if isinstance(timeout_s, bool) or not isinstance(timeout_s, (int, float)) or not 0 < timeout_s < 3600:
            raise InvalidRequest("timeout_s", f"must be seconds in (0, 3600), got {timeout_s!r}")
        self.url = url
        self.binary = bool(binary)
        self.timeout_s = float(timeout_s)
        self.content_type = CONTENT_TYPE_BINARY if self.binary else CONTENT_TYPE_JSON
        kind, opts = _parse_url(url)
        self.transport_name = kind
        if kind == "http":
            from fuzzygrasp.client._http import HttpTransport  # noqa: PLC0415 - lazy: httpx only when used

            self._t: Any = HttpTransport(
                opts["base_url"], token=token, transport=http_transport, async_transport=http_async_transport
            )
        else:
            from fuzzygrasp.client._zenoh import ZenohTransport  # noqa: PLC0415 - lazy: zenoh only when used

            self._t = ZenohTransport(
                opts["endpoints"],
                mode=opts["mode"],
                config_path=opts["config_path"],
                shm=bool(zenoh_shm) or opts.get("shm", False),
                direct=opts.get("direct", True),
                shm_ref=opts.get("shm_ref", True),
            )

    def replicas(self) -> list[str]:
        """Replica ids discovered through liveliness (zenoh); [] over HTTP."""
        return self._t.replicas()

    def _rebuild(self, req: PlanRequest) -> Callable[[float], bytes]:
        def rebuild(remaining_s: float) -> bytes:
            return encode_request(dataclasses.replace(req, deadline_ms=max(remaining_s, 0.001) * 1000.0), self.binary)

        return rebuild

    def _prepare_arrays(
        self,
        rgb,
        depth_m,
        intrinsics,
        background_rgb,
        background_depth_m,
        mask,
        gripper,
        params,
        deadline_s,
        request_id,
    ) -> tuple[bytes | list, float, PlanRequest]:
        """Build (validating client-side) and encode the request of ``plan()``."""
        req = build_request(
            rgb,
            depth_m,
            intrinsics,
            background_rgb=background_rgb,
            background_depth_m=background_depth_m,
            mask=mask,
            gripper=gripper,
            params=params,
            deadline_s=deadline_s if deadline_s is not None else self.timeout_s,
            request_id=request_id,
            check_pixels=False,  # the service reads every pixel anyway (docs/decisions.md, "SDK")
        )
        return self._prepare(req, None)

    def _prepare(self, req: PlanRequest, deadline_s: float | None) -> tuple[bytes | list, float, PlanRequest]:
        if not isinstance(req, PlanRequest):
            raise InvalidRequest("request", f"must be a PlanRequest, got {type(req).__name__}")
        if deadline_s is None:
            deadline_s = req.deadline_ms / 1000.0 if req.deadline_ms is not None else self.timeout_s
        if isinstance(deadline_s, bool) or not isinstance(deadline_s, (int, float)) or not 0 < deadline_s < 3600:
            raise InvalidRequest("deadline_s", f"must be seconds in (0, 3600), got {deadline_s!r}")
        if req.deadline_ms is None or abs(req.deadline_ms - deadline_s * 1000.0) > 1e-6:
            req = _with_deadline(req, float(deadline_s) * 1000.0)
        deadline = time.monotonic() + float(deadline_s)
        if self.binary and getattr(self._t, "wants_parts", False):  # the transport joins only if it must
            return encode_request_parts(req), deadline, req
        return encode_request(req, self.binary), deadline, req

    @staticmethod
    def _check(req: PlanRequest, resp: PlanResponse) -> PlanResponse:
        if resp.request_id and resp.request_id != req.request_id:
            raise SchemaError("request_id", f"the answer is for {resp.request_id!r}, not {req.request_id!r}")
        return resp


class GraspClient(_Base):
    """Blocking client of the grasp-planning service.

    Parameters
    ----------
    url : str, default "zenoh"
        ``"zenoh"`` (a peer session connecting to tcp/127.0.0.1:7447),
        ``"zenoh://tcp/127.0.0.1:7447"`` (comma-separate several endpoints; options
        ``mode=peer|client``, ``config=PATH`` of a zenoh json5 file, ``shm=0|1``,
        ``direct=0|1``, ``shm_ref=0|1``) or ``"http://host:port"``.
    binary : bool, default True
        The binary encoding; False: JSON.
    token : str or None, default None
        The HTTP bearer token.
    timeout_s : float, default 5.0
        The default per-call deadline, seconds, in (0, 3600).
    zenoh_shm : bool, default False
        Put each request straight into a Zenoh shared-memory buffer (same host;
        relies on Zenoh's *unstable* ``zenoh.shm`` and falls back to the plain
        payload on any failure); the same as ``shm=1``.
    http_transport, http_async_transport : optional
        httpx transports for the HTTP client (tests pass ``MockTransport``).

    Notes
    -----
    Over Zenoh the client sends to a planner worker's own key when it can
    (``direct=0``: the replicas' keys only), and to a worker on the same host
    by a shared-memory reference rather than the bytes (``shm_ref=0``: the
    bytes); :class:`fuzzygrasp.client.transport.ZenohTransport` has the policy.

    Examples
    --------
    >>> with GraspClient("http://127.0.0.1:8000") as gc:  # doctest: +SKIP
    ...     resp = gc.plan(rgb, depth_m, intr)
    """

    def plan(
        self,
        rgb: np.ndarray,
        depth_m: np.ndarray,
        intrinsics: Intrinsics,
        *,
        background_rgb: np.ndarray | None = None,
        background_depth_m: np.ndarray | None = None,
        mask: np.ndarray | None = None,
        gripper: GripperSpec | None = None,
        params: Mapping[str, ParamValue] | None = None,
        deadline_s: float | None = None,
        request_id: str | None = None,
    ) -> PlanResponse:
        """Plan grasps for one RGB-D frame.

        Parameters
        ----------
        rgb : ndarray of uint8, shape (H, W, 3)
            Colour, RGB order.
        depth_m : ndarray of float32, shape (H, W)
            z-depth in metres; 0 or NaN where there is no reading.
        intrinsics : Intrinsics
            The camera's pinhole intrinsics, in pixels.
        background_rgb, background_depth_m : ndarray, optional
            The empty table, for background subtraction.
        mask : ndarray of bool or uint8, shape (H, W), optional
            Non-zero where the objects are, instead of segmentation.
        gripper : GripperSpec, optional
            The gripper to plan for; None: the service's default.
        params : mapping of str to number or str, optional
            Planner parameters by name (``PlannerParams`` fields).
        deadline_s : float, optional
            This call's deadline in seconds; None: ``timeout_s``.
        request_id : str, optional
            None: a random one.

        Returns
        -------
        PlanResponse
            The ranked grasps, in the camera optical frame.

        Raises
        ------
        InvalidRequest
            A bad input; nothing was sent.
        PlanningError
            The service refused or failed the request (``.error`` is its body).
        Timeout
            No answer within the deadline.
        ConnectionError_
            No service reachable.
        """
        body, deadline, req = self._prepare_arrays(
            rgb, depth_m, intrinsics, background_rgb, background_depth_m, mask, gripper, params, deadline_s, request_id
        )
        return self._check(req, self._t.request(body, self.content_type, deadline, self._rebuild(req)))

    def plan_request(self, req: PlanRequest, *, deadline_s: float | None = None) -> PlanResponse:
        """Send a ready :class:`PlanRequest` (deadline: ``deadline_s``, else ``req.deadline_ms``, else ``timeout_s``)."""
        body, deadline, req = self._prepare(req, deadline_s)
        return self._check(req, self._t.request(body, self.content_type, deadline, self._rebuild(req)))

    def stream(
        self,
        camera: str,
        intrinsics: Intrinsics,
        *,
        background_rgb: np.ndarray | None = None,
        background_depth_m: np.ndarray | None = None,
        gripper: GripperSpec | None = None,
        params: Mapping[str, ParamValue] | None = None,
        deadline_s: float | None = None,
    ) -> FrameStream:
        """Open a frame stream of ``camera`` (Zenoh only): the newest frame is planned, older ones dropped.

        Parameters
        ----------
        camera : str
            The stream's name, 1-64 characters of ``[A-Za-z0-9_.-]`` (one sender per camera).
        intrinsics : Intrinsics
            The camera's, for every frame.
        background_rgb, background_depth_m : ndarray, optional
            The empty table, sent with every frame (the service keeps no state).
        gripper, params : optional
            As for :meth:`plan`, for every frame.
        deadline_s : float, optional
            Each frame's deadline and the default wait for a result; None: ``timeout_s``.

        Returns
        -------
        FrameStream
            ``send(rgb, depth_m)`` puts a frame (never waits for planning); iterating it, or
            ``result()``, gives the newest :class:`~fuzzygrasp.client.stream.StreamResult`, which says
            which frame it answers and how many were dropped before it.

        Raises
        ------
        InvalidRequest
            A bad input, or an HTTP client.
        """
        from fuzzygrasp.client._framestream import FrameStream  # noqa: PLC0415 - zenoh only

        return FrameStream(
            self,
            camera,
            intrinsics,
            background_rgb=background_rgb,
            background_depth_m=background_depth_m,
            gripper=gripper,
            params=params,
            deadline_s=deadline_s,
        )

    def close(self) -> None:
        self._t.close()

    def __enter__(self) -> GraspClient:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


class AsyncGraspClient(_Base):
    """asyncio client with the same arguments and methods as :class:`GraspClient`, awaited. Example::

    async with AsyncGraspClient("zenoh") as gc:
        resp = await gc.plan(rgb, depth_m, intr, deadline_s=1.0)
    """

    async def plan(
        self,
        rgb: np.ndarray,
        depth_m: np.ndarray,
        intrinsics: Intrinsics,
        *,
        background_rgb: np.ndarray | None = None,
        background_depth_m: np.ndarray | None = None,
        mask: np.ndarray | None = None,
        gripper: GripperSpec | None = None,
        params: Mapping[str, ParamValue] | None = None,
        deadline_s: float | None = None,
        request_id: str | None = None,
    ) -> PlanResponse:
        """Plan grasps for one RGB-D frame; see :meth:`GraspClient.plan`."""
        body, deadline, req = self._prepare_arrays(
            rgb, depth_m, intrinsics, background_rgb, background_depth_m, mask, gripper, params, deadline_s, request_id
        )
        return self._check(req, await self._t.request_async(body, self.content_type, deadline, self._rebuild(req)))

    async def plan_request(self, req: PlanRequest, *, deadline_s: float | None = None) -> PlanResponse:
        """Send a ready :class:`PlanRequest`; see :meth:`GraspClient.plan_request`."""
        body, deadline, req = self._prepare(req, deadline_s)
        return self._check(req, await self._t.request_async(body, self.content_type, deadline, self._rebuild(req)))

    def stream(
        self,
        camera: str,
        intrinsics: Intrinsics,
        *,
        background_rgb: np.ndarray | None = None,
        background_depth_m: np.ndarray | None = None,
        gripper: GripperSpec | None = None,
        params: Mapping[str, ParamValue] | None = None,
        deadline_s: float | None = None,
    ) -> AsyncFrameStream:
        """A frame stream whose results are awaited (``async for``); call it inside the running loop.

        See :meth:`GraspClient.stream`.
        """
        from fuzzygrasp.client._framestream import AsyncFrameStream  # noqa: PLC0415 - zenoh only

        return AsyncFrameStream(
            self,
            camera,
            intrinsics,
            background_rgb=background_rgb,
            background_depth_m=background_depth_m,
            gripper=gripper,
            params=params,
            deadline_s=deadline_s,
        )

    async def aclose(self) -> None:
        if hasattr(self._t, "aclose"):
            await self._t.aclose()
        else:
            self._t.close()

    async def __aenter__(self) -> AsyncGraspClient:
        return self

    async def __aexit__(self, *exc: Any) -> None:
        await self.aclose()
