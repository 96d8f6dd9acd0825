// The relief-map photo browser of §6.1 as a web page, written with /flowput.js only (as
// python/apps/photo_browser.py is with the Python client): a touch on a landmark of the relief
// puts that landmark's photo on the table beside it, joined by a leader line; a second touch on
// the landmark, or a touch on the photo, takes it away. The relief must be registered with its
// landmark regions (flowput serve --model relief=... --regions relief=...; ?model=NAME for another name).
import { FlowPut } from "/flowput.js";

const LANDMARKS = {
  peak: { title: "MAIN PEAK", sky: "rgb(120,170,230)", ground: "rgb(110,100,90)", x: 0.45, h: 0.5 },
  second_peak: { title: "SECOND PEAK", sky: "rgb(250,180,120)", ground: "rgb(90,80,100)", x: 0.6, h: 0.4 },
  east_hill: { title: "EAST HILL", sky: "rgb(150,200,240)", ground: "rgb(80,140,70)", x: 0.5, h: 0.2 },
  west_hill: { title: "WEST HILL", sky: "rgb(200,210,160)", ground: "rgb(120,110,60)", x: 0.4, h: 0.25 },
};
const PHOTO_SIZE = [0.09, 0.07];          // metres on the table
const PHOTO_PIXELS = [180, 140];
const MAX_DISTANCE = 0.25;                // metres: a photo stays within this of its landmark
const WEIGHTS = { weight_distance: 2, weight_projectability: 1, weight_facing: 0.5 };
const LANDMARK_RGBA = 0xebebe4ff, SHOWN_RGBA = 0xffc828ff;

const app = { modelName: new URLSearchParams(location.search).get("model") || "relief", modelId: 0, objectId: 0, shown: {}, lines: [] };
window.app = app;
const $ = (id) => document.getElementById(id);

function log(line) {
  app.lines.push(line);
  $("log").textContent = app.lines.slice(-40).join("\n");
}

// A landmark's "photo": a sky, a mountain silhouette and its name.
function photo(name) {
  const lm = LANDMARKS[name], [w, h] = PHOTO_PIXELS;
  const c = document.createElement("canvas");
  c.width = w, c.height = h;
  const g = c.getContext("2d");
  g.fillStyle = lm.sky; g.fillRect(0, 0, w, h);
  const horizon = h * 0.62, px = lm.x * w, height = lm.h * h;
  g.fillStyle = lm.ground;
  g.beginPath(); g.moveTo(0, h);
  for (let x = 0; x <= w; ++x) g.lineTo(x, horizon - Math.max(0, height * (1 - Math.abs(x - px) / (0.45 * w))));
  g.lineTo(w, h); g.fill();
  g.strokeStyle = "#fff"; g.lineWidth = 8; g.strokeRect(0, 0, w, h);
  g.fillStyle = "#fff"; g.fillRect(4, h - 26, w - 8, 22);
  g.fillStyle = "#141414"; g.font = "bold 14px system-ui, sans-serif"; g.textAlign = "center";
  g.fillText(lm.title, w / 2, h - 10);
  return c;
}

// The map around the relief (48 × 32 cm at 2 mm a pixel): land, a grid, the river.
function contextMap() {
  const c = document.createElement("canvas");
  c.width = 240, c.height = 160;
  const g = c.getContext("2d");
  g.fillStyle = "rgb(200,225,190)"; g.fillRect(0, 0, 240, 160);
  g.fillStyle = "rgb(150,170,150)";
  for (let x = 0; x < 240; x += 20) g.fillRect(x, 0, 1, 160);
  for (let y = 0; y < 160; y += 20) g.fillRect(0, y, 240, 1);
  g.strokeStyle = "rgb(60,120,210)"; g.lineWidth = 6; g.beginPath();
  for (let x = 0; x < 240; ++x) g.lineTo(x, 86 + 5 * Math.sin(x * 0.09));
  g.stroke();
  return c;
}

async function paint(fp) {
  const colours = {};
  for (const k of Object.keys(LANDMARKS)) colours[k] = k in app.shown ? SHOWN_RGBA : LANDMARK_RGBA;
  await fp.setRegionColors(app.objectId, colours);
}

function showOnPage() {
  $("photos").replaceChildren(...Object.entries(app.shown).map(([k, s]) => {
    const fig = document.createElement("figure");
    fig.style.margin = "0";
    fig.dataset.landmark = k;
    const cap = document.createElement("figcaption");
    const p = s.placement;
    cap.textContent = p ? `${k}: ${p.status} at x ${p.centre_table.x.toFixed(3)} y ${p.centre_table.y.toFixed(3)} m` : `${k}: pending`;
    fig.append(s.canvas, cap);
    return fig;
  }));
}

async function show(fp, landmark, pointObject) {
  const id = "photo-" + landmark, canvas = photo(landmark);
  app.shown[landmark] = { id, canvas, placement: null };
  showOnPage();
  const placement = await fp.putElement({
    id, image: canvas, size: PHOTO_SIZE, anchor: { object: app.objectId, point: [pointObject.x, pointObject.y, pointObject.z] },
    constraints: { draw_line: true, max_distance: MAX_DISTANCE, ...WEIGHTS }, priority: 10,
  });
  app.shown[landmark].placement = placement;
  log(`shown ${landmark} as ${id} (${placement.status})`);
  showOnPage();
  await paint(fp);
}

async function hide(fp, landmark, why) {
  const s = app.shown[landmark];
  delete app.shown[landmark];
  showOnPage();
  await fp.removeElement(s.id);
  log(`hidden ${landmark} (${why})`);
  await paint(fp);
}

async function onTouch(fp, t) {
  if (t.phase !== "DOWN") return;
  const onPhoto = Object.keys(app.shown).find((k) => app.shown[k].id === t.element_id);
  if (t.element_id && onPhoto) {
    return hide(fp, onPhoto, `touch on the photo at pixel (${t.element_pixel.x.toFixed(0)}, ${t.element_pixel.y.toFixed(0)})`);
  }
  if (t.object_id !== app.objectId || !(t.region in LANDMARKS)) {
    return log(`touch on ${t.object_id ? t.model_name : "the table"}${t.region ? " region " + t.region : ""}: nothing to do`);
  }
  if (t.region in app.shown) return hide(fp, t.region, "second touch on the landmark");
  return show(fp, t.region, t.point_object);
}

function onEvent(fp, e) {
  const o = (e.object_recognised || e.object_moved)?.object;
  if (o && o.model_id === app.modelId && (app.objectId === 0 || e.object_recognised)) {
    const fresh = app.objectId !== o.object_id;
    app.objectId = o.object_id;
    if (fresh) {
      $("ready").textContent = `relief tracked (object ${o.object_id})`;
      log(`ready object ${o.object_id}`);
      fp.setContextLayer(o.object_id, contextMap(), 0.002).then(() => paint(fp)).catch((err) => log(err.message));
    }
  }
  if (e.touch && app.objectId) onTouch(fp, e.touch).catch((err) => log(err.message));
  const l = e.element_layout;
  const shown = l && Object.values(app.shown).find((s) => s.id === l.element_id);
  if (shown) {
    shown.placement = { ...shown.placement, status: l.status, visible: l.visible, centre_table: l.centre_table };
    showOnPage();
  }
}

async function main() {
  const fp = await FlowPut.connect();
  app.fp = fp;
  $("conn").textContent = "connected";
  const model = (await fp.models()).find((m) => m.name === app.modelName);
  if (!model) {
    $("ready").textContent = `no model '${app.modelName}': start flowput serve with --model ${app.modelName}=relief_map.ply --regions ${app.modelName}=scenarios/regions/relief_map.regions.json`;
    return;
  }
  app.modelId = model.id;
  log(`model ${model.id} '${model.name}' with ${(model.regions || []).length} touch regions`);
  fp.onEvent((e) => onEvent(fp, e));
  await fp.subscribe({ objects: true, touches: true, layout: true, initial_state: true });
  app.ready = true;
}

main().catch((e) => {
  $("conn").textContent = `error: ${e.message}`;
  $("conn").className = "err";
});
