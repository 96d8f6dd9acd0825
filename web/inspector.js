// The inspector (docs/WEB.md): the live depth image colour-mapped and the colour image, the
// tracked objects, touches with their trails and the elements drawn over them and over a
// top-down table view on the projectability map, and the server's status. Everything comes from
// flowput.js; the state is on window.inspector (the browser tests read it).
import { FlowPut, projectToImage, transformPoint } from "/flowput.js";

const OBJECT_COLOUR = "#ff00ff";  // markers the tests look for in screenshots: no colour-map has it
const TOUCH_COLOUR = "#00ffff";
const TRAIL_COLOUR = "#ffe14d";
const ELEMENT_COLOUR = "#ff9a1f";
const PROJECTOR_COLOUR = "#7cfc00";  // the projector's frame on the table
const MAX_SPACE_COLOUR = "#b388ff";  // the maximum-space contours
const TRAIL_SECONDS = 2;

const $ = (id) => document.getElementById(id);

const state = {
  paused: false,
  recording: null,         // the server's last answer to `record`
  objects: new Map(),      // object_id → ObjectState
  touches: new Map(),      // touch_id → {touch, trail: [{x, y, z, t}], up_at}
  elements: new Map(),     // element_id → ElementLayout (+ anchor_table from GetLayout)
  depthHeader: null,
  colorHeader: null,
  irHeader: null,          // null: the source gives no IR (its view stays black)
  events: 0,
  lastSequence: 0,
  draws: 0,
  fps: 0,
  status: null,
  map: null,               // {bitmap, origin, cell, width, height}
  models: new Map(),       // model id → flowput.v1.Model (its footprint)
  table: null,             // the last Surface/GetTable: table model, projector frame, max-space contours
  // What the last draw put where: object markers (depth canvas pixels, page pixels); on the table
  // canvas, each outline as its table-frame points and canvas pixels.
  drawn: { objects: [], footprints: [], elements: [], projector: null, maxSpace: [] },
  firstObjectMs: null,     // performance.now() when a tracked object was first drawn
};
window.inspector = state;

const depthCanvas = $("depth"), colorCanvas = $("color"), irCanvas = $("ir"), tableCanvas = $("table");
const depthImage = new OffscreenCanvas(512, 424), irImage = new OffscreenCanvas(512, 424);
let colorBitmap = null;

// Turbo (Mikhailov 2019, polynomial fit): near = red, far = blue; no magenta anywhere.
function turbo(t) {
  const r = 0.1357 + t * (4.5974 - t * (42.3277 - t * (130.5887 - t * (150.5666 - t * 58.1375))));
  const g = 0.0914 + t * (2.1856 + t * (4.8052 - t * (14.0195 - t * (4.2109 + t * 2.7747))));
  const b = 0.1067 + t * (12.5925 - t * (60.1097 - t * (109.0745 - t * (88.5066 - t * 26.8183))));
  return [r, g, b].map((c) => Math.max(0, Math.min(255, Math.round(c * 255))));
}
const LUT = Array.from({ length: 256 }, (_, i) => turbo(1 - i / 255));

// The depth range shown: the fields', or with "auto" from the frame's 1st percentile of valid
// depths (the nearest things) to its 75th plus 4 cm (the table, which fills most of the image;
// the floor beyond its edges is left out, so the table's few centimetres get the colours).
function depthRange(d) {
  if (!$("auto").checked) return [Number($("near").value), Number($("far").value)];
  const hist = new Uint32Array(1024);
  let n = 0;
  for (let i = 0; i < d.length; i += 7) if (d[i]) hist[Math.min(1023, d[i] >> 3)] += 1, (n += 1);
  let acc = 0, lo = 0, hi = 1023;
  for (let b = 0; b < 1024; ++b) {
    acc += hist[b];
    if (acc < 0.01 * n) lo = b;
    if (acc < 0.75 * n) hi = b + 1;
  }
  const near = Math.max(0, lo * 8 - 10), far = Math.max(near + 50, hi * 8 + 40);
  $("near").value = near, $("far").value = far;
  return [near, far];
}

function colourDepth(frame) {
  const [near, far] = depthRange(frame.depth);
  if (depthImage.width !== frame.width || depthImage.height !== frame.height) {
    depthImage.width = frame.width;
    depthImage.height = frame.height;
  }
  const ctx = depthImage.getContext("2d");
  const img = ctx.createImageData(frame.width, frame.height);
  const d = frame.depth, out = img.data, scale = 255 / Math.max(1, far - near);
  for (let i = 0; i < d.length; ++i) {
    const o = 4 * i;
    if (d[i] === 0) {
      out[o] = out[o + 1] = out[o + 2] = 0;
    } else {
      const c = LUT[Math.max(0, Math.min(255, Math.round((d[i] - near) * scale)))];
      out[o] = c[0], out[o + 1] = c[1], out[o + 2] = c[2];
    }
    out[o + 3] = 255;
  }
  ctx.putImageData(img, 0, 0);
}

// The IR amplitude as grey, 0 .. its 99th percentile (the brightest spots saturate).
function greyIr(frame) {
  const d = frame.ir, hist = new Uint32Array(4096);
  let n = 0;
  for (let i = 0; i < d.length; i += 7) hist[d[i] >> 4] += 1, (n += 1);
  let acc = 0, hi = 4095;
  for (let b = 0; b < 4096; ++b) if ((acc += hist[b]) >= 0.99 * n) { hi = b; break; }
  const top = Math.max(16, (hi + 1) << 4), scale = 255 / top;
  if (irImage.width !== frame.width || irImage.height !== frame.height) irImage.width = frame.width, irImage.height = frame.height;
  const ctx = irImage.getContext("2d");
  const img = ctx.createImageData(frame.width, frame.height), out = img.data;
  for (let i = 0; i < d.length; ++i) {
    const g = Math.min(255, Math.round(d[i] * scale));
    out[4 * i] = out[4 * i + 1] = out[4 * i + 2] = g;
    out[4 * i + 3] = 255;
  }
  ctx.putImageData(img, 0, 0);
  state.irTop = top;
}

function onFrame(frame) {
  if (state.paused) return;
  if (frame.type === "ir") {
    state.irHeader = frame.header;
    greyIr(frame);
    return;
  }
  if (frame.type === "depth") {
    state.depthHeader = frame.header;
    colourDepth(frame);
  } else if (frame.type === "color") {
    state.colorHeader = frame.header;
    if (colorBitmap) colorBitmap.close();
    colorBitmap = frame.bitmap;
  }
}

function onEvent(e) {
  state.events += 1;
  state.lastSequence = Number(e.sequence);
  if (state.paused) return;
  const o = e.object_recognised || e.object_moved;
  if (o) state.objects.set(o.object.object_id, o.object);
  if (e.object_lost) state.objects.delete(e.object_lost.object.object_id);
  if (e.touch) onTouch(e.touch, e.time_s);
  if (e.element_layout) {
    const l = e.element_layout;
    if (l.status === "removed") state.elements.delete(l.element_id);
    else state.elements.set(l.element_id, { ...state.elements.get(l.element_id), ...l });
  }
  log(describe(e));
}

function onTouch(t, time) {
  const now = performance.now() / 1000;
  let k = state.touches.get(t.touch_id);
  if (!k) state.touches.set(t.touch_id, (k = { trail: [], up_at: 0 }));
  k.touch = t;
  k.trail.push({ ...t.point_table, t: now });
  if (t.phase === "UP") k.up_at = now;
}

function describe(e) {
  const seq = `#${e.sequence}`;
  if (e.object_recognised) return `${seq} recognised ${e.object_recognised.object.model_name} (${e.object_recognised.object.object_id})`;
  if (e.object_lost) return `${seq} lost ${e.object_lost.object.model_name} (${e.object_lost.object.object_id}): ${e.object_lost.reason}`;
  if (e.touch && e.touch.phase !== "MOVE") {
    const t = e.touch;
    const on = t.object_id ? `${t.model_name} ${t.region ? "region " + t.region : ""}` : t.element_id ? `element ${t.element_id}` : "the table";
    return `${seq} touch ${t.phase.toLowerCase()} ${t.touch_id} on ${on}`;
  }
  if (e.element_layout) return `${seq} element ${e.element_layout.element_id} ${e.element_layout.status}`;
  return null;
}

const logLines = [];
function log(line) {
  if (!line) return;
  logLines.push(line);
  if (logLines.length > 200) logLines.shift();
  $("log").textContent = logLines.slice(-60).join("\n");
  $("log").scrollTop = 1e9;
}

// --- drawing ---

function drawMarker(ctx, p, colour, radius) {
  ctx.beginPath();
  ctx.arc(p.u, p.v, radius, 0, 2 * Math.PI);
  ctx.fillStyle = colour;
  ctx.fill();
  ctx.lineWidth = 1.5;
  ctx.strokeStyle = "#fff";
  ctx.stroke();
}

function label(ctx, p, text, colour) {
  ctx.font = "12px system-ui, sans-serif";
  const w = ctx.measureText(text).width;
  ctx.fillStyle = "rgba(0,0,0,0.65)";
  ctx.fillRect(p.u + 10, p.v - 8, w + 6, 16);
  ctx.fillStyle = colour;
  ctx.fillText(text, p.u + 13, p.v + 4);
}

function objectText(o) {
  const st = o.held ? "held" : o.moving ? "moving" : "still";
  return `${o.object_id} ${o.model_name} ${(o.confidence * 100).toFixed(0)}% ${st}${o.ambiguous ? " sym" : ""}`;
}

// The overlays on a camera image: `project(x, y, z)` → canvas pixels or null.
// A closed polygon of table-frame points ({x, y}, z = 0 unless given): drawn, and returned as
// {table, px} (null when a point does not project).
function polygon(ctx, project, points, colour, width) {
  const px = points.map((p) => project(p.x, p.y, p.z ?? 0));
  if (px.length < 2 || px.some((p) => !p)) return null;
  ctx.beginPath();
  ctx.moveTo(px[0].u, px[0].v);
  for (const p of px.slice(1)) ctx.lineTo(p.u, p.v);
  ctx.closePath();
  ctx.strokeStyle = colour;
  ctx.lineWidth = width;
  ctx.stroke();
  return { table: points, px };
}

// An element's rectangle on the table: its size (GetLayout's) at its scale, turned by its angle.
function elementCorners(e) {
  const w = (e.size.x * e.scale) / 2, h = (e.size.y * e.scale) / 2, c = Math.cos(e.angle), s = Math.sin(e.angle);
  return [[-w, -h], [w, -h], [w, h], [-w, h]].map(([x, y]) => ({ x: e.centre_table.x + c * x - s * y, y: e.centre_table.y + s * x + c * y }));
}

// An object's footprint (its model's, Models/ListModels) by its pose, table frame.
function footprintOf(o) {
  const m = state.models.get(o.model_id);
  if (!m || !m.footprint || m.footprint.length < 3) return null;
  return m.footprint.map((p) => transformPoint(o.T_table_object, p.x, p.y, 0));
}

function drawTableOverlays(ctx, project, drawn) {
  const t = state.table;
  if (!t) return;
  if (t.projector_frame_table && t.projector_frame_table.length > 2) {
    const d = polygon(ctx, project, t.projector_frame_table, PROJECTOR_COLOUR, 2);
    if (drawn) drawn.projector = d;
  }
  for (const c of t.max_space || []) {
    const d = polygon(ctx, project, c.points_table, MAX_SPACE_COLOUR, 2);
    if (drawn && d) drawn.maxSpace.push({ object_id: c.object_id, ...d });
  }
}

function drawOverlays(ctx, project, recordMarkers, drawn) {
  const now = performance.now() / 1000;
  drawTableOverlays(ctx, project, drawn);
  for (const [, e] of state.elements) {
    if (!e.visible || !e.centre_table) continue;
    const c = project(e.centre_table.x, e.centre_table.y, 0);
    const a = e.anchor_table ? project(e.anchor_table.x, e.anchor_table.y, 0) : null;
    if (!c) continue;
    if (a) {
      ctx.beginPath(); ctx.moveTo(a.u, a.v); ctx.lineTo(c.u, c.v);
      ctx.strokeStyle = ELEMENT_COLOUR; ctx.lineWidth = 1; ctx.stroke();
    }
    let at = c;  // the label: beside the rectangle, above its right end (not over its edges)
    if (e.size && e.size.x > 0) {
      const d = polygon(ctx, project, elementCorners(e), ELEMENT_COLOUR, 2);
      if (drawn && d) drawn.elements.push({ element_id: e.element_id, ...d });
      if (d) at = { u: Math.max(...d.px.map((p) => p.u)), v: Math.min(...d.px.map((p) => p.v)) - 10 };
    } else {
      ctx.strokeStyle = ELEMENT_COLOUR; ctx.lineWidth = 2;
      ctx.strokeRect(c.u - 6, c.v - 6, 12, 12);  // no size known yet (before the first GetLayout)
    }
    label(ctx, at, `${e.element_id} ${e.status}`, ELEMENT_COLOUR);
  }
  for (const [, k] of state.touches) {
    const pts = k.trail.filter((p) => now - p.t < TRAIL_SECONDS).map((p) => project(p.x, p.y, p.z)).filter(Boolean);
    if (pts.length > 1) {
      ctx.beginPath(); ctx.moveTo(pts[0].u, pts[0].v);
      for (const p of pts) ctx.lineTo(p.u, p.v);
      ctx.strokeStyle = TRAIL_COLOUR; ctx.lineWidth = 2; ctx.stroke();
    }
    if (!k.up_at && pts.length) {
      drawMarker(ctx, pts[pts.length - 1], TOUCH_COLOUR, 5);
      label(ctx, pts[pts.length - 1], `touch ${k.touch.touch_id}${k.touch.region ? " " + k.touch.region : ""}`, TOUCH_COLOUR);
    }
  }
  for (const [, o] of state.objects) {
    const t = o.T_table_object.translation;
    const p = project(t.x, t.y, t.z);
    if (!p) continue;
    const foot = footprintOf(o);
    if (foot) {
      const d = polygon(ctx, project, foot, OBJECT_COLOUR, 2);
      if (drawn && d) drawn.footprints.push({ object_id: o.object_id, ...d });
    }
    drawMarker(ctx, p, OBJECT_COLOUR, 7);
    label(ctx, p, objectText(o), "#fff");
    if (recordMarkers) recordMarkers(o, p);
  }
}

function canvasToPage(canvas, p) {
  const r = canvas.getBoundingClientRect();
  return { x: r.left + (p.u * r.width) / canvas.width, y: r.top + (p.v * r.height) / canvas.height };
}

function drawCamera(canvas, image, header, record) {
  const ctx = canvas.getContext("2d");
  ctx.fillStyle = "#000";
  ctx.fillRect(0, 0, canvas.width, canvas.height);
  if (!header) return;
  if (canvas.width !== header.width || canvas.height !== header.height) {
    canvas.width = header.width;
    canvas.height = header.height;
  }
  if (image) ctx.drawImage(image, 0, 0);
  drawOverlays(ctx, (x, y, z) => projectToImage(header, x, y, z), record, null);
}

function tableProjector() {
  const m = state.map || { origin: { x: -0.798, y: 0.498 }, cell: 0.004, width: 400, height: 250 };
  const sx = tableCanvas.width / m.width, sy = tableCanvas.height / m.height;
  return (x, y) => ({ u: ((x - m.origin.x) / m.cell + 0.5) * sx, v: ((m.origin.y - y) / m.cell + 0.5) * sy });
}

function drawTable() {
  const ctx = tableCanvas.getContext("2d");
  ctx.fillStyle = "#101214";
  ctx.fillRect(0, 0, tableCanvas.width, tableCanvas.height);
  if (state.map) {
    ctx.imageSmoothingEnabled = false;
    ctx.globalAlpha = 0.8;
    ctx.drawImage(state.map.bitmap, 0, 0, tableCanvas.width, tableCanvas.height);
    ctx.globalAlpha = 1;
  }
  const project = tableProjector();
  const drawn = { footprints: [], elements: [], projector: null, maxSpace: [] };
  drawOverlays(ctx, (x, y) => project(x, y), null, drawn);
  Object.assign(state.drawn, drawn);
}

function draw() {
  requestAnimationFrame(draw);
  if (state.paused) return;
  const markers = [];
  drawCamera(depthCanvas, depthImage, state.depthHeader, (o, p) => markers.push({ object_id: o.object_id, canvas: "depth", ...p, page: canvasToPage(depthCanvas, p) }));
  drawCamera(colorCanvas, colorBitmap, state.colorHeader || state.depthHeader, null);
  drawCamera(irCanvas, state.irHeader ? irImage : null, state.irHeader, null);
  drawTable();
  state.drawn.objects = markers;
  if (markers.length && state.firstObjectMs == null) state.firstObjectMs = performance.now();
  state.draws += 1;
  const now = performance.now() / 1000;
  for (const [id, k] of state.touches) if (k.up_at && now - k.up_at > TRAIL_SECONDS) state.touches.delete(id);
}

// --- status and map, polled ---

// The table model's health (Surface/GetTable): state, shares learned and modelled, the last refit.
function tableModelText() {
  const h = state.table && state.table.table_model;
  if (!h) return "-";
  const pct = (x) => `${(100 * x).toFixed(1)}%`;
  const refit = Number(h.plane_refit_frame) >= 0
    ? `pose set at frame ${h.plane_refit_frame} (last refit ${(1000 * h.plane_correction_m).toFixed(2)} mm, ${h.plane_correction_deg.toFixed(3)}°)`
    : "no pose yet";
  return `${h.state}${h.ok ? "" : " (not in use)"}: ${pct(h.learned_share)} learned, ${pct(h.modelled_share)} modelled, ` +
    `${pct(h.valid_share)} valid; ${h.frames_learned} frames, relearned ${h.relearned}; ${refit}${h.message ? "; " + h.message : ""}`;
}

// A failure here (a server without Surface/GetTable) leaves the outlines out, not the status.
async function pollTable(fp) {
  try {
    state.table = await fp.table();
    // The footprints of models not known yet (a model registered since).
    if ([...state.objects.values()].some((o) => !state.models.has(o.model_id)))
      for (const m of await fp.models()) state.models.set(m.id, m);
  } catch (e) {
    log(`table: ${e.message}`);
  }
}

function showStatus(s) {
  state.status = s;
  state.statusTable = state.table;  // the GetTable the status shows
  const m = s.median || {};
  const rows = [
    ["source", `${s.source.description} ${s.source.state.toLowerCase()}${s.source.reason ? ": " + s.source.reason : ""}`],
    ["frame rate", `${s.frame_rate_hz.toFixed(1)} /s (${s.frames_processed} processed, ${s.frames_skipped} skipped)`],
    ["pipeline", `${m.total_ms.toFixed(2)} ms median: preprocess ${m.preprocess_ms.toFixed(2)}, tracking ${m.tracking_ms.toFixed(2)}, recognition ${m.recognition_ms.toFixed(2)}`],
    ["touch, events", `${m.touch_ms.toFixed(2)} ms, ${m.events_ms.toFixed(2)} ms`],
    ["layout", s.background ? `${s.background.median_total_ms.toFixed(1)} ms median, ${s.background.elements} elements, ${s.background.layout_status || "-"}` : "-"],
    ["table", s.table_known ? "known" : "not yet"],
    ["table model", tableModelText()],
    ["clients", `${s.subscribers} subscribed, ${s.subscribers_dropped} dropped`],
    ["inspector", `${state.fps.toFixed(0)} draws/s, ${state.events} events`],
  ];
  $("status").innerHTML = rows.map(([k, v]) => `<tr><td>${k}</td><td>${v}</td></tr>`).join("");
  $("objects").innerHTML = [...state.objects.values()]
    .map((o) => `<tr><td>${o.object_id}</td><td>${objectText(o)}</td><td>x ${o.T_table_object.translation.x.toFixed(3)} y ${o.T_table_object.translation.y.toFixed(3)} m</td></tr>`)
    .join("");
}

async function pollMap(fp) {
  try {
    const r = await fp.call("Surface/GetMap", { encoding: "PNG" });
    const bytes = Uint8Array.from(atob(r.map.data), (c) => c.charCodeAt(0));
    const bitmap = await createImageBitmap(new Blob([bytes], { type: "image/png" }));
    state.map = { bitmap, origin: r.origin_table, cell: r.cell, width: r.map.width, height: r.map.height };
  } catch (e) {
    if (e.code !== "FAILED_PRECONDITION") log(`map: ${e.message}`);
  }
}

async function pollLayout(fp) {
  const r = await fp.layout();
  for (const p of r.placements || []) {
    const e = state.elements.get(p.element_id) || {};
    state.elements.set(p.element_id, { ...p, ...e, anchor_table: p.anchor_table, centre_table: e.centre_table || p.centre_table, visible: e.visible ?? p.visible, size: p.size });
  }
}

// Drop a PLY, STL or OBJ file on the page: registered as a model named after the file, in the
// unit chosen in the header (Models/RegisterModel; the server's checks answer).
function enableModelDrop(fp) {
  document.addEventListener("dragover", (e) => e.preventDefault());
  document.addEventListener("drop", async (e) => {
    e.preventDefault();
    for (const file of e.dataTransfer.files) {
      const m = /^(.*)\.(ply|stl|obj)$/i.exec(file.name);
      if (!m) {
        log(`${file.name}: not a PLY, STL or OBJ file`);
        continue;
      }
      const name = m[1].replace(/[^A-Za-z0-9_.-]/g, "_").slice(0, 64);
      try {
        const model = await fp.registerModel({ name, bytes: file, format: m[2].toLowerCase(), unit: $("unit").value });
        log(`registered model ${model.id} '${model.name}' (${model.triangles} triangles) from ${file.name}`);
      } catch (err) {
        log(`${file.name}: ${err.message}`);
      }
    }
  });
}

// Record a clip of the processed frames on the server (the socket's `record`): the button starts
// and stops; the header shows the recording's frames and its folder.
function showRecording(r) {
  state.recording = r;
  const text = r.recording ? `recording ${r.name}: ${r.frames_written} frames` :
    r.name ? `${r.name}: ${r.frames_written} frames in ${r.directory}${r.error ? " (" + r.error + ")" : ""}` : "";
  $("recording").textContent = text;
  $("record").textContent = r.recording ? "Stop" : "Record";
  $("record").classList.toggle("on", r.recording);
}

function enableRecord(fp) {
  const name = () => $("clip").value || `clip_${new Date().toISOString().replace(/[^0-9]/g, "").slice(0, 14)}`;
  $("record").onclick = async () => {
    try {
      showRecording(state.recording && state.recording.recording ? await fp.stopRecording() : await fp.record({ name: name() }));
      log(state.recording.recording ? `recording ${state.recording.name} to ${state.recording.directory}` : `recorded ${state.recording.frames_written} frames to ${state.recording.directory}`);
    } catch (e) {
      log(`record: ${e.message}`);
    }
  };
  fp.recording().then(showRecording, (e) => log(`record: ${e.message}`));
  setInterval(() => fp.recording().then(showRecording, () => {}), 1000);
}

async function main() {
  const fp = await FlowPut.connect();
  state.fp = fp;
  $("conn").textContent = "connected";
  fp.onEvent(onEvent).onFrame(onFrame);
  fp.onError((e) => log(`error ${e.code}: ${e.message}`));
  fp.onClose(() => ($("conn").textContent = "disconnected"));
  await fp.subscribe({ objects: true, touches: true, layout: true, initial_state: true });
  await fp.frames({ depth: true, color: true, ir: true, rate_hz: 10 });
  $("pause").onclick = () => {
    state.paused = !state.paused;
    $("pause").classList.toggle("on", state.paused);
    $("pause").textContent = state.paused ? "Paused" : "Pause";
  };
  enableModelDrop(fp);
  enableRecord(fp);
  let lastDraws = 0, lastAt = performance.now();
  setInterval(async () => {
    const now = performance.now();
    state.fps = ((state.draws - lastDraws) * 1000) / (now - lastAt);
    lastDraws = state.draws, lastAt = now;
    if (state.paused) return;
    try {
      await pollTable(fp);
      showStatus(await fp.status());
      await pollLayout(fp);
    } catch (e) {
      log(`status: ${e.message}`);
    }
  }, 1000);
  pollMap(fp);
  setInterval(() => state.paused || pollMap(fp), 2000);
  state.ready = true;
}

requestAnimationFrame(draw);
main().catch((e) => {
  $("conn").textContent = `error: ${e.message}`;
  $("conn").className = "err";
});
