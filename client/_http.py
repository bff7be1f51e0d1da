"""HTTP transport (httpx, imported lazily): ``POST {base}/v1/plan``, sync and async.

Decisions: ``trust_env=False`` (no proxy from the environment: the service is
on loopback or a known address); a bearer token when given; one attempt per
call (a load balancer, not the client, spreads HTTP load); the per-call
deadline is the httpx timeout. A non-2xx answer whose body is not our
``ErrorInfo`` (a proxy page, FastAPI's own 422) becomes a PlanningError with
a code derived from the status and the body's first 300 characters.
"""

from __future__ import annotations

import time
from typing import Any

from fuzzygrasp.client.errors import ConnectionError_, PlanningError, SchemaError, Timeout, TransportError
from fuzzygrasp.client.schema import ErrorInfo, PlanResponse, decode_error, decode_response

INSTALL_HINT = "the HTTP transport needs httpx: pip install fuzzygrasp[client]"
PLAN_PATH = "/v1/plan"
DEFAULT_URL = "http://127.0.0.1:8000"
_STATUS_CODES = {
    400: "bad_request",
    401: "unauthorized",
    403: "unauthorized",
    408: "deadline_exceeded",
    413: "too_large",
    415: "bad_request",
    422: "invalid_field",
    429: "unavailable",
    503: "unavailable",
    504: "deadline_exceeded",
}


def import_httpx() -> Any:
    try:
        import httpx  # noqa: PLC0415 - lazy on purpose: `import client` stays light
    except ImportError as e:  # pragma: no cover - depends on the install
        raise ImportError(INSTALL_HINT) from e
    return httpx


def _headers(content_type: str, token: str | None) -> dict[str, str]:
    h = {"Content-Type": content_type, "Accept": content_type}
    if token:
        h["Authorization"] = f"Bearer {token}"
    return h


def _interpret(status: int, body: bytes, content_type: str | None) -> PlanResponse:
    if 200 <= status < 300:
        return decode_response(body, content_type)
    try:
        info = decode_error(body, content_type)
    except SchemaError:
        code = _STATUS_CODES.get(status, "internal")
        text = body[:300].decode("utf-8", "replace")
        info = ErrorInfo(code, f"HTTP {status}: {text}")
    raise PlanningError(info)


class HttpTransport:
    """Sync and async HTTP; ``transport``/``async_transport`` are passed to httpx (tests use MockTransport)."""

    def __init__(
        self,
        base_url: str = DEFAULT_URL,
        *,
        token: str | None = None,
        transport: Any = None,
        async_transport: Any = None,
    ) -> None:
        self._httpx = import_httpx()
        self.base_url = base_url.rstrip("/")
        self.token = token
        self._transport = transport
        self._async_transport = async_transport
        self._client: Any = None
        self._aclient: Any = None

    def _sync(self) -> Any:
        if self._client is None:
            self._client = self._httpx.Client(base_url=self.base_url, trust_env=False, transport=self._transport)
        return self._client

    def _async(self) -> Any:
        if self._aclient is None:
            self._aclient = self._httpx.AsyncClient(
                base_url=self.base_url, trust_env=False, transport=self._async_transport
            )
        return self._aclient

    def _timeout(self, deadline: float) -> Any:
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            raise Timeout("the deadline passed before the request was sent")
        return self._httpx.Timeout(remaining)

    def _map(self, e: Exception) -> TransportError:
        h = self._httpx
        if isinstance(e, h.TimeoutException):
            return Timeout(f"no answer from {self.base_url} within the deadline: {type(e).__name__}")
        return ConnectionError_(
            f"cannot reach {self.base_url}{PLAN_PATH}: {type(e).__name__}: {e}; is grasp-service running there?"
        )

    def request(self, body: bytes, content_type: str, deadline: float, rebuild: Any = None) -> PlanResponse:
        timeout = self._timeout(deadline)
        try:
            r = self._sync().post(PLAN_PATH, content=body, headers=_headers(content_type, self.token), timeout=timeout)
        except self._httpx.HTTPError as e:
            raise self._map(e) from e
        return _interpret(r.status_code, r.content, r.headers.get("content-type"))

    async def request_async(self, body: bytes, content_type: str, deadline: float, rebuild: Any = None) -> PlanResponse:
        timeout = self._timeout(deadline)
        try:
            r = await self._async().post(
                PLAN_PATH, content=body, headers=_headers(content_type, self.token), timeout=timeout
            )
        except self._httpx.HTTPError as e:
            raise self._map(e) from e
        return _interpret(r.status_code, r.content, r.headers.get("content-type"))

    def get_json(self, path: str, timeout_s: float = 2.0) -> tuple[int, Any]:
        """GET a small JSON endpoint (``/healthz``, ``/readyz``): (status, parsed body or text)."""
        try:
            r = self._sync().get(path, timeout=timeout_s, headers=_headers("application/json", self.token))
        except self._httpx.HTTPError as e:
            raise self._map(e) from e
        try:
            return r.status_code, r.json()
        except ValueError:
            return r.status_code, r.text

    def replicas(self) -> list[str]:
        return []

    def close(self) -> None:
        if self._client is not None:
            self._client.close()
            self._client = None

    async def aclose(self) -> None:
        if self._aclient is not None:
            await self._aclient.aclose()
            self._aclient = None
        self.close()
