// The touch-region editor (docs/WEB.md): a registered model's mesh (Models/GetModelMesh) drawn
// on a canvas (orthographic, turned and tilted by the sliders, back faces culled, painter's
// order, Lambert shading); dragging paints the front-most triangles under the brush into the
// region being drawn; "Add region" names it; "Save" writes the region file (the format of
// `flowput regions`, docs/TOUCH.md: triangles by index) as a download; "Apply to the model"
// replaces the running model's regions with it (Models/SetModelRegions). State on window.editor.
import { FlowPut } from "/flowput.js";

const $ = (id) => document.getElementById(id);
const COLOURS = ["#ff5252", "#40c4ff", "#69f0ae", "#ffd740", "#e040fb", "#ff6e40", "#b2ff59", "#536dfe"];
const canvas = $("view");

const editor = {
  model: null,             // {name, vertices: Float32Array, triangles: Uint32Array}
  painting: new Set(),     // triangle indices of the region being drawn
  regions: [],             // [{name, triangles: [..]}]
  saved: null,             // the last saved file's text
  applied: null,           // the model's regions as the server gave them back after Apply, or its refusal
  screen: null,            // per triangle: [u0, v0, u1, v1, u2, v2], depth, front-facing
  ready: false,
};
window.editor = editor;

function view() {
  const az = (Number($("azimuth").value) * Math.PI) / 180, el = (Number($("elevation").value) * Math.PI) / 180;
  const e = [Math.cos(el) * Math.cos(az), Math.cos(el) * Math.sin(az), Math.sin(el)];  // towards the viewer
  const r = [-Math.sin(az), Math.cos(az), 0];
  const u = [e[1] * r[2] - e[2] * r[1], e[2] * r[0] - e[0] * r[2], e[0] * r[1] - e[1] * r[0]];
  return { e, r, u };
}

// Every triangle into canvas pixels: corners, mean depth (larger is farther), facing the viewer.
function project() {
  const m = editor.model, V = m.vertices, T = m.triangles, n = T.length / 3;
  const { e, r, u } = view();
  let lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
  for (let i = 0; i < V.length; i += 3) for (let k = 0; k < 3; ++k) lo[k] = Math.min(lo[k], V[i + k]), hi[k] = Math.max(hi[k], V[i + k]);
  const c = [0, 1, 2].map((k) => (lo[k] + hi[k]) / 2);
  const radius = Math.max(1e-6, Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]) / 2);
  const scale = (0.9 * Math.min(canvas.width, canvas.height)) / (2 * radius);
  const px = new Float32Array(2 * V.length / 3), depth = new Float32Array(V.length / 3);
  for (let i = 0, j = 0; i < V.length; i += 3, ++j) {
    const d = [V[i] - c[0], V[i + 1] - c[1], V[i + 2] - c[2]];
    px[2 * j] = canvas.width / 2 + scale * (d[0] * r[0] + d[1] * r[1] + d[2] * r[2]);
    px[2 * j + 1] = canvas.height / 2 - scale * (d[0] * u[0] + d[1] * u[1] + d[2] * u[2]);
    depth[j] = -(d[0] * e[0] + d[1] * e[1] + d[2] * e[2]);
  }
  const tris = new Array(n);
  for (let t = 0; t < n; ++t) {
    const a = T[3 * t], b = T[3 * t + 1], k = T[3 * t + 2];
    const ab = [V[3 * b] - V[3 * a], V[3 * b + 1] - V[3 * a + 1], V[3 * b + 2] - V[3 * a + 2]];
    const ak = [V[3 * k] - V[3 * a], V[3 * k + 1] - V[3 * a + 1], V[3 * k + 2] - V[3 * a + 2]];
    const nx = ab[1] * ak[2] - ab[2] * ak[1], ny = ab[2] * ak[0] - ab[0] * ak[2], nz = ab[0] * ak[1] - ab[1] * ak[0];
    const nl = Math.hypot(nx, ny, nz) || 1, facing = (nx * e[0] + ny * e[1] + nz * e[2]) / nl;
    tris[t] = { t, p: [px[2 * a], px[2 * a + 1], px[2 * b], px[2 * b + 1], px[2 * k], px[2 * k + 1]], d: [depth[a], depth[b], depth[k]],
                depth: (depth[a] + depth[b] + depth[k]) / 3, facing };
  }
  editor.screen = tris;
}

function regionOf(t) {
  for (let i = editor.regions.length - 1; i >= 0; --i) if (editor.regions[i].set.has(t)) return i;
  return -1;
}

function draw() {
  const ctx = canvas.getContext("2d");
  ctx.fillStyle = "#101214";
  ctx.fillRect(0, 0, canvas.width, canvas.height);
  if (!editor.model) return;
  project();
  const order = editor.screen.filter((s) => s.facing > 0).sort((a, b) => b.depth - a.depth);
  for (const s of order) {
    const g = Math.round(60 + 170 * s.facing);
    const reg = regionOf(s.t);
    ctx.fillStyle = editor.painting.has(s.t) ? "#ffffff" : reg >= 0 ? COLOURS[reg % COLOURS.length] : `rgb(${g},${g},${g})`;
    ctx.beginPath();
    ctx.moveTo(s.p[0], s.p[1]); ctx.lineTo(s.p[2], s.p[3]); ctx.lineTo(s.p[4], s.p[5]);
    ctx.closePath();
    ctx.fill();
    ctx.strokeStyle = ctx.fillStyle;  // no cracks between triangles
    ctx.lineWidth = 0.5;
    ctx.stroke();
  }
}

// The front-most front-facing triangle at canvas pixel (x, y) and its depth there, or null.
function pick(x, y) {
  let best = null;
  for (const s of editor.screen) {
    if (s.facing <= 0) continue;
    const [x0, y0, x1, y1, x2, y2] = s.p;
    const det = (y1 - y2) * (x0 - x2) + (x2 - x1) * (y0 - y2);
    if (Math.abs(det) < 1e-9) continue;
    const l0 = ((y1 - y2) * (x - x2) + (x2 - x1) * (y - y2)) / det, l1 = ((y2 - y0) * (x - x2) + (x0 - x2) * (y - y2)) / det, l2 = 1 - l0 - l1;
    if (l0 < 0 || l1 < 0 || l2 < 0) continue;
    const d = l0 * s.d[0] + l1 * s.d[1] + l2 * s.d[2];
    if (!best || d < best.depth) best = { t: s.t, depth: d };
  }
  return best;
}

// The triangle under the pointer, and those front-facing whose centre is within the brush and
// not behind the picked surface (1 % of the model's depth range: the same surface).
function paint(x, y) {
  const hit = pick(x, y);
  if (!hit) return;
  const brush = Number($("brush").value), erase = $("erase").checked;
  const chosen = [hit.t];
  if (brush > 0) {
    let lo = Infinity, hi = -Infinity;
    for (const s of editor.screen) lo = Math.min(lo, s.depth), hi = Math.max(hi, s.depth);
    const tol = 0.01 * (hi - lo);
    for (const s of editor.screen) {
      if (s.facing <= 0) continue;
      const cx = (s.p[0] + s.p[2] + s.p[4]) / 3, cy = (s.p[1] + s.p[3] + s.p[5]) / 3;
      if (Math.hypot(cx - x, cy - y) <= brush && s.depth <= hit.depth + tol) {
        const front = pick(cx, cy);
        if (front && front.t === s.t) chosen.push(s.t);
      }
    }
  }
  for (const t of chosen) erase ? editor.painting.delete(t) : editor.painting.add(t);
  draw();
}

function canvasXY(ev) {
  const r = canvas.getBoundingClientRect();
  return [((ev.clientX - r.left) * canvas.width) / r.width, ((ev.clientY - r.top) * canvas.height) / r.height];
}

function showRegions() {
  $("regions").innerHTML = editor.regions
    .map((g, i) => `<tr><td style="color:${COLOURS[i % COLOURS.length]}">■ ${g.name}</td><td>${g.triangles.length} triangles</td></tr>`)
    .join("");
}

function say(text) {
  $("msg").textContent = text;
}

// The region file: format_version 1, the model's name, every region by its triangles.
function regionFile() {
  return JSON.stringify({ format_version: 1, model: editor.model.name, unit: "m", regions: editor.regions.map((g) => ({ name: g.name, triangles: g.triangles })) }, null, 2) + "\n";
}

async function load(fp, name) {
  const m = await fp.call("Models/GetModelMesh", { name });
  editor.model = { name, vertices: Float32Array.from(m.vertices), triangles: Uint32Array.from(m.triangles) };
  editor.painting.clear();
  editor.regions = [];
  showRegions();
  draw();
  say(`${name}: ${editor.model.triangles.length / 3} triangles`);
}

async function main() {
  const fp = await FlowPut.connect();
  const models = await fp.models();
  const wanted = new URLSearchParams(location.search).get("model");
  $("model").innerHTML = models.map((m) => `<option${m.name === wanted ? " selected" : ""}>${m.name}</option>`).join("");
  $("model").onchange = () => load(fp, $("model").value).catch((e) => say(e.message));
  for (const id of ["azimuth", "elevation"]) $(id).oninput = draw;
  let down = false;
  canvas.addEventListener("pointerdown", (ev) => { down = true; paint(...canvasXY(ev)); });
  canvas.addEventListener("pointermove", (ev) => { if (down) paint(...canvasXY(ev)); });
  window.addEventListener("pointerup", () => (down = false));
  $("add").onclick = () => {
    const name = $("name").value.trim();
    if (!/^.{1,64}$/.test(name)) return say("a region needs a name (1..64 characters)");
    if (editor.regions.some((g) => g.name === name)) return say(`there is a region '${name}' already`);
    if (!editor.painting.size) return say("paint some triangles first");
    const triangles = [...editor.painting].sort((a, b) => a - b);
    editor.regions.push({ name, triangles, set: new Set(triangles) });
    editor.painting.clear();
    showRegions();
    draw();
    say(`${name}: ${triangles.length} triangles`);
  };
  $("save").onclick = () => {
    if (!editor.model || !editor.regions.length) return say("add a region first");
    editor.saved = regionFile();
    const a = $("download");
    a.href = URL.createObjectURL(new Blob([editor.saved], { type: "application/json" }));
    a.download = `${editor.model.name}.regions.json`;
    a.textContent = a.download;
    a.click();
    say(`saved ${a.download}`);
  };
  $("apply").onclick = async () => {
    if (!editor.model || !editor.regions.length) return say("add a region first");
    try {
      const m = await fp.setModelRegions(editor.model.name, regionFile());
      editor.applied = { regions: m.regions || [] };
      say(`${editor.model.name}: ${editor.applied.regions.length} region(s) in use`);
    } catch (e) {
      editor.applied = { error: e.message };
      say(`refused: ${e.message}`);
    }
  };
  if (models.length) await load(fp, $("model").value);
  editor.ready = true;
}

main().catch((e) => say(`error: ${e.message}`));
