// hetcov view: plays a finished run and follows a live one (Server-Sent Events from /api/events).
// Plain canvas drawing, no libraries. window.__hetcov exposes what is on screen, for tests and scripts.
"use strict";

const KINDS = {
  single_integrator: { color: "#1f77b4", trail: "#7fb1d8", shape: "circle", label: "single integrator" },
  double_integrator: { color: "#ff7f0e", trail: "#f5b77d", shape: "square", label: "double integrator" },
  unicycle: { color: "#2ca02c", trail: "#86c986", shape: "triangle", label: "unicycle" },
};
const OTHER = { color: "#9467bd", trail: "#c3acd8", shape: "diamond", label: "other" };
const TRAIL_POINTS = 50;            // points per trail at most
const MAX_FRAMES = 20000;           // the page thins older frames beyond this (long live runs)

const $ = (id) => document.getElementById(id);
const S = {
  scene: null, frames: [], series: { t: [] }, cells: new Map(), lastCells: null, epoch: -1,
  live: false, status: "", index: 0, playing: false, speed: 1, follow: true, simTime: 0,
  lastWall: null, layers: { density: true, cells: true, trails: true, setpoints: true, ids: false },
  density: null, cellsInFlight: null, source: null, dirty: true, chartsDirty: true,
  estimateAgent: 0, estimateAt: -1e9, estimateKey: null, estimateTimer: null, trailSeconds: 10,
};

// ---- the test hook -------------------------------------------------------------------------
const rafTimes = [];
const hook = (window.__hetcov = {
  ready: false, live: false, index: 0, count: 0, k: null, t: null, positions: [], H: null,
  Hc: null, age: null, fps: 0, drawMs: 0, status: "",
  measureFps(seconds) {
    return new Promise((resolve) => {
      let frames = 0, draw = 0, worst = 0;
      const start = performance.now();
      const tick = (now) => {
        frames += 1;
        draw += hook.drawMs;
        worst = Math.max(worst, hook.drawMs);
        if (now - start < seconds * 1000) requestAnimationFrame(tick);
        else resolve({ fps: frames / ((now - start) / 1000), draw_ms_mean: draw / frames,
                       draw_ms_max: worst, frames });
      };
      requestAnimationFrame(tick);
    });
  },
  play() { setPlaying(true); }, pause() { setPlaying(false); },
  setSpeed(v) { S.speed = +v; $("speed").value = String(v); },
  scrubTo(i) { scrubTo(i); },
});

// ---- loading --------------------------------------------------------------------------------
async function getJSON(url) {
  const r = await fetch(url, { cache: "no-store" });
  if (!r.ok) throw new Error(`${url}: ${r.status}`);
  return r.json();
}

async function loadScene() {
  S.scene = await getJSON("/api/scene");
  const sc = S.scene;
  $("name").textContent = sc.name;
  document.title = `hetcov: ${sc.name}`;
  S.density = null;
  const img = new Image();
  img.onload = () => { S.density = img; S.dirty = true; };
  img.src = `/api/density.png?e=${S.epoch}`;
  $("adaptive").hidden = !sc.adaptive;
  $("nonconvex").hidden = !sc.nonconvex;
  if (sc.adaptive) {
    const sel = $("agent");
    sel.innerHTML = "";
    sc.ids.forEach((id, i) => {
      const o = document.createElement("option");
      o.value = i; o.textContent = `${id + 1} (${kindOf(i).label})`;
      sel.appendChild(o);
    });
    sel.value = String(S.estimateAgent);
    loadEstimate("/api/estimate.png?agent=-1", $("est-true"), $("true-caption"), "true", -1);
  }
  buildLegend();
}

async function loadRun() {
  const run = await getJSON("/api/run");
  S.epoch = run.epoch;
  await loadScene();
  S.frames = run.frames;
  S.series = run.series;
  S.cells = new Map();
  S.lastCells = null;
  setLive(run.live, run.status);
  if (run.live) { S.follow = true; S.index = Math.max(0, S.frames.length - 1); }
  else { S.follow = false; S.index = Math.max(0, S.frames.length - 1); S.playing = false; }
  if (S.frames.length) S.simTime = S.frames[S.index].t;
  afterFramesChanged();
  connect();
  hook.ready = true;
}

function connect() {
  if (S.source) S.source.close();
  S.source = null;
  if (!S.live) return;
  const lastK = S.frames.length ? S.frames[S.frames.length - 1].k : -1;
  const st = S.series.t, lastT = st.length ? st[st.length - 1] : -1;
  const q = new URLSearchParams({ k: lastK, t: lastT, epoch: S.epoch });
  const es = new EventSource(`/api/events?${q}`);
  es.onmessage = (e) => onUpdate(JSON.parse(e.data));
  es.addEventListener("reload", () => { es.close(); S.source = null; loadRun(); });
  S.source = es;
}

function onUpdate(u) {
  if (u.epoch !== S.epoch) { loadRun(); return; }
  const lastK = S.frames.length ? S.frames[S.frames.length - 1].k : -1;
  for (const f of u.frames) if (f.k > lastK || S.frames.length === 0) S.frames.push(f);
  if (S.frames.length > MAX_FRAMES) {
    const half = S.frames.length >> 1;
    S.frames = S.frames.slice(0, half).filter((_, i) => i % 2 === 0).concat(S.frames.slice(half));
  }
  appendSeries(u.series);
  if (u.cells) S.cells.set(u.cells.g, u.cells.lines);
  trimCells();
  if (u.status !== undefined) setLive(true, u.status);
  if (S.follow) S.index = S.frames.length - 1;
  afterFramesChanged();
}

function appendSeries(rows) {
  if (!rows || !rows.t || !rows.t.length) return;
  const s = S.series;
  const n0 = s.t.length;
  for (const [name, vals] of Object.entries(rows)) {
    if (!s[name]) s[name] = new Array(n0).fill(null);
    s[name].push(...vals);
  }
  for (const [name, vals] of Object.entries(s)) while (vals.length < s.t.length) vals.push(null);
  S.chartsDirty = true;
}

function trimCells() {
  while (S.cells.size > 600) S.cells.delete(S.cells.keys().next().value);
}

function setLive(live, status) {
  S.live = live;
  S.status = status || "";
  hook.live = live;
  hook.status = S.status;
  const m = $("mode");
  m.textContent = live ? "live" : "finished";
  m.className = "badge " + (live ? "live" : "finished");
  $("status").textContent = S.status;
  $("live").hidden = !live;
}

// ---- time -----------------------------------------------------------------------------------
function frameAtTime(t) {          // last frame with frames[i].t <= t
  const F = S.frames;
  let lo = 0, hi = F.length - 1;
  if (hi < 0) return 0;
  if (t <= F[0].t) return 0;
  while (lo < hi) {
    const mid = (lo + hi + 1) >> 1;
    if (F[mid].t <= t) lo = mid; else hi = mid - 1;
  }
  return lo;
}

function seriesIndexAtTime(t) {
  const T = S.series.t;
  let lo = -1, hi = T.length - 1;
  while (lo < hi) {
    const mid = (lo + hi + 1) >> 1;
    if (T[mid] <= t + 1e-9) lo = mid; else hi = mid - 1;
  }
  return lo;
}

function setPlaying(on) {
  if (on && !S.live && S.index >= S.frames.length - 1) { S.index = 0; }
  S.playing = on;
  if (on) { S.follow = false; S.simTime = S.frames.length ? S.frames[S.index].t : 0; }
  S.lastWall = null;
  $("play").innerHTML = on ? "&#10074;&#10074;" : "&#9654;";
}

function scrubTo(i) {
  i = Math.max(0, Math.min(S.frames.length - 1, Math.round(i)));
  S.index = i;
  S.follow = S.live && i === S.frames.length - 1;
  if (S.frames.length) S.simTime = S.frames[i].t;
  S.dirty = true;
  S.chartsDirty = true;
  updateReadouts();
}

function afterFramesChanged() {
  const sc = $("scrub");
  sc.max = String(Math.max(0, S.frames.length - 1));
  if (S.frames.length) S.index = Math.min(S.index, S.frames.length - 1);
  hook.count = S.frames.length;
  S.dirty = true;
  S.chartsDirty = true;
  updateReadouts();
}

// ---- map drawing ----------------------------------------------------------------------------
function kindOf(i) { return KINDS[S.scene.kinds[i]] || OTHER; }

function fitCanvas(canvas) {
  const dpr = window.devicePixelRatio || 1;
  const w = Math.max(1, Math.round(canvas.clientWidth * dpr));
  const h = Math.max(1, Math.round(canvas.clientHeight * dpr));
  if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; return true; }
  return false;
}

function transform(canvas) {
  const [x0, y0, x1, y1] = S.scene.bounds;
  const pad = 0.04 * Math.max(x1 - x0, y1 - y0);
  const W = canvas.width, H = canvas.height;
  const s = Math.min(W / (x1 - x0 + 2 * pad), H / (y1 - y0 + 2 * pad));
  const ox = (W - s * (x1 - x0)) / 2 - s * x0, oy = (H + s * (y1 - y0)) / 2 + s * y0;
  return { s, X: (x) => ox + s * x, Y: (y) => oy - s * y };
}

let hatch = null;
function hatchPattern(ctx) {
  if (hatch) return hatch;
  const c = document.createElement("canvas");
  c.width = c.height = 8;
  const g = c.getContext("2d");
  g.fillStyle = "#c8c8c8"; g.fillRect(0, 0, 8, 8);
  g.strokeStyle = "#888"; g.lineWidth = 1;
  g.beginPath(); g.moveTo(0, 8); g.lineTo(8, 0); g.stroke();
  hatch = ctx.createPattern(c, "repeat");
  return hatch;
}

function ringPath(ctx, T, flat) {
  ctx.moveTo(T.X(flat[0]), T.Y(flat[1]));
  for (let j = 2; j < flat.length; j += 2) ctx.lineTo(T.X(flat[j]), T.Y(flat[j + 1]));
  ctx.closePath();
}

function shapePath(ctx, shape, x, y, r, heading) {
  if (shape === "circle") { ctx.moveTo(x + r, y); ctx.arc(x, y, r, 0, 2 * Math.PI); return; }
  if (shape === "square") { ctx.rect(x - 0.85 * r, y - 0.85 * r, 1.7 * r, 1.7 * r); return; }
  if (shape === "diamond") {
    ctx.moveTo(x, y - r); ctx.lineTo(x + r, y); ctx.lineTo(x, y + r); ctx.lineTo(x - r, y);
    ctx.closePath(); return;
  }
  const a = -heading;                      // triangle pointing along the heading (screen y down)
  const p = (ang, rr) => [x + rr * Math.cos(a + ang), y + rr * Math.sin(a + ang)];
  const [ax, ay] = p(0, 1.35 * r), [bx, by] = p(2.4, r), [cx, cy] = p(-2.4, r);
  ctx.moveTo(ax, ay); ctx.lineTo(bx, by); ctx.lineTo(cx, cy); ctx.closePath();
}

// The density and the holes change only with the canvas size: drawn once into an offscreen canvas
// and copied 1:1 every frame (scaling the heat map every frame costs more than everything else).
let bg = { key: null, canvas: null };
function background(canvas, T) {
  const sc = S.scene;
  const key = `${canvas.width}x${canvas.height}:${S.layers.density && !!S.density}:${S.epoch}`;
  if (bg.key === key) return bg.canvas;
  const c = document.createElement("canvas");
  c.width = canvas.width; c.height = canvas.height;
  const ctx = c.getContext("2d");
  const [x0, y0, x1, y1] = sc.bounds;
  if (S.layers.density && S.density) {
    ctx.imageSmoothingEnabled = true;
    ctx.drawImage(S.density, T.X(x0), T.Y(y1), T.s * (x1 - x0), T.s * (y1 - y0));
  }
  if (sc.blocked.length) {
    ctx.beginPath();
    for (const ring of sc.blocked) ringPath(ctx, T, ring);
    ctx.fillStyle = hatchPattern(ctx);
    ctx.fill("evenodd");
  }
  bg = { key, canvas: c };
  return c;
}

function drawMap() {
  const canvas = $("map");
  fitCanvas(canvas);
  const ctx = canvas.getContext("2d");
  const sc = S.scene;
  ctx.setTransform(1, 0, 0, 1, 0, 0);
  ctx.fillStyle = "#fff";
  ctx.fillRect(0, 0, canvas.width, canvas.height);
  if (!sc) return;
  const T = transform(canvas);
  const [x0, y0, x1, y1] = sc.bounds;
  ctx.drawImage(background(canvas, T), 0, 0);
  const F = S.frames[S.index];
  const n = sc.n;
  const r = Math.max(2.5, Math.min(9, T.s * Math.max(x1 - x0, y1 - y0) / (4 * Math.sqrt(n) + 12)));
  if (F && S.layers.cells) {
    let lines = S.cells.get(F.g);
    if (!lines) { requestCells(F.g); lines = S.lastCells; } else S.lastCells = lines;
    if (lines) {
      ctx.beginPath();
      for (const l of lines) {
        ctx.moveTo(T.X(l[0]), T.Y(l[1]));
        for (let j = 2; j < l.length; j += 2) ctx.lineTo(T.X(l[j]), T.Y(l[j + 1]));
      }
      ctx.strokeStyle = "rgba(40,40,40,0.75)";
      ctx.lineWidth = Math.max(1, 0.12 * r);
      ctx.stroke();
    }
  }
  ctx.beginPath();
  for (const ring of sc.rings) ringPath(ctx, T, ring);
  ctx.strokeStyle = "#111";
  ctx.lineWidth = Math.max(1.5, 0.25 * r);
  ctx.stroke();
  if (!F) return;
  const lost = new Set(F.lost || []), out = new Set(F.out || []);
  if (S.layers.trails) drawTrails(ctx, T, r);
  if (S.layers.setpoints) {
    ctx.beginPath();
    for (let i = 0; i < n; i++) {
      if (lost.has(i) || F.sx[i] === null) continue;
      const X = T.X(F.sx[i]), Y = T.Y(F.sy[i]), d = 0.55 * r;
      ctx.moveTo(X - d, Y - d); ctx.lineTo(X + d, Y + d); ctx.moveTo(X - d, Y + d); ctx.lineTo(X + d, Y - d);
    }
    ctx.strokeStyle = "#c2185b";
    ctx.lineWidth = Math.max(1, 0.2 * r);
    ctx.stroke();
    ctx.beginPath();
    for (let i = 0; i < n; i++) {
      if (lost.has(i) || F.sx[i] === null || F.x[i] === null) continue;
      ctx.moveTo(T.X(F.x[i]), T.Y(F.y[i])); ctx.lineTo(T.X(F.sx[i]), T.Y(F.sy[i]));
    }
    ctx.strokeStyle = "rgba(194,24,91,0.35)";
    ctx.lineWidth = 1;
    ctx.stroke();
  }
  const groups = new Map();
  for (let i = 0; i < n; i++) {
    if (F.x[i] === null) continue;                     // not seen yet (a distributed run's late agent)
    const key = lost.has(i) ? "lost" : sc.kinds[i];
    if (!groups.has(key)) groups.set(key, []);
    groups.get(key).push(i);
  }
  for (const [key, members] of groups) {
    const style = key === "lost" ? null : (KINDS[key] || OTHER);
    ctx.beginPath();
    for (const i of members) {
      shapePath(ctx, (style || kindOf(i)).shape, T.X(F.x[i]), T.Y(F.y[i]), r, F.h[i] || 0);
    }
    ctx.fillStyle = style ? style.color : "#bdbdbd";
    ctx.fill();
    ctx.strokeStyle = "#111";
    ctx.lineWidth = Math.max(0.8, 0.12 * r);
    ctx.stroke();
  }
  ctx.beginPath();                             // headings
  for (let i = 0; i < n; i++) {
    if (F.x[i] === null) continue;
    const X = T.X(F.x[i]), Y = T.Y(F.y[i]), h = F.h[i] || 0;
    ctx.moveTo(X, Y); ctx.lineTo(X + 2.2 * r * Math.cos(h), Y - 2.2 * r * Math.sin(h));
  }
  ctx.strokeStyle = "#111";
  ctx.lineWidth = Math.max(1, 0.18 * r);
  ctx.stroke();
  if (lost.size) {
    ctx.beginPath();
    for (const i of lost) {
      if (F.x[i] === null) continue;
      const X = T.X(F.x[i]), Y = T.Y(F.y[i]), d = 1.3 * r;
      ctx.moveTo(X - d, Y - d); ctx.lineTo(X + d, Y + d); ctx.moveTo(X - d, Y + d); ctx.lineTo(X + d, Y - d);
    }
    ctx.strokeStyle = "#d50000";
    ctx.lineWidth = Math.max(2, 0.3 * r);
    ctx.stroke();
  }
  if (out.size) {
    ctx.beginPath();
    for (const i of out) { if (F.x[i] === null) continue; const X = T.X(F.x[i]), Y = T.Y(F.y[i]); ctx.moveTo(X + 2 * r, Y); ctx.arc(X, Y, 2 * r, 0, 2 * Math.PI); }
    ctx.strokeStyle = "#d50000";
    ctx.lineWidth = Math.max(1.5, 0.2 * r);
    ctx.stroke();
  }
  if (sc.adaptive && F.x[S.estimateAgent] !== null) {   // whose estimate is shown
    const i = S.estimateAgent, X = T.X(F.x[i]), Y = T.Y(F.y[i]);
    ctx.beginPath(); ctx.arc(X, Y, 2.3 * r, 0, 2 * Math.PI);
    ctx.strokeStyle = "#6a1b9a"; ctx.lineWidth = Math.max(1.5, 0.25 * r); ctx.setLineDash([4, 3]);
    ctx.stroke(); ctx.setLineDash([]);
  }
  if (S.layers.ids) {
    ctx.fillStyle = "#000";
    ctx.font = `${Math.max(9, Math.round(1.3 * r))}px system-ui, sans-serif`;
    for (let i = 0; i < n; i++) ctx.fillText(String(sc.ids[i] + 1), T.X(F.x[i]) + 1.2 * r, T.Y(F.y[i]) - 1.2 * r);
  }
}

function drawTrails(ctx, T, r) {
  const F = S.frames, end = S.index;
  if (end < 1) return;
  const t0 = F[end].t - S.trailSeconds;
  let start = frameAtTime(t0);
  const stride = Math.max(1, Math.ceil((end - start) / TRAIL_POINTS));
  const sc = S.scene;
  const byKind = new Map();
  for (let i = 0; i < sc.n; i++) {
    const k = sc.kinds[i];
    if (!byKind.has(k)) byKind.set(k, []);
    byKind.get(k).push(i);
  }
  ctx.lineWidth = Math.max(1, 0.22 * r);
  for (const [kind, members] of byKind) {
    ctx.beginPath();
    for (const i of members) {
      let first = true;
      for (let j = start; j <= end; j += stride) {
        const f = F[j];
        if (f.x[i] === null) continue;
        if (first) { ctx.moveTo(T.X(f.x[i]), T.Y(f.y[i])); first = false; }
        else ctx.lineTo(T.X(f.x[i]), T.Y(f.y[i]));
      }
      if (!first && F[end].x[i] !== null) ctx.lineTo(T.X(F[end].x[i]), T.Y(F[end].y[i]));
    }
    ctx.strokeStyle = (KINDS[kind] || OTHER).trail;       // opaque: cheaper to draw than alpha
    ctx.stroke();
  }
}

function requestCells(g) {
  if (S.cellsInFlight !== null || S.cells.has(g)) return;
  S.cellsInFlight = g;
  getJSON(`/api/cells?g=${g}`).then((c) => { S.cells.set(c.g, c.lines); trimCells(); S.dirty = true; })
    .catch(() => {}).finally(() => { S.cellsInFlight = null; });
}

// ---- charts ---------------------------------------------------------------------------------
function fmt(v) {
  if (v === null || v === undefined || !isFinite(v)) return "–";
  return Math.abs(v) >= 1e5 || (Math.abs(v) < 1e-3 && v !== 0) ? v.toExponential(4) : String(+v.toPrecision(6));
}

function drawChart(canvas, curves, opts) {
  fitCanvas(canvas);
  const ctx = canvas.getContext("2d");
  const W = canvas.width, H = canvas.height, dpr = window.devicePixelRatio || 1;
  ctx.setTransform(1, 0, 0, 1, 0, 0);
  ctx.fillStyle = "#fff"; ctx.fillRect(0, 0, W, H);
  const T = S.series.t;
  let lo = Infinity, hi = -Infinity;
  for (const c of curves) for (const v of c.values) if (v !== null && (!opts.log || v > 0)) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
  ctx.font = `${11 * dpr}px system-ui, sans-serif`;
  ctx.fillStyle = "#555";
  ctx.fillText(opts.title, 6 * dpr, 13 * dpr);
  if (!T.length || !isFinite(lo)) return;
  const log = opts.log && hi / lo > 20;
  const f = (v) => (log ? Math.log10(v) : v);
  let a = f(lo), b = f(hi);
  if (b - a < 1e-12 * Math.max(1, Math.abs(b))) { a -= 0.5 * Math.max(Math.abs(a), 1e-9); b += 0.5 * Math.max(Math.abs(b), 1e-9); }
  const tmin = T[0], tmax = Math.max(T[T.length - 1], S.frames.length ? S.frames[S.frames.length - 1].t : 0, tmin + 1e-9);
  const L = 52 * dpr, R = 8 * dpr, Tp = 20 * dpr, B = 18 * dpr;
  const X = (t) => L + (W - L - R) * (t - tmin) / (tmax - tmin);
  const Y = (v) => H - B - (H - B - Tp) * (f(v) - a) / (b - a);
  ctx.strokeStyle = "#ccc"; ctx.lineWidth = 1;
  ctx.strokeRect(L, Tp, W - L - R, H - B - Tp);
  ctx.fillStyle = "#555";
  ctx.fillText(fmt(log ? 10 ** b : b), 2, Tp + 9 * dpr);
  ctx.fillText(fmt(log ? 10 ** a : a), 2, H - B);
  ctx.fillText(`${tmin.toFixed(1)}`, L, H - 4 * dpr);
  const tl = `${tmax.toFixed(1)} s`;
  ctx.fillText(tl, W - R - ctx.measureText(tl).width, H - 4 * dpr);
  const step = Math.max(1, Math.floor(T.length / (W - L - R)));
  for (const c of curves) {
    ctx.beginPath();
    let pen = false;
    for (let i = 0; i < T.length; i += step) {
      const v = c.values[i];
      if (v === null || (log && v <= 0)) { pen = false; continue; }
      if (!pen) { ctx.moveTo(X(T[i]), Y(v)); pen = true; } else ctx.lineTo(X(T[i]), Y(v));
    }
    const last = c.values.length - 1;
    if (pen && last >= 0 && c.values[last] !== null) ctx.lineTo(X(T[last]), Y(c.values[last]));
    ctx.strokeStyle = c.color; ctx.lineWidth = 1.5 * dpr;
    ctx.setLineDash(c.dash ? [5 * dpr, 3 * dpr] : []);
    ctx.stroke();
  }
  ctx.setLineDash([]);
  let lx = W - R - 4 * dpr;
  for (const c of curves.slice().reverse()) {
    const w = ctx.measureText(c.label).width;
    lx -= w;
    ctx.fillStyle = c.color; ctx.fillText(c.label, lx, 13 * dpr);
    lx -= 12 * dpr;
  }
  const F = S.frames[S.index];
  if (F) {
    ctx.strokeStyle = "#d50000"; ctx.lineWidth = 1 * dpr;
    ctx.beginPath(); ctx.moveTo(X(F.t), Tp); ctx.lineTo(X(F.t), H - B); ctx.stroke();
  }
}

function drawCharts() {
  const s = S.series;
  const curves = [{ values: s.H || [], color: "#1565c0", label: "H" },
                  { values: s.H_centroid || [], color: "#c62828", label: "H_centroid", dash: true }];
  if (s.cost_geodesic) curves.push({ values: s.cost_geodesic, color: "#2e7d32", label: "H_geodesic" });
  drawChart($("chart-cost"), curves, { log: true, title: "coverage cost" });
  if (S.scene.adaptive && s.param_error)
    drawChart($("chart-param"), [{ values: s.param_error, color: "#6a1b9a", label: "(1/n) Σ‖â_i − a‖" }],
              { log: true, title: "parameter error" });
  if (S.scene.nonconvex && s.time_outside)
    drawChart($("chart-outside"), [{ values: s.time_outside, color: "#d84315", label: "Σ_i time outside" }],
              { log: false, title: "time outside the region [s]" });
}

// ---- readouts -------------------------------------------------------------------------------
function valueAt(name, j) {
  const col = S.series[name];
  return col && j >= 0 && j < col.length ? col[j] : null;
}

function updateReadouts() {
  const F = S.frames[S.index];
  $("scrub").value = String(S.index);
  if (!F || !S.scene) return;
  const j = seriesIndexAtTime(F.t);
  const H = valueAt("H", j), Hc = valueAt("H_centroid", j);
  $("clock").textContent = `t = ${F.t.toFixed(2)} s`;
  $("cost-H").textContent = fmt(H);
  $("cost-Hc").textContent = fmt(Hc);
  const nLost = (F.lost || []).length;
  $("agents").textContent = `${S.scene.n}` + (nLost ? `, ${nLost} lost` : "");
  if (S.scene.adaptive) {
    $("param-error").textContent = fmt(valueAt("param_error", j));
    updateEstimate(F);
  }
  if (S.scene.nonconvex) {
    $("time-outside").textContent = `${fmt(valueAt("time_outside", j))} s`;
    $("n-outside").textContent = String((F.out || []).length);
  }
  hook.index = S.index; hook.k = F.k; hook.t = F.t; hook.H = H; hook.Hc = Hc;
  hook.positions = F.x.map((x, i) => [x, F.y[i]]);
  hook.lost = F.lost || [];
  hook.age = F.w !== undefined ? Date.now() / 1000 - F.w : null;
}

function updateEstimate(F) {              // at most every 400 ms; the latest request always goes out
  const key = `${S.estimateAgent}:${F.k}:${S.epoch}`;
  const wait = S.estimateAt + 400 - performance.now();
  if (key === S.estimateKey) return;
  if (wait > 0) {
    if (!S.estimateTimer) S.estimateTimer = setTimeout(() => { S.estimateTimer = null; updateEstimate(S.frames[S.index]); }, wait);
    return;
  }
  S.estimateKey = key; S.estimateAt = performance.now();
  const agent = S.estimateAgent;
  loadEstimate(`/api/estimate.png?agent=${agent}&k=${F.k}&e=${S.epoch}`, $("est-agent"), $("est-caption"),
               `agent ${S.scene.ids[agent] + 1}, t = ${F.t.toFixed(1)} s`, agent);
}

// an estimate image (own colour scale) and its peak value for the caption
function loadEstimate(url, img, caption, label, agent) {
  fetch(url, { cache: "no-store" }).then((r) => {
    if (!r.ok) throw new Error(String(r.status));
    const peak = +r.headers.get("X-Hetcov-Peak");
    return r.blob().then((b) => {
      if (img.dataset.url) URL.revokeObjectURL(img.dataset.url);
      img.dataset.url = URL.createObjectURL(b);
      img.onload = () => { img.dataset.agent = String(agent); };
      img.src = img.dataset.url;
      caption.textContent = `${label}, peak ${fmt(peak)}`;
    });
  }).catch(() => { caption.textContent = `${label}: no estimate`; });
}

function buildLegend() {
  const box = $("legend");
  box.innerHTML = "";
  const seen = [...new Set(S.scene.kinds)];
  const entries = seen.map((k) => KINDS[k] || OTHER).concat([
    { color: "#bdbdbd", shape: "circle", label: "lost", cross: true }]);
  for (const e of entries) {
    const span = document.createElement("span");
    const c = document.createElement("canvas");
    c.width = c.height = 32;
    const g = c.getContext("2d");
    g.beginPath(); shapePath(g, e.shape, 16, 16, 10, Math.PI / 2);
    g.fillStyle = e.color; g.fill(); g.strokeStyle = "#111"; g.lineWidth = 2; g.stroke();
    if (e.cross) { g.beginPath(); g.moveTo(4, 4); g.lineTo(28, 28); g.moveTo(4, 28); g.lineTo(28, 4); g.strokeStyle = "#d50000"; g.lineWidth = 4; g.stroke(); }
    span.appendChild(c);
    span.appendChild(document.createTextNode(e.label));
    box.appendChild(span);
  }
  const sp = document.createElement("span");
  sp.innerHTML = '<b style="color:#c2185b">&times;</b> setpoint';
  box.appendChild(sp);
}

// ---- the loop ---------------------------------------------------------------------------------
function loop(now) {
  rafTimes.push(now);
  while (rafTimes.length && now - rafTimes[0] > 1000) rafTimes.shift();
  hook.fps = rafTimes.length;
  if (S.scene && S.frames.length) {
    if (S.playing) {
      if (S.lastWall !== null) S.simTime += (now - S.lastWall) / 1000 * S.speed;
      S.lastWall = now;
      const last = S.frames.length - 1;
      const i = frameAtTime(S.simTime);
      if (i !== S.index) { S.index = i; S.dirty = true; S.chartsDirty = true; updateReadouts(); }
      if (S.simTime >= S.frames[last].t) {
        if (S.live) { S.follow = true; setPlaying(false); }
        else setPlaying(false);
      }
    }
    if (S.live && S.follow && S.index !== S.frames.length - 1) { S.index = S.frames.length - 1; updateReadouts(); }
    const t0 = performance.now();
    if (S.dirty || S.playing) { drawMap(); S.dirty = false; }
    if (S.chartsDirty) { drawCharts(); S.chartsDirty = false; }
    hook.drawMs = performance.now() - t0;
    const F = S.frames[S.index];
    if (F && F.w !== undefined) hook.age = Date.now() / 1000 - F.w;
  }
  requestAnimationFrame(loop);
}

// ---- controls ---------------------------------------------------------------------------------
$("play").addEventListener("click", () => setPlaying(!S.playing));
$("speed").addEventListener("change", (e) => { S.speed = +e.target.value; });
$("scrub").addEventListener("input", (e) => { setPlaying(false); scrubTo(+e.target.value); });
$("live").addEventListener("click", () => { setPlaying(false); scrubTo(S.frames.length - 1); S.follow = true; });
$("agent").addEventListener("change", (e) => { S.estimateAgent = +e.target.value; S.dirty = true; updateReadouts(); });
for (const box of document.querySelectorAll("#layers input")) {
  box.addEventListener("change", (e) => { S.layers[e.target.dataset.layer] = e.target.checked; S.dirty = true; });
}
document.addEventListener("keydown", (e) => {
  if (e.code === "Space" && e.target.tagName !== "SELECT") { e.preventDefault(); setPlaying(!S.playing); }
});
window.addEventListener("resize", () => { S.dirty = true; S.chartsDirty = true; });

loadRun().catch((err) => { $("status").textContent = `cannot load the run: ${err}`; });
requestAnimationFrame(loop);
