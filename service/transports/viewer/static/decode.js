// Image files in the browser: which kind a file is, PNG (8/16-bit) and baseline TIFF decoding to
// numbers, JPEG to raw rgb8, base64. The page sends PNG/TIFF files to the service as they are (the
// service decodes them and names what is wrong); these decoders only feed the 2-D and 3-D views.

export function kindOf(bytes) {
  const b = bytes;
  if (b.length >= 8 && b[0] === 0x89 && b[1] === 0x50 && b[2] === 0x4e && b[3] === 0x47) return "png";
  if (b.length >= 3 && b[0] === 0xff && b[1] === 0xd8 && b[2] === 0xff) return "jpeg";
  if (b.length >= 4 && ((b[0] === 0x49 && b[1] === 0x49 && b[2] === 0x2a && b[3] === 0) ||
                        (b[0] === 0x4d && b[1] === 0x4d && b[2] === 0 && b[3] === 0x2a))) return "tiff";
  return "unknown";
}

export function base64(bytes) {
  let s = "";
  const step = 0x8000;
  for (let i = 0; i < bytes.length; i += step) {
    s += String.fromCharCode.apply(null, bytes.subarray(i, i + step));
  }
  return btoa(s);
}

export function fromBase64(text) {
  const s = atob(text);
  const out = new Uint8Array(s.length);
  for (let i = 0; i < s.length; i++) out[i] = s.charCodeAt(i);
  return out;
}

async function inflate(bytes, format) {
  const stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream(format));
  return new Uint8Array(await new Response(stream).arrayBuffer());
}

function paeth(a, b, c) {
  const p = a + b - c, pa = Math.abs(p - a), pb = Math.abs(p - b), pc = Math.abs(p - c);
  return pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
}

// -> {width, height, channels, bits, data: Uint8Array | Uint16Array (row-major, interleaved)}
export async function decodePNG(bytes) {
  if (kindOf(bytes) !== "png") throw new Error("not a PNG file");
  const dv = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  let pos = 8, width = 0, height = 0, bits = 0, colorType = 0, interlace = 0, palette = null;
  const idat = [];
  while (pos + 8 <= bytes.length) {
    const len = dv.getUint32(pos);
    const type = String.fromCharCode(...bytes.subarray(pos + 4, pos + 8));
    const body = bytes.subarray(pos + 8, pos + 8 + len);
    if (type === "IHDR") {
      width = dv.getUint32(pos + 8); height = dv.getUint32(pos + 12);
      bits = body[8]; colorType = body[9]; interlace = body[12];
    } else if (type === "PLTE") palette = body;
    else if (type === "IDAT") idat.push(body);
    else if (type === "IEND") break;
    pos += 12 + len;
  }
  const channels = { 0: 1, 2: 3, 3: 1, 4: 2, 6: 4 }[colorType];
  if (!width || !height || channels === undefined) throw new Error("PNG header is unreadable");
  if (interlace) throw new Error("interlaced PNG is not supported by the viewer's decoder");
  if (bits !== 8 && bits !== 16) throw new Error(`${bits}-bit PNG is not supported by the viewer's decoder`);
  let n = 0;
  for (const c of idat) n += c.length;
  const z = new Uint8Array(n);
  n = 0;
  for (const c of idat) { z.set(c, n); n += c.length; }
  const raw = await inflate(z, "deflate");
  const bpp = channels * bits / 8, stride = width * bpp;
  if (raw.length < height * (stride + 1)) throw new Error("PNG data is truncated");
  const out = new Uint8Array(height * stride);
  for (let y = 0; y < height; y++) {
    const f = raw[y * (stride + 1)], src = y * (stride + 1) + 1, dst = y * stride;
    for (let i = 0; i < stride; i++) {
      const x = raw[src + i];
      const a = i >= bpp ? out[dst + i - bpp] : 0;
      const b = y > 0 ? out[dst - stride + i] : 0;
      const c = i >= bpp && y > 0 ? out[dst - stride + i - bpp] : 0;
      out[dst + i] = (f === 0 ? x : f === 1 ? x + a : f === 2 ? x + b : f === 3 ? x + ((a + b) >> 1)
                      : x + paeth(a, b, c)) & 0xff;
    }
  }
  if (colorType === 3) {
    if (!palette) throw new Error("palette PNG without a palette");
    const rgb = new Uint8Array(width * height * 3);
    for (let i = 0; i < width * height; i++) rgb.set(palette.subarray(out[i] * 3, out[i] * 3 + 3), i * 3);
    return { width, height, channels: 3, bits: 8, data: rgb };
  }
  if (bits === 8) return { width, height, channels, bits, data: out };
  const d16 = new Uint16Array(width * height * channels);
  for (let i = 0; i < d16.length; i++) d16[i] = (out[2 * i] << 8) | out[2 * i + 1];
  return { width, height, channels, bits, data: d16 };
}

function lzwDecode(src, expected) {
  const out = new Uint8Array(expected);
  let o = 0, bitPos = 0, width = 9, prev = null;
  let dict = [];
  const reset = () => { dict = []; for (let i = 0; i < 256; i++) dict.push(Uint8Array.of(i)); dict.push(null, null); width = 9; };
  reset();
  const total = src.length * 8;
  while (bitPos + width <= total && o < expected) {
    let code = 0;
    for (let i = 0; i < width; i++, bitPos++) code = (code << 1) | ((src[bitPos >> 3] >> (7 - (bitPos & 7))) & 1);
    if (code === 256) { reset(); prev = null; continue; }
    if (code === 257) break;
    let entry;
    if (code < dict.length && dict[code]) entry = dict[code];
    else if (prev) { entry = new Uint8Array(prev.length + 1); entry.set(prev); entry[prev.length] = prev[0]; }
    else throw new Error("corrupt LZW data");
    if (prev) { const e = new Uint8Array(prev.length + 1); e.set(prev); e[prev.length] = entry[0]; dict.push(e); }
    out.set(entry.subarray(0, Math.min(entry.length, expected - o)), o);
    o += entry.length;
    prev = entry;
    if (dict.length + 1 >= (1 << width) && width < 12) width++;
  }
  return out;
}

// Baseline TIFF, one channel: strips, no/LZW/deflate compression, predictor 1/2/3; uint8/16/32 or float32/64.
// -> {width, height, float: bool, data: Float32Array} (the stored numbers, not scaled)
export async function decodeTIFF(bytes) {
  if (kindOf(bytes) !== "tiff") throw new Error("not a TIFF file");
  const dv = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  const le = bytes[0] === 0x49;
  const u16 = (p) => dv.getUint16(p, le), u32 = (p) => dv.getUint32(p, le);
  const ifd = u32(4), count = u16(ifd), tags = {};
  const size = { 1: 1, 3: 2, 4: 4, 16: 8 };
  for (let i = 0; i < count; i++) {
    const p = ifd + 2 + 12 * i, tag = u16(p), type = u16(p + 2), n = u32(p + 4);
    const sz = size[type] || 1, at = n * sz <= 4 ? p + 8 : u32(p + 8), vals = [];
    for (let k = 0; k < n && k < 1 << 20; k++) {
      vals.push(type === 3 ? u16(at + 2 * k) : type === 4 ? u32(at + 4 * k) : type === 1 ? bytes[at + k] : 0);
    }
    tags[tag] = vals;
  }
  const width = tags[256][0], height = tags[257][0], bps = (tags[258] || [1])[0];
  const comp = (tags[259] || [1])[0], spp = (tags[277] || [1])[0], fmt = (tags[339] || [1])[0];
  const predictor = (tags[317] || [1])[0];
  if (spp !== 1) throw new Error(`TIFF with ${spp} channels; depth needs one`);
  if (!tags[273]) throw new Error("tiled TIFF is not supported by the viewer's decoder");
  const rows = (tags[278] || [height])[0], offs = tags[273], counts = tags[279];
  const bytesPer = bps / 8, rowBytes = width * bytesPer;
  const raw = new Uint8Array(rowBytes * height);
  for (let s = 0; s < offs.length; s++) {
    const nrows = Math.min(rows, height - s * rows);
    if (nrows <= 0) break;
    const want = nrows * rowBytes, src = bytes.subarray(offs[s], offs[s] + counts[s]);
    let strip;
    if (comp === 1) strip = src;
    else if (comp === 5) strip = lzwDecode(src, want);
    else if (comp === 8 || comp === 32946) strip = await inflate(src, "deflate");
    else throw new Error(`TIFF compression ${comp} is not supported by the viewer's decoder`);
    strip = strip.slice(0, want);
    for (let r = 0; r < nrows; r++) {
      const row = strip.subarray(r * rowBytes, (r + 1) * rowBytes);
      if (predictor === 3) {
        for (let i = 1; i < rowBytes; i++) row[i] = (row[i] + row[i - 1]) & 0xff;
        const tmp = row.slice();
        for (let j = 0; j < width; j++) for (let k = 0; k < bytesPer; k++) {
          row[j * bytesPer + (le ? bytesPer - 1 - k : k)] = tmp[k * width + j];
        }
      }
      raw.set(row, (s * rows + r) * rowBytes);
    }
  }
  const rv = new DataView(raw.buffer);
  const data = new Float32Array(width * height);
  const isFloat = fmt === 3;
  for (let i = 0; i < data.length; i++) {
    const p = i * bytesPer;
    data[i] = isFloat ? (bps === 64 ? rv.getFloat64(p, le) : rv.getFloat32(p, le))
      : bps === 8 ? raw[p] : bps === 16 ? rv.getUint16(p, le) : rv.getUint32(p, le);
  }
  if (predictor === 2 && !isFloat) {
    for (let y = 0; y < height; y++) for (let x = 1; x < width; x++) {
      const i = y * width + x;
      data[i] = (data[i] + data[i - 1]) % 2 ** bps;
    }
  }
  return { width, height, float: isFloat, data };
}

// Depth in metres (0 = no reading) from a PNG or TIFF file; integers are scaled by depthScale.
export async function decodeDepth(bytes, depthScale) {
  const kind = kindOf(bytes);
  let width, height, values, isFloat = false;
  if (kind === "png") {
    const p = await decodePNG(bytes);
    if (p.channels !== 1) throw new Error(`depth PNG has ${p.channels} channels; depth needs one`);
    ({ width, height } = p);
    values = p.data;
  } else if (kind === "tiff") {
    const t = await decodeTIFF(bytes);
    ({ width, height } = t);
    values = t.data;
    isFloat = t.float;
  } else throw new Error("depth must be a PNG or TIFF file");
  const out = new Float32Array(width * height);
  const s = isFloat ? 1 : depthScale;
  for (let i = 0; i < out.length; i++) {
    const v = values[i] * s;
    out[i] = Number.isFinite(v) && v > 0 ? v : 0;
  }
  return { width, height, data: out };
}

// A colour file as pixels: {width, height, rgba: Uint8ClampedArray, bitmap}; no colour management.
export async function decodeColour(bytes) {
  const bitmap = await createImageBitmap(new Blob([bytes]), { colorSpaceConversion: "none", premultiplyAlpha: "none" });
  const c = new OffscreenCanvas(bitmap.width, bitmap.height);
  const g = c.getContext("2d", { willReadFrequently: true });
  g.drawImage(bitmap, 0, 0);
  const rgba = g.getImageData(0, 0, bitmap.width, bitmap.height).data;
  return { width: bitmap.width, height: bitmap.height, rgba, bitmap };
}

export function rgbaToRgb8(rgba) {
  const n = rgba.length / 4, out = new Uint8Array(n * 3);
  for (let i = 0; i < n; i++) {
    out[3 * i] = rgba[4 * i]; out[3 * i + 1] = rgba[4 * i + 1]; out[3 * i + 2] = rgba[4 * i + 2];
  }
  return out;
}
