"""``/viewer`` on a real replica: its routes and files, and the page itself in headless Chromium.

The browser tests drive Debian's ``/usr/bin/chromium`` (``GRASP_CHROMIUM`` overrides the path)
with Playwright for Python; they skip, saying what is missing, when either is absent. Their
screenshots are kept in ``out/test-artifacts/viewer/`` (git-ignored; ``GRASP_ARTIFACTS`` names
another folder for ``viewer/``). The page is compared with the API: the same files sent to ``POST /v1/plan`` by this test
give the rows the page shows.
"""

from __future__ import annotations

import base64
import hashlib
import json
import os
import re
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

import cv2
import httpx
import numpy as np
import pytest

from fuzzygrasp.client.synthetic import synthetic_scene
from fuzzygrasp.client.testing import ServiceProcess
from fuzzygrasp.service.planner.overlay import RULE_COLOURS
from fuzzygrasp.service.transports.viewer import STATIC_DIR
from fuzzygrasp.service.transports.viewer.samples import SAMPLES, _scene, sample, sample_parts

pytestmark = [pytest.mark.slow, pytest.mark.timeout(240)]

ROOT = Path(__file__).resolve().parents[3]
TOKEN = "viewer-test-token"
CHROMIUM = os.environ.get("GRASP_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
SETTLED = "body[data-status=done], body[data-status=error]"
# Chromium's own line for a fetch answered 4xx; the page shows the body itself (asserted separately)
REFUSED_FETCH = "Failed to load resource: the server responded with a status of"


@pytest.fixture(scope="module")
def svc() -> Iterator[ServiceProcess]:
    with ServiceProcess(workers=1, zenoh=False) as s:
        yield s


def _post(url: str, body: dict, token: str | None = None) -> httpx.Response:
    headers = {"Content-Type": "application/json", "Accept": "application/json"}
    if token:
        headers["Authorization"] = f"Bearer {token}"
    return httpx.post(url + "/v1/plan", content=json.dumps(body), headers=headers, timeout=60)


def _body(name: str, *, depth_part: str = "depth") -> dict:
    """The request the page builds for sample ``name``'s files (PNG/TIFF as they are), as the API is sent it."""
    s = sample(name)

    def img(part: str) -> dict:
        data, mt = s.files[part]
        return {
            "encoding": "png" if mt == "image/png" else "tiff",
            "width": s.intrinsics["width"],
            "height": s.intrinsics["height"],
            "data": base64.b64encode(data).decode(),
        }

    body = {
        "schema_version": "1",
        "request_id": f"api-{name}",
        "rgb": img("rgb"),
        "depth": img(depth_part),
        "intrinsics": s.intrinsics,
        "gripper": {
            "max_opening_m": 0.085,
            "plate_width_m": 0.012,
            "plate_length_m": 0.02,
            "finger_depth_m": 0.04,
            "clearance_m": 0.0,
        },
        "params": {},
        "depth_scale_m": s.depth_scale_m,
        "diagnostics": {"labels": True, "gaussians": True},
    }
    if "background_rgb" in s.files:
        body["background_rgb"], body["background_depth"] = img("background_rgb"), img("background_depth")
    return body


# ------------------------------------------------------------------ routes, no browser
def test_the_page_its_files_and_samples_are_served_with_a_strict_policy(svc):
    r = httpx.get(svc.http_url + "/viewer", follow_redirects=False)
    assert r.status_code == 308 and r.headers["location"].endswith("/viewer/")
    r = httpx.get(svc.http_url + "/viewer/")
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/html")
    csp = r.headers["content-security-policy"]
    assert "script-src 'self'" in csp and "default-src 'none'" in csp and "frame-ancestors 'none'" in csp
    assert "unsafe" not in csp and "http" not in r.text.replace("http-equiv", "")  # nothing from elsewhere
    for f in ("viewer.js", "decode.js", "draw2d.js", "scene3d.js", "viewer.css", "vendor/three/three.module.js"):
        a = httpx.get(f"{svc.http_url}/viewer/static/{f}")
        assert a.status_code == 200 and a.content == (STATIC_DIR / f).read_bytes(), f
        if f.endswith(".js"):
            assert "javascript" in a.headers["content-type"], f  # module scripts need a JS media type
    index = httpx.get(svc.http_url + "/viewer/samples.json").json()
    assert [s["name"] for s in index] == list(SAMPLES)
    for s in index:
        for part, url in s["files"].items():
            got = httpx.get(f"{svc.http_url}/viewer/{url}")
            assert got.status_code == 200 and got.content == sample(s["name"]).files[part][0], url
    bad = httpx.get(svc.http_url + "/viewer/samples/nope/rgb.png")
    assert bad.status_code == 404 and bad.json()["code"] == "bad_request"
    assert httpx.get(svc.http_url + "/viewer/samples/box/rgb.tiff").status_code == 404
    paths = httpx.get(svc.http_url + "/openapi.json").json()["paths"]
    assert not [p for p in paths if p.startswith("/viewer")]


def test_the_page_colours_candidates_as_the_overlay_does():
    js = (STATIC_DIR / "draw2d.js").read_text()
    block = re.search(r"RULE_COLOURS = \{(.*?)\}", js, re.S)
    assert block is not None
    colours = {
        k: tuple(int(h[i : i + 2], 16) for i in (0, 2, 4)) for k, h in re.findall(r'(\w+): "#(\w{6})"', block[1])
    }
    assert colours == RULE_COLOURS


def test_vendored_three_is_the_npm_files():
    d = STATIC_DIR / "vendor" / "three"
    lines = (d / "SHA256SUMS").read_text().split("\n")
    sums = dict(reversed(line.split()) for line in lines if line.strip())
    assert set(sums) == {"three.module.js", "three.core.js", "LICENSE"}
    for name, digest in sums.items():
        assert hashlib.sha256((d / name).read_bytes()).hexdigest() == digest, name
    assert "MIT License" in (d / "LICENSE").read_text()
    assert "from './three.core.js'" in (d / "three.module.js").read_text()


@pytest.mark.parametrize("name", list(SAMPLES))
def test_sample_files_decode_to_their_scene(name):
    s, sc = sample(name), _scene(name)

    def dec(part: str) -> np.ndarray:
        return cv2.imdecode(np.frombuffer(s.files[part][0], np.uint8), cv2.IMREAD_UNCHANGED)

    assert np.array_equal(cv2.cvtColor(dec("rgb"), cv2.COLOR_BGR2RGB), sc.rgb)
    d = dec("depth")
    if d.dtype == np.float32:
        assert np.array_equal(d, sc.depth_m, equal_nan=True)
    else:
        want = np.nan_to_num(sc.depth_m, nan=0.0).astype(np.float64)
        assert d.dtype == np.uint16 and np.abs(d * s.depth_scale_m - want).max() <= 0.0005 + 1e-6  # mm, rounded
    assert (s.intrinsics["width"], s.intrinsics["height"]) == (sc.rgb.shape[1], sc.rgb.shape[0])
    i = sc.intrinsics
    assert s.intrinsics == {"fx": i.fx, "fy": i.fy, "cx": i.cx, "cy": i.cy, "width": i.width, "height": i.height}
    assert {p: mt for p, (_, mt) in s.files.items()} == sample_parts(name)
    assert ("background_rgb" in s.files) == (name != "clutter")


# ------------------------------------------------------------------ the browser
@pytest.fixture(scope="module")
def browser():
    if not Path(CHROMIUM).is_file():
        pytest.skip(f"no Chromium at {CHROMIUM}: apt-get install -y chromium (or set GRASP_CHROMIUM)")
    sync_api = pytest.importorskip("playwright.sync_api", reason="Playwright for Python is not installed")
    profile = tempfile.mkdtemp(prefix="viewer-chromium-")
    with sync_api.sync_playwright() as p:
        ctx = p.chromium.launch_persistent_context(
            profile,
            executable_path=CHROMIUM,
            headless=True,
            args=CHROMIUM_ARGS,
            viewport={"width": 1700, "height": 1250},
        )
        try:
            yield ctx
        finally:
            ctx.close()
            shutil.rmtree(profile, ignore_errors=True)


@pytest.fixture(scope="module")
def artefacts() -> Path:
    d = Path(os.environ.get("GRASP_ARTIFACTS") or ROOT / "out" / "test-artifacts") / "viewer"
    d.mkdir(parents=True, exist_ok=True)
    return d


class Page:
    """One tab on the viewer, with what its console said."""

    def __init__(self, ctx, url: str) -> None:
        self.page = ctx.new_page()
        self.console: list[tuple[str, str]] = []
        self.page.on("console", lambda m: self.console.append((m.type, m.text)))
        self.page.on("pageerror", lambda e: self.console.append(("pageerror", str(e))))
        self.page.goto(url + "/viewer/")
        self.page.wait_for_selector("body[data-status=idle]", timeout=30000)

    def errors(self, allow: str | None = None) -> list[tuple[str, str]]:
        return [
            (t, m) for t, m in self.console if t in ("error", "pageerror") and not (allow is not None and allow in m)
        ]

    def upload(self, tmp: Path, files: dict[str, tuple[str, bytes]]) -> None:
        for slot, (fname, data) in files.items():
            (tmp / fname).write_bytes(data)
            self.page.set_input_files(f"#file-{slot}", str(tmp / fname))
        for slot in ("background_rgb", "background_depth"):
            if slot not in files:
                self.page.click("#clear-background")

    def intrinsics(self, intr: dict, depth_scale_m: float) -> None:
        self.page.select_option("#preset", "custom")
        for k, v in intr.items():
            self.page.fill(f"#{k}", str(v))
        self.page.fill("#depth-scale", str(depth_scale_m))

    def plan(self) -> str:
        self.page.click("#plan")
        self.page.wait_for_selector(SETTLED, timeout=90000)
        return self.page.get_attribute("body", "data-status") or ""

    def shot(self, selector: str | None, path: Path) -> np.ndarray:
        if selector is None:
            self.page.screenshot(path=str(path), full_page=True)
        else:
            self.page.locator(selector).screenshot(path=str(path))
        img = cv2.imread(str(path), cv2.IMREAD_COLOR)
        assert img is not None, path
        return img

    def rows(self) -> list[list[str]]:
        return self.page.eval_on_selector_all(
            "#grasps tbody tr", "rows => rows.map(r => Array.from(r.cells).map(c => c.textContent))"
        )

    def close(self) -> None:
        self.page.close()


@pytest.fixture
def page(browser, svc):
    p = Page(browser, svc.http_url)
    yield p
    p.close()


def _files(name: str) -> dict[str, tuple[str, bytes]]:
    ext = {"image/png": "png", "image/tiff": "tiff"}
    return {part: (f"{name}_{part}.{ext[mt]}", data) for part, (data, mt) in sample(name).files.items()}


def _not_blank(img: np.ndarray, what: str) -> None:
    assert img.size and img.std() > 12, f"{what}: flat picture (std {img.std():.1f})"
    colours = np.unique(img.reshape(-1, 3)[::7], axis=0)
    assert len(colours) > 200, f"{what}: only {len(colours)} colours"


def _near(img_bgr: np.ndarray, hex_rgb: str, tol: int = 40) -> int:
    rgb = np.array([int(hex_rgb[i : i + 2], 16) for i in (1, 3, 5)])
    return int((np.abs(img_bgr[:, :, ::-1].astype(int) - rgb).max(axis=2) < tol).sum())


def _check_rows(rows: list[list[str]], grasps: list[dict]) -> None:
    """The page's table, cell by cell, against the API's grasps (numbers to the digits shown)."""
    assert len(rows) == len(grasps) > 0

    def close(text: str, x: float | None, digits: int) -> None:
        if x is None:
            assert text == "–"
        else:
            assert abs(float(text) - x) <= 0.5 * 10**-digits + 1e-9, (text, x)

    for i, (row, g) in enumerate(zip(rows, grasps)):
        rank, obj, k, comp, viable, q, width_mm, pos, quat, _rules = row
        assert (int(rank), int(obj), int(k), int(comp)) == (i + 1, g["object_id"], g["k"], g["component"])
        assert viable == ("yes" if g["viable"] else "no")
        close(q, g["quality"], 3)
        close(width_mm, g["width_m"] * 1000, 1)
        for t, x in zip(pos.split(", "), g["position_m"]):
            close(t, x, 4)
        for t, x in zip(quat.split(", "), g["quaternion_xyzw"]):
            close(t, x, 3)


def _labels_off_objects(layout: dict, labels_png: dict, n_candidates: int) -> None:
    """Each label box on the 2-D canvas shows no object pixel (the service's labels image) and none overlap."""
    lab = cv2.imdecode(np.frombuffer(base64.b64decode(labels_png["data"]), np.uint8), cv2.IMREAD_UNCHANGED)
    cx, cy = layout["crop"][:2]
    scale = layout["scale"]
    boxes = layout["boxes"]
    assert 0 < len(boxes) <= n_candidates
    for i, (x0, y0, w, h) in enumerate(boxes):
        ys, xs = np.mgrid[y0 : y0 + h, x0 : x0 + w]
        u = np.floor(cx + (xs + 0.5) / scale).astype(int)
        v = np.floor(cy + (ys + 0.5) / scale).astype(int)
        assert not lab[v, u].any(), f"label {i} lies on an object"
        for a0, b0, a1, b1 in boxes[:i]:
            assert x0 + w <= a0 or a0 + a1 <= x0 or y0 + h <= b0 or b0 + b1 <= y0, "labels overlap"


def test_uploaded_sample_plans_as_the_api_does_and_both_views_are_drawn(page, svc, artefacts, tmp_path):
    name = "ring"
    s = sample(name)
    page.upload(tmp_path, _files(name))
    page.intrinsics(s.intrinsics, s.depth_scale_m)
    assert page.plan() == "done", page.page.inner_text("#error")
    api = _post(svc.http_url, _body(name))
    assert api.status_code == 200
    want = api.json()
    got = page.page.evaluate("() => window.viewer.lastResponse")
    assert got["grasps"] == want["grasps"] and got["candidates"] == want["candidates"]
    assert got["diagnostics"]["labels"] == want["diagnostics"]["labels"]
    _check_rows(page.rows(), want["grasps"])
    assert page.page.evaluate("() => window.viewer.lastRequest.encodings") == {
        "rgb": "png",
        "depth": "png",
        "background_rgb": "png",
        "background_depth": "png",
    }
    timings = page.page.eval_on_selector_all("#timings tr", "rs => rs.map(r => r.cells[0].textContent)")
    assert set(want["timings_ms"]) <= set(timings) and "round trip (this browser)" in timings
    n_cand = page.page.eval_on_selector_all("#candidates tbody tr", "rs => rs.length")
    assert n_cand == len(want["candidates"])

    page.page.wait_for_timeout(300)  # the 3-D view renders on the next animation frame
    view2d = page.shot("#view2d", artefacts / "viewer_2d_ring.png")
    view3d = page.shot("#view3d", artefacts / "viewer_3d_ring.png")
    page.shot(None, artefacts / "viewer_page_ring.png")
    _not_blank(view2d, "2-D view")
    _not_blank(view3d, "3-D view")
    clear = np.array([0x24, 0x1F, 0x1B])  # the 3-D view's background, BGR
    assert (np.abs(view3d.astype(int) - clear).max(axis=2) > 10).mean() > 0.3, "the point cloud covers the view"
    assert page.page.evaluate("() => window.viewer.cloudPoints") > 50000
    rules = {c["failures"][0]["rule"] for c in want["candidates"] if c["failures"]}
    colours = page.page.evaluate("() => window.viewer.ruleColours")
    assert rules, "the ring's K = 1 and 2 candidates break rules"
    for rule in rules:
        assert _near(view2d, colours[rule]) > 20, f"no {rule}-coloured candidate in the 2-D view"
    assert _near(view2d, "#00dcdc") > 50, "the chosen K's ellipses"
    layout = page.page.evaluate("() => window.viewer.layout2d")
    _labels_off_objects(layout, want["diagnostics"]["labels"], len(want["candidates"]))
    assert page.errors() == []


def test_clicking_a_row_highlights_its_grasp_in_both_views(page, artefacts):
    page.page.select_option("#sample", "clutter")
    page.page.click("#load-sample")
    page.page.wait_for_selector(SETTLED, timeout=90000)
    assert page.page.get_attribute("body", "data-status") == "done"
    row = "#grasps tbody tr[data-rank='1']"
    page.page.click(row)
    page.page.wait_for_timeout(300)
    assert page.page.get_attribute(row, "class") == "selected"
    after2 = page.shot("#view2d", artefacts / "viewer_2d_clutter_selected.png")
    after3 = page.shot("#view3d", artefacts / "viewer_3d_clutter_selected.png")
    page.page.click(row)  # a second click clears the highlight; the 3-D camera stays where the first put it
    page.page.wait_for_timeout(300)
    assert page.page.get_attribute(row, "class") == ""
    plain2, plain3 = page.shot("#view2d", artefacts / "a.png"), page.shot("#view3d", artefacts / "b.png")
    assert _near(after2, "#00a0ff", 30) > _near(plain2, "#00a0ff", 30) + 30, "the selected rectangle is drawn"
    assert _near(after3, "#ffd000", 40) > _near(plain3, "#ffd000", 40) + 30, "the selected gripper turns yellow"
    (artefacts / "a.png").unlink()
    (artefacts / "b.png").unlink()
    page.page.mouse.move(1300, 300)
    box = page.page.locator("#view3d").bounding_box()
    assert box is not None
    page.page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    page.page.mouse.down()
    page.page.mouse.move(box["x"] + box["width"] / 2 + 120, box["y"] + box["height"] / 2 + 40, steps=5)
    page.page.mouse.up()
    page.page.mouse.wheel(0, -300)
    page.page.wait_for_timeout(300)
    orbited = page.shot("#view3d", artefacts / "viewer_3d_clutter_orbited.png")
    assert np.abs(orbited.astype(int) - plain3.astype(int)).mean() > 3, "orbit and zoom move the camera"
    assert page.errors() == []


def test_float_tiff_depth_and_a_jpeg_colour_image(page, svc, artefacts, tmp_path):
    """The T sample's depth is a float TIFF (sent as it is; decoded here for 3-D); a JPEG goes as rgb8."""
    page.page.select_option("#sample", "t")
    page.page.click("#load-sample")
    page.page.wait_for_selector(SETTLED, timeout=90000)
    assert page.page.get_attribute("body", "data-status") == "done", page.page.inner_text("#error")
    want = _post(svc.http_url, _body("t")).json()
    _check_rows(page.rows(), want["grasps"])
    assert page.page.evaluate("() => window.viewer.cloudPoints") > 50000, "the TIFF decodes in the browser"
    sc = synthetic_scene()
    ok, jpg = cv2.imencode(".jpg", cv2.cvtColor(sc.rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 95])
    assert ok
    box = sample("box")
    page.upload(
        tmp_path,
        {
            "rgb": ("box.jpg", jpg.tobytes()),
            "depth": ("box_depth.png", box.files["depth"][0]),
            "background_rgb": ("bg.png", box.files["background_rgb"][0]),
            "background_depth": ("bg_depth.png", box.files["background_depth"][0]),
        },
    )
    page.intrinsics(box.intrinsics, box.depth_scale_m)
    assert page.plan() == "done", page.page.inner_text("#error")
    assert page.page.evaluate("() => window.viewer.lastRequest.encodings.rgb") == "rgb8"
    resp = page.page.evaluate("() => window.viewer.lastResponse")
    assert resp["n_objects"] == 1 and resp["k_chosen"] == {"1": 1} and resp["grasps"][0]["viable"]
    page.shot(None, artefacts / "viewer_page_jpeg.png")
    assert page.errors() == []


def test_dropped_files_plan_as_picked_ones_do(page, svc):
    name = "box"
    for slot, (fname, data) in _files(name).items():
        drop = page.page.evaluate_handle(
            """([name, b64]) => {
                const dt = new DataTransfer();
                dt.items.add(new File([Uint8Array.from(atob(b64), (c) => c.charCodeAt(0))], name));
                return dt;
            }""",
            [fname, base64.b64encode(data).decode()],
        )
        page.page.dispatch_event(f"label.drop[data-slot={slot}]", "drop", {"dataTransfer": drop})
        page.page.wait_for_selector(f"#name-{slot}:has-text('{fname}')")  # the page reads the file
        assert f"{len(data)} bytes" in page.page.inner_text(f"#name-{slot}")
    page.intrinsics(sample(name).intrinsics, sample(name).depth_scale_m)
    assert page.plan() == "done", page.page.inner_text("#error")
    _check_rows(page.rows(), _post(svc.http_url, _body(name)).json()["grasps"])
    assert page.errors() == []


def test_an_invalid_upload_shows_the_services_error(page, svc, artefacts, tmp_path):
    name = "box"
    files = _files(name)
    files["depth"] = ("colour_as_depth.png", sample(name).files["rgb"][0])  # a colour PNG where depth goes
    page.upload(tmp_path, files)
    page.intrinsics(sample(name).intrinsics, 0.001)
    assert page.plan() == "error"
    body = _body(name)
    body["depth"] = dict(body["depth"], data=body["rgb"]["data"])
    api = _post(svc.http_url, body)
    err = api.json()
    assert api.status_code == 422 and err["code"] == "invalid_field" and err["field"] == "depth.data"
    shown = page.page.inner_text("#error")
    assert err["message"] in shown and "422" in shown and "depth.data" in shown
    assert page.page.evaluate("() => window.viewer.lastError") == err
    assert page.page.eval_on_selector_all("#grasps tbody tr", "rs => rs.length") == 0
    page.shot(None, artefacts / "viewer_page_error.png")
    assert page.errors(allow=REFUSED_FETCH) == []
    assert len(page.errors()) == 1  # only Chromium's line about the refused fetch


def test_a_service_that_does_not_answer_is_said_so(page):
    page.page.route("**/v1/plan", lambda route: route.abort())
    page.page.select_option("#sample", "box")
    page.page.click("#load-sample")
    page.page.wait_for_selector(SETTLED, timeout=90000)
    assert page.page.get_attribute("body", "data-status") == "error"
    assert page.page.inner_text("#status") == "The service could not be reached."
    assert page.page.inner_text("#error").startswith("The service did not answer:")
    assert page.page.evaluate("() => window.viewer.lastError.code") == "network"
    assert page.errors(allow="net::ERR_FAILED") == []


@pytest.fixture(scope="module")
def svc_token() -> Iterator[ServiceProcess]:
    with ServiceProcess(workers=1, zenoh=False, env={"GRASP_AUTH_TOKEN": TOKEN}) as s:
        yield s


def test_with_the_token_on_the_page_asks_for_it_and_then_plans(browser, svc_token, artefacts):
    assert httpx.get(svc_token.http_url + "/viewer/").status_code == 200  # the page itself is only code
    assert _post(svc_token.http_url, _body("box")).status_code == 401
    p = Page(browser, svc_token.http_url)
    try:
        p.page.select_option("#sample", "box")
        p.page.click("#load-sample")
        p.page.wait_for_selector(SETTLED, timeout=90000)
        assert p.page.get_attribute("body", "data-status") == "error"
        shown = p.page.inner_text("#error")
        assert "401" in shown and "unauthorized" in shown and "bearer token" in shown
        p.page.fill("#token", TOKEN)
        assert p.plan() == "done", p.page.inner_text("#error")
        want = _post(svc_token.http_url, _body("box"), TOKEN).json()
        _check_rows(p.rows(), want["grasps"])
        assert p.errors(allow=REFUSED_FETCH) == [] and len(p.errors()) == 1
    finally:
        p.close()
