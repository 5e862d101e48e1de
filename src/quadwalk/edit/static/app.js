// quadwalk editor: a 2D top view of the path graph (SVG) and a three.js view of
// the dog walking it. All geometry and motion come from the API:
//   POST /api/path   -> segments, candidate tangents, senses
//   POST /api/walk   -> GLB of the walk (+ metrics in the X-Quadwalk-Check header)
//   POST /api/bvh    -> the same walk as BVH text
//   POST /api/render -> a render job to poll, then its MP4
//   POST /api/route  -> a path graph through the points clicked in route mode
//   POST /api/rig    -> an uploaded .glb rig's id, bones, chains and limits; /api/walk with
//                       "rig": id then answers that rig walking instead of the dog
// Every error answer is {"error", "field", "circles", "tangents", "segments"} (and
// /api/route's "obstacles"): the circles and obstacles (1-based) and tangents (0-based)
// it names are drawn in red.
// window.quadwalkEditor exposes the state for tests and the curious.
import * as THREE from "three";
import { GLTFLoader } from "three/addons/loaders/GLTFLoader.js";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";

const $ = (id) => document.getElementById(id);
const SVGNS = "http://www.w3.org/2000/svg";
// The server walks the Fig. 2 loop in < 100 ms: a short pause after the last edit is
// enough to avoid a walk per pointer move, and the preview still follows a drag closely.
const WALK_DEBOUNCE_MS = 200;
const LAPS_RANGE = [0.25, 10];
const VIDEO_SIZE = { width: 640, height: 360 };
const POLL_MS = 400;

// ---------------------------------------------------------------- state
const state = {
  doc: null, // the path graph document being edited (tangents + first_sense, no per-circle senses)
  selected: null, // index of the selected circle
  speed: 1.0,
  profile: null, // [[s, V], ...] knots, or null for the constant speed
  gait: "auto",
  size: 1.0,
  laps: 1.0,
  rig: null, // the /api/rig answer of the uploaded rig that walks instead of the dog, or null
};
const editor = (window.quadwalkEditor = {
  ready: false, // true once the first dog has loaded in the 3D view
  state,
  path: null, // the last valid /api/path response
  pathError: null, // the error of the current graph, if any (the last valid path stays drawn)
  pathProblem: null, // what that error names: {field, circles (1-based), tangents, segments}
  walkError: null,
  walkProblem: null,
  rigError: null, // the message of the last refused rig upload
  job: null, // the MP4 render in progress or last finished: the server's status object
  check: null, // summary + metrics of the dog on screen
  requests: [], // {method, url, status, ms} of every API call
  scene: { loads: 0 },
  dog: null, // [x, y] of the dog on the ground (our frame), updated every frame
  edits: 0,
});
// Route mode: points P1 (start), waypoints..., Pn (goal) clicked on the ground; the server
// makes a path graph through them (POST /api/route), previewed here, loaded by "Make path".
const route = (editor.route = {
  on: false, // in route mode: clicks on the ground add points, the graph is drawn faintly
  points: [], // [x, y] metres, rounded like circle centres
  minRadius: 1.0,
  corners: false, // keep the polyline and round its corners (else: the shortest route)
  selected: null, // index of the clicked point: Del removes it (else the last one)
  preview: null, // the /api/route answer for the points as they are (its segments in `path`)
  stale: false, // the preview drawn is of earlier points (a newer one is coming)
  result: null, // the /api/route answer "Make path" loaded last
  error: null, // the message of the last failed route request, null once one succeeds
  problem: null, // what that error names: {field, circles, tangents, segments}
  bad: [], // indices of the points it names (drawn red)
  obstacles: [], // {center: [x, y], radius} | {polygon: [[x, y], ...]}, metres: routed around
  margin: 0.2, // dog half-width + clearance kept from the obstacles, metres
  obstacleSelected: null, // index of the clicked obstacle: Del removes it (before any point)
  badObstacles: [], // indices of the obstacles the error names (drawn red)
  busy: false, // a route request is in flight
  making: false, // ... and it is "Make path"
});

// ---------------------------------------------------------------- API
async function api(url, body, { binary = false, signal } = {}) {
  const t0 = performance.now();
  const opts = body === undefined ? {} : {
    method: "POST", body: JSON.stringify(body), headers: { "Content-Type": "application/json" }, signal,
  };
  const rec = { method: opts.method || "GET", url, status: 0, ms: 0 };
  editor.requests.push(rec);
  if (editor.requests.length > 1000) editor.requests.shift(); // bounded: a long session polls renders
  const res = await fetch(url, opts);
  rec.status = res.status;
  rec.ms = Math.round(performance.now() - t0);
  if (!res.ok) throw await apiError(res);
  if (binary) return { data: await res.arrayBuffer(), headers: res.headers };
  return res.json();
}

async function apiError(res) {
  // The server's JSON error, tolerating any body (a proxy's HTML page, an older server
  // without the circle lists): the page must keep working whatever comes back.
  let body = null;
  try { body = await res.json(); } catch { /* not JSON */ }
  const err = new Error((body && typeof body.error === "string" && body.error) || `HTTP ${res.status}`);
  const list = (v) => (Array.isArray(v) ? v : []);
  err.api = true;
  err.status = res.status;
  err.problem = {
    field: body && typeof body.field === "string" ? body.field : null,
    circles: list(body && body.circles).filter(Number.isInteger),
    tangents: list(body && body.tangents).filter(Number.isInteger),
    segments: list(body && body.segments).filter((x) => typeof x === "string"),
    obstacles: list(body && body.obstacles).filter(Number.isInteger),
  };
  return err;
}

function saveBlob(blob, name) {
  const url = URL.createObjectURL(blob);
  saveUrl(url, name);
  setTimeout(() => URL.revokeObjectURL(url), 1000);
}

function saveUrl(url, name) {
  const a = Object.assign(document.createElement("a"), { href: url, download: name });
  document.body.appendChild(a); a.click(); a.remove();
}

// ---------------------------------------------------------------- the document
function normalise(doc) {
  // Work on tangents + first_sense: drop per-circle senses (derive tangents from them if needed).
  const circles = (doc.circles || []).map((c) => ({ center: [...c.center], radius: c.radius, sense: c.sense }));
  const closed = !!doc.closed;
  const m = closed ? circles.length : circles.length - 1;
  let tangents = doc.tangents ? [...doc.tangents] : null;
  if (!tangents) {
    tangents = [];
    for (let i = 0; i < m; i++) {
      const a = circles[i].sense, b = circles[(i + 1) % circles.length].sense;
      tangents.push(a === b ? "external" : "internal");
    }
  }
  const first = doc.first_sense || circles[0]?.sense || "cw";
  const out = { circles: circles.map(({ center, radius }) => ({ center, radius })), tangents, closed, first_sense: first };
  if (doc.name) out.name = doc.name;
  if (!closed && doc.start_angle !== undefined) out.start_angle = doc.start_angle;
  if (!closed && doc.end_angle !== undefined) out.end_angle = doc.end_angle;
  return out;
}

function setDoc(doc, { fit = true } = {}) {
  state.doc = normalise(doc);
  state.selected = null;
  editor.path = null;
  renderPanel(); // first: its height (the tangent chips) decides the top view's
  if (fit) fitView();
  changed({ immediate: true });
}

const round = (v, d = 100) => Math.round(v * d) / d;
const flip = (k) => (k === "internal" ? "external" : "internal");

function senseOf(i) {
  // travel sense of circle i from first_sense and the tangents (internal flips)
  let s = state.doc.first_sense;
  for (let k = 0; k < i; k++) if (state.doc.tangents[k] === "internal") s = s === "cw" ? "ccw" : "cw";
  return s;
}

function allSenses() {
  return state.doc.circles.map((_, i) => senseOf(i));
}

function setSenses(senses) {
  // first_sense + tangents from the travel sense of every circle: internal where they differ
  const d = state.doc, n = senses.length, m = d.closed ? n : n - 1;
  d.first_sense = senses[0];
  d.tangents = Array.from({ length: m }, (_, k) => (senses[k] === senses[(k + 1) % n] ? "external" : "internal"));
}

function moveCircle(i, step) {
  // Renumber by swapping C(i+1) with its neighbour. Each circle keeps its own sense of
  // travel (a circle the path bends round the other way stays so) and the tangent kinds
  // follow from the senses. Round a closed graph the senses change an even number of
  // times in any order, so its number of internal tangents stays even.
  const d = state.doc, n = d.circles.length;
  let j = i + step;
  if (d.closed) j = (j + n) % n;
  else if (j < 0 || j >= n) return status(`C${i + 1} is already the ${step < 0 ? "first" : "last"} circle of the open path`, "error");
  const s = allSenses();
  [d.circles[i], d.circles[j]] = [d.circles[j], d.circles[i]];
  [s[i], s[j]] = [s[j], s[i]];
  setSenses(s);
  if (!d.closed) {
    // start/end angles are points on the first/last circle: a new circle there drops them
    if (i === 0 || j === 0) delete d.start_angle;
    if (i === n - 1 || j === n - 1) delete d.end_angle;
  }
  state.selected = j;
  changed();
}

function addCircle(x, y) {
  const d = state.doc, n = d.circles.length;
  const r = state.selected !== null ? d.circles[state.selected].radius : medianRadius();
  const c = { center: [round(x), round(y)], radius: r };
  // insert where it lengthens the polygon of centres least (or after the selected circle)
  let at;
  if (state.selected !== null) at = state.selected + 1;
  else {
    const P = d.circles.map((q) => q.center), dist = (a, b) => Math.hypot(a[0] - b[0], a[1] - b[1]);
    let best = Infinity;
    const m = d.closed ? n : n - 1;
    for (let i = 0; i < m; i++) {
      const a = P[i], b = P[(i + 1) % n], cost = dist(a, c.center) + dist(c.center, b) - dist(a, b);
      if (cost < best) { best = cost; at = i + 1; }
    }
    if (!d.closed) {
      if (dist(c.center, P[0]) < best) { best = dist(c.center, P[0]); at = 0; }
      if (dist(c.center, P[n - 1]) < best) at = n;
    }
  }
  // the old tangent into position `at` keeps its kind on the way in; the new one leaving is external
  d.circles.splice(at, 0, c);
  if (at === 0) d.tangents.splice(0, 0, "external");
  else d.tangents.splice(at, 0, "external");
  if (!d.closed && at === 0) delete d.start_angle;
  if (!d.closed && at === n) delete d.end_angle;
  state.selected = at;
  changed();
}

function medianRadius() {
  const r = state.doc.circles.map((c) => c.radius).sort((a, b) => a - b);
  return r.length ? r[Math.floor(r.length / 2)] : 1;
}

function deleteCircle(i) {
  const d = state.doc, n = d.circles.length;
  if (n <= 2) return status("a path graph needs at least two circles", "error");
  const newFirst = i === 0 ? senseOf(1) : d.first_sense;
  if (d.closed) {
    // tangents (i-1 -> i) and (i -> i+1) merge into one: internal iff exactly one was
    const a = (i - 1 + n) % n, b = i;
    const merged = (d.tangents[a] === "internal") !== (d.tangents[b] === "internal") ? "internal" : "external";
    d.tangents[a] = merged;
    d.tangents.splice(b, 1);
  } else if (i === 0) {
    d.tangents.shift(); delete d.start_angle;
  } else if (i === n - 1) {
    d.tangents.pop(); delete d.end_angle;
  } else {
    const merged = (d.tangents[i - 1] === "internal") !== (d.tangents[i] === "internal") ? "internal" : "external";
    d.tangents.splice(i - 1, 2, merged);
  }
  d.circles.splice(i, 1);
  d.first_sense = newFirst;
  state.selected = null;
  changed();
}

function toggleTangent(k) {
  state.doc.tangents[k] = flip(state.doc.tangents[k]);
  changed();
}

function setClosed(closed) {
  const d = state.doc;
  if (closed === d.closed) return;
  if (closed) {
    const odd = d.tangents.filter((t) => t === "internal").length % 2 === 1;
    d.tangents.push(odd ? "internal" : "external"); // keep the number of internal tangents even
    delete d.start_angle; delete d.end_angle;
  } else d.tangents.pop();
  d.closed = closed;
  changed();
}

// ---------------------------------------------------------------- requests
let pathSeq = 0, pathBusy = false, pathAgain = false;
let walkSeq = 0, walkTimer = null, walkAbort = null, walkPromise = Promise.resolve();
let glb = null; // {data: ArrayBuffer, key: JSON of the walk request it answers}

// Undo history of the document: one entry per edit, one per whole drag (not per pointer move).
const history = { past: [], future: [], current: null, limit: 200 };

function record() {
  const snap = JSON.stringify(state.doc);
  if (snap === history.current) return;
  if (history.current !== null) {
    history.past.push(history.current);
    if (history.past.length > history.limit) history.past.shift();
  }
  history.current = snap;
  history.future = [];
  renderUndo();
}

function stepHistory(back) {
  const from = back ? history.past : history.future, to = back ? history.future : history.past;
  if (!from.length) return;
  to.push(history.current);
  history.current = from.pop();
  state.doc = JSON.parse(history.current);
  if (state.selected !== null && state.selected >= state.doc.circles.length) state.selected = null;
  changed({ record: false });
  renderUndo();
}

function renderUndo() {
  $("undo").disabled = !history.past.length;
  $("redo").disabled = !history.future.length;
}

function changed({ immediate = false, record: rec = true } = {}) {
  editor.edits++;
  if (rec && !drag) record(); // a drag is recorded once, when it ends
  requestPath();
  clearTimeout(walkTimer);
  walkTimer = setTimeout(() => { walkTimer = null; requestWalk(); }, immediate ? 0 : WALK_DEBOUNCE_MS);
  render();
  renderPanel();
}

async function requestPath() {
  if (pathBusy) { pathAgain = true; return; } // one in flight at a time; the latest edit wins
  pathBusy = true;
  const seq = ++pathSeq;
  try {
    const res = await api("/api/path", state.doc);
    if (seq === pathSeq) { editor.path = res; editor.pathError = null; editor.pathProblem = null; }
  } catch (e) {
    if (seq === pathSeq) { editor.pathError = e.message; editor.pathProblem = e.problem || null; }
  } finally {
    pathBusy = false;
    if (pathAgain) { pathAgain = false; requestPath(); } else { render(); renderPanel(); renderStatus(); }
  }
}

function walkRequest() {
  // the body of /api/walk, /api/bvh and /api/render
  return { graph: state.doc, speed: state.profile || state.speed, gait: state.gait, size: state.size, laps: state.laps };
}

function walkBody() {
  // the body of /api/walk: the dog's request, or the uploaded rig's (its own size)
  if (!state.rig) return walkRequest();
  return { graph: state.doc, speed: state.profile || state.speed, gait: state.gait, laps: state.laps, rig: state.rig.rig };
}

function requestWalk() {
  walkPromise = doWalk();
  return walkPromise;
}

async function doWalk() {
  const seq = ++walkSeq;
  if (walkAbort) walkAbort.abort();
  walkAbort = new AbortController();
  const body = walkBody(), key = JSON.stringify(body);
  $("loading").hidden = false;
  renderStatus();
  try {
    const res = await api("/api/walk", body, { binary: true, signal: walkAbort.signal });
    if (seq !== walkSeq) return;
    editor.walkError = null; editor.walkProblem = null;
    const check = JSON.parse(res.headers.get("X-Quadwalk-Check") || "null");
    await showDog(res.data, check);
    glb = { data: res.data, key };
    $("dl-glb").disabled = false;
  } catch (e) {
    if (e.name === "AbortError" || seq !== walkSeq) return;
    editor.walkError = e.message; editor.walkProblem = e.problem || null;
  } finally {
    if (seq === walkSeq) { $("loading").hidden = true; render(); renderPanel(); renderStatus(); }
  }
}

async function walkUpToDate() {
  // the walk of the document as it is now: start a pending (debounced) one at once and wait
  if (walkTimer !== null) { clearTimeout(walkTimer); walkTimer = null; requestWalk(); }
  let p;
  do { p = walkPromise; await p; } while (p !== walkPromise); // a newer walk may have started meanwhile
}

// ---------------------------------------------------------------- status line
function status(msg, kind = "ok") {
  const el = $("status-msg");
  el.textContent = msg;
  el.className = kind;
}

function renderStatus() {
  const d = state.doc;
  if (!d) return;
  if (route.on) return renderRouteStatus();
  if (editor.pathError) status(editor.pathError, "error");
  else if (editor.walkError) status(editor.walkError, "error");
  else if (editor.rigError) status(editor.rigError, "error");
  else if (!$("loading").hidden) status("walking the dog…", "busy");
  else if (editor.check && editor.check.rig) status(`ok: ${editor.check.rig.name} walks this path`, "ok");
  else if (editor.check) status(editor.check.report.ok ? "ok: the dog walks this path" : "the walk breaks a hard limit (see metrics)", editor.check.report.ok ? "ok" : "error");
  const p = editor.path, c = editor.check;
  const bits = [`${d.circles.length} circles`, d.closed ? "closed" : "open"];
  if (p) bits.push(`${p.length.toFixed(2)} m`);
  if (c) {
    const laps = c.laps ?? state.laps, walked = d.closed ? `${laps} lap${laps === 1 ? "" : "s"} ` : "";
    bits.push(`${c.gait} ${c.speed.toFixed(2)} m/s`, `${walked}${c.duration.toFixed(1)} s`, `${c.frames} frames`);
  }
  $("status-info").textContent = bits.join(" · ");
}

function problem() {
  // What the current error names, as 0-based sets, or null when the graph and walk are fine.
  // A path error wins: the walk of an invalid graph fails for the same reason.
  const msg = editor.pathError || editor.walkError;
  if (!msg) return null;
  const p = (editor.pathError ? editor.pathProblem : editor.walkProblem) || {};
  const n = state.doc.circles.length, m = state.doc.tangents.length;
  return {
    msg,
    field: p.field || null,
    circles: new Set((p.circles || []).map((c) => c - 1).filter((i) => i >= 0 && i < n)),
    tangents: new Set((p.tangents || []).filter((k) => k >= 0 && k < m)),
    segments: new Set(p.segments || []),
  };
}

function wrapText(msg, width = 46) {
  // lines of at most ~width characters, breaking after "reason:" first (SVG text does not wrap)
  const lines = [];
  for (const part of msg.split(/(?<=:) /)) {
    let line = "";
    for (const word of part.split(" ")) {
      if (line && line.length + 1 + word.length > width) { lines.push(line); line = word; } else line = line ? `${line} ${word}` : word;
    }
    if (line) lines.push(line);
  }
  return lines;
}

// ---------------------------------------------------------------- 2D view
const svg = $("editor");
const view = { ox: 0, oy: 0, scale: 40, w: 600, h: 400 }; // screen = (ox + x*scale, oy - y*scale)
const toScreen = (x, y) => [view.ox + x * view.scale, view.oy - y * view.scale];
const toWorld = (sx, sy) => [(sx - view.ox) / view.scale, (view.oy - sy) / view.scale];

function fitView() {
  const d = state.doc;
  if (!d || !d.circles.length) return;
  // the size now, not the last one the ResizeObserver reported (the panel may just have grown)
  const b = svg.getBoundingClientRect();
  if (b.width && b.height) { view.w = b.width; view.h = b.height; }
  let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
  for (const c of d.circles) {
    x0 = Math.min(x0, c.center[0] - c.radius); x1 = Math.max(x1, c.center[0] + c.radius);
    y0 = Math.min(y0, c.center[1] - c.radius); y1 = Math.max(y1, c.center[1] + c.radius);
  }
  for (const [x, y] of route.on ? route.points : []) {
    x0 = Math.min(x0, x); x1 = Math.max(x1, x); y0 = Math.min(y0, y); y1 = Math.max(y1, y);
  }
  for (const b of route.on ? route.obstacles.map(obstacleBox).filter(Boolean) : []) {
    x0 = Math.min(x0, b[0]); y0 = Math.min(y0, b[1]); x1 = Math.max(x1, b[2]); y1 = Math.max(y1, b[3]);
  }
  const pad = 1.6, top = $("legend").offsetHeight + 14; // metres of margin; pixels kept for the legend
  view.scale = Math.min(view.w / (x1 - x0 + 2 * pad), (view.h - top) / (y1 - y0 + 2 * pad));
  view.ox = view.w / 2 - ((x0 + x1) / 2) * view.scale;
  view.oy = top + (view.h - top) / 2 + ((y0 + y1) / 2) * view.scale;
  render();
}

function el(tag, attrs, parent) {
  const e = document.createElementNS(SVGNS, tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (parent) parent.appendChild(e);
  return e;
}

function arcPoints(seg, step = 0.05) {
  const [cx, cy] = seg.center, r = seg.radius;
  const a0 = Math.atan2(seg.start[1] - cy, seg.start[0] - cx);
  const n = Math.max(2, Math.ceil(Math.abs(seg.sweep) / step));
  const pts = [];
  for (let i = 0; i <= n; i++) {
    const a = a0 + (seg.sweep * i) / n;
    pts.push([cx + r * Math.cos(a), cy + r * Math.sin(a)]);
  }
  return pts;
}

const pointsAttr = (pts) => pts.map(([x, y]) => toScreen(x, y).map((v) => v.toFixed(1)).join(",")).join(" ");

function arrowAt(g, x, y, heading, cls) {
  const [sx, sy] = toScreen(x, y), a = (-heading * 180) / Math.PI;
  el("path", { d: "M 6 0 L -4 -5 L -2 0 L -4 5 Z", class: cls, transform: `translate(${sx.toFixed(1)},${sy.toFixed(1)}) rotate(${a.toFixed(1)})` }, g);
}

function render() {
  const d = state.doc;
  if (!d) return;
  svg.replaceChildren();
  svg.classList.toggle("routing", route.on); // the graph faint under the route
  // grid
  const g0 = el("g", { class: "grid" }, svg);
  const [wx0, wy1] = toWorld(0, 0), [wx1, wy0] = toWorld(view.w, view.h);
  const step = view.scale < 6 ? 5 : 1;
  for (let x = Math.ceil(wx0 / step) * step; x <= wx1; x += step) {
    const [sx] = toScreen(x, 0);
    el("line", { x1: sx, x2: sx, y1: 0, y2: view.h, class: x === 0 ? "axis" : x % 5 === 0 ? "grid5" : "grid1" }, g0);
  }
  for (let y = Math.ceil(wy0 / step) * step; y <= wy1; y += step) {
    const [, sy] = toScreen(0, y);
    el("line", { x1: 0, x2: view.w, y1: sy, y2: sy, class: y === 0 ? "axis" : y % 5 === 0 ? "grid5" : "grid1" }, g0);
  }
  if (route.obstacles.length) renderObstacles(); // faint outside route mode
  // candidate tangents
  const p = editor.path;
  const stale = !!editor.pathError;
  if (p && !stale) {
    const gc = el("g", {}, svg);
    for (const [[x0, y0], [x1, y1]] of p.candidate_tangents) {
      const [a, b] = toScreen(x0, y0), [c, e] = toScreen(x1, y1);
      el("line", { x1: a, y1: b, x2: c, y2: e, class: "cand" }, gc);
    }
  }
  // circles (red: named by the current error)
  const prob = problem();
  const gcir = el("g", {}, svg);
  d.circles.forEach((c, i) => {
    const [sx, sy] = toScreen(...c.center), sel = i === state.selected, bad = !!prob && prob.circles.has(i);
    const ring = el("circle", { cx: sx, cy: sy, r: Math.max(1, c.radius * view.scale), class: "circle" + (sel ? " sel" : "") + (bad ? " bad" : "") + (i === hoverCircle ? " hover" : ""), "data-circle": i }, gcir);
    if (bad) el("title", {}, ring).textContent = `C${i + 1}: ${prob.msg}`;
    el("circle", { cx: sx, cy: sy, r: 2, class: "centre" + (bad ? " bad" : "") }, gcir);
    const t = el("text", { x: sx, y: sy - 11, class: "cnum" + (sel ? " sel" : "") + (bad ? " bad" : ""), "data-circle": i }, gcir);
    t.textContent = `C${i + 1}`;
    if (sel) {
      const [hx, hy] = toScreen(c.center[0] + c.radius * Math.SQRT1_2, c.center[1] + c.radius * Math.SQRT1_2);
      el("circle", { cx: hx, cy: hy, r: 5, class: "handle" }, gcir);
    }
  });
  // the chosen path (the last valid one, grey and dashed while the graph is invalid)
  let segAnchor = null; // where the first segment the error names is labelled
  if (p) {
    const gp = el("g", { class: stale ? "stale" : "" }, svg);
    const gl = el("g", {}, svg);
    for (const seg of p.segments) {
      const pts = seg.kind === "arc" ? arcPoints(seg) : [seg.start, seg.end];
      // on the path of this very graph (not a stale one) the named tangents are red lines too
      const tangentOf = seg.kind === "line" ? parseInt(seg.label.slice(1), 10) / 2 - 1 : -1;
      const badSeg = !!prob && (prob.segments.has(seg.label) || (!stale && prob.tangents.has(tangentOf)));
      el("polyline", { points: pointsAttr(pts), class: "path" + (stale ? " stale" : "") + (badSeg ? " bad" : ""), "data-label": seg.label }, gp);
      const mid = pts[Math.floor(pts.length / 2)];
      let mx = mid[0], my = mid[1], heading = seg.start_heading;
      if (seg.kind === "line") { mx = (seg.start[0] + seg.end[0]) / 2; my = (seg.start[1] + seg.end[1]) / 2; }
      else heading = (seg.start_heading + seg.end_heading) / 2;
      if (seg.length * view.scale > 30) arrowAt(gp, mx, my, heading, "arrow" + (stale ? " stale" : ""));
      // label: outside the arc, to the left of a line
      let [lx, ly] = toScreen(mx, my);
      if (seg.kind === "arc") {
        const [cx, cy] = toScreen(...seg.center), dx = lx - cx, dy = ly - cy, L = Math.hypot(dx, dy) || 1;
        lx += (dx / L) * 13; ly += (dy / L) * 13;
      } else {
        lx -= Math.sin(heading) * 13; ly -= Math.cos(heading) * 13; // left of travel
      }
      if (badSeg && !segAnchor) segAnchor = { x: lx, y: ly, r: 8 };
      const t = el("text", { x: lx.toFixed(1), y: ly.toFixed(1), class: "lab " + seg.kind + (badSeg ? " bad" : "") }, gl);
      t.textContent = seg.label;
      if (seg.kind === "line") {
        const k = parseInt(seg.label.slice(1), 10) / 2 - 1; // L(2i) leaves C_i: tangent i-1
        const hit = el("polyline", { points: pointsAttr(pts), class: "hit", "data-tangent": k }, svg);
        const tip = el("title", {}, hit);
        tip.textContent = `${seg.label}: ${d.tangents[k]} tangent C${k + 1} → C${((k + 1) % d.circles.length) + 1} (click to switch)`;
      }
    }
    if (!p.closed && p.segments.length) {
      const [ax, ay] = toScreen(...p.segments[0].start);
      el("circle", { cx: ax, cy: ay, r: 5, class: "endpoint" + (d.start_angle !== undefined ? " set" : "") }, svg);
      const last = p.segments[p.segments.length - 1];
      const [bx, by] = toScreen(...last.end);
      el("rect", { x: bx - 4.5, y: by - 4.5, width: 9, height: 9, class: "endpoint" + (d.end_angle !== undefined ? " set" : "") }, svg);
    }
  }
  if (prob) renderProblem(prob, stale ? null : segAnchor);
  // the dog, where the 3D view has it
  dogDot = el("circle", { cx: -99, cy: -99, r: 6, class: "dog" }, svg);
  placeDogDot();
  // scale bar
  const bar = niceLength(100 / view.scale);
  const bx = view.w - 70 - bar * view.scale, by = view.h - 14;
  el("line", { x1: bx, x2: bx + bar * view.scale, y1: by, y2: by, class: "scalebar" }, svg);
  const st = el("text", { x: bx + (bar * view.scale) / 2 - 8, y: by - 5, class: "scaletext" }, svg);
  st.textContent = `${bar} m`;
  if (route.on) renderRoute();
}

function renderProblem(prob, segAnchor) {
  // The message beside the first circle the error names, else beside the first segment
  // (`segAnchor`, when the path on screen is this graph's), else the first tangent. The
  // tangents of a graph with no path (the last valid one is drawn stale) are red dashes
  // between the centres: there is no line to colour.
  const d = state.doc, n = d.circles.length, g = el("g", { class: "problem" }, svg);
  let anchor = null;
  for (const k of segAnchor ? [] : prob.tangents) {
    const [ax, ay] = toScreen(...d.circles[k].center), [bx, by] = toScreen(...d.circles[(k + 1) % n].center);
    const line = el("line", { x1: ax, y1: ay, x2: bx, y2: by, class: "bad-tangent", "data-tangent": k }, g);
    el("title", {}, line).textContent = `L${2 * (k + 1)} (${d.tangents[k]}, C${k + 1} → C${((k + 1) % n) + 1}): ${prob.msg}`;
    anchor ??= { x: (ax + bx) / 2, y: (ay + by) / 2, r: 0 };
  }
  if (segAnchor) anchor = segAnchor;
  if (prob.circles.size) {
    const i = Math.min(...prob.circles), [sx, sy] = toScreen(...d.circles[i].center);
    anchor = { x: sx, y: sy, r: d.circles[i].radius * view.scale };
  }
  if (!anchor) return; // nothing to point at: the status line says it
  const lines = wrapText(prob.msg), lh = 14, w = 6.4 * Math.max(...lines.map((l) => l.length));
  const x = Math.min(Math.max(anchor.x, w / 2 + 8), view.w - w / 2 - 8);
  let y = anchor.y + anchor.r + 18; // below the circle, or above it when that is off the view
  if (y + lh * lines.length > view.h - 24) y = Math.max(lh, anchor.y - anchor.r - 10 - lh * (lines.length - 1));
  const t = el("text", { x: x.toFixed(1), y: y.toFixed(1), class: "errmsg" }, g);
  // (a space ends each line but the last so that the text's textContent reads as the message)
  lines.forEach((line, k) => { el("tspan", { x: x.toFixed(1), dy: k ? lh : 0 }, t).textContent = k < lines.length - 1 ? `${line} ` : line; });
}

function niceLength(x) {
  const p = 10 ** Math.floor(Math.log10(x)), m = x / p;
  return (m < 2 ? 1 : m < 5 ? 2 : 5) * p;
}

let dogDot = null;
function placeDogDot() {
  if (!dogDot || !editor.dog) return;
  const [sx, sy] = toScreen(...editor.dog);
  dogDot.setAttribute("cx", sx.toFixed(1));
  dogDot.setAttribute("cy", sy.toFixed(1));
}

// --- pointer interaction
let drag = null, hoverCircle = null;

function hitCircle(sx, sy) {
  // {i, part: "rim"|"inside"} of the circle under the pointer, rims first
  const d = state.doc;
  let best = null;
  d.circles.forEach((c, i) => {
    const [cx, cy] = toScreen(...c.center), dist = Math.hypot(sx - cx, sy - cy), r = c.radius * view.scale;
    const rim = Math.abs(dist - r);
    const isSelHandle = i === state.selected && Math.hypot(sx - cx - r * Math.SQRT1_2, sy - cy + r * Math.SQRT1_2) < 8;
    if (isSelHandle || (rim < 6 && r > 10)) {
      if (!best || best.part !== "rim" || rim < best.score) best = { i, part: "rim", score: isSelHandle ? -1 : rim };
    } else if (dist < r || dist < 8) {
      if (!best || (best.part === "inside" && r < best.score)) best = { i, part: "inside", score: r };
    }
  });
  return best;
}

function local(ev) {
  const b = svg.getBoundingClientRect();
  return [ev.clientX - b.left, ev.clientY - b.top];
}

svg.addEventListener("pointerdown", (ev) => {
  if (!state.doc || ev.button > 0) return;
  svg.focus();
  const [sx, sy] = local(ev);
  if (route.on) {
    // a route point is dragged; the ground pans, or (a click) gets a new point
    // Shift+drag makes a circle obstacle (press: centre, drag: radius); an obstacle is moved
    const i = hitPoint(sx, sy), k = i === null && !ev.shiftKey ? hitObstacle(sx, sy) : null;
    if (i !== null) drag = { mode: "point", i, sx, sy, moved: false, p0: [...route.points[i]] };
    else if (ev.shiftKey) drag = { mode: "new-obstacle", k: null, sx, sy, moved: false, c: toWorld(sx, sy).map((v) => round(v)) };
    else if (k !== null) drag = { mode: "obstacle", k, sx, sy, moved: false, o0: JSON.parse(JSON.stringify(route.obstacles[k])) };
    else drag = { mode: "pan", sx, sy, ox: view.ox, oy: view.oy, moved: false };
    svg.setPointerCapture(ev.pointerId);
    return;
  }
  const tangent = ev.target.getAttribute && ev.target.getAttribute("data-tangent");
  const hit = hitCircle(sx, sy), end = hitEnd(sx, sy);
  if (end) {
    drag = { mode: "angle", end, sx, sy, moved: false };
  } else if (hit) {
    const c = state.doc.circles[hit.i];
    drag = { mode: hit.part === "rim" ? "radius" : "move", i: hit.i, sx, sy, moved: false, c0: [...c.center] };
  } else if (tangent !== null && tangent !== undefined) {
    drag = { mode: "tangent", k: parseInt(tangent, 10), sx, sy, moved: false };
  } else {
    drag = { mode: "pan", sx, sy, ox: view.ox, oy: view.oy, moved: false };
  }
  svg.setPointerCapture(ev.pointerId);
});

function hitEnd(sx, sy) {
  // "start" | "end" when the pointer is on an open path's start dot or end square
  const d = state.doc, p = editor.path;
  if (d.closed || !p || p.closed || editor.pathError || !p.segments.length) return null;
  const near = ([x, y]) => { const [qx, qy] = toScreen(x, y); return Math.hypot(sx - qx, sy - qy) < 8; };
  if (near(p.segments[0].start)) return "start";
  if (near(p.segments[p.segments.length - 1].end)) return "end";
  return null;
}

function setEndAngle(which, degrees) {
  // where the open walk starts on C1 / ends on Cn, degrees ccw from +x; null: the tangent point
  const key = which === "start" ? "start_angle" : "end_angle";
  if (degrees === null) delete state.doc[key];
  else state.doc[key] = round(degrees, 10);
  changed();
}

svg.addEventListener("pointermove", (ev) => {
  const [sx, sy] = local(ev);
  const [wx, wy] = toWorld(sx, sy);
  $("cursor").textContent = `x ${wx.toFixed(2)}  y ${wy.toFixed(2)} m`;
  if (!drag && route.on) {
    svg.style.cursor = hitPoint(sx, sy) !== null ? "grab" : !ev.shiftKey && hitObstacle(sx, sy) !== null ? "move" : "crosshair";
    return;
  }
  if (!drag) {
    const hit = hitCircle(sx, sy);
    const h = hit ? hit.i : null;
    svg.style.cursor = hitEnd(sx, sy) ? "grab" : hit ? (hit.part === "rim" ? "ew-resize" : "move") : "crosshair";
    if (h !== hoverCircle) { hoverCircle = h; render(); }
    return;
  }
  if (Math.hypot(sx - drag.sx, sy - drag.sy) > 3) drag.moved = true;
  if (!drag.moved) return;
  const c = drag.i !== undefined ? state.doc.circles[drag.i] : null;
  if (drag.mode === "point") {
    const [x0, y0] = toWorld(drag.sx, drag.sy);
    route.points[drag.i] = [round(drag.p0[0] + wx - x0), round(drag.p0[1] + wy - y0)];
    route.selected = drag.i; route.obstacleSelected = null;
    routeEdited();
  } else if (drag.mode === "obstacle") {
    const [x0, y0] = toWorld(drag.sx, drag.sy), dx = wx - x0, dy = wy - y0, o = drag.o0;
    const shift = ([x, y]) => [round(x + dx), round(y + dy)];
    route.obstacles[drag.k] = o.polygon ? { ...o, polygon: o.polygon.map(shift) } : { ...o, center: shift(o.center) };
    selectObstacle(drag.k);
    routeEdited();
  } else if (drag.mode === "new-obstacle") {
    const radius = Math.max(MIN_OBSTACLE_RADIUS, round(Math.hypot(wx - drag.c[0], wy - drag.c[1])));
    if (drag.k === null) { route.obstacles.push({ center: drag.c, radius }); drag.k = route.obstacles.length - 1; }
    else route.obstacles[drag.k].radius = radius;
    selectObstacle(drag.k);
    routeEdited();
  } else if (drag.mode === "angle") {
    const d = state.doc, k = drag.end === "start" ? 0 : d.circles.length - 1, [cx, cy] = d.circles[k].center;
    setEndAngle(drag.end, Math.round((Math.atan2(wy - cy, wx - cx) * 180) / Math.PI)); // whole degrees, (-180, 180]
  } else if (drag.mode === "move") {
    const [x0, y0] = toWorld(drag.sx, drag.sy);
    c.center = [round(drag.c0[0] + wx - x0), round(drag.c0[1] + wy - y0)];
    state.selected = drag.i;
    changed();
  } else if (drag.mode === "radius") {
    c.radius = Math.max(0.05, round(Math.hypot(wx - c.center[0], wy - c.center[1])));
    state.selected = drag.i;
    changed();
  } else if (drag.mode === "pan") {
    view.ox = drag.ox + sx - drag.sx;
    view.oy = drag.oy + sy - drag.sy;
    render();
  }
});

svg.addEventListener("pointerup", (ev) => {
  if (!drag) return;
  const [sx, sy] = local(ev);
  const dr = drag;
  drag = null;
  if (dr.moved) { if (!["pan", "point", "obstacle", "new-obstacle"].includes(dr.mode)) record(); return; }
  if (dr.mode === "point") { route.selected = dr.i; route.obstacleSelected = null; render(); return; }
  if (dr.mode === "obstacle") { selectObstacle(dr.k); render(); return; }
  if (dr.mode === "new-obstacle") return; // a Shift+click: no obstacle without a radius
  if (route.on && dr.mode === "pan") { addPoint(...toWorld(sx, sy)); return; }
  if (dr.mode === "move" || dr.mode === "radius") { state.selected = dr.i; render(); renderPanel(); }
  else if (dr.mode === "tangent") toggleTangent(dr.k);
  else if (dr.mode === "pan") {
    if (state.selected !== null) { state.selected = null; render(); renderPanel(); return; } // first click deselects
    addCircle(...toWorld(sx, sy));
  }
});

svg.addEventListener("pointerleave", () => {
  // no hover highlight or cursor position left behind once the pointer is elsewhere
  $("cursor").textContent = "";
  if (hoverCircle !== null && !drag) { hoverCircle = null; render(); }
});

svg.addEventListener("wheel", (ev) => {
  ev.preventDefault();
  const [sx, sy] = local(ev), [wx, wy] = toWorld(sx, sy);
  view.scale = Math.min(400, Math.max(2, view.scale * Math.exp(-ev.deltaY * 0.0015)));
  view.ox = sx - wx * view.scale;
  view.oy = sy + wy * view.scale;
  render();
}, { passive: false });

window.addEventListener("keydown", (ev) => {
  if (route.on && ev.key === "Escape") { ev.preventDefault(); setRouteMode(false); return; } // from any control
  if (ev.target instanceof HTMLInputElement || ev.target instanceof HTMLSelectElement) return;
  const plain = !ev.ctrlKey && !ev.metaKey && !ev.altKey;
  if (plain && ev.key.toLowerCase() === "r") { ev.preventDefault(); setRouteMode(!route.on); return; }
  if (route.on) {
    if (ev.key === "Delete" || ev.key === "Backspace") {
      ev.preventDefault(); // the selected obstacle, else the selected point, else the last point
      if (route.obstacleSelected !== null) removeObstacle(route.obstacleSelected);
      else removePoint(route.selected ?? route.points.length - 1);
    }
  } else {
    if ((ev.key === "Delete" || ev.key === "Backspace") && state.selected !== null) { ev.preventDefault(); deleteCircle(state.selected); }
    if ((ev.key === "[" || ev.key === "]") && state.selected !== null) { ev.preventDefault(); moveCircle(state.selected, ev.key === "[" ? -1 : +1); }
    if (ev.key === "Escape") { state.selected = null; render(); renderPanel(); }
  }
  if ((ev.ctrlKey || ev.metaKey) && ev.key.toLowerCase() === "z") { ev.preventDefault(); stepHistory(!ev.shiftKey); }
  if ((ev.ctrlKey || ev.metaKey) && ev.key.toLowerCase() === "y") { ev.preventDefault(); stepHistory(false); }
});
$("undo").addEventListener("click", () => stepHistory(true));
$("redo").addEventListener("click", () => stepHistory(false));

new ResizeObserver(() => {
  const b = svg.getBoundingClientRect();
  const first = view.w === 600 && view.h === 400;
  view.w = b.width; view.h = b.height;
  if (first) fitView(); else render();
}).observe(svg);

// ---------------------------------------------------------------- panel
function renderPanel() {
  const d = state.doc;
  if (!d) return;
  $("closed").checked = d.closed;
  $("first-sense").value = d.first_sense;
  const sel = state.selected, box = $("selection"), n = d.circles.length, prob = problem();
  box.classList.toggle("none", sel === null);
  box.classList.toggle("bad", sel !== null && !!prob && prob.circles.has(sel));
  if (sel === null) {
    $("sel-name").textContent = "no circle selected";
    for (const id of ["sel-x", "sel-y", "sel-r"]) $(id).value = "";
  } else {
    const c = d.circles[sel];
    $("sel-name").textContent = `C${sel + 1} (${senseOf(sel)})`;
    for (const [id, v] of [["sel-x", c.center[0]], ["sel-y", c.center[1]], ["sel-r", c.radius]]) {
      if (document.activeElement !== $(id)) $(id).value = v;
    }
  }
  // an open path has a first and a last circle; round a closed one C1 swaps with Cn
  $("move-earlier").disabled = sel === null || (!d.closed && sel === 0);
  $("move-later").disabled = sel === null || (!d.closed && sel === n - 1);
  // the input the error's field names, if it is on screen
  const fieldInput = { speed: state.profile ? "profile" : "speed", gait: "gait", size: "size", laps: "laps" };
  if (prob && prob.field && /^speed\[\d+\]$/.test(prob.field)) fieldInput[prob.field] = "profile";
  const m = prob && prob.field && /^circles\[(\d+)\]\.(center|radius)/.exec(prob.field);
  if (m && +m[1] === sel) fieldInput[prob.field] = m[2] === "radius" ? "sel-r" : "sel-x";
  for (const id of ["speed", "profile", "gait", "size", "laps", "sel-x", "sel-y", "sel-r"]) {
    const bad = !!prob && !!prob.field && fieldInput[prob.field] === id;
    $(id).classList.toggle("bad", bad);
    $(id).title = bad ? prob.msg : "";
  }
  $("ends").hidden = d.closed;
  for (const [id, key] of [["start-angle", "start_angle"], ["end-angle", "end_angle"]]) {
    // shown to 0.01°; the document keeps what it has (a generated route's exact angle)
    if (document.activeElement !== $(id)) $(id).value = d[key] === undefined ? "" : round(d[key]);
    const bad = !!prob && prob.field === key;
    $(id).classList.toggle("bad", bad);
    $(id).title = bad ? prob.msg : "";
  }
  $("end-name").textContent = `C${n}`;
  $("laps").disabled = !d.closed; // the server walks an open path once
  $("laps").closest("label").title = d.closed ? "Laps round the closed path" : "An open path is walked once (laps apply to closed paths)";
  const box2 = $("tangents");
  box2.replaceChildren();
  // an error about the tangents as a whole (the parity of a closed graph): any one may fix it
  box2.classList.toggle("bad", !!prob && prob.field === "tangents");
  box2.title = prob && prob.field === "tangents" ? prob.msg : "";
  d.tangents.forEach((t, k) => {
    const b = document.createElement("button");
    const bad = !!prob && prob.tangents.has(k);
    b.className = `chip ${t}` + (bad ? " bad" : "");
    b.dataset.tangent = k;
    b.title = (bad ? `${prob.msg} — ` : "") + `L${2 * (k + 1)}: click to make it ${flip(t)}`;
    b.innerHTML = `<b>L${2 * (k + 1)}</b> C${k + 1}→C${((k + 1) % n) + 1} ${t === "internal" ? "int" : "ext"}`;
    b.addEventListener("click", () => toggleTangent(k));
    box2.appendChild(b);
  });
  renderRoutePanel();
}

$("closed").addEventListener("change", (e) => setClosed(e.target.checked));
for (const [id, which] of [["start-angle", "start"], ["end-angle", "end"]]) {
  $(id).addEventListener("change", (e) => {
    const v = e.target.value.trim() === "" ? null : parseFloat(e.target.value);
    if (v === null || Number.isFinite(v)) setEndAngle(which, v);
  });
}
$("first-sense").addEventListener("change", (e) => { state.doc.first_sense = e.target.value; changed(); });
for (const [id, f] of [["sel-x", (c, v) => { c.center[0] = v; }], ["sel-y", (c, v) => { c.center[1] = v; }], ["sel-r", (c, v) => { c.radius = v; }]]) {
  $(id).addEventListener("input", (e) => {
    const v = parseFloat(e.target.value);
    if (state.selected === null || !Number.isFinite(v)) return;
    f(state.doc.circles[state.selected], v);
    changed();
  });
}
$("delete").addEventListener("click", () => { if (state.selected !== null) deleteCircle(state.selected); });
$("move-earlier").addEventListener("click", () => { if (state.selected !== null) moveCircle(state.selected, -1); });
$("move-later").addEventListener("click", () => { if (state.selected !== null) moveCircle(state.selected, +1); });
$("fit").addEventListener("click", fitView);

function slider(id, key, fmt) {
  const input = $(id), out = $(`${id}-out`);
  const show = () => { out.textContent = fmt(parseFloat(input.value)); };
  input.addEventListener("input", () => { state[key] = parseFloat(input.value); show(); scheduleWalkOnly(); });
  show();
}
function scheduleWalkOnly() {
  clearTimeout(walkTimer);
  walkTimer = setTimeout(() => { walkTimer = null; requestWalk(); }, WALK_DEBOUNCE_MS);
}
slider("speed", "speed", (v) => `${v.toFixed(2)} m/s`);
slider("size", "size", (v) => v.toFixed(2));
$("gait").addEventListener("change", (e) => { state.gait = e.target.value; scheduleWalkOnly(); });

function parseProfile(text) {
  // "0:0.8, 15:3.5" -> [[0, 0.8], [15, 3.5]]; null when empty; undefined when malformed
  const parts = text.split(",").map((p) => p.trim()).filter((p) => p);
  if (!parts.length) return null;
  const knots = parts.map((p) => p.split(":").map((x) => Number(x.trim())));
  return knots.every((k) => k.length === 2 && k.every(Number.isFinite)) ? knots : undefined;
}
$("profile").addEventListener("input", (e) => {
  const knots = parseProfile(e.target.value);
  e.target.classList.toggle("bad", knots === undefined);
  e.target.title = knots === undefined ? "knots are s:V pairs, e.g. 0:0.8, 15:3.5" : "";
  if (knots === undefined) return;
  state.profile = knots;
  $("speed").disabled = !!knots; // the profile sets the speed
  scheduleWalkOnly();
});
$("laps").addEventListener("input", (e) => {
  // walk only a number in range; the field keeps what is typed until it loses focus
  const v = parseFloat(e.target.value);
  if (!Number.isFinite(v) || v < LAPS_RANGE[0] || v > LAPS_RANGE[1]) return;
  state.laps = v;
  scheduleWalkOnly();
});
$("laps").addEventListener("change", (e) => {
  const v = parseFloat(e.target.value);
  const laps = Number.isFinite(v) ? Math.min(LAPS_RANGE[1], Math.max(LAPS_RANGE[0], v)) : state.laps;
  e.target.value = laps;
  if (laps !== state.laps) { state.laps = laps; scheduleWalkOnly(); }
});

$("example").addEventListener("change", async (e) => {
  if (!e.target.value) return;
  try { setDoc(await api(`/api/example/${encodeURIComponent(e.target.value)}`)); } catch (err) { status(err.message, "error"); }
});
$("open-file").addEventListener("click", () => $("file-input").click());
$("file-input").addEventListener("change", async (e) => {
  const f = e.target.files[0];
  if (!f) return;
  try { setDoc(JSON.parse(await f.text())); $("example").value = ""; } catch (err) { status(`${f.name}: ${err.message}`, "error"); }
  e.target.value = "";
});
// ---------------------------------------------------------------- route mode
// Points clicked on the ground, start to goal; the server routes a path graph through
// them. Every edit of the points asks for a preview (debounced, stale answers aborted);
// "Make path" loads the answer with setDoc, one undo step like any other edit.
let routeSeq = 0, routeTimer = null, routeAbort = null;

function setRouteMode(on) {
  if (!state.doc || on === route.on) return;
  cancelRoute();
  route.on = on;
  route.selected = null; route.obstacleSelected = null;
  state.selected = null; hoverCircle = null;
  $("legend-edit").hidden = on;
  $("legend-route").hidden = !on;
  $("route-box").hidden = !on;
  $("graph-box").classList.toggle("routing", on);
  $("route-toggle").setAttribute("aria-pressed", String(on));
  if (on && route.points.length >= 2) routeEdited(); // preview the points kept from last time
  render(); renderPanel(); renderStatus();
}

function hitPoint(sx, sy) {
  // index of the route point under the pointer (the topmost: the latest), or null
  for (let i = route.points.length - 1; i >= 0; i--) {
    const [px, py] = toScreen(...route.points[i]);
    if (Math.hypot(sx - px, sy - py) < 9) return i;
  }
  return null;
}

function addPoint(x, y) {
  route.points.push([round(x), round(y)]);
  route.selected = null; route.obstacleSelected = null;
  routeEdited();
}

function removePoint(i) {
  if (i === null || i < 0 || i >= route.points.length) return;
  route.points.splice(i, 1);
  route.selected = null;
  routeEdited();
}

// --- obstacles: circles and polygons (from a file) the route keeps `margin` away from,
// in the server's format and order (its messages name "obstacle k", 1-based)
const MIN_OBSTACLE_RADIUS = 0.1;
const finiteXY = (v) => Array.isArray(v) && v.length === 2 && v.every(Number.isFinite);
const isCircleObstacle = (o) => !!o && finiteXY(o.center) && Number.isFinite(o.radius); // (r <= 0: a dot, the server says why)
const isPolygonObstacle = (o) => !!o && Array.isArray(o.polygon) && o.polygon.length >= 3 && o.polygon.every(finiteXY);

function clearance(o) {
  // the radius the planner keeps the route out of: radius + margin, at least the turning radius
  const m = Number.isFinite(route.margin) ? route.margin : 0, r = Number.isFinite(route.minRadius) ? route.minRadius : 0;
  return Math.max(o.radius + m, r);
}

function obstacleBox(o) {
  // [x0, y0, x1, y1] of an obstacle with its clearance, or null if it cannot be drawn
  if (isCircleObstacle(o)) { const [x, y] = o.center, r = clearance(o); return [x - r, y - r, x + r, y + r]; }
  if (!isPolygonObstacle(o)) return null;
  const xs = o.polygon.map((v) => v[0]), ys = o.polygon.map((v) => v[1]);
  return [Math.min(...xs), Math.min(...ys), Math.max(...xs), Math.max(...ys)];
}

function insidePolygon([x, y], P) {
  let inside = false;
  for (let i = 0, j = P.length - 1; i < P.length; j = i++) {
    const [xi, yi] = P[i], [xj, yj] = P[j];
    if ((yi > y) !== (yj > y) && x < xi + ((y - yi) * (xj - xi)) / (yj - yi)) inside = !inside;
  }
  return inside;
}

function hitObstacle(sx, sy) {
  // index of the obstacle under the pointer (the topmost: the latest), or null
  const w = toWorld(sx, sy);
  for (let k = route.obstacles.length - 1; k >= 0; k--) {
    const o = route.obstacles[k];
    if (isCircleObstacle(o)) {
      const [cx, cy] = toScreen(...o.center);
      if (Math.hypot(sx - cx, sy - cy) < Math.max(o.radius * view.scale, 8)) return k;
    } else if (isPolygonObstacle(o) && insidePolygon(w, o.polygon)) return k;
  }
  return null;
}

function selectObstacle(k) {
  route.obstacleSelected = k;
  route.selected = null; // one thing selected: Del removes it
}

function removeObstacle(k) {
  if (k === null || k < 0 || k >= route.obstacles.length) return;
  route.obstacles.splice(k, 1);
  route.obstacleSelected = null;
  routeEdited();
}

function setObstacles(list) {
  route.obstacles = list;
  route.obstacleSelected = null;
  routeEdited();
}

function renderObstacles() {
  // grey bodies, the clearance of circles dotted, numbered O1..On like the server's messages;
  // faint and unlabelled outside route mode (the route made around them stays readable)
  const g = el("g", { class: "obstacle-layer" + (route.on ? "" : " faint") }, svg);
  route.obstacles.forEach((o, k) => {
    const bad = route.on && route.badObstacles.includes(k), sel = route.on && k === route.obstacleSelected;
    const cls = bad ? " bad" : sel ? " sel" : "";
    let body = null, label = null;
    if (isCircleObstacle(o)) {
      const [cx, cy] = toScreen(...o.center);
      el("circle", { cx, cy, r: Math.max(1, clearance(o) * view.scale), class: "obst-ring" + cls, "data-obstacle": k }, g);
      body = el("circle", { cx, cy, r: Math.max(2, o.radius * view.scale), class: "obst" + cls, "data-obstacle": k }, g);
      label = [cx, cy];
    } else if (isPolygonObstacle(o)) {
      body = el("polygon", { points: pointsAttr(o.polygon), class: "obst" + cls, "data-obstacle": k }, g);
      const n = o.polygon.length;
      label = toScreen(o.polygon.reduce((a, v) => a + v[0], 0) / n, o.polygon.reduce((a, v) => a + v[1], 0) / n);
    }
    if (!body) return; // malformed: the server's message says what is wrong with it
    const what = o.polygon ? `polygon of ${o.polygon.length} vertices` : `circle r ${o.radius} m at (${o.center.join(", ")}), clearance ${round(clearance(o), 1000)} m`;
    el("title", {}, body).textContent = `obstacle ${k + 1}: ${what}` + (bad ? `: ${route.error}` : "");
    if (!route.on) return;
    const t = el("text", { x: label[0].toFixed(1), y: label[1].toFixed(1), class: "olab" + cls, "data-obstacle": k }, g);
    t.textContent = `O${k + 1}`;
  });
}

function cancelRoute() {
  // forget the route request in flight or pending: its answer is for other points
  clearTimeout(routeTimer); routeTimer = null;
  if (routeAbort) { routeAbort.abort(); routeAbort = null; }
  routeSeq++;
  route.busy = route.making = false;
}

function routeEdited() {
  cancelRoute();
  route.error = null; route.problem = null; route.bad = []; route.badObstacles = [];
  if (route.points.length >= 2) {
    route.stale = !!route.preview;
    routeTimer = setTimeout(previewRoute, WALK_DEBOUNCE_MS);
  } else {
    route.preview = null; route.stale = false;
  }
  render(); renderPanel(); renderStatus();
}

const routeBody = () => ({
  points: route.points, min_radius: route.minRadius, corners: route.corners, obstacles: route.obstacles, margin: route.margin,
});

async function previewRoute() {
  routeTimer = null;
  const seq = ++routeSeq, ctl = (routeAbort = new AbortController());
  route.busy = true;
  renderStatus();
  try {
    const res = await api("/api/route", routeBody(), { signal: ctl.signal }); // with its segments
    if (seq !== routeSeq) return;
    route.preview = res;
  } catch (e) {
    if (e.name === "AbortError" || seq !== routeSeq) return;
    route.preview = null;
    routeFailed(e);
  } finally {
    if (seq === routeSeq) { route.busy = false; route.stale = false; routeAbort = null; render(); renderPanel(); renderStatus(); }
  }
}

function routeFailed(e) {
  route.error = e.message;
  route.problem = e.problem || null;
  // the point the error's field names, and every other point its message names (two corners)
  const bad = new Set(), m = route.problem && route.problem.field && /^points\[(\d+)\]$/.exec(route.problem.field);
  if (m) bad.add(+m[1]);
  for (const v of e.message.matchAll(/\bpoints\[(\d+)\]/g)) bad.add(+v[1]);
  route.bad = [...bad].filter((i) => i < route.points.length);
  // the obstacles it names (1-based in the answer), and the one its field is (obstacles[k])
  const obs = new Set((route.problem ? route.problem.obstacles || [] : []).map((k) => k - 1));
  const f = route.problem && route.problem.field && /^obstacles\[(\d+)\]$/.exec(route.problem.field);
  if (f) obs.add(+f[1]);
  route.badObstacles = [...obs].filter((k) => k >= 0 && k < route.obstacles.length).sort((a, b) => a - b);
}

async function makePath() {
  if (route.points.length < 2 || route.making) return;
  cancelRoute();
  const seq = routeSeq;
  route.busy = route.making = true;
  route.error = null; route.problem = null; route.bad = []; route.badObstacles = [];
  renderPanel(); renderStatus();
  try {
    const res = await api("/api/route", routeBody());
    if (seq !== routeSeq) return; // the points changed or route mode was left meanwhile
    route.result = res;
    route.busy = route.making = false;
    setRouteMode(false);
    $("example").value = "";
    setDoc(res.graph); // recorded: one Ctrl+Z brings the previous graph back
    const detail = res.detail.length > 70 ? `${res.detail.slice(0, 69)}…` : res.detail;
    const what = res.mode === "obstacles" ? "a path around the obstacles" : `a ${res.mode} path`;
    job(`made ${what}, ${res.length.toFixed(2)} m: ${detail}`, "ok");
    $("status-job").title = `${res.mode}: ${res.detail}`;
  } catch (e) {
    if (seq !== routeSeq) return;
    routeFailed(e);
  } finally {
    if (seq === routeSeq) { route.busy = route.making = false; render(); renderPanel(); renderStatus(); }
  }
}

function renderRoute() {
  // the preview path (thin), the polyline of the points (dashed) and the numbered points
  const g = el("g", { class: "route-layer" }, svg), pv = route.preview, stale = route.stale ? " stale" : "";
  if (pv && pv.path) {
    for (const c of pv.graph.circles) {
      const [cx, cy] = toScreen(...c.center);
      el("circle", { cx, cy, r: Math.max(1, c.radius * view.scale), class: "rcircle" }, g);
    }
    for (const seg of pv.path.segments) {
      const pts = seg.kind === "arc" ? arcPoints(seg) : [seg.start, seg.end];
      el("polyline", { points: pointsAttr(pts), class: "rpath" + stale, "data-label": seg.label }, g);
      if (seg.length * view.scale > 40) {
        const mid = seg.kind === "arc" ? pts[Math.floor(pts.length / 2)] : [(seg.start[0] + seg.end[0]) / 2, (seg.start[1] + seg.end[1]) / 2];
        const heading = seg.kind === "arc" ? (seg.start_heading + seg.end_heading) / 2 : seg.start_heading;
        arrowAt(g, mid[0], mid[1], heading, "rarrow" + stale);
      }
    }
  }
  if (route.points.length > 1) el("polyline", { points: pointsAttr(route.points), class: "rpoly" }, g);
  const scr = route.points.map(([x, y]) => toScreen(x, y));
  route.points.forEach(([x, y], i) => {
    const [sx, sy] = scr[i], bad = route.bad.includes(i);
    const k = bad ? " bad" : i === route.selected ? " sel" : "";
    const dot = el("circle", { cx: sx, cy: sy, r: 6, class: "rpt" + k, "data-point": i }, g);
    el("title", {}, dot).textContent = `P${i + 1} (${x}, ${y})` + (bad ? `: ${route.error}` : "");
    // the label outside the corner: away from the legs to the neighbours (up-right if none)
    let dx = 0, dy = 0;
    for (const j of [i - 1, i + 1]) {
      if (j < 0 || j >= scr.length) continue;
      const ux = scr[j][0] - sx, uy = scr[j][1] - sy, L = Math.hypot(ux, uy);
      if (L > 1e-6) { dx -= ux / L; dy -= uy / L; }
    }
    const L = Math.hypot(dx, dy);
    if (L < 0.3) { dx = 0.7; dy = -0.7; } else { dx /= L; dy /= L; } // a straight pass: above-right
    const t = el("text", { x: (sx + dx * 15).toFixed(1), y: (sy + dy * 15).toFixed(1), class: "rlab" + k, "data-point": i }, g);
    t.textContent = `P${i + 1}`;
  });
}

function renderRouteStatus() {
  const n = route.points.length, pv = route.preview;
  if (route.error) status(route.error, "error");
  else if (n < 2) status(n ? "route: click the goal (and any waypoints before it)" : "route: click the ground where the walk starts", "busy");
  else if (route.busy || routeTimer !== null) status(route.making ? "making the path…" : "routing…", "busy");
  else if (pv) status(`preview: ${pv.mode} path, ${pv.length.toFixed(2)} m (${pv.detail}) — Make path loads it`, "ok");
  const bits = [`${n} route point${n === 1 ? "" : "s"}`, `min radius ${Number.isFinite(route.minRadius) ? route.minRadius : "?"} m`, route.corners ? "round corners" : "shortest route"];
  const m = route.obstacles.length;
  if (m) bits.push(`${m} obstacle${m === 1 ? "" : "s"}, margin ${Number.isFinite(route.margin) ? route.margin : "?"} m`);
  $("status-info").textContent = bits.join(" · ");
}

function renderRoutePanel() {
  const n = route.points.length;
  $("route-count").textContent = n ? `${n} point${n === 1 ? "" : "s"}` : "no points";
  $("route-make").disabled = n < 2 || route.making;
  $("route-clear").disabled = !n;
  const m = route.obstacles.length;
  $("route-obs-count").textContent = m ? `${m} obstacle${m === 1 ? "" : "s"}` : "no obstacles";
  $("route-obs-clear").disabled = $("route-obs-save").disabled = !m;
  const field = route.error && route.problem ? route.problem.field : null;
  // "obstacles": the list as a whole (with round corners: not yet), the button that loads it
  for (const [id, key] of [["route-radius", "min_radius"], ["route-corners", "corners"], ["route-margin", "margin"], ["route-obs-open", "obstacles"]]) {
    const bad = field === key || (key === "corners" && field === "obstacles" && route.corners);
    $(id).classList.toggle("bad", bad);
    $(id).title = bad ? route.error : $(id).dataset.title ?? "";
  }
}

$("route-toggle").addEventListener("click", () => setRouteMode(!route.on));
$("route-make").addEventListener("click", makePath);
$("route-clear").addEventListener("click", () => { route.points = []; route.selected = null; routeEdited(); });
$("route-radius").addEventListener("input", (e) => {
  route.minRadius = parseFloat(e.target.value); // not a number: sent as null, the server says why
  routeEdited();
});
$("route-corners").addEventListener("change", (e) => { route.corners = e.target.checked; routeEdited(); });
$("route-margin").addEventListener("input", (e) => {
  route.margin = parseFloat(e.target.value); // not a number: sent as null, the server says why
  routeEdited();
});
$("route-obs-clear").addEventListener("click", () => setObstacles([]));
$("route-obs-open").addEventListener("click", () => $("route-obs-file").click());
$("route-obs-file").addEventListener("change", async (e) => {
  // a list of obstacles or {"obstacles": [...]} (the file `quadwalk route --obstacles` reads);
  // the items go to the server as they are: it says what is wrong with one
  const f = e.target.files[0];
  e.target.value = "";
  if (!f) return;
  try {
    const data = JSON.parse(await f.text());
    const list = Array.isArray(data) ? data : data && Array.isArray(data.obstacles) ? data.obstacles : null;
    if (!list) throw new Error('not a list of obstacles or {"obstacles": [...]}');
    setObstacles(list);
    fitView();
    job(`${f.name}: ${list.length} obstacle${list.length === 1 ? "" : "s"}`, "ok");
  } catch (err) {
    job(`${f.name}: ${err.message}`, "error");
  }
});
$("route-obs-save").addEventListener("click", () => {
  saveBlob(new Blob([JSON.stringify(route.obstacles, null, 1) + "\n"], { type: "application/json" }), "obstacles.json");
});
for (const id of ["route-radius", "route-corners", "route-margin", "route-obs-open"]) $(id).dataset.title = $(id).title;

// ---------------------------------------------------------------- downloads
async function postForBlob(url, body) {
  const res = await fetch(url, { method: "POST", body: JSON.stringify(body), headers: { "Content-Type": "application/json" } });
  if (!res.ok) throw await apiError(res);
  return res.blob();
}

let jobTimer = null;
function job(msg, kind = "busy") {
  // downloads report here, beside the graph's own status; a success fades after a while
  const el = $("status-job");
  el.textContent = msg;
  el.className = kind;
  clearTimeout(jobTimer);
  if (kind === "ok") jobTimer = setTimeout(() => { if (el.textContent === msg) el.textContent = ""; }, 8000);
}

$("download").addEventListener("click", async () => {
  try {
    saveBlob(await postForBlob("/api/save", state.doc), "path-graph.json");
    job("downloaded path-graph.json", "ok");
  } catch (err) { job(`cannot save: ${err.message}`, "error"); }
});

$("dl-glb").addEventListener("click", async () => {
  // the GLB the 3D view plays, once it is the walk of the document as it is now
  await walkUpToDate();
  if (!glb || glb.key !== JSON.stringify(walkBody())) return job(`no GLB of this path: ${editor.pathError || editor.walkError || "the walk failed"}`, "error");
  const name = state.rig ? `${state.rig.name.replace(/\.glb$/i, "")}_walk.glb` : "walk.glb";
  saveBlob(new Blob([glb.data], { type: "model/gltf-binary" }), name);
  job(`downloaded ${name}`, "ok");
});

$("dl-bvh").addEventListener("click", async () => {
  const b = $("dl-bvh");
  b.disabled = true;
  job("writing BVH…");
  try {
    saveBlob(await postForBlob("/api/bvh", walkRequest()), "walk.bvh");
    job("downloaded walk.bvh", "ok");
  } catch (err) { job(`no BVH: ${err.message}`, "error"); } finally { b.disabled = false; }
});

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

$("dl-mp4").addEventListener("click", async () => {
  // One render at a time: the button stays disabled until this one is done or failed.
  const b = $("dl-mp4");
  if (b.disabled) return;
  b.disabled = true;
  job("rendering MP4…");
  try {
    const start = await api("/api/render", { ...walkRequest(), ...VIDEO_SIZE });
    let st = { id: start.id, state: "queued", done: 0, total: start.frames, error: null, url: null };
    editor.job = st;
    while (st.state === "queued" || st.state === "running") {
      const pct = st.total ? Math.floor((100 * st.done) / st.total) : 0;
      job(st.state === "queued" ? "MP4 render queued…" : `rendering MP4 ${pct} %`);
      b.textContent = st.state === "queued" ? "MP4 …" : `MP4 ${pct} %`;
      await sleep(POLL_MS);
      st = editor.job = await api(start.status_url);
    }
    if (st.state !== "done" || !st.url) throw new Error(st.error || `render ${st.state}`);
    saveUrl(st.url, "walk.mp4");
    job("downloaded walk.mp4", "ok");
  } catch (err) {
    job(`no MP4: ${err.message}`, "error");
  } finally {
    b.disabled = false;
    b.textContent = "MP4";
  }
});

// ---------------------------------------------------------------- 3D view
const host = $("view");
const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(Math.min(window.devicePixelRatio, 2));
renderer.shadowMap.enabled = true;
renderer.shadowMap.type = THREE.PCFSoftShadowMap;
renderer.toneMapping = THREE.ACESFilmicToneMapping;
renderer.toneMappingExposure = 1.05;
host.appendChild(renderer.domElement);

const scene = new THREE.Scene();
const sky = new THREE.Color(0xcfdbe6);
scene.background = sky;
scene.fog = new THREE.Fog(sky, 18, 60);
scene.add(new THREE.HemisphereLight(0xf4f8ff, 0x7d7462, 1.5));
const sun = new THREE.DirectionalLight(0xfff4e0, 2.6);
sun.castShadow = true;
sun.shadow.mapSize.set(2048, 2048);
sun.shadow.bias = -0.0004;
sun.shadow.normalBias = 0.02;
for (const k of ["left", "bottom"]) sun.shadow.camera[k] = -3;
for (const k of ["right", "top"]) sun.shadow.camera[k] = 3;
sun.shadow.camera.near = 0.5; sun.shadow.camera.far = 20;
scene.add(sun, sun.target);

function groundTexture() {
  const c = document.createElement("canvas");
  c.width = c.height = 256;
  const g = c.getContext("2d");
  g.fillStyle = "#b7c4a0"; g.fillRect(0, 0, 256, 256);
  g.fillStyle = "#b1bf9a"; g.fillRect(0, 0, 128, 128); g.fillRect(128, 128, 128, 128);
  g.strokeStyle = "#9fae88"; g.lineWidth = 3; g.strokeRect(0, 0, 256, 256);
  const t = new THREE.CanvasTexture(c);
  t.wrapS = t.wrapT = THREE.RepeatWrapping;
  t.repeat.set(100, 100); // 2 m tiles of 1 m checks on a 200 m plane
  t.anisotropy = 8;
  t.colorSpace = THREE.SRGBColorSpace;
  return t;
}
const ground = new THREE.Mesh(new THREE.PlaneGeometry(200, 200), new THREE.MeshStandardMaterial({ map: groundTexture(), roughness: 1 }));
ground.rotation.x = -Math.PI / 2;
ground.receiveShadow = true;
scene.add(ground);

const camera = new THREE.PerspectiveCamera(40, 1, 0.05, 300);
camera.position.set(3, 2.2, 4);
const controls = new OrbitControls(camera, renderer.domElement);
controls.enableDamping = true;
controls.maxPolarAngle = Math.PI * 0.495;
controls.minDistance = 0.8;
controls.maxDistance = 60;
controls.target.set(0, 0.4, 0);

let model = null, mixer = null, action = null, rootBone = null, extras = null, playing = true;
const loader = new GLTFLoader();
const clock = new THREE.Clock();

function ribbon(points, width, y, color) {
  // a flat strip of `width` metres along a polyline on the ground (glTF frame)
  const pos = [], idx = [];
  for (let i = 0; i < points.length; i++) {
    const a = points[Math.max(0, i - 1)], b = points[Math.min(points.length - 1, i + 1)];
    let dx = b.x - a.x, dz = b.z - a.z;
    const L = Math.hypot(dx, dz) || 1;
    dx /= L; dz /= L;
    pos.push(points[i].x - dz * width / 2, y, points[i].z + dx * width / 2, points[i].x + dz * width / 2, y, points[i].z - dx * width / 2);
    if (i > 0) { const k = 2 * i; idx.push(k - 2, k - 1, k, k - 1, k + 1, k); }
  }
  const geo = new THREE.BufferGeometry();
  geo.setAttribute("position", new THREE.Float32BufferAttribute(pos, 3));
  geo.setIndex(idx);
  geo.computeVertexNormals();
  const m = new THREE.Mesh(geo, new THREE.MeshStandardMaterial({ color, roughness: 0.8, side: THREE.DoubleSide, polygonOffset: true, polygonOffsetFactor: -2 }));
  m.receiveShadow = true;
  return m;
}

function circleOutlines(doc) {
  const g = new THREE.Group();
  const mat = new THREE.LineBasicMaterial({ color: 0x4c6ef5, transparent: true, opacity: 0.45 });
  for (const c of doc.circles) {
    const pts = [];
    for (let i = 0; i <= 96; i++) {
      const a = (i / 96) * 2 * Math.PI;
      pts.push(toThree(c.center[0] + c.radius * Math.cos(a), c.center[1] + c.radius * Math.sin(a), 0.004));
    }
    g.add(new THREE.Line(new THREE.BufferGeometry().setFromPoints(pts), mat));
  }
  return g;
}

function disposeTree(obj) {
  obj.traverse((o) => {
    if (o.geometry) o.geometry.dispose();
    if (o.material) for (const m of [].concat(o.material)) { if (m.map) m.map.dispose(); m.dispose(); }
  });
}

function showDog(buffer, check) {
  return new Promise((resolve, reject) => {
    loader.parse(buffer, "", (gltf) => {
      const frac = action && action.getClip().duration ? (action.time / action.getClip().duration) % 1 : 0;
      if (model) { scene.remove(model); disposeTree(model); }
      if (extras) { scene.remove(extras); disposeTree(extras); }
      model = gltf.scene;
      editor.check = check; // first: it says which ground frame the extras are drawn in
      extras = new THREE.Group();
      let skinned = null;
      model.traverse((o) => {
        if (o.isSkinnedMesh) { skinned = o; o.castShadow = true; o.frustumCulled = false; }
        if (o.isLine) {
          o.visible = false; // drawn as a ribbon instead
          const a = o.geometry.attributes.position, pts = [];
          o.updateWorldMatrix(true, false);
          for (let i = 0; i < a.count; i++) pts.push(new THREE.Vector3().fromBufferAttribute(a, i).applyMatrix4(o.matrixWorld));
          extras.add(ribbon(pts, 0.07, 0.003, 0xe8590c));
        }
      });
      extras.add(circleOutlines(state.doc));
      const rig = check && check.rig;
      // a user's rig comes back as their file plus a clip: no path line in it, drawn here
      if (rig && editor.path) extras.add(ribbon(pathPoints3d(editor.path.segments), 0.07 * viewScale(), 0.003, 0xe8590c));
      scene.add(model, extras);
      rootBone = rig
        ? model.getObjectByName(THREE.PropertyBinding.sanitizeNodeName(rig.root)) || (skinned ? skinned.skeleton.bones[0] : model)
        : model.getObjectByName("spine_mid") || model.getObjectByName("root") || model;
      mixer = new THREE.AnimationMixer(model);
      const clip = gltf.animations[0];
      action = mixer.clipAction(clip);
      action.play();
      action.time = frac * clip.duration;
      action.paused = !playing || scrubbing;
      mixer.update(0);
      const first = !editor.ready || recenter;
      recenter = false;
      if (first) placeCamera();
      redraw();
      renderMetrics(check);
      editor.scene = {
        loads: editor.scene.loads + 1,
        bones: skinned ? skinned.skeleton.bones.length : 0,
        triangles: skinned ? skinned.geometry.index.count / 3 : 0,
        tracks: clip.tracks.length,
        duration: clip.duration,
        bytes: buffer.byteLength,
        rig: rig ? rig.name : null,
      };
      $("scrub").max = clip.duration.toFixed(3);
      editor.ready = true;
      resolve();
    }, (err) => reject(new Error(`cannot load the dog: ${err.message || err}`)));
  });
}

// Our ground frame (x forward, y left, z up) -> the 3D view's (glTF: y up). The dog's GLB
// is x, z, -y; a user's rig walks the path in its own file's world, whose axes the server
// sends (rig.frame: file -> ours, so ours -> file is its transpose; glTF's: the dog's).
const DOG_FRAME = [[1, 0, 0], [0, 0, -1], [0, 1, 0]];
const groundFrame = () => (editor.check && editor.check.rig ? editor.check.rig.frame : DOG_FRAME);
function toThree(x, y, h) {
  const F = groundFrame();
  return new THREE.Vector3(F[0][0] * x + F[1][0] * y + F[2][0] * h, F[0][1] * x + F[1][1] * y + F[2][1] * h, F[0][2] * x + F[1][2] * y + F[2][2] * h);
}
function fromThree(v) {
  const F = groundFrame();
  return [F[0][0] * v.x + F[0][1] * v.y + F[0][2] * v.z, F[1][0] * v.x + F[1][1] * v.y + F[1][2] * v.z];
}

function pathPoints3d(segments) {
  // the path's segments (our frame: x, y on the ground) as points in glTF's (x, -z)
  const pts = [];
  for (const seg of segments) {
    const xy = seg.kind === "arc" ? arcPoints(seg) : [seg.start, seg.end];
    for (const [x, y] of xy) pts.push(toThree(x, y, 0));
  }
  return pts;
}

// The view is framed for the dog of size 1 (hip ~0.5 m); a rig is framed for its own height,
// a little wider (a small rig's boxes fill the view otherwise).
const DOG_HIP_HEIGHT = 0.5, RIG_VIEW_MARGIN = 1.4;
let recenter = false; // the next walk shown places the camera again (another animal)
const viewScale = () => (state.rig ? Math.min(4, Math.max(0.15, (RIG_VIEW_MARGIN * state.rig.hip_height) / DOG_HIP_HEIGHT)) : 1);

const dogPos = new THREE.Vector3(), fwd = new THREE.Vector3();
function placeCamera() {
  // beside and a little ahead of the dog, looking at it
  model.updateMatrixWorld(true);
  rootBone.getWorldPosition(dogPos);
  if (state.rig && action) {
    // a rig's bones have their own axes: its heading is where its root goes next
    const t = action.time, p0 = dogPos.clone();
    action.time = Math.min(t + 0.2, action.getClip().duration); mixer.update(0); model.updateMatrixWorld(true);
    rootBone.getWorldPosition(fwd).sub(p0).setY(0);
    action.time = t; mixer.update(0); model.updateMatrixWorld(true);
    if (fwd.lengthSq() < 1e-12) fwd.set(1, 0, 0);
    fwd.normalize();
  } else fwd.set(1, 0, 0).transformDirection(rootBone.matrixWorld).setY(0).normalize();
  const left = new THREE.Vector3(0, 1, 0).cross(fwd).normalize();
  const k = viewScale();
  controls.minDistance = 0.8 * k;
  controls.target.set(dogPos.x, 0.4 * k, dogPos.z);
  camera.position.copy(dogPos).addScaledVector(left, 3.2 * k).addScaledVector(fwd, 1.6 * k).setY(1.5 * k);
  controls.update();
  redraw();
}

function resize3d() {
  const w = host.clientWidth, h = host.clientHeight;
  renderer.setSize(w, h, false);
  camera.aspect = w / Math.max(1, h);
  camera.updateProjectionMatrix();
  redraw();
}
new ResizeObserver(resize3d).observe(host);

// Frames are drawn only when something moves: the clip plays, the camera orbits (or its
// damping settles), or `dirty` says the scene changed (a new dog, a seek, a resize). A
// paused editor then costs nothing, which matters with software WebGL, where one frame
// of this scene takes ~200 ms of the main thread that input and edits also need.
let dirty = true;
const redraw = () => { dirty = true; };
controls.addEventListener("change", redraw);
editor.renders = 0;
const delta = new THREE.Vector3();
function frame() {
  const dt = Math.min(clock.getDelta(), 0.1);
  const moving = !!action && !action.paused;
  if (mixer && moving) mixer.update(dt);
  if (model && rootBone && (moving || dirty)) {
    model.updateMatrixWorld(true);
    rootBone.getWorldPosition(dogPos);
    editor.dog = fromThree(dogPos);
    placeDogDot();
    if ($("follow").checked) {
      // move camera and target with the dog: the user's orbit offset stays
      delta.set(dogPos.x, 0.4 * viewScale(), dogPos.z).sub(controls.target);
      controls.target.add(delta);
      camera.position.add(delta);
    }
    sun.position.set(dogPos.x + 2, 6, dogPos.z + 3);
    sun.target.position.copy(dogPos);
    renderHud();
    renderTime();
  }
  const orbiting = controls.update();
  if (moving || dirty || orbiting) {
    dirty = false;
    renderer.render(scene, camera);
    editor.renders++;
  }
  requestAnimationFrame(frame);
}
requestAnimationFrame(frame);

function renderMetrics(check) {
  // the table `quadwalk check` prints, for the dog on screen
  const body = $("metrics-table").tBodies[0];
  body.replaceChildren();
  const fmt = (v) => (Math.abs(v) >= 1e4 || (v !== 0 && Math.abs(v) < 1e-3) ? v.toExponential(2) : +v.toPrecision(4)).toString();
  for (const m of (check && check.report && check.report.metrics) || []) {
    const tr = document.createElement("tr");
    tr.className = m.ok ? "" : "fail";
    tr.title = m.detail || "";
    const cells = [m.name, `${fmt(m.value)} ${m.unit}`, m.limit === null ? "" : fmt(m.limit), m.limit === null ? "" : m.ok ? "ok" : "FAIL"];
    cells.forEach((text, k) => {
      const td = document.createElement("td");
      td.textContent = text;
      if (k === 1 || k === 2) td.className = "num";
      if (k === 3 && m.ok) td.className = "ok";
      tr.appendChild(td);
    });
    body.appendChild(tr);
  }
}

function gaitAt(c, t) {
  // the gait the walk has at time t: the last change at or before it
  let name = c.gait;
  for (const [t0, g] of c.gaits || []) if (t0 <= t + 1e-9) name = g;
  return name;
}

let hudText = "";
function renderHud() {
  const c = editor.check;
  if (!c || !action) return;
  // the time is on the scrubber; here the distance walked of the whole walk
  const laps = c.laps ?? 1, total = c.length * laps, s = (action.time / Math.max(c.duration, 1e-9)) * total;
  const ok = !!c.report && c.report.ok;
  const html = (c.rig ? `<b>${escapeHtml(c.rig.name)}</b> · ${c.rig.bones} bones<br>` : "") +
    `<span class="big">${gaitAt(c, action.time)} · ${c.speed.toFixed(2)} m/s${c.speed_profile ? " mean" : ""}</span><br>` +
    (c.gait === "auto" ? `gait chosen by speed (${[...new Set((c.gaits || []).map((g) => g[1]))].join(", ")})<br>` : "") +
    `s ≈ ${s.toFixed(1)} of ${total.toFixed(1)} m<br>` +
    (c.report ? `metrics: <span class="${ok ? "ok" : "bad"}">${ok ? "all hard limits met" : "hard limit broken"}</span>`
      : "metrics: the default dog's only (a rig is held to its own reach)");
  if (html !== hudText) { $("hud").innerHTML = html; hudText = html; }
}

let shownTime = "";
function renderTime() {
  // the scrubber follows the clip, except while the user holds it
  if (!action) return;
  const t = action.time, txt = `${t.toFixed(1)} / ${action.getClip().duration.toFixed(1)} s`;
  if (!scrubbing) $("scrub").value = t;
  if (txt !== shownTime) { $("time-out").textContent = txt; shownTime = txt; }
}

function setPlaying(on) {
  playing = on;
  if (action) action.paused = !playing || scrubbing;
  $("play").textContent = playing ? "Pause" : "Play";
  redraw();
}
$("play").addEventListener("click", () => setPlaying(!playing));
$("follow").addEventListener("change", redraw); // paused: jump to the dog now

// Seeking: the clip holds still while the scrubber is held (pointer or keys), then
// plays on if it was playing.
let scrubbing = false;
const scrub = $("scrub");
scrub.addEventListener("pointerdown", () => { scrubbing = true; if (action) action.paused = true; });
scrub.addEventListener("input", () => seek(parseFloat(scrub.value)));
const release = () => { if (!scrubbing) return; scrubbing = false; if (action) action.paused = !playing; };
scrub.addEventListener("pointerup", release);
scrub.addEventListener("pointercancel", release);
scrub.addEventListener("change", release);

function seek(t) {
  if (!action || !Number.isFinite(t)) return;
  action.time = Math.min(Math.max(0, t), action.getClip().duration);
  mixer.update(0);
  renderTime();
  redraw();
}

window.addEventListener("keydown", (ev) => {
  // space plays/pauses unless a control has the focus (it would press or type there too)
  if (ev.key !== " " || ev.target instanceof HTMLInputElement || ev.target instanceof HTMLSelectElement || ev.target instanceof HTMLButtonElement) return;
  ev.preventDefault();
  setPlaying(!playing);
});

// ---------------------------------------------------------------- a user's rig
function escapeHtml(text) {
  return String(text).replace(/[&<>"']/g, (c) => `&#${c.charCodeAt(0)};`);
}

function renderRig() {
  const r = state.rig, info = $("rig-info");
  if (r) {
    const top = r.limits.max_speed, turn = r.limits.min_turning_radius;
    info.textContent = `${r.name}: ${r.bones} bones, hip ${r.hip_height.toFixed(2)} m · fastest walk ${top.walk.toFixed(2)}, trot ${top.trot.toFixed(2)}, gallop ${top.gallop.toFixed(2)} m/s` +
      (turn ? ` · tightest turn ${turn.radius.toFixed(2)} m at ${turn.speed.toFixed(2)} m/s` : "");
    info.title = Object.entries(r.chains).map(([k, v]) => `${k}: ${v.join(" › ") || "—"}`).join("\n");
  } else {
    info.textContent = "the default dog";
    info.title = "";
  }
  info.classList.toggle("bad", !!editor.rigError);
  $("rig-default").hidden = !r;
  $("size").disabled = !!r; // a rig walks at its own size
  $("size").closest("label").title = r ? "a rig walks at its own size" : "";
  for (const id of ["dl-bvh", "dl-mp4"]) {
    // the dog's exports: for a rig, the command line (quadwalk walk --rig -o x.bvh)
    $(id).disabled = !!r;
  }
}

async function uploadRig(file) {
  const url = `/api/rig?name=${encodeURIComponent(file.name)}`, t0 = performance.now();
  const rec = { method: "POST", url, status: 0, ms: 0 };
  editor.requests.push(rec);
  editor.rigError = null;
  status(`reading the rig ${file.name}…`, "busy");
  $("rig-open").disabled = true;
  try {
    const res = await fetch(url, { method: "POST", body: file, headers: { "Content-Type": "model/gltf-binary" } });
    rec.status = res.status;
    rec.ms = Math.round(performance.now() - t0);
    if (!res.ok) throw await apiError(res);
    state.rig = await res.json();
    editor.rigError = null;
    recenter = true;
    renderRig();
    await requestWalk();
  } catch (e) {
    editor.rigError = `rig not loaded: ${e.message}`;
    renderRig();
    renderStatus();
  } finally {
    $("rig-open").disabled = false;
  }
}

$("rig-open").addEventListener("click", () => $("rig-input").click());
$("rig-input").addEventListener("change", (e) => {
  const file = e.target.files && e.target.files[0];
  e.target.value = ""; // the same file chosen again uploads again
  if (file) uploadRig(file);
});
$("rig-default").addEventListener("click", () => {
  state.rig = null;
  editor.rigError = null;
  recenter = true;
  renderRig();
  requestWalk();
});

// ---------------------------------------------------------------- for tests and scripts
editor.toScreen = (x, y) => toScreen(x, y); // world metres -> pixels in the SVG
editor.busy = () => pathBusy || !$("loading").hidden || walkTimer !== null || routeTimer !== null || route.busy;
editor.seek = (t) => seek(t);
editor.time = () => (action ? action.time : null); // seconds into the clip on screen
editor.playing = () => !!action && !action.paused;
editor.setDoc = (doc) => setDoc(doc); // load a document as the Open… button does
editor.placeCamera = () => { if (model) placeCamera(); };
editor.select = (i) => { state.selected = i; render(); renderPanel(); };
editor.uploadRig = (file) => uploadRig(file); // a File or Blob with a name, as the Rig… button
editor.history = () => ({ past: history.past.length, future: history.future.length });

// ---------------------------------------------------------------- start
(async function start() {
  try {
    const ex = await api("/api/examples");
    for (const e of ex.examples) {
      const o = document.createElement("option");
      o.value = e.name; o.textContent = `${e.name} — ${e.title}`;
      $("example").appendChild(o);
    }
    if (ex.initial) $("example").value = ex.initial;
    setDoc(await api("/api/initial"));
  } catch (e) {
    status(`cannot start: ${e.message}`, "error");
  }
})();
