// volpipe explore front end: plain JS, no build step.
// The UI edits `state` (see volpipe/explore/state.py) and sends it whole with each render
// request over the WebSocket; the server renders with volpipe's own ray caster.
"use strict";

const $ = (id) => document.getElementById(id);
const vp = {            // test and debugging hooks (read by the browser tests)
  state: null, info: null, frames: 0, lastMeta: null, lastFinal: null, requestId: 0,
  errors: [], idle() {
    return !!(this.lastFinal && this.lastFinal.meta.id === this.requestId && !this.pendingError);
  },
  pendingError: false,
};
window.vp = vp;

let ws = null, wsQueue = null, pendingMeta = null, sentAt = {}, previewTimes = [];
const hist1d = {}, hist2d = {};
let current = 0;        // index of the layer being edited

// ------------------------------------------------------------------ small helpers
const clamp = (x, a, b) => Math.min(b, Math.max(a, x));
const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
const add = (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
const mul = (a, s) => [a[0] * s, a[1] * s, a[2] * s];
const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
const norm = (a) => Math.hypot(a[0], a[1], a[2]);
const unit = (a) => mul(a, 1 / norm(a));
function rotate(v, axis, ang) {           // Rodrigues, right-handed, radians
  const k = unit(axis), c = Math.cos(ang), s = Math.sin(ang);
  return add(add(mul(v, c), mul(cross(k, v), s)), mul(k, dot(k, v) * (1 - c)));
}
const srgbToLin = (c) => (c <= 0.04045 ? c / 12.92 : Math.pow((c + 0.055) / 1.055, 2.4));
const linToSrgb = (c) => (c <= 0.0031308 ? 12.92 * c : 1.055 * Math.pow(c, 1 / 2.4) - 0.055);
function hexToLin(h) {
  return [1, 3, 5].map((i) => +srgbToLin(parseInt(h.substr(i, 2), 16) / 255).toFixed(5));
}
function linToHex(c) {
  return "#" + c.map((v) => Math.round(clamp(linToSrgb(clamp(v, 0, 1)), 0, 1) * 255)
    .toString(16).padStart(2, "0")).join("");
}
const fmt = (x) => (x === null || x === undefined || !isFinite(x) ? "–" : Math.abs(x) >= 1e4 || (Math.abs(x) < 1e-3 && x !== 0) ? x.toExponential(3) : +x.toPrecision(5));
function say(text, ok) { const m = $("message"); m.textContent = text || ""; m.className = ok ? "ok" : ""; }
// The session token of the URL volpipe explore printed: the server wants it on /api and /ws.
const TOKEN = new URLSearchParams(location.search).get("token") || "";
async function api(path, body) {
  const auth = { Authorization: `token ${TOKEN}` };
  const r = await fetch(path, body === undefined ? { headers: auth } : {
    method: "POST", headers: { ...auth, "Content-Type": "application/json" },
    body: JSON.stringify(body) });
  const j = await r.json();
  if (!r.ok) throw new Error(j.error || r.statusText);
  return j;
}
const layer = () => vp.state.layers[current];

// ------------------------------------------------------------------ WebSocket and frames
function connect() {
  ws = new WebSocket(`ws://${location.host}/ws?token=${encodeURIComponent(TOKEN)}`);
  ws.binaryType = "blob";
  ws.onopen = () => { say(""); if (wsQueue) { ws.send(wsQueue); wsQueue = null; } };
  ws.onclose = () => { $("frameinfo").textContent = "disconnected"; setTimeout(connect, 1000); };
  ws.onmessage = async (ev) => {
    if (typeof ev.data === "string") {
      const m = JSON.parse(ev.data);
      if (m.type === "frame") { pendingMeta = m; return; }
      if (m.type === "error") {
        vp.errors.push(m.message);
        if (m.id === vp.requestId || m.id === undefined) vp.pendingError = true;
        say(m.message);
      }
      return;
    }
    const meta = pendingMeta; pendingMeta = null;
    if (!meta) return;
    await showFrame(meta, ev.data);
  };
}

let sendRaf = null, sendInteractive = false;
function requestRender(interactive) {
  // One request per animation frame at most (the newest wins); the server renders the newest.
  // The id advances now, so vp.idle() turns false at once (not only when the frame is sent).
  sendInteractive = !!interactive;
  vp.requestId += 1; vp.pendingError = false;
  if (sendRaf !== null) return;
  sendRaf = requestAnimationFrame(() => {
    sendRaf = null;
    const msg = JSON.stringify({ type: "render", id: vp.requestId, interactive: sendInteractive, state: vp.state });
    sentAt[vp.requestId] = performance.now();
    if (ws && ws.readyState === WebSocket.OPEN) ws.send(msg); else wsQueue = msg;
  });
}

async function showFrame(meta, blob) {
  const bmp = await createImageBitmap(blob);
  const c = $("view"), g = c.getContext("2d");
  if (c.width !== meta.full_width || c.height !== meta.full_height) {
    c.width = meta.full_width; c.height = meta.full_height;
  }
  g.imageSmoothingEnabled = true;
  g.drawImage(bmp, 0, 0, c.width, c.height);
  vp.frames += 1; vp.lastMeta = meta;
  if (meta.stage === "final") vp.lastFinal = { meta, blob };
  if (meta.id === vp.requestId) say("");
  const now = performance.now();
  if (meta.stage === "preview") {
    previewTimes.push(now); previewTimes = previewTimes.filter((t) => now - t < 2000);
  }
  const fps = previewTimes.length > 1 ? (previewTimes.length - 1) / ((now - previewTimes[0]) / 1000) : null;
  const rt = sentAt[meta.id] ? now - sentAt[meta.id] : null;
  $("frameinfo").textContent =
    `${meta.stage} ${meta.width}×${meta.height} step ${fmt(meta.step)}\n` +
    `render ${(meta.render_s * 1000).toFixed(0)} ms` + (rt ? ` · round trip ${rt.toFixed(0)} ms` : "") +
    (fps && meta.stage === "preview" ? ` · ${fps.toFixed(1)} fps` : "") +
    `\n${(meta.samples_per_s / 1e6).toFixed(0)} Msamples/s` +
    (meta.compile_s > 0.05 ? ` · compile ${meta.compile_s.toFixed(1)} s` : "");
}

// ------------------------------------------------------------------ camera: trackball, pan, zoom
function basis(cam) {
  const f = unit(sub(cam.focal_point, cam.position));
  const r = unit(cross(f, cam.view_up));
  return { f, r, u: cross(r, f) };
}
function tbPoint(x, y) {               // Bell's virtual trackball: sphere inside, hyperbola outside
  const d2 = x * x + y * y;
  return d2 <= 0.5 ? [x, y, Math.sqrt(1 - d2)] : [x, y, 0.5 / Math.sqrt(d2)];
}
function ndc(ev) {
  const c = $("view"), b = c.getBoundingClientRect(), s = Math.min(b.width, b.height) / 2;
  return [(ev.clientX - b.left - b.width / 2) / s, -(ev.clientY - b.top - b.height / 2) / s];
}
function trackball(p0, p1) {
  const v0 = unit(tbPoint(...p0)), v1 = unit(tbPoint(...p1));
  const ax = cross(v0, v1), s = norm(ax);
  if (s < 1e-9) return;
  const ang = Math.atan2(s, dot(v0, v1)) * 1.5;
  const cam = vp.state.camera, { f, r, u } = basis(cam);
  // Axis from camera coordinates (x right, y up, z towards the viewer) to world.
  const axw = add(add(mul(r, ax[0]), mul(u, ax[1])), mul(f, -ax[2]));
  // Turning the object by +ang equals turning the camera about the focal point by −ang.
  const off = rotate(sub(cam.position, cam.focal_point), axw, -ang);
  cam.position = add(cam.focal_point, off);
  cam.view_up = rotate(u, axw, -ang);
}
function pan(dx, dy) {
  const cam = vp.state.camera, { f, r, u } = basis(cam), c = $("view");
  const h = c.getBoundingClientRect().height;
  const half = cam.projection === "orthographic" ? cam.parallel_scale
    : norm(sub(cam.position, cam.focal_point)) * Math.tan(cam.view_angle * Math.PI / 360);
  const d = add(mul(r, -dx * 2 * half / h), mul(u, dy * 2 * half / h));
  cam.position = add(cam.position, d); cam.focal_point = add(cam.focal_point, d);
}
function zoom(factor) {
  const cam = vp.state.camera;
  if (cam.projection === "orthographic") cam.parallel_scale *= factor;
  else cam.position = add(cam.focal_point, mul(sub(cam.position, cam.focal_point), factor));
}
function setupView() {
  const c = $("view");
  let drag = null;
  c.addEventListener("contextmenu", (e) => e.preventDefault());
  c.addEventListener("pointerdown", (e) => {
    c.setPointerCapture(e.pointerId);
    const mode = e.button === 2 ? "zoom" : (e.button === 1 || e.shiftKey) ? "pan" : "rotate";
    drag = { mode, p: ndc(e), x: e.clientX, y: e.clientY };
    e.preventDefault();
  });
  c.addEventListener("pointermove", (e) => {
    if (!drag) return;
    if (drag.mode === "rotate") { const p = ndc(e); trackball(drag.p, p); drag.p = p; }
    else if (drag.mode === "pan") pan(e.clientX - drag.x, e.clientY - drag.y);
    else zoom(Math.exp((e.clientY - drag.y) * 0.005));
    drag.x = e.clientX; drag.y = e.clientY;
    requestRender(true);
  });
  const end = () => { if (drag) { drag = null; requestRender(false); } };
  c.addEventListener("pointerup", end);
  c.addEventListener("pointercancel", end);
  let wheelTimer = null;
  c.addEventListener("wheel", (e) => {
    e.preventDefault(); zoom(Math.exp(e.deltaY * 0.001)); requestRender(true);
    clearTimeout(wheelTimer); wheelTimer = setTimeout(() => requestRender(false), 200);
  }, { passive: false });
  $("reset-camera").onclick = () => {
    vp.state.camera = JSON.parse(JSON.stringify(vp.info.state.camera)); requestRender(false);
  };
}

// ------------------------------------------------------------------ 1-D transfer-function editor
const TF = { pad: 6, barH: 14 };
function sOf(v, L) { return L.scale === "log10" ? (v > 0 ? Math.log10(v) : -Infinity) : v; }
function xOfValue(v, L, W) {
  const lo = sOf(L.range[0], L), hi = sOf(L.range[1], L);
  return TF.pad + (sOf(v, L) - lo) / (hi - lo) * (W - 2 * TF.pad);
}
function valueOfX(x, L, W) {
  const lo = sOf(L.range[0], L), hi = sOf(L.range[1], L);
  const s = lo + clamp((x - TF.pad) / (W - 2 * TF.pad), 0, 1) * (hi - lo);
  return L.scale === "log10" ? Math.pow(10, s) : s;
}
const ymax = () => +$("ymax").value;
function yOfA(a, H) { return TF.pad + (1 - clamp(a / ymax(), 0, 1)) * (H - 2 * TF.pad - TF.barH); }
function aOfY(y, H) { return clamp((1 - (y - TF.pad) / (H - 2 * TF.pad - TF.barH)) * ymax(), 0, 1); }
function rangeOK(L) {
  return isFinite(L.range[0]) && isFinite(L.range[1]) && L.range[0] < L.range[1] &&
    (L.scale !== "log10" || L.range[0] > 0);
}
function opacityCurve(L, v) {          // the same rules as volpipe.transfer (points + gaussians)
  const s = sOf(clamp(v, L.range[0], L.range[1]), L);
  let a = 0;
  if (L.opacity_mode === "points") {
    const P = L.points;
    if (P.length) {
      const ps = P.map((p) => sOf(p[0], L));
      if (s <= ps[0]) a = P[0][1];
      else if (s >= ps[ps.length - 1]) a = P[P.length - 1][1];
      else for (let i = 1; i < P.length; i++) if (s <= ps[i]) {
        const t = (s - ps[i - 1]) / (ps[i] - ps[i - 1]); a = P[i - 1][1] + t * (P[i][1] - P[i - 1][1]); break;
      }
    }
  } else {
    for (const c of L.channels) if (c.enabled)
      a += c.height * Math.exp(-0.5 * Math.pow((s - sOf(c.mean, L)) / c.width, 2));
  }
  return clamp(a, 0, 1);
}
function drawTF1D() {
  const c = $("tf1d"), g = c.getContext("2d"), W = c.width, H = c.height, L = layer();
  g.clearRect(0, 0, W, H);
  if (!L) return;
  if (!rangeOK(L)) {
    g.fillStyle = "#ffb35c"; g.fillText("invalid range: need lo < hi (and lo > 0 for log10)", 10, 20); return;
  }
  // The bars are binned over the transfer function's range (fetched once per range); until
  // that arrives the data-range histogram stands in.
  const vk = viewKey(L);
  let h = hist1d[vk];
  if (!h) { h = hist1d[histKey(L)]; fetchViewHist(L, vk); }
  if (h && h.counts.length) {         // log counts, as bars
    const m = Math.max(...h.log_counts) || 1;
    g.fillStyle = "#555";
    for (let i = 0; i < h.counts.length; i++) {
      const x0 = xOfValue(h.edges[i], L, W), x1 = xOfValue(h.edges[i + 1], L, W);
      if (x1 < 0 || x0 > W || !isFinite(x0) || !isFinite(x1)) continue;
      const y = yOfA(ymax() * h.log_counts[i] / m, H);
      g.fillRect(x0, y, Math.max(1, x1 - x0), H - TF.barH - TF.pad - y);
    }
  }
  // colour bar
  const lut = L.color ? null : (typeof L.colormap === "string" ? vp.info.colormaps[L.colormap] : L.colorbar);
  for (let x = TF.pad; x < W - TF.pad; x++) {
    const t = (x - TF.pad) / (W - 2 * TF.pad);
    let rgb;
    if (L.color) rgb = L.color.map((v) => Math.round(linToSrgb(clamp(v, 0, 1)) * 255));
    else if (lut) rgb = lut[Math.round(t * (lut.length - 1))];
    else rgb = [128, 128, 128];
    g.fillStyle = `rgb(${rgb[0]},${rgb[1]},${rgb[2]})`;
    g.fillRect(x, H - TF.barH, 1, TF.barH);
  }
  // opacity curve
  g.strokeStyle = "#fff"; g.lineWidth = 1.5; g.beginPath();
  for (let x = TF.pad; x <= W - TF.pad; x++) {
    const y = yOfA(opacityCurve(L, valueOfX(x, L, W)), H);
    if (x === TF.pad) g.moveTo(x, y); else g.lineTo(x, y);
  }
  g.stroke();
  if (L.opacity_mode === "points") {
    g.fillStyle = "#ffd24c";
    for (const p of L.points) {
      g.beginPath(); g.arc(xOfValue(p[0], L, W), yOfA(p[1], H), 4, 0, 2 * Math.PI); g.fill();
    }
  }
  g.fillStyle = "#aaa"; g.font = "11px sans-serif";
  g.fillText(fmt(L.range[0]), TF.pad, 12);
  const t = fmt(L.range[1]) + "", tw = g.measureText(t).width;
  g.fillText(t, W - TF.pad - tw, 12);
  g.fillText(`opacity ≤ ${ymax()} per voxel · ${L.scale}`, W / 2 - 60, 12);
  if (h && h.message) { g.fillStyle = "#ffb35c"; g.fillText(h.message, 10, 28); }
}
vp.pointXY = (i) => {                  // page coordinates of control point i (for the tests)
  const c = $("tf1d"), b = c.getBoundingClientRect(), L = layer(), p = L.points[i];
  return [b.left + xOfValue(p[0], L, c.width) * b.width / c.width,
          b.top + yOfA(p[1], c.height) * b.height / c.height];
};
function setupTF1D() {
  const c = $("tf1d");
  let drag = -1;
  const pos = (e) => { const b = c.getBoundingClientRect();
    return [(e.clientX - b.left) * c.width / b.width, (e.clientY - b.top) * c.height / b.height]; };
  const hit = (x, y) => {
    const L = layer();
    for (let i = 0; i < L.points.length; i++) {
      const p = L.points[i];
      if (Math.hypot(xOfValue(p[0], L, c.width) - x, yOfA(p[1], c.height) - y) < 7) return i;
    }
    return -1;
  };
  c.addEventListener("contextmenu", (e) => e.preventDefault());
  c.addEventListener("pointerdown", (e) => {
    const L = layer(); if (!L || L.opacity_mode !== "points" || !rangeOK(L)) return;
    const [x, y] = pos(e); let i = hit(x, y);
    if (e.button === 2) { if (i >= 0 && L.points.length > 1) { L.points.splice(i, 1); changed(false); } return; }
    if (i < 0) {                      // new point
      L.points.push([valueOfX(x, L, c.width), aOfY(y, c.height)]);
      L.points.sort((a, b) => a[0] - b[0]); i = hit(x, y);
    }
    drag = i; c.setPointerCapture(e.pointerId); changed(true);
  });
  c.addEventListener("pointermove", (e) => {
    if (drag < 0) return;
    const L = layer(), [x, y] = pos(e);
    const p = L.points[drag];
    p[0] = valueOfX(x, L, c.width); p[1] = +aOfY(y, c.height).toFixed(6);
    // keep the order: a point cannot pass its neighbours
    const eps = (L.range[1] - L.range[0]) * 1e-6;
    if (drag > 0) p[0] = Math.max(p[0], L.points[drag - 1][0] + eps);
    if (drag < L.points.length - 1) p[0] = Math.min(p[0], L.points[drag + 1][0] - eps);
    changed(true);
  });
  const end = () => { if (drag >= 0) { drag = -1; changed(false); } };
  c.addEventListener("pointerup", end); c.addEventListener("pointercancel", end);
  c.addEventListener("dblclick", (e) => {
    const L = layer(), [x, y] = pos(e), i = hit(x, y);
    if (i >= 0 && L.points.length > 1) { L.points.splice(i, 1); changed(false); }
  });
}
function drawChannels() {
  const L = layer(), box = $("channels");
  box.innerHTML = "";
  const on = L && L.opacity_mode === "channels";
  $("channels-tools").style.display = on ? "" : "none";
  if (!on) return;
  L.channels.forEach((ch, i) => {
    const row = document.createElement("div"); row.className = "row";
    row.innerHTML = `<label><input type="checkbox" ${ch.enabled ? "checked" : ""} data-k="enabled"> A${i + 1}</label>
      <label>mean <input type="number" step="any" value="${ch.mean}" data-k="mean"></label>
      <label>width <input type="number" step="any" min="0" value="${ch.width}" data-k="width"></label>
      <label>height <input type="number" step="0.01" min="0" max="1" value="${ch.height}" data-k="height"></label>
      <button type="button" data-k="del">×</button>`;
    row.querySelectorAll("input").forEach((inp) => inp.addEventListener("change", () => {
      ch[inp.dataset.k] = inp.type === "checkbox" ? inp.checked : parseFloat(inp.value); changed(false);
    }));
    row.querySelector("button").onclick = () => { L.channels.splice(i, 1); refreshLayer(); changed(false); };
    box.appendChild(row);
  });
}

// ------------------------------------------------------------------ 2-D editor (value × |∇f|)
function drawTF2D() {
  const c = $("tf2d"), g = c.getContext("2d"), W = c.width, H = c.height, L = layer();
  g.clearRect(0, 0, W, H);
  const h = L && hist2d[`${vp.state.timestep}/${L.field}`];
  if (!h || !h.log_counts.length) {
    g.fillStyle = "#aaa"; g.fillText(h && h.message ? h.message : "loading histogram…", 10, 20); return;
  }
  const nv = h.log_counts.length, ng = h.log_counts[0].length;
  let m = 0; for (const row of h.log_counts) for (const v of row) m = Math.max(m, v);
  const img = g.createImageData(nv, ng);
  for (let i = 0; i < nv; i++) for (let j = 0; j < ng; j++) {
    const t = Math.sqrt(h.log_counts[i][j] / (m || 1)), k = ((ng - 1 - j) * nv + i) * 4;
    img.data[k] = img.data[k + 1] = img.data[k + 2] = Math.round(t * 200); img.data[k + 3] = 255;
  }
  const tmp = document.createElement("canvas"); tmp.width = nv; tmp.height = ng;
  tmp.getContext("2d").putImageData(img, 0, 0);
  g.imageSmoothingEnabled = false; g.drawImage(tmp, 0, 0, W, H);
  const v0 = h.value_edges[0], v1 = h.value_edges[nv], gmax = h.gradient_max;
  const X = (v) => (v - v0) / (v1 - v0) * W, Y = (gm) => H - gm / gmax * H;
  for (const t of L.triangles) {
    const col = linToHex(t.color || [1, 1, 1]);
    g.strokeStyle = col; g.fillStyle = col + "55"; g.beginPath();
    g.moveTo(X(t.value), Y(0)); g.lineTo(X(t.value - t.width), Y(t.gradient));
    g.lineTo(X(t.value + t.width), Y(t.gradient)); g.closePath(); g.fill(); g.stroke();
  }
  const voxel = vp.info.voxel;
  for (const s of L.levoy) {          // wedge |f − f_v| ≤ r |∇f|
    const col = linToHex(s.color || [1, 1, 1]), r = s.radius * voxel;
    g.strokeStyle = col; g.fillStyle = col + "44"; g.beginPath();
    g.moveTo(X(s.value), Y(0)); g.lineTo(X(s.value - r * gmax), Y(gmax));
    g.lineTo(X(s.value + r * gmax), Y(gmax)); g.closePath(); g.fill(); g.stroke();
  }
  g.fillStyle = "#ccc"; g.font = "11px sans-serif";
  g.fillText(`value ${fmt(v0)} … ${fmt(v1)} · |∇f| up to ${fmt(gmax)}`, 6, 12);
  vp.tf2dAxes = { X, Y, v0, v1, gmax };
}
vp.apexXY = (i) => {                   // page coordinates of triangle i's apex (for the tests)
  const c = $("tf2d"), b = c.getBoundingClientRect(), A = vp.tf2dAxes, t = layer().triangles[i];
  return [b.left + A.X(t.value) * b.width / c.width, b.top + (A.Y(0) - 2) * b.height / c.height];
};
function setupTF2D() {
  const c = $("tf2d");
  let drag = null;
  const pos = (e) => { const b = c.getBoundingClientRect();
    return [(e.clientX - b.left) * c.width / b.width, (e.clientY - b.top) * c.height / b.height]; };
  c.addEventListener("pointerdown", (e) => {
    const A = vp.tf2dAxes, L = layer(); if (!A) return;
    const [x, y] = pos(e);
    L.levoy.forEach((lv, i) => {
      if (Math.hypot(A.X(lv.value) - x, A.Y(0) - y) < 8) drag = { i, part: "levoy" };
    });
    L.triangles.forEach((t, i) => {
      if (Math.hypot(A.X(t.value) - x, A.Y(0) - y) < 8) drag = { i, part: "apex" };
      else if (Math.hypot(A.X(t.value + t.width) - x, A.Y(t.gradient) - y) < 8 ||
               Math.hypot(A.X(t.value - t.width) - x, A.Y(t.gradient) - y) < 8) drag = { i, part: "top" };
    });
    if (drag) { c.setPointerCapture(e.pointerId); }
  });
  c.addEventListener("pointermove", (e) => {
    if (!drag) return;
    const A = vp.tf2dAxes, [x, y] = pos(e);
    const v = A.v0 + x / c.width * (A.v1 - A.v0), gm = (1 - y / c.height) * A.gmax;
    const t = drag.part === "levoy" ? layer().levoy[drag.i] : layer().triangles[drag.i];
    if (drag.part === "apex" || drag.part === "levoy") t.value = v;
    else { t.width = Math.max(Math.abs(v - t.value), (A.v1 - A.v0) * 1e-3); t.gradient = Math.max(gm, A.gmax * 1e-3); }
    changed(true); drawPrims2D();
  });
  const end = () => { if (drag) { drag = null; changed(false); } };
  c.addEventListener("pointerup", end); c.addEventListener("pointercancel", end);
  $("add-triangle").onclick = () => {
    const A = vp.tf2dAxes, L = layer(); if (!A) return;
    L.triangles.push({ value: (A.v0 + A.v1) / 2, width: (A.v1 - A.v0) / 8, gradient: A.gmax / 2,
                       opacity: 0.5, color: [1, 0.6, 0.2], falloff: 0.3 });
    drawPrims2D(); changed(false);
  };
  $("add-levoy").onclick = () => {
    const A = vp.tf2dAxes, L = layer(); if (!A) return;
    L.levoy.push({ value: (A.v0 + A.v1) / 2, radius: 1.0, opacity: 0.8, color: [0.9, 0.9, 0.9] });
    drawPrims2D(); changed(false);
  };
  $("tf2d-section").addEventListener("toggle", () => { if ($("tf2d-section").open) loadHist2D(); });
}
function drawPrims2D() {
  const L = layer(), box = $("prims2d"); box.innerHTML = "";
  if (!L) return;
  const rows = (list, kind, keys) => list.forEach((p, i) => {
    const row = document.createElement("div"); row.className = "row prim";
    row.innerHTML = `<b>${kind} ${i + 1}</b>` + keys.map((k) =>
      `<label>${k} <input type="number" step="any" value="${+(+p[k]).toPrecision(6)}" data-k="${k}"></label>`).join("") +
      `<input type="color" value="${linToHex(p.color || [1, 1, 1])}"> <button type="button">×</button>`;
    row.querySelectorAll("input[type=number]").forEach((inp) => inp.addEventListener("change", () => {
      p[inp.dataset.k] = parseFloat(inp.value); changed(false);
    }));
    row.querySelector("input[type=color]").addEventListener("change", (e) => { p.color = hexToLin(e.target.value); changed(false); });
    row.querySelector("button").onclick = () => { list.splice(i, 1); drawPrims2D(); changed(false); };
    box.appendChild(row);
  });
  rows(L.triangles, "triangle", ["value", "width", "gradient", "opacity", "falloff"]);
  rows(L.levoy, "Levoy", ["value", "radius", "opacity"]);
}
async function loadHist2D() {
  const L = layer(); if (!L) return;
  const key = `${vp.state.timestep}/${L.field}`;
  if (!hist2d[key]) {
    try { hist2d[key] = await api(`/api/histogram2d?timestep=${vp.state.timestep}&field=${encodeURIComponent(L.field)}`); }
    catch (e) { say(e.message); return; }
  }
  drawTF2D();
}

// ------------------------------------------------------------------ controls ↔ state
const histKey = (L) => `${vp.state.timestep}/${L.field}/${L.scale}`;
const viewKey = (L) => `${histKey(L)}/${L.range[0]}/${L.range[1]}`;
const inflight = new Set();
function fetchViewHist(L, vk) {
  if (inflight.has(vk)) return;
  inflight.add(vk);
  api(`/api/histogram?timestep=${vp.state.timestep}&field=${encodeURIComponent(L.field)}` +
      `&scale=${L.scale}&lo=${L.range[0]}&hi=${L.range[1]}`)
    .then((r) => { hist1d[vk] = r; if (layer() && viewKey(layer()) === vk) drawTF1D(); })
    .catch(() => {})            // a bad range is reported by the render request already
    .finally(() => inflight.delete(vk));
}
async function loadHist(L) {
  const key = histKey(L);
  if (!hist1d[key]) {
    try {
      hist1d[key] = await api(`/api/histogram?timestep=${vp.state.timestep}&field=${encodeURIComponent(L.field)}&scale=${L.scale}`);
    } catch (e) { say(e.message); return null; }
  }
  return hist1d[key];
}
function changed(interactive) {
  drawTF1D(); if ($("tf2d-section").open) drawTF2D();
  requestRender(interactive);
}
function fillSelect(sel, items, value) {
  sel.innerHTML = items.map((n) => `<option>${n}</option>`).join(""); sel.value = value;
}
function refreshAll() {
  const S = vp.state, R = S.render;
  fillSelect($("mode"), vp.info.capabilities.modes, R.mode);
  $("isovalue").value = R.isovalue ?? ""; $("step").value = R.step;
  $("projection").value = S.camera.projection; $("view-angle").value = S.camera.view_angle;
  $("background").value = linToHex(S.image.background || [0, 0, 0]);
  $("width").value = S.image.width; $("height").value = S.image.height; $("jitter").checked = !!R.jitter;
  $("bbox").checked = !!S.image.bbox;
  $("scene-name").value = S.name || "";
  const sh = S.shading;
  $("shading").checked = !!sh.enabled; $("sh-model").value = sh.model;
  $("sh-ambient").value = sh.ambient; $("sh-diffuse").value = sh.diffuse;
  $("sh-specular").value = sh.specular; $("sh-shininess").value = sh.shininess;
  $("timestep").value = S.timestep; timestepLabel();
  current = Math.min(current, S.layers.length - 1);
  refreshLayer();
}
function refreshLayer() {
  const S = vp.state, L = layer();
  fillSelect($("layer-select"), S.layers.map((l, i) => `${i + 1}: ${l.field || "(no field)"}`),
    `${current + 1}: ${L.field || "(no field)"}`);
  fillSelect($("field"), vp.fields, L.field);
  $("layer-enabled").checked = L.enabled !== false;
  $("scale").value = L.scale; $("range-lo").value = L.range[0]; $("range-hi").value = L.range[1];
  const cmNames = Object.keys(vp.info.colormaps);
  if (L.colormap && typeof L.colormap === "object") {   // control points from a preset
    const lab = "preset: " + (L.preset_name || "control points");
    fillSelect($("colormap"), [lab].concat(cmNames), lab);
  } else fillSelect($("colormap"), cmNames, L.colormap);
  $("use-color").checked = !!L.color; if (L.color) $("color").value = linToHex(L.color);
  $("opmode-" + L.opacity_mode).checked = true;
  drawChannels(); drawPrims2D();
  loadHist(L).then(() => drawTF1D());
  if ($("tf2d-section").open) loadHist2D();
  drawTF1D();
}
function timestepLabel() {
  const t = vp.info.timesteps[vp.state.timestep];
  $("timestep-label").textContent = t ? `${t.name}` + (t.id !== null ? ` (id ${t.id})` : "") : "";
}
const num = (id) => { const v = $(id).value.trim(); return v === "" ? NaN : Number(v); };
function setupControls() {
  const S = () => vp.state;
  $("mode").onchange = () => {
    S().render.mode = $("mode").value;
    if (S().render.mode === "isosurface" && (S().render.isovalue === null || S().render.isovalue === undefined)) {
      const L = layer(); S().render.isovalue = +((L.range[0] + L.range[1]) / 2).toPrecision(6);
      $("isovalue").value = S().render.isovalue;
    }
    requestRender(false);
  };
  $("isovalue").onchange = () => { const v = num("isovalue"); S().render.isovalue = isNaN(v) ? null : v; requestRender(false); };
  $("step").onchange = () => { S().render.step = num("step"); requestRender(false); };
  $("projection").onchange = () => { S().camera.projection = $("projection").value; requestRender(false); };
  $("view-angle").onchange = () => { S().camera.view_angle = num("view-angle"); requestRender(false); };
  $("background").onchange = () => { S().image.background = hexToLin($("background").value); requestRender(false); };
  $("width").onchange = () => { S().image.width = Math.round(num("width")); requestRender(false); };
  $("height").onchange = () => { S().image.height = Math.round(num("height")); requestRender(false); };
  $("jitter").onchange = () => { S().render.jitter = $("jitter").checked; requestRender(false); };
  $("bbox").onchange = () => { S().image.bbox = $("bbox").checked; requestRender(false); };
  $("scene-name").onchange = () => { S().name = $("scene-name").value; };
  const shade = () => {
    const sh = S().shading;
    sh.enabled = $("shading").checked; sh.model = $("sh-model").value;
    for (const k of ["ambient", "diffuse", "specular", "shininess"]) sh[k] = num("sh-" + k);
    requestRender(false);
  };
  for (const id of ["shading", "sh-model", "sh-ambient", "sh-diffuse", "sh-specular", "sh-shininess"]) $(id).onchange = shade;
  const ts = $("timestep");
  ts.oninput = () => { S().timestep = +ts.value; timestepLabel(); requestRender(true); };
  ts.onchange = () => { S().timestep = +ts.value; timestepLabel(); refreshLayer(); requestRender(false); };
  $("layer-select").onchange = () => { current = $("layer-select").selectedIndex; refreshLayer(); };
  $("add-layer").onclick = async () => {
    const used = S().layers.map((l) => l.field);
    const f = vp.fields.find((n) => !used.includes(n));
    if (!f) { say("every field already has a layer"); return; }
    S().layers.push({ field: f, enabled: true, range: [0, 1], scale: "linear", colormap: "viridis", color: null,
                      opacity_mode: "points", points: [], channels: [], levoy: [], triangles: [], extra: {} });
    current = S().layers.length - 1;
    await fieldChanged(f); refreshLayer(); requestRender(false);
  };
  $("remove-layer").onclick = () => {
    if (S().layers.length <= 1) { say("the scene needs at least one layer"); return; }
    S().layers.splice(current, 1); current = 0; refreshLayer(); requestRender(false);
  };
  $("layer-enabled").onchange = () => { layer().enabled = $("layer-enabled").checked; requestRender(false); };
  $("field").onchange = async () => { await fieldChanged($("field").value); refreshLayer(); requestRender(false); };
  $("scale").onchange = async () => {
    const L = layer(); L.scale = $("scale").value;
    if (L.scale === "log10" && !(L.range[0] > 0)) {   // move lo to the smallest positive value
      const h = await loadHist(L);
      if (h && h.positive_min) L.range[0] = h.positive_min;
    }
    refreshLayer(); requestRender(false);
  };
  const rng = () => { layer().range = [num("range-lo"), num("range-hi")]; drawTF1D(); requestRender(false); };
  $("range-lo").onchange = rng; $("range-hi").onchange = rng;
  $("range-reset").onclick = async () => {
    const L = layer(), h = await loadHist(L);
    if (h && h.min !== null) { L.range = [L.scale === "log10" ? h.positive_min : h.min, h.max]; refreshLayer(); requestRender(false); }
  };
  $("colormap").onchange = () => {
    if ($("colormap").value.startsWith("preset: ")) return;
    const L = layer(); L.colormap = $("colormap").value; L.color = null; delete L.colorbar; delete L.preset_name;
    $("use-color").checked = false; refreshLayer(); changed(false);
  };
  const col = () => { layer().color = $("use-color").checked ? hexToLin($("color").value) : null; changed(false); };
  $("use-color").onchange = col; $("color").onchange = col;
  for (const m of ["points", "channels"]) $("opmode-" + m).onchange = () => {
    const L = layer(); L.opacity_mode = m;
    if (m === "channels" && !L.channels.length) {
      const sm = (sOf(L.range[0], L) + sOf(L.range[1], L)) / 2;
      L.channels.push({ enabled: true, mean: L.scale === "log10" ? Math.pow(10, sm) : sm,
                        width: (sOf(L.range[1], L) - sOf(L.range[0], L)) / 10, height: 0.05 });
    }
    if (m === "points" && !L.points.length) L.points = [[L.range[0], 0], [L.range[1], 0.05]];
    drawChannels(); changed(false);
  };
  $("add-channel").onclick = () => {
    const L = layer(), sm = (sOf(L.range[0], L) + sOf(L.range[1], L)) / 2;
    L.channels.push({ enabled: true, mean: L.scale === "log10" ? Math.pow(10, sm) : sm,
                      width: (sOf(L.range[1], L) - sOf(L.range[0], L)) / 10, height: 0.05 });
    drawChannels(); changed(false);
  };
  $("ymax").onchange = drawTF1D;
  $("save").onclick = async () => {
    try {
      const r = await api("/api/save", { path: $("save-path").value, state: vp.state });
      $("yaml").textContent = r.yaml; say(`saved ${r.path} — render it with: ${r.command}`, true);
      vp.saved = r;
    } catch (e) { say(e.message); }
  };
  $("download").onclick = async () => {
    try {
      const r = await api("/api/scene", { state: vp.state });
      $("yaml").textContent = r.yaml;
      const a = document.createElement("a");
      a.href = URL.createObjectURL(new Blob([r.yaml], { type: "text/yaml" }));
      a.download = ($("save-path").value.split("/").pop() || "scene.yaml"); a.click();
    } catch (e) { say(e.message); }
  };
  const loaded = (r) => { vp.state = r.state; current = 0; refreshAll(); requestRender(false); say("scene loaded", true); };
  $("load").onclick = async () => {
    try { loaded(await api("/api/load", { path: $("load-path").value, timestep: vp.state.timestep })); }
    catch (e) { say(e.message); }
  };
  const presetLoaded = (r) => { vp.state.layers[current] = r.layer; refreshLayer(); changed(false); say(r.note, true); };
  $("preset-load").onclick = async () => {
    try { presetLoaded(await api("/api/preset/load", { path: $("preset-path").value, name: $("preset-name").value, layer: layer() })); }
    catch (e) { say(e.message); }
  };
  $("preset-upload").onchange = async (e) => {
    const f = e.target.files[0]; if (!f) return;
    try { presetLoaded(await api("/api/preset/load", { json: await f.text(), name: $("preset-name").value, layer: layer() })); }
    catch (err) { say(err.message); }
  };
  $("preset-save").onclick = async () => {
    try {
      const path = $("preset-path").value.trim();
      const r = await api("/api/preset/save", { state: vp.state, layer: current, name: $("preset-name").value || layer().field,
                                                path: path || undefined });
      if (r.path) { say(`saved preset ${r.name} into ${r.path}`, true); return; }
      const a = document.createElement("a");
      a.href = URL.createObjectURL(new Blob([r.json], { type: "application/json" }));
      a.download = `${r.name}.json`; a.click(); say(`downloaded preset ${r.name}`, true);
    } catch (e) { say(e.message); }
  };
  $("upload").onchange = async (e) => {
    const f = e.target.files[0]; if (!f) return;
    try { loaded(await api("/api/load", { yaml: await f.text(), timestep: vp.state.timestep })); }
    catch (err) { say(err.message); }
  };
}
async function fieldChanged(f) {
  const L = layer(); L.field = f;
  const h = await loadHist(L);
  if (!h) return;
  if (h.min === null) { say(h.message); return; }   // empty field: keep the old range, say why
  let lo = L.scale === "log10" ? h.positive_min : h.min, hi = h.max;
  if (lo === null) { L.scale = "linear"; lo = h.min; }
  if (!(hi > lo)) { const pad = Math.abs(lo) * 0.5 || 0.5; lo -= pad; hi += pad; say(h.message); }
  L.range = [lo, hi];
  L.points = [[lo, 0], [L.scale === "log10" ? Math.pow(10, (Math.log10(lo) + Math.log10(hi)) / 2) : (lo + hi) / 2, 0.01], [hi, 0.05]];
  L.levoy = []; L.triangles = [];
}

// ------------------------------------------------------------------ start
async function main() {
  vp.info = await api("/api/info");
  vp.fields = vp.info.fields;
  vp.state = JSON.parse(JSON.stringify(vp.info.state));
  $("input-name").textContent = `${vp.info.input} — data directory ${vp.info.root}`;
  $("timestep").max = vp.info.timesteps.length - 1;
  $("timestep").disabled = vp.info.timesteps.length < 2;
  const caps = vp.info.capabilities;
  $("shading-note").textContent = caps.shading ? "" :
    "This volpipe's scene format has no shading key yet: shading is not rendered or saved.";
  $("tf2d-note").textContent = caps.tf2d ? "" :
    "This volpipe's scene format has no levoy/triangles keys yet: 2-D widgets are edited but not rendered or saved.";
  setupView(); setupTF1D(); setupTF2D(); setupControls();
  refreshAll();
  connect();
  requestRender(false);
}
main().catch((e) => say("start failed: " + e.message));
