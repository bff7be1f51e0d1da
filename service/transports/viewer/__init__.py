"""``/viewer``: a self-contained web page that plans through the service's own ``POST /v1/plan``.

The page (``static/``: HTML, CSS, ES modules and three.js vendored from npm, see
``static/vendor/three/VENDOR.md``) is only a client: it asks for nothing the API does not give
any client. Its routes serve files and synthetic sample frames only, so they need no token (the
page asks for the token and sends it with each plan, as every client does) and are left out of
the OpenAPI document. The document gets a strict Content-Security-Policy: scripts, styles and
connections from this origin only, no inline code, no framing.
"""

from __future__ import annotations

from pathlib import Path

from fastapi import FastAPI, Request
from fastapi.responses import FileResponse, JSONResponse, RedirectResponse, Response
from fastapi.staticfiles import StaticFiles

from .samples import SAMPLES, sample, sample_index, sample_parts

__all__ = ["STATIC_DIR", "VIEWER_PATH", "mount_viewer", "PAGE_HEADERS"]

VIEWER_PATH = "/viewer"
STATIC_DIR = Path(__file__).parent / "static"
PAGE_HEADERS = {
    "Content-Security-Policy": (
        "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' blob: data:; "
        "connect-src 'self'; base-uri 'none'; form-action 'none'; frame-ancestors 'none'"
    ),
    "X-Content-Type-Options": "nosniff",
    "Referrer-Policy": "no-referrer",
    "Cache-Control": "no-cache",
}
_MEDIA = {"png": "image/png", "tiff": "image/tiff"}


def mount_viewer(app: FastAPI) -> None:
    """Add ``/viewer`` (the page), ``/viewer/static/*`` and ``/viewer/samples*`` to ``app``."""
    app.mount(f"{VIEWER_PATH}/static", StaticFiles(directory=str(STATIC_DIR)), name="viewer-static")

    @app.get(VIEWER_PATH, include_in_schema=False)
    async def viewer_redirect(request: Request) -> Response:
        return RedirectResponse(request.scope.get("root_path", "") + VIEWER_PATH + "/", status_code=308)

    @app.get(VIEWER_PATH + "/", include_in_schema=False)
    async def viewer_page() -> Response:
        return FileResponse(STATIC_DIR / "index.html", media_type="text/html", headers=PAGE_HEADERS)

    @app.get(VIEWER_PATH + "/samples.json", include_in_schema=False)
    async def viewer_samples() -> Response:
        return JSONResponse(sample_index("samples"), headers={"Cache-Control": "no-cache"})

    @app.get(VIEWER_PATH + "/samples/{name}/{filename}", include_in_schema=False)
    def viewer_sample_file(name: str, filename: str) -> Response:  # sync: run in a thread (renders on first call)
        part, _, ext = filename.partition(".")
        if name not in SAMPLES:
            return _not_found(f"no sample named like that; known: {', '.join(SAMPLES)}")
        parts = sample_parts(name)
        if _MEDIA.get(ext) is None or parts.get(part) != _MEDIA[ext]:
            return _not_found(f"sample {name} has {', '.join(parts)} (.png or .tiff as listed in samples.json)")
        data, media = sample(name).files[part]
        return Response(data, media_type=media, headers={"Cache-Control": "max-age=3600"})


def _not_found(message: str) -> Response:
    from fuzzygrasp.client.schema import ErrorInfo, encode_error

    return Response(encode_error(ErrorInfo("bad_request", message)), status_code=404, media_type="application/json")
