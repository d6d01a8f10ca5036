// The live viewer's page: plain WebGL2, no libraries. It draws the latest
// frame of the solve (GET /api/frame, binary), follows the server's state
// events (GET /api/events), plots the convergence history, and sends the
// controls (POST /api/control) and clicks (POST /api/pick).
"use strict";

const $ = (id) => document.getElementById(id);
const canvas = $("gl");
const gl = canvas.getContext("webgl2", { antialias: true, preserveDrawingBuffer: true });

// What tests and curious users can read: frames drawn, the last one's number.
window.viewer = { framesDrawn: 0, frame: 0, status: null, error: null };

function fail(message) {
  window.viewer.error = message;
  $("message").textContent = message;
}

if (!gl) {
  fail("this browser has no WebGL2: the scene cannot be drawn");
}

// ---------------------------------------------------------------- shaders

function compile(vs, fs) {
  const make = (type, src) => {
    const s = gl.createShader(type);
    gl.shaderSource(s, src);
    gl.compileShader(s);
    if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(s));
    return s;
  };
  const p = gl.createProgram();
  gl.attachShader(p, make(gl.VERTEX_SHADER, vs));
  gl.attachShader(p, make(gl.FRAGMENT_SHADER, fs));
  gl.linkProgram(p);
  if (!gl.getProgramParameter(p, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(p));
  return p;
}

// Linear radiance times 2^exposure, clamped, sRGB-encoded: the CLI's PNG tone map.
const SURFACE_VS = `#version 300 es
in vec3 position; in vec3 colour;
uniform mat4 mvp;
out vec3 v_colour;
void main() { v_colour = colour; gl_Position = mvp * vec4(position, 1.0); }`;
const SURFACE_FS = `#version 300 es
precision highp float;
in vec3 v_colour;
uniform float scale;
uniform float alpha;
uniform bool tone;
out vec4 out_colour;
vec3 srgb(vec3 c) {
  c = clamp(c, 0.0, 1.0);
  return mix(12.92 * c, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, step(0.0031308, c));
}
void main() { out_colour = vec4(tone ? srgb(v_colour * scale) : v_colour, alpha); }`;

const surface = gl && compile(SURFACE_VS, SURFACE_FS);

// ---------------------------------------------------------------- matrices

const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
const add = (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
const mul = (a, s) => [a[0] * s, a[1] * s, a[2] * s];
const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
const norm = (a) => mul(a, 1 / Math.hypot(a[0], a[1], a[2]));

function perspective(fovy, aspect, near, far) {
  const f = 1 / Math.tan(fovy / 2);
  return [f / aspect, 0, 0, 0, 0, f, 0, 0, 0, 0, (far + near) / (near - far), -1, 0, 0, (2 * far * near) / (near - far), 0];
}

function lookAt(eye, target, up) {
  const z = norm(sub(eye, target));
  const x = norm(cross(up, z));
  const y = cross(z, x);
  return [x[0], y[0], z[0], 0, x[1], y[1], z[1], 0, x[2], y[2], z[2], 0, -dot(x, eye), -dot(y, eye), -dot(z, eye), 1];
}

function multiply(a, b) {
  const o = new Array(16).fill(0);
  for (let c = 0; c < 4; c++) for (let r = 0; r < 4; r++) for (let k = 0; k < 4; k++) o[c * 4 + r] += a[k * 4 + r] * b[c * 4 + k];
  return o;
}

// ---------------------------------------------------------------- camera

const cam = { target: [0, 0, 0], up: [0, 1, 0], u: [1, 0, 0], v: [0, 0, 1], yaw: 0, pitch: 0, dist: 1, fov: 40, near: 0.01, far: 100 };

function eye() {
  const cp = Math.cos(cam.pitch);
  const dir = add(add(mul(cam.u, cp * Math.cos(cam.yaw)), mul(cam.v, cp * Math.sin(cam.yaw))), mul(cam.up, Math.sin(cam.pitch)));
  return add(cam.target, mul(dir, cam.dist));
}

function setCamera(info) {
  const lo = info.bounds[0], hi = info.bounds[1];
  const diag = Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]) || 1;
  let e, t, up, fov;
  if (info.camera) {
    e = info.camera.eye; t = info.camera.look_at; up = info.camera.up; fov = info.camera.fov_y_degrees;
  } else {
    t = mul(add(lo, hi), 0.5); up = [0, 1, 0]; fov = 45;
    e = add(t, [0, 0, 1.6 * diag]);
  }
  cam.up = norm(up);
  const d = sub(e, t);
  cam.dist = Math.hypot(d[0], d[1], d[2]) || diag;
  cam.target = t;
  cam.fov = fov;
  // A basis (u, v) of the plane normal to up; the eye's direction in it.
  const helper = Math.abs(cam.up[0]) < 0.9 ? [1, 0, 0] : [0, 0, 1];
  cam.u = norm(cross(cam.up, cross(helper, cam.up)));
  cam.v = cross(cam.up, cam.u);
  const dn = norm(d);
  cam.pitch = Math.asin(Math.max(-1, Math.min(1, dot(dn, cam.up))));
  cam.yaw = Math.atan2(dot(dn, cam.v), dot(dn, cam.u));
  cam.near = diag * 1e-3;
  cam.far = diag * 20 + cam.dist;
}

function viewProjection() {
  const aspect = canvas.width / Math.max(1, canvas.height);
  return multiply(perspective((cam.fov * Math.PI) / 180, aspect, cam.near, cam.far), lookAt(eye(), cam.target, cam.up));
}

// The ray through a pixel (CSS coordinates), for picking.
function ray(px, py) {
  const e = eye();
  const f = norm(sub(cam.target, e));
  const r = norm(cross(f, cam.up));
  const u = cross(r, f);
  const rect = canvas.getBoundingClientRect();
  const t = Math.tan((cam.fov * Math.PI) / 360);
  const x = ((2 * (px - rect.left)) / rect.width - 1) * t * (rect.width / rect.height);
  const y = (1 - (2 * (py - rect.top)) / rect.height) * t;
  return { origin: e, direction: norm(add(f, add(mul(r, x), mul(u, y)))) };
}

// ---------------------------------------------------------------- geometry buffers

function buffers(positions, colours) {
  const vao = gl.createVertexArray();
  gl.bindVertexArray(vao);
  const bind = (data, name) => {
    const b = gl.createBuffer();
    gl.bindBuffer(gl.ARRAY_BUFFER, b);
    gl.bufferData(gl.ARRAY_BUFFER, data, gl.STATIC_DRAW);
    const loc = gl.getAttribLocation(surface, name);
    gl.enableVertexAttribArray(loc);
    gl.vertexAttribPointer(loc, 3, gl.FLOAT, false, 0, 0);
    return b;
  };
  const pb = bind(positions, "position");
  const cb = bind(colours, "colour");
  gl.bindVertexArray(null);
  return { vao, count: positions.length / 3, release: () => { gl.deleteBuffer(pb); gl.deleteBuffer(cb); gl.deleteVertexArray(vao); } };
}

const scene = { tris: null, lines: null, overlay: null, outline: null, boxes: null };

function replace(key, value) {
  if (scene[key]) scene[key].release();
  scene[key] = value;
}

function parseFrame(buf) {
  const dv = new DataView(buf);
  const magic = String.fromCharCode(dv.getUint8(0), dv.getUint8(1), dv.getUint8(2), dv.getUint8(3));
  if (magic !== "RADF") throw new Error("not a frame");
  const number = dv.getUint32(8, true), v = dv.getUint32(12, true), l = dv.getUint32(16, true);
  const f = new Float32Array(buf, 20);
  return { number, positions: f.subarray(0, 3 * v), colours: f.subarray(3 * v, 6 * v), lines: f.subarray(6 * v, 6 * v + 3 * l) };
}

function uniformColour(n, c) {
  const a = new Float32Array(3 * n);
  for (let i = 0; i < n; i++) a.set(c, 3 * i);
  return a;
}

// ---------------------------------------------------------------- exposure

let exposure = 0;
let autoExposed = false;

function autoExposure(colours) {
  const lum = [];
  for (let i = 0; i < colours.length; i += 9) lum.push(Math.max(colours[i], colours[i + 1], colours[i + 2]));
  lum.sort((a, b) => a - b);
  const p = lum[Math.floor(0.9 * (lum.length - 1))] || 0;
  // The first frames may show only the emitters: try again on the next.
  if (!(p > 0)) return false;
  setExposure(Math.round(4 * Math.log2(0.8 / p)) / 4);
  return true;
}

function setExposure(stops) {
  exposure = Math.max(-12, Math.min(12, stops));
  $("exposure").value = exposure;
  $("exposureValue").textContent = exposure.toFixed(2);
  draw();
}

// ---------------------------------------------------------------- drawing

function draw() {
  if (!gl || !scene.tris) return;
  const dpr = window.devicePixelRatio || 1;
  const w = Math.floor(canvas.clientWidth * dpr), h = Math.floor(canvas.clientHeight * dpr);
  if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; }
  gl.viewport(0, 0, canvas.width, canvas.height);
  gl.clearColor(0.08, 0.085, 0.1, 1);
  gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
  gl.enable(gl.DEPTH_TEST);
  gl.useProgram(surface);
  gl.uniformMatrix4fv(gl.getUniformLocation(surface, "mvp"), false, viewProjection());
  gl.uniform1f(gl.getUniformLocation(surface, "scale"), Math.pow(2, exposure));
  const tone = gl.getUniformLocation(surface, "tone");
  const alpha = gl.getUniformLocation(surface, "alpha");
  gl.uniform1f(alpha, 1);
  gl.enable(gl.POLYGON_OFFSET_FILL);
  gl.polygonOffset(1, 1);
  gl.uniform1i(tone, 1);
  gl.bindVertexArray(scene.tris.vao);
  gl.drawArrays(gl.TRIANGLES, 0, scene.tris.count);
  gl.disable(gl.POLYGON_OFFSET_FILL);
  gl.uniform1i(tone, 0);
  if ($("links").checked && scene.overlay) {
    // The link sources over the scene, translucent so that it shows through.
    gl.depthFunc(gl.LEQUAL);
    gl.enable(gl.BLEND);
    gl.blendFunc(gl.SRC_ALPHA, gl.ONE_MINUS_SRC_ALPHA);
    gl.uniform1f(alpha, 0.7);
    gl.bindVertexArray(scene.overlay.vao);
    gl.drawArrays(gl.TRIANGLES, 0, scene.overlay.count);
    gl.uniform1f(alpha, 1);
    gl.disable(gl.BLEND);
    gl.depthFunc(gl.LESS);
  }
  if ($("wire").checked && scene.lines) {
    gl.bindVertexArray(scene.lines.vao);
    gl.drawArrays(gl.LINES, 0, scene.lines.count);
  }
  if ($("clusters").checked && scene.boxes) {
    gl.bindVertexArray(scene.boxes.vao);
    gl.drawArrays(gl.LINES, 0, scene.boxes.count);
  }
  if (scene.outline) {
    gl.disable(gl.DEPTH_TEST);
    gl.bindVertexArray(scene.outline.vao);
    gl.drawArrays(gl.LINES, 0, scene.outline.count);
    gl.enable(gl.DEPTH_TEST);
  }
  gl.bindVertexArray(null);
}

// ---------------------------------------------------------------- frames

let state = null;
let fetching = false;
let shown = { frame: -1, mode: "" };

function modeQuery() {
  const mode = $("mode").value;
  return mode === "level" ? `mode=level&level=${Math.max(0, parseInt($("level").value || "0", 10))}` : `mode=${mode}`;
}

async function fetchFrame() {
  if (fetching || !state || state.frame === 0) return;
  const query = modeQuery();
  if (shown.frame === state.frame && shown.mode === query) return;
  fetching = true;
  try {
    const r = await fetch(`/api/frame?${query}`);
    if (!r.ok) {
      fail((await r.json()).error);
      shown = { frame: state.frame, mode: query };
      return;
    }
    $("message").textContent = "";
    const f = parseFrame(await r.arrayBuffer());
    replace("tris", buffers(f.positions, f.colours));
    replace("lines", buffers(f.lines, uniformColour(f.lines.length / 3, [0.05, 0.05, 0.05])));
    if (!autoExposed) autoExposed = autoExposure(f.colours);
    shown = { frame: f.number, mode: query };
    draw();
    window.viewer.framesDrawn += 1;
    window.viewer.frame = f.number;
  } catch (e) {
    fail(`frame: ${e.message}`);
    // Not again for this frame: the next state event retries.
    shown = { frame: state.frame, mode: query };
  } finally {
    fetching = false;
    // A newer frame may have arrived meanwhile.
    if (state && (state.frame !== shown.frame || modeQuery() !== shown.mode)) setTimeout(fetchFrame, 0);
  }
}

// ---------------------------------------------------------------- state, history, plot

const history = [];
let fetchingHistory = false;

async function fetchHistory() {
  if (fetchingHistory) return;
  fetchingHistory = true;
  try {
    const from = history.length;
    const r = await fetch(`/api/history?from=${from}`);
    if (r.ok) {
      const records = await r.json();
      history.length = from;
      for (const h of records) history.push(h);
      plot();
    }
  } finally {
    fetchingHistory = false;
    if (state && state.steps > history.length) setTimeout(fetchHistory, 50);
  }
}

function describe(s) {
  const last = s.last;
  const lines = [`${s.status.state}${s.status.message ? ": " + s.status.message : ""} · frame ${s.frame} · ${s.leaves} leaves`];
  if (last) {
    // serde_json writes a non-finite number as null.
    const num = (x) => (x == null ? "—" : x.toExponential(3));
    lines.push(`step ${last.iteration} · ${last.seconds.toFixed(2)} s`);
    lines.push(`residual ${num(last.residual)}` + (last.unshot != null ? ` · unshot ${num(last.unshot)}` : ""));
  }
  return lines.join("\n");
}

function onState(s) {
  state = s;
  window.viewer.status = s.status.state;
  $("status").textContent = describe(s);
  if (s.max_level != null) $("level").max = s.max_level;
  $("clusterbox").style.display = s.clusters > 0 ? "" : "none";
  if (s.clusters > 0 && !clusterBoxes) fetchClusters();
  fetchFrame();
  if (s.steps > history.length) fetchHistory();
}

function plot() {
  const c = $("plot"), g = c.getContext("2d");
  const W = c.width, H = c.height, L = 70, R = 14, T = 14, B = 44;
  g.clearRect(0, 0, W, H);
  g.font = "20px system-ui";
  g.fillStyle = "#99a";
  const axis = $("axis").value;
  const series = [["residual", "#7cf"], ["unshot", "#fc6"]]
    .map(([key, colour]) => [key, colour, history.filter((h) => h[key] != null && h[key] > 0).map((h) => [h[axis], Math.log10(h[key])])])
    .filter((s) => s[2].length);
  if (!series.length) { g.fillText("no history yet", L, H / 2); return; }
  // Loops, not spreads: a long run has more points than arguments fit.
  let [x0, x1, ya, yb] = [Infinity, -Infinity, Infinity, -Infinity];
  for (const s of series) for (const [x, y] of s[2]) { x0 = Math.min(x0, x); x1 = Math.max(x1, x); ya = Math.min(ya, y); yb = Math.max(yb, y); }
  x1 = Math.max(x1, x0 + 1e-9);
  const y0 = Math.floor(ya), y1 = Math.max(Math.ceil(yb), y0 + 1);
  const px = (x) => L + ((x - x0) / (x1 - x0)) * (W - L - R);
  const py = (y) => T + ((y1 - y) / (y1 - y0)) * (H - T - B);
  g.strokeStyle = "#555";
  g.strokeRect(L, T, W - L - R, H - T - B);
  for (let y = y0; y <= y1; y++) { g.fillText(`1e${y}`, 8, py(y) + 7); }
  g.fillText(axis === "seconds" ? `${x0.toFixed(2)} s` : `${x0}`, L, H - 14);
  const right = axis === "seconds" ? `${x1.toFixed(2)} s` : `${x1}`;
  g.fillText(right, W - R - g.measureText(right).width, H - 14);
  let legend = L + 10;
  for (const [key, colour, pts] of series) {
    g.strokeStyle = colour; g.lineWidth = 2.5; g.beginPath();
    pts.forEach(([x, y], i) => (i ? g.lineTo(px(x), py(y)) : g.moveTo(px(x), py(y))));
    g.stroke();
    g.fillStyle = colour; g.fillText(key, legend, T + 24); legend += g.measureText(key).width + 20;
  }
}

// ---------------------------------------------------------------- clusters

let clusterBoxes = null;

async function fetchClusters() {
  const r = await fetch("/api/clusters");
  if (!r.ok) return;
  clusterBoxes = await r.json();
  $("depth").max = clusterBoxes.reduce((m, c) => Math.max(m, c.depth), 0);
  showClusters();
}

// The edges of the boxes at the chosen depth, in cyan.
function showClusters() {
  if (!clusterBoxes) return;
  const depth = parseInt($("depth").value || "0", 10);
  const pts = [];
  for (const c of clusterBoxes.filter((c) => c.depth === depth)) {
    const corner = (i) => [i & 1 ? c.max[0] : c.min[0], i & 2 ? c.max[1] : c.min[1], i & 4 ? c.max[2] : c.min[2]];
    for (let i = 0; i < 8; i++) for (const bit of [1, 2, 4]) if (!(i & bit)) pts.push(...corner(i), ...corner(i | bit));
  }
  replace("boxes", pts.length ? buffers(new Float32Array(pts), uniformColour(pts.length / 3, [0.2, 0.9, 1])) : null);
  draw();
}

// ---------------------------------------------------------------- picking

function heat(t) {
  // Dark blue → red → yellow, for the energy a link carries relative to the largest.
  t = Math.max(0, Math.min(1, t));
  return [Math.min(1, 2 * t), Math.max(0, 2 * t - 1), Math.max(0, 0.6 - 1.2 * t)];
}

function showPick(p) {
  const tri = [], col = [];
  const max = p.links.reduce((m, l) => Math.max(m, l.gathered[0] + l.gathered[1] + l.gathered[2]), 1e-30);
  for (const l of p.links) {
    const c = heat(Math.pow((l.gathered[0] + l.gathered[1] + l.gathered[2]) / max, 0.35));
    const v = l.source;
    for (let k = 1; k + 1 < v.length; k++) { tri.push(...v[0], ...v[k], ...v[k + 1]); col.push(...c, ...c, ...c); }
  }
  replace("overlay", tri.length ? buffers(new Float32Array(tri), new Float32Array(col)) : null);
  const out = [];
  for (let k = 0; k < p.polygon.length; k++) out.push(...p.polygon[k], ...p.polygon[(k + 1) % p.polygon.length]);
  replace("outline", buffers(new Float32Array(out), uniformColour(out.length / 3, [1, 1, 1])));
  const L = p.radiance.map((x) => x.toPrecision(4)).join(", ");
  const top = p.links.slice(0, 6).map((l) => `  F·V ${l.transport.toExponential(2)}  F·V·B ${l.gathered.map((x) => x.toPrecision(3)).join(" ")}`);
  $("pickinfo").textContent = `leaf ${p.leaf} · L = (${L})\n` +
    (p.links_known ? `${p.links.length} links (coloured by the energy they carry):\n${top.join("\n")}` : "no links known for this method at this moment");
  draw();
}

async function pickAt(x, y) {
  const body = JSON.stringify(ray(x, y));
  const r = await fetch("/api/pick", { method: "POST", headers: { "content-type": "application/json" }, body });
  if (r.ok) showPick(await r.json());
  else { replace("overlay", null); replace("outline", null); $("pickinfo").textContent = (await r.json()).error; draw(); }
}

// ---------------------------------------------------------------- input

let drag = null;
canvas.addEventListener("mousedown", (e) => { drag = { x: e.clientX, y: e.clientY, moved: false, pan: e.shiftKey }; });
window.addEventListener("mouseup", (e) => {
  if (drag && !drag.moved && e.target === canvas) pickAt(e.clientX, e.clientY);
  drag = null;
});
window.addEventListener("mousemove", (e) => {
  if (!drag) return;
  const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
  if (Math.abs(dx) + Math.abs(dy) > 2) drag.moved = true;
  drag.x = e.clientX; drag.y = e.clientY;
  if (drag.pan) {
    const e0 = eye(), f = norm(sub(cam.target, e0)), r = norm(cross(f, cam.up)), u = cross(r, f);
    const s = (cam.dist * Math.tan((cam.fov * Math.PI) / 360) * 2) / canvas.clientHeight;
    cam.target = add(cam.target, add(mul(r, -dx * s), mul(u, dy * s)));
  } else {
    cam.yaw -= dx * 0.008;
    cam.pitch = Math.max(-1.55, Math.min(1.55, cam.pitch + dy * 0.008));
  }
  draw();
});
canvas.addEventListener("wheel", (e) => { e.preventDefault(); cam.dist *= Math.exp(e.deltaY * 0.001); draw(); }, { passive: false });
window.addEventListener("resize", draw);

async function control(action) {
  const r = await fetch("/api/control", { method: "POST", headers: { "content-type": "application/json" }, body: JSON.stringify({ action }) });
  const body = await r.json();
  if (!r.ok) fail(body.error);
  else if (body.saved) $("message").textContent = `saved ${body.saved}`;
}

for (const a of ["pause", "resume", "step", "stop", "save"]) $(a).addEventListener("click", () => control(a));
$("mode").addEventListener("change", () => { $("levelbox").style.display = $("mode").value === "level" ? "" : "none"; fetchFrame(); });
$("level").addEventListener("change", fetchFrame);
$("wire").addEventListener("change", draw);
$("clusters").addEventListener("change", draw);
$("depth").addEventListener("change", showClusters);
$("links").addEventListener("change", draw);
$("exposure").addEventListener("input", () => setExposure(parseFloat($("exposure").value)));
$("auto").addEventListener("click", () => { autoExposed = false; shown.frame = -1; fetchFrame(); });
$("axis").addEventListener("change", plot);
$("levelbox").style.display = "none";
$("clusterbox").style.display = "none";

// ---------------------------------------------------------------- start

(async function start() {
  try {
    const info = await (await fetch("/api/scene")).json();
    $("title").textContent = `${info.name} · ${info.method}`;
    document.title = `radiosity · ${info.name}`;
    setCamera(info);
  } catch (e) {
    fail(`scene: ${e.message}`);
  }
  const events = new EventSource("/api/events");
  events.addEventListener("state", (e) => onState(JSON.parse(e.data)));
  events.onerror = () => { $("status").textContent = "disconnected: is the server still running?"; };
})();
