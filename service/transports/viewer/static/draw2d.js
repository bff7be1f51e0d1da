// The 2-D view: the frame, the segmentation labels, the chosen K's Gaussians as ellipses and every
// candidate rectangle coloured by the first rule it broke, with its S(R); optionally cropped to the
// objects and scaled up (the paper's Fig. 6/8). Everything is drawn from the service's response.

export const RULE_COLOURS = {
  proper: "#ffffff",
  width: "#ff8c00",
  collision: "#e600c8",
  quality: "#e62828",
  depth: "#9a9a9a",
};
const CHOSEN_OPENING = "#00dc00", CHOSEN_PLATES = "#ffe600", ELLIPSE = "#00dcdc", SELECTED = "#00a0ff";
const LABEL_COLOURS = [[0, 0, 0], [0, 150, 255], [255, 80, 80], [80, 220, 80], [255, 200, 0], [200, 90, 255],
  [0, 220, 200], [255, 140, 40], [160, 160, 255]];

export function ruleOf(candidate) {
  return candidate.failures.length ? candidate.failures[0].rule : "proper";
}

// The K whose Gaussians are shown for each object: the chosen one, else the largest tried.
export function shownK(resp) {
  const ks = {};
  for (const c of resp.candidates) ks[c.object_id] = Math.max(ks[c.object_id] || 0, c.k);
  for (const [o, k] of Object.entries(resp.k_chosen || {})) ks[o] = k;
  return ks;
}

// Eigen-decomposition of [[a, b], [b, c]]: major and minor variance, angle of the major axis.
export function eig2(a, b, c) {
  const h = (a + c) / 2, r = Math.hypot((a - c) / 2, b);
  return { lmax: h + r, lmin: Math.max(h - r, 0), angle: 0.5 * Math.atan2(2 * b, a - c) };
}

function corners(rect) {
  const [u, v] = rect.center_px, c = Math.cos(rect.angle_rad), s = Math.sin(rect.angle_rad);
  const ax = c * rect.width_px / 2, ay = s * rect.width_px / 2;
  const bx = -s * rect.height_px / 2, by = c * rect.height_px / 2;
  return [[u - ax - bx, v - ay - by], [u + ax - bx, v + ay - by], [u + ax + bx, v + ay + by], [u - ax + bx, v - ay + by]];
}

function cropBox(resp, width, height, labels, widthFactor) {
  let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
  const add = (u, v) => { x0 = Math.min(x0, u); y0 = Math.min(y0, v); x1 = Math.max(x1, u); y1 = Math.max(y1, v); };
  for (const c of resp.candidates) for (const [u, v] of corners(c.rect)) add(u, v);
  const ks = shownK(resp), f = widthFactor;
  for (const gs of resp.diagnostics ? resp.diagnostics.gaussians : []) {
    if (ks[gs.object_id] !== gs.k) continue;
    const [a, , c] = gs.covariance_px2, [u, v] = gs.mean_px;
    const du = f * Math.sqrt(Math.max(a, 0)), dv = f * Math.sqrt(Math.max(c, 0));
    add(u - du, v - dv); add(u + du, v + dv); // the ellipse's bounding box
  }
  if (labels) {
    for (let y = 0; y < labels.height; y += 2) for (let x = 0; x < labels.width; x += 2) {
      if (labels.data[y * labels.width + x]) add(x, y);
    }
  }
  if (!Number.isFinite(x0)) return [0, 0, width, height];
  const m = 0.15 * Math.max(x1 - x0, y1 - y0, 40);
  x0 = Math.max(0, Math.floor(x0 - m)); y0 = Math.max(0, Math.floor(y0 - m));
  x1 = Math.min(width, Math.ceil(x1 + 1 + m)); y1 = Math.min(height, Math.ceil(y1 + 1 + m));
  return [x0, y0, x1 - x0, y1 - y0];
}

// Draw the plan on ``canvas``. ``frame``: {bitmap, width, height}; ``labels``: {width, height, data} or null.
// Returns the layout: the frame's crop [u, v, width, height], the scale, and each label's box [x, y, w, h]
// on the canvas (labels go to the nearest spot off the objects and the other labels).
export function draw2d(canvas, frame, resp, opts) {
  const { width, height } = frame;
  const f = opts.widthFactor || 2.5;
  const [cx, cy, cw, ch] = opts.crop && resp ? cropBox(resp, width, height, opts.labels, f) : [0, 0, width, height];
  const maxW = opts.maxWidth || 960, maxH = opts.maxHeight || 720;
  const scale = Math.min(maxW / cw, maxH / ch);
  canvas.width = Math.max(1, Math.round(cw * scale));
  canvas.height = Math.max(1, Math.round(ch * scale));
  const g = canvas.getContext("2d");
  g.imageSmoothingEnabled = scale < 2;
  g.drawImage(frame.bitmap, cx, cy, cw, ch, 0, 0, canvas.width, canvas.height);
  const layout = { crop: [cx, cy, cw, ch], scale, boxes: [] };
  if (!resp) return layout;
  const P = (u, v) => [(u + 0.5 - cx) * scale, (v + 0.5 - cy) * scale]; // pixel centres at integer (u, v)
  if (opts.showMask && opts.labels) drawLabels(g, opts.labels, cx, cy, cw, ch, canvas);
  if (opts.showEllipses) drawEllipses(g, resp, P, scale, f);
  const free = freeSpace(opts.labels, cx, cy, scale, canvas.width, canvas.height, layout.boxes);
  const best = new Set();
  const seen = new Set();
  for (const gr of resp.grasps) {
    if (gr.viable && !seen.has(gr.object_id)) { seen.add(gr.object_id); best.add(key(gr)); }
  }
  const texts = [];
  if (opts.showCandidates) {
    for (const c of resp.candidates) {
      if (best.has(key(c))) continue;
      const col = RULE_COLOURS[ruleOf(c)];
      poly(g, corners(c.rect).map(([u, v]) => P(u, v)), col, 1.5);
      const q = c.quality === null ? "–" : c.quality.toFixed(2);
      texts.push([`K${c.k}.${c.component} S=${q}`, P(...c.rect.center_px), col]);
    }
  }
  for (const gr of resp.grasps) {
    if (!best.has(key(gr))) continue;
    const p = corners(gr.rect).map(([u, v]) => P(u, v));
    seg(g, p[0], p[1], CHOSEN_OPENING, 3); seg(g, p[2], p[3], CHOSEN_OPENING, 3);
    seg(g, p[1], p[2], CHOSEN_PLATES, 3); seg(g, p[3], p[0], CHOSEN_PLATES, 3);
    texts.unshift([`K${gr.k}.${gr.component} S=${gr.quality.toFixed(2)}`, P(...gr.rect.center_px), CHOSEN_PLATES]);
  }
  for (const [s, at, col] of texts) text(g, s, at, col, free, layout.boxes);
  if (opts.selected !== null && opts.selected !== undefined && resp.grasps[opts.selected]) {
    const gr = resp.grasps[opts.selected];
    poly(g, corners(gr.rect).map(([u, v]) => P(u, v)), SELECTED, 4, [6, 4]);
  }
  if (opts.legend) legend(g, canvas);
  return layout;
}

function key(x) { return `${x.object_id}/${x.k}/${x.component}`; }

function drawLabels(g, labels, cx, cy, cw, ch, canvas) {
  const c = new OffscreenCanvas(labels.width, labels.height);
  const lg = c.getContext("2d");
  const img = lg.createImageData(labels.width, labels.height);
  for (let i = 0; i < labels.data.length; i++) {
    const l = labels.data[i];
    if (!l) continue;
    const col = LABEL_COLOURS[1 + ((l - 1) % (LABEL_COLOURS.length - 1))];
    img.data[4 * i] = col[0]; img.data[4 * i + 1] = col[1]; img.data[4 * i + 2] = col[2]; img.data[4 * i + 3] = 110;
  }
  lg.putImageData(img, 0, 0);
  g.save();
  g.imageSmoothingEnabled = false;
  g.drawImage(c, cx, cy, cw, ch, 0, 0, canvas.width, canvas.height);
  g.restore();
}

function drawEllipses(g, resp, P, scale, f) {
  const ks = shownK(resp);
  const diag = resp.diagnostics;
  if (!diag) return;
  g.save();
  g.strokeStyle = ELLIPSE;
  g.lineWidth = 1.5;
  for (const gs of diag.gaussians) {
    if (ks[gs.object_id] !== gs.k) continue;
    const [a, b, c] = gs.covariance_px2;
    const e = eig2(a, b, c);
    const [x, y] = P(...gs.mean_px);
    g.beginPath();
    g.ellipse(x, y, f * Math.sqrt(e.lmax) * scale, f * Math.sqrt(e.lmin) * scale, e.angle, 0, 2 * Math.PI);
    g.stroke();
    g.beginPath();
    g.arc(x, y, 2.5, 0, 2 * Math.PI);
    g.fillStyle = ELLIPSE;
    g.fill();
  }
  g.restore();
}

function poly(g, pts, colour, w, dash) {
  g.save();
  g.strokeStyle = colour; g.lineWidth = w;
  if (dash) g.setLineDash(dash);
  g.beginPath();
  pts.forEach(([x, y], i) => (i ? g.lineTo(x, y) : g.moveTo(x, y)));
  g.closePath();
  g.stroke();
  g.restore();
}

function seg(g, a, b, colour, w) {
  g.save();
  g.strokeStyle = colour; g.lineWidth = w;
  g.beginPath(); g.moveTo(a[0], a[1]); g.lineTo(b[0], b[1]); g.stroke();
  g.restore();
}

// free(x, y, w, h): whether a box on the canvas stays 3 px off every object pixel and 2 px off every box
// placed so far; object pixels are counted with a summed-area table of the labels seen on the canvas.
function freeSpace(labels, cx, cy, scale, W, H, boxes) {
  let I = null;
  if (labels) {
    I = new Int32Array((W + 1) * (H + 1));
    for (let y = 0; y < H; y++) {
      const v = Math.floor(cy + (y + 0.5) / scale);
      let row = 0;
      for (let x = 0; x < W; x++) {
        const u = Math.floor(cx + (x + 0.5) / scale);
        if (v >= 0 && v < labels.height && u >= 0 && u < labels.width && labels.data[v * labels.width + u]) row++;
        I[(y + 1) * (W + 1) + x + 1] = I[y * (W + 1) + x + 1] + row;
      }
    }
  }
  return (x0, y0, w, h) => {
    if (x0 < 0 || y0 < 0 || x0 + w > W || y0 + h > H) return false;
    if (I) {
      const a = Math.max(0, x0 - 3), b = Math.max(0, y0 - 3), c = Math.min(W, x0 + w + 3), d = Math.min(H, y0 + h + 3);
      if (I[d * (W + 1) + c] - I[b * (W + 1) + c] - I[d * (W + 1) + a] + I[b * (W + 1) + a] > 0) return false;
    }
    return !boxes.some((r) => x0 < r[0] + r[2] + 2 && r[0] < x0 + w + 2 && y0 < r[1] + r[3] + 2 && r[1] < y0 + h + 2);
  };
}

// A label in a dark box at the nearest free spot around its anchor (rings of 16 directions), tied to the
// anchor by a thin line; a label with no free spot is left out (the tables list every candidate).
function text(g, s, [x, y], colour, free, boxes) {
  g.save();
  g.font = "12px sans-serif";
  const w = Math.ceil(g.measureText(s).width) + 6, h = 16;
  const far = Math.max(g.canvas.width, g.canvas.height);
  let spot = null;
  for (let r = 10; r < far && !spot; r += 6) {
    for (let k = 0; k < 16; k++) {
      const t = -Math.PI / 4 + (k * Math.PI) / 8;
      const bx = Math.round(x + r * Math.cos(t) - w / 2), by = Math.round(y + r * Math.sin(t) - h / 2);
      if (free(bx, by, w, h)) { spot = [bx, by]; break; }
    }
  }
  if (spot) {
    const [bx, by] = spot;
    boxes.push([bx, by, w, h]);
    g.strokeStyle = colour; g.lineWidth = 1;
    g.beginPath(); g.moveTo(x, y);
    g.lineTo(Math.min(Math.max(x, bx), bx + w), Math.min(Math.max(y, by), by + h)); g.stroke();
    g.fillStyle = "rgba(0, 0, 0, 0.75)";
    g.fillRect(bx, by, w, h);
    g.fillStyle = colour;
    g.fillText(s, bx + 3, by + 12);
  }
  g.restore();
}

// What each colour means: [name, colour]; the page shows it beside the canvas, draw2d on it when asked.
export const LEGEND = [["proper", RULE_COLOURS.proper], ["broke width", RULE_COLOURS.width],
  ["broke collision", RULE_COLOURS.collision], ["broke quality", RULE_COLOURS.quality], ["broke depth", RULE_COLOURS.depth],
  ["chosen: opening", CHOSEN_OPENING], ["chosen: plates", CHOSEN_PLATES], ["Gaussian (f·√λ)", ELLIPSE],
  ["selected row", SELECTED]];

function legend(g, canvas) {
  const items = LEGEND;
  g.save();
  g.font = "12px sans-serif";
  const w = 140, h = 16 * items.length + 8, x = canvas.width - w - 6, y = 6;
  g.fillStyle = "rgba(0, 0, 0, 0.65)";
  g.fillRect(x, y, w, h);
  items.forEach(([name, col], i) => {
    g.fillStyle = col;
    g.fillRect(x + 6, y + 8 + 16 * i, 14, 3);
    g.fillStyle = "#ffffff";
    g.fillText(name, x + 26, y + 14 + 16 * i);
  });
  g.restore();
}
