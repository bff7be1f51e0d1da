// The viewer page: gathers a frame (files or a sample), sends one PlanRequest to ../v1/plan (JSON,
// images base64, asking for diagnostics) and shows the answer in 2-D, in 3-D and in tables. PNG and
// TIFF files go to the service as they are, so its own messages name what is wrong; a JPEG is decoded
// here to raw rgb8 (the service takes rgb8, bgr8, PNG or TIFF). document.body.dataset.status tells
// a test (or a person) where the page is: loading, idle, planning, done, error.
import { base64, decodeColour, decodeDepth, decodePNG, fromBase64, kindOf, rgbaToRgb8 } from "./decode.js";
import { LEGEND, RULE_COLOURS, draw2d, ruleOf } from "./draw2d.js";
import { Scene3D } from "./scene3d.js";

const $ = (id) => document.getElementById(id);
const PLAN_URL = new URL("../v1/plan", document.baseURI).href;
const SAMPLES_URL = new URL("samples.json", document.baseURI).href;
const SLOTS = ["rgb", "depth", "background_rgb", "background_depth"];
const PRESETS = { realsense: 615, kinect: 525, synthetic: 570 }; // fx = fy at 640 px wide, centre of the image
const GRIPPER = ["max_opening_m", "plate_width_m", "plate_length_m", "finger_depth_m", "clearance_m"];
const PARAM_DEFAULTS = { em_variant: "fuzzy", k_max: 6, seed: 0 };

const files = {}; // slot -> {name, bytes}
let samples = [];
let view = null; // what is drawn: {frame, labels, resp, depth, rgba, intr, gripper}
let selected = null;
let scene = null;

const state = { lastResponse: null, lastError: null, lastRequest: null, cloudPoints: 0, ruleColours: RULE_COLOURS, layout2d: null };
window.viewer = state;

function setStatus(s, text) {
  document.body.dataset.status = s;
  $("status").textContent = text;
}

function showError(text) {
  const e = $("error");
  e.hidden = !text;
  e.textContent = text || "";
}

function setFile(slot, name, bytes) {
  if (bytes) files[slot] = { name, bytes };
  else delete files[slot];
  $(`name-${slot}`).textContent = bytes ? `${name} (${bytes.length} bytes, ${kindOf(bytes)})` : slot.startsWith("background") ? "none" : "drop or pick";
}

function applyPreset() {
  const p = $("preset").value;
  if (p === "custom") return;
  const w = Number($("width").value) || 640, h = Number($("height").value) || 480;
  const f = PRESETS[p] * w / 640;
  $("fx").value = f; $("fy").value = f; $("cx").value = (w - 1) / 2; $("cy").value = (h - 1) / 2;
}

function intrinsics() {
  const n = (id) => Number($(id).value);
  return { fx: n("fx"), fy: n("fy"), cx: n("cx"), cy: n("cy"), width: Math.round(n("width")), height: Math.round(n("height")) };
}

function gripper() {
  const g = {};
  for (const k of GRIPPER) g[k] = Number($(k).value);
  return g;
}

function params() {
  const p = {};
  const em = $("em_variant").value, k = Number($("k_max").value), seed = Number($("seed").value);
  if (em !== PARAM_DEFAULTS.em_variant) p.em_variant = em;
  if (k !== PARAM_DEFAULTS.k_max) p.k_max = k;
  if (seed !== PARAM_DEFAULTS.seed) p.seed = seed;
  return p;
}

// A colour file as a wire Image (PNG/TIFF as they are, JPEG decoded to rgb8) and, when the browser can, its pixels.
async function colourImage(bytes, size) {
  const kind = kindOf(bytes);
  let pix = null;
  try { pix = await decodeColour(bytes); } catch (e) { pix = null; }
  if (kind === "jpeg" && pix) {
    return { img: { encoding: "rgb8", width: pix.width, height: pix.height, data: base64(rgbaToRgb8(pix.rgba)) }, pix };
  }
  const w = pix ? pix.width : size.width, h = pix ? pix.height : size.height;
  return { img: { encoding: kind === "tiff" ? "tiff" : "png", width: w, height: h, data: base64(bytes) }, pix };
}

async function depthImage(bytes, scale, size) {
  let dec = null, why = "";
  try { dec = await decodeDepth(bytes, scale); } catch (e) { why = e.message; }
  const kind = kindOf(bytes);
  const w = dec ? dec.width : size.width, h = dec ? dec.height : size.height;
  return { img: { encoding: kind === "tiff" ? "tiff" : "png", width: w, height: h, data: base64(bytes) }, dec, why };
}

async function plan() {
  if (!files.rgb || !files.depth) { showError("Pick an RGB and a depth file first (or load a sample)."); setStatus("idle", "Waiting for a frame."); return; }
  if (!!files.background_rgb !== !!files.background_depth) {
    showError("The background needs both its RGB and its depth file (or neither)."); setStatus("idle", "Waiting."); return;
  }
  showError("");
  setStatus("planning", "Planning…");
  const scale = Number($("depth-scale").value);
  const size = { width: Number($("width").value) || 640, height: Number($("height").value) || 480 };
  const rgb = await colourImage(files.rgb.bytes, size);
  if (rgb.pix) {
    $("width").value = rgb.pix.width; $("height").value = rgb.pix.height;
    applyPreset();
  }
  const intr = intrinsics();
  const dsize = { width: intr.width, height: intr.height };
  const depth = await depthImage(files.depth.bytes, scale, dsize);
  const body = {
    schema_version: "1",
    request_id: `viewer-${Date.now()}`,
    rgb: rgb.img,
    depth: depth.img,
    intrinsics: intr,
    gripper: gripper(),
    params: params(),
    depth_scale_m: scale,
    diagnostics: { labels: true, gaussians: true },
  };
  if (files.background_rgb) {
    body.background_rgb = (await colourImage(files.background_rgb.bytes, dsize)).img;
    body.background_depth = (await depthImage(files.background_depth.bytes, scale, dsize)).img;
  }
  const headers = { "Content-Type": "application/json", Accept: "application/json" };
  const token = $("token").value.trim();
  if (token) headers.Authorization = `Bearer ${token}`;
  const t0 = performance.now();
  let r, text;
  try {
    r = await fetch(PLAN_URL, { method: "POST", headers, body: JSON.stringify(body) });
    text = await r.text();
  } catch (e) {
    fail(`The service did not answer: ${e.message}`, null);
    return;
  }
  const roundTrip = performance.now() - t0;
  state.lastRequest = { encodings: Object.fromEntries(Object.entries(body).filter(([, v]) => v && v.encoding).map(([k, v]) => [k, v.encoding])), status: r.status };
  let data = null;
  try { data = JSON.parse(text); } catch (e) { data = null; }
  if (!r.ok) {
    const err = data && data.code ? data : { code: "bad_request", message: text.slice(0, 300), field: null };
    let hint = "";
    if (r.status === 401) { hint = "\nEnter the service's bearer token above."; $("token").focus(); }
    fail(`HTTP ${r.status} ${err.code}: ${err.message}${err.field ? `\nfield: ${err.field}` : ""}${hint}`, err);
    return;
  }
  state.lastResponse = data;
  state.lastError = null;
  let labels = null;
  const lab = data.diagnostics && data.diagnostics.labels;
  if (lab) {
    try {
      const p = await decodePNG(fromBase64(lab.data));
      labels = { width: p.width, height: p.height, data: p.data };
    } catch (e) { labels = null; }
  }
  const frame = rgb.pix
    ? { bitmap: rgb.pix.bitmap, width: rgb.pix.width, height: rgb.pix.height }
    : { bitmap: new OffscreenCanvas(intr.width, intr.height), width: intr.width, height: intr.height };
  view = { frame, labels, resp: data, depth: depth.dec, rgba: rgb.pix ? rgb.pix.rgba : null, intr, gripper: body.gripper };
  selected = null;
  redraw2d();
  fillTables(data, roundTrip);
  draw3d(depth.why);
  setStatus("done", `${data.grasps.length} grasps, ${data.candidates.length} candidates, ${data.n_objects} object(s); ` +
    `replica ${data.replica_id || "?"}; round trip ${roundTrip.toFixed(1)} ms`);
}

function fail(text, err) {
  state.lastError = err || { code: "network", message: text, field: null };
  state.lastResponse = null;
  for (const id of ["grasps", "candidates", "timings"]) $(id).tBodies[0].replaceChildren();
  $("message").textContent = "";
  showError(text);
  setStatus("error", err ? "The service refused the request." : "The service could not be reached.");
}

function redraw2d() {
  if (!view) return;
  const widthFactor = 2.5;
  const c = $("view2d"), dpr = window.devicePixelRatio || 1;
  const w = Math.max(320, (c.parentElement.clientWidth - 12) * dpr);
  state.layout2d = draw2d(c, view.frame, view.resp, {
    maxWidth: w,
    maxHeight: 0.75 * w,
    labels: view.labels,
    showMask: $("show-mask").checked,
    showEllipses: $("show-ellipses").checked,
    showCandidates: $("show-candidates").checked,
    crop: $("crop").checked,
    selected,
    legend: false,
    widthFactor,
  });
}

function draw3d(why) {
  if (!scene) return;
  if (view.depth) {
    scene.setCloud(view.depth, view.rgba && view.depth.width === view.frame.width ? view.rgba : null, view.intr);
  }
  state.cloudPoints = view.depth ? scene.points : 0;
  const g = view.resp.grasps;
  scene.setGrasps(g, view.gripper, g.length ? g[0].position_m : null);
  if (why) $("message").textContent = `3-D view: ${why}`;
}

const fmt = (x, n = 3) => (x === null || x === undefined ? "–" : Number(x).toFixed(n));

function cell(tr, text, cls) {
  const td = document.createElement("td");
  td.textContent = text;
  if (cls) td.className = cls;
  tr.appendChild(td);
  return td;
}

function fillTables(resp, roundTrip) {
  const byKey = {};
  for (const c of resp.candidates) byKey[`${c.object_id}/${c.k}/${c.component}`] = c;
  const tb = $("grasps").tBodies[0];
  tb.replaceChildren();
  resp.grasps.forEach((g, i) => {
    const tr = document.createElement("tr");
    tr.dataset.rank = String(i);
    const c = byKey[`${g.object_id}/${g.k}/${g.component}`];
    cell(tr, String(i + 1));
    cell(tr, String(g.object_id));
    cell(tr, String(g.k));
    cell(tr, String(g.component));
    cell(tr, g.viable ? "yes" : "no", g.viable ? "yes" : "no");
    cell(tr, fmt(g.quality));
    cell(tr, fmt(g.width_m * 1000, 1));
    cell(tr, g.position_m.map((x) => fmt(x, 4)).join(", "));
    cell(tr, g.quaternion_xyzw.map((x) => fmt(x, 3)).join(", "));
    cell(tr, c && c.failures.length ? c.failures.map((f) => f.rule).join(", ") : "");
    tr.addEventListener("click", () => select(i));
    tb.appendChild(tr);
  });
  const cb = $("candidates").tBodies[0];
  cb.replaceChildren();
  for (const c of resp.candidates) {
    const tr = document.createElement("tr");
    cell(tr, String(c.object_id));
    cell(tr, String(c.k));
    cell(tr, String(c.component));
    cell(tr, fmt(c.quality));
    cell(tr, c.width_m === null ? "–" : fmt(c.width_m * 1000, 1));
    const td = cell(tr, "");
    const sw = document.createElement("span");
    sw.className = "swatch";
    sw.style.background = RULE_COLOURS[ruleOf(c)];
    td.appendChild(sw);
    td.appendChild(document.createTextNode(c.failures.length
      ? c.failures.map((f) => `${f.rule} (${fmt(f.value)} / ${fmt(f.limit)})`).join("; ") : "proper"));
    cb.appendChild(tr);
  }
  const tt = $("timings").tBodies[0];
  tt.replaceChildren();
  const rows = Object.entries(resp.timings_ms).concat([["round trip (this browser)", roundTrip]]);
  for (const [k, v] of rows) {
    const tr = document.createElement("tr");
    cell(tr, k);
    cell(tr, fmt(v, 2));
    tt.appendChild(tr);
  }
  $("message").textContent = resp.message ? `Planner: ${resp.message}` : "";
}

function select(i) {
  selected = selected === i ? null : i;
  for (const tr of $("grasps").tBodies[0].rows) tr.classList.toggle("selected", Number(tr.dataset.rank) === selected);
  redraw2d();
  if (scene) scene.highlight(selected);
}

async function loadSample() {
  const s = samples.find((x) => x.name === $("sample").value);
  if (!s) return;
  setStatus("planning", `Loading sample ${s.name}…`);
  for (const slot of SLOTS) {
    const url = s.files[slot];
    if (!url) { setFile(slot, "", null); continue; }
    const r = await fetch(new URL(url, document.baseURI));
    setFile(slot, url.split("/").slice(-2).join("/"), new Uint8Array(await r.arrayBuffer()));
  }
  $("depth-scale").value = s.depth_scale_m;
  $("preset").value = "custom";
  for (const k of ["fx", "fy", "cx", "cy", "width", "height"]) $(k).value = s.intrinsics[k];
  await plan();
}

function wireDrop(label) {
  const slot = label.dataset.slot;
  const input = label.querySelector("input[type=file]");
  const take = async (f) => setFile(slot, f.name, new Uint8Array(await f.arrayBuffer()));
  input.addEventListener("change", async () => { if (input.files[0]) await take(input.files[0]); });
  label.addEventListener("dragover", (e) => { e.preventDefault(); label.classList.add("over"); });
  label.addEventListener("dragleave", () => label.classList.remove("over"));
  label.addEventListener("drop", async (e) => {
    e.preventDefault();
    label.classList.remove("over");
    if (e.dataTransfer.files[0]) await take(e.dataTransfer.files[0]);
  });
}

function fillLegend() {
  const box = $("legend");
  for (const [name, colour] of LEGEND) {
    const item = document.createElement("span");
    const sw = document.createElement("span");
    sw.className = "swatch";
    sw.style.background = colour;
    item.append(sw, name);
    box.appendChild(item);
  }
}

async function init() {
  fillLegend();
  document.querySelectorAll(".drop").forEach(wireDrop);
  $("preset").addEventListener("change", applyPreset);
  $("width").value = 640; $("height").value = 480;
  applyPreset();
  $("inputs").addEventListener("submit", (e) => { e.preventDefault(); plan(); });
  $("load-sample").addEventListener("click", loadSample);
  $("clear-background").addEventListener("click", () => { setFile("background_rgb", "", null); setFile("background_depth", "", null); });
  for (const id of ["show-mask", "show-ellipses", "show-candidates", "crop"]) $(id).addEventListener("change", redraw2d);
  try {
    scene = new Scene3D($("view3d"));
  } catch (e) {
    scene = null;
    $("message").textContent = `3-D view unavailable: ${e.message}`;
  }
  try {
    const r = await fetch(SAMPLES_URL);
    samples = await r.json();
  } catch (e) { samples = []; }
  const sel = $("sample");
  sel.replaceChildren();
  for (const s of samples) {
    const o = document.createElement("option");
    o.value = s.name; o.textContent = s.name;
    sel.appendChild(o);
  }
  const title = () => { const s = samples.find((x) => x.name === sel.value); $("sample-title").textContent = s ? s.title : ""; };
  sel.addEventListener("change", title);
  title();
  setStatus("idle", "Pick a sample or drop a frame, then Plan.");
}

init();
