// flowput.js: a small ES module client of `flowput serve --http` (docs/API.md "Web socket",
// docs/WEB.md). No dependencies. Messages are the proto's (proto/flowput/v1) in proto3's JSON
// mapping with the proto's field names; 64-bit integers (sequence, frame, *_unix_ns,
// layout_update) come as strings.
//
//   import { FlowPut } from "/flowput.js";
//   const fp = await FlowPut.connect();                       // ws://<this page's host>/ws
//   fp.onEvent((e) => { if (e.touch) console.log(e.touch.region); });
//   await fp.subscribe({ objects: true, touches: true, layout: true, initial_state: true });
//   await fp.putElement({ id: "note", image: canvas, size: [0.09, 0.07], anchor: { table: [0.2, 0.1] } });
//   const layout = await fp.call("Elements/GetLayout");
//
// Every call returns a Promise of the RPC's response; a refusal rejects with a FlowPutError
// whose code is the gRPC status name (INVALID_ARGUMENT, NOT_FOUND, ...) and whose message is the
// server's.

export class FlowPutError extends Error {
  constructor(code, message) {
    super(`${code}: ${message}`);
    this.code = code;
    this.serverMessage = message;
  }
}

// The socket URL of the server that served this page (its token travels as the cookie the page
// load set, or ?token= of the page's own URL).
export function defaultUrl() {
  const l = globalThis.location;
  const token = new URLSearchParams(l.search).get("token");
  return `${l.protocol === "https:" ? "wss" : "ws"}://${l.host}/ws${token ? "?token=" + encodeURIComponent(token) : ""}`;
}

// Bytes (Uint8Array or ArrayBuffer) as base64, as proto3 JSON carries `bytes` fields.
export function bytesBase64(bytes) {
  const b = bytes instanceof Uint8Array ? bytes : new Uint8Array(bytes);
  let s = "";
  for (let i = 0; i < b.length; i += 0x8000) s += String.fromCharCode(...b.subarray(i, i + 0x8000));
  return btoa(s);
}

// A canvas as the base64 PNG an Image message carries.
export async function pngBase64(canvas) {
  const blob = await new Promise((resolve) => canvas.toBlob(resolve, "image/png"));
  return bytesBase64(await blob.arrayBuffer());
}

// The system clock now in nanoseconds, as the server stamps its events (publish_unix_ns).
export function nowUnixNs() {
  return BigInt(Math.round((performance.timeOrigin + performance.now()) * 1e3)) * 1000n;
}

export class FlowPut {
  // Opens the socket and waits for the server's hello (its calls and limits: fp.hello).
  static connect(url = defaultUrl()) {
    return new Promise((resolve, reject) => {
      const fp = new FlowPut(url);
      fp._ready = { resolve, reject };
    });
  }

  constructor(url) {
    this.url = url;
    this.hello = null;
    this._nextId = 1;
    this._pending = new Map();
    this._eventHandlers = [];
    this._frameHandlers = [];
    this._errorHandlers = [];
    this._closeHandlers = [];
    this.ws = new WebSocket(url);
    this.ws.binaryType = "arraybuffer";
    this.ws.onmessage = (m) => this._receive(m);
    this.ws.onclose = (c) => {
      for (const [, p] of this._pending) p.reject(new FlowPutError("UNAVAILABLE", "the socket closed"));
      this._pending.clear();
      if (this._ready) this._ready.reject(new FlowPutError("UNAVAILABLE", `cannot open ${url} (${c.code})`));
      this._ready = null;
      for (const h of this._closeHandlers) h(c);
    };
  }

  // fn(event) for every event of the subscription, in order (fn(events, batch) gets the batch too).
  onEvent(fn) { this._eventHandlers.push(fn); return this; }
  // fn(frame) for every image: {type: "depth"|"color"|"ir", header, width, height, depth: Uint16Array (mm) | bitmap: ImageBitmap | ir: Uint16Array}.
  onFrame(fn) { this._frameHandlers.push(fn); return this; }
  // fn({code, message}) for errors that answer no call (a malformed message, the subscription's end).
  onError(fn) { this._errorHandlers.push(fn); return this; }
  onClose(fn) { this._closeHandlers.push(fn); return this; }

  // Any unary RPC of proto/flowput/v1 by "Service/Method" with its request message.
  call(method, request = {}) { return this._send({ call: method, request }); }
  // The events of flowput.v1.SubscribeRequest from now on (replaces an earlier subscription).
  subscribe({ objects = true, touches = true, layout = false, initial_state = true } = {}) {
    return this._send({ subscribe: { objects, touches, layout, initial_state } });
  }
  unsubscribe() { return this._send({ unsubscribe: {} }); }
  // Images of the latest frames at most rate_hz a second (binary messages; onFrame).
  frames({ depth = true, color = true, ir = false, rate_hz = 10 } = {}) { return this._send({ frames: { depth, color, ir, rate_hz } }); }
  // Recording the processed frames on the server (its --record-dir): start({name, maxSeconds}),
  // stop ({stop: true}) or ask ({}); each answers {recording, name, directory, frames_written,
  // frames_dropped, seconds, error}.
  record({ name, maxSeconds } = {}) {
    return this._send({ record: maxSeconds ? { name, max_seconds: maxSeconds } : { name } });
  }
  stopRecording() { return this._send({ record: { stop: true } }); }
  recording() { return this._send({ record: {} }); }
  close() { this.ws.close(); }

  // --- helpers over call() ---
  status() { return this.call("Status/GetStatus"); }
  models() { return this.call("Models/ListModels").then((r) => r.models); }
  layout() { return this.call("Elements/GetLayout"); }
  // Surface/GetTable: the table model's health, the projector's frame on the table, the
  // maximum-space contours.
  table() { return this.call("Surface/GetTable"); }
  // An element showing `image` (a canvas or a base64 PNG string), `size` [w, h] metres, anchored at
  // {table: [x, y]} or {object: id, point: [x, y, z]} (object frame). `constraints` as
  // flowput.v1.LayoutConstraints; `extra` any other Element fields (priority, pinned, viewer, dock).
  async putElement({ id, image, size, anchor, constraints = {}, ...extra }) {
    const data = typeof image === "string" ? image : await pngBase64(image);
    const a = anchor.table
      ? { table_point: { x: anchor.table[0], y: anchor.table[1], z: 0 } }
      : { object_point: { object_id: anchor.object, point_object: { x: anchor.point[0], y: anchor.point[1], z: anchor.point[2] } } };
    const r = await this.call("Elements/PutElement", {
      element: { element_id: id, content: { encoding: "PNG", data }, size: { x: size[0], y: size[1] }, anchor: a, constraints, ...extra },
    });
    return r.placement;
  }
  // A registered model's touch regions replaced by a region file's text (Models/SetModelRegions;
  // empty clears them): touches are named by them from the next frame on.
  async setModelRegions(name, regionsJson) {
    const r = await this.call("Models/SetModelRegions", { name, regions_json: regionsJson });
    return r.model;
  }
  // A model from a mesh file's bytes (a File or ArrayBuffer; format "ply", "stl" or "obj"; unit
  // "m", "cm", "mm" or "inch"; regionsJson: a region file's text, optional).
  async registerModel({ name, bytes, format, unit = "m", regionsJson = "" }) {
    const data = bytes instanceof Blob ? await bytes.arrayBuffer() : bytes;
    const units = { m: "METRE", cm: "CENTIMETRE", mm: "MILLIMETRE", inch: "INCH" };
    const r = await this.call("Models/RegisterModel", { name, mesh_data: bytesBase64(data), format, unit: units[unit], regions_json: regionsJson });
    return r.model;
  }
  removeElement(id) { return this.call("Elements/RemoveElement", { element_id: id }).then((r) => r.placement); }
  // A colour per touch region of a tracked object: {region: 0xRRGGBBAA}.
  setRegionColors(objectId, colors) {
    return this.call("ObjectContent/SetObjectTexture", {
      object_id: objectId,
      region_colors: { colors: Object.entries(colors).map(([region, rgba]) => ({ region, rgba: rgba >>> 0 })) },
    });
  }
  async setContextLayer(objectId, image, metresPerPixel, yaw = 0) {
    const data = typeof image === "string" ? image : await pngBase64(image);
    return this.call("ObjectContent/SetContextLayer", { object_id: objectId, image: { encoding: "PNG", data }, metres_per_pixel: metresPerPixel, yaw });
  }

  _send(message) {
    const id = this._nextId++;
    return new Promise((resolve, reject) => {
      this._pending.set(id, { resolve, reject });
      this.ws.send(JSON.stringify({ id, ...message }));
    });
  }

  _receive(m) {
    if (typeof m.data !== "string") return this._binary(m.data);
    const msg = JSON.parse(m.data);
    if (msg.events) {
      for (const e of msg.events) for (const h of this._eventHandlers) h(e, msg.events);
      return;
    }
    if (msg.hello) {
      this.hello = msg.hello;
      if (this._ready) this._ready.resolve(this);
      this._ready = null;
      return;
    }
    const p = msg.id != null ? this._pending.get(msg.id) : null;
    if (p && (msg.response || msg.error)) this._pending.delete(msg.id);
    if (msg.error) {
      const err = new FlowPutError(msg.error.code, msg.error.message);
      if (p) p.reject(err);
      else for (const h of this._errorHandlers) h(msg.error);
      if (!p && this._errorHandlers.length === 0) console.warn("flowput:", err.message);
    } else if (p) {
      p.resolve(msg.response);
    }
  }

  async _binary(buf) {
    const n = new DataView(buf).getUint32(0, true);
    const header = JSON.parse(new TextDecoder().decode(new Uint8Array(buf, 4, n)));
    const frame = { type: header.type, header, width: header.width, height: header.height };
    if (header.encoding === "u16_mm") {
      frame.depth = new Uint16Array(buf.slice(4 + n));
    } else if (header.encoding === "u16") {
      frame.ir = new Uint16Array(buf.slice(4 + n));
    } else if (header.encoding === "jpeg") {
      frame.bitmap = await createImageBitmap(new Blob([new Uint8Array(buf, 4 + n)], { type: "image/jpeg" }));
    }
    for (const h of this._frameHandlers) h(frame);
  }
}

// A table-frame point through a frame header's camera (T_camera_table, pinhole and Brown–Conrady
// distortion) to image pixels; null behind the camera.
export function projectToImage(header, x, y, z) {
  const T = header.T_camera_table, c = header.camera;
  const px = T[0] * x + T[1] * y + T[2] * z + T[3];
  const py = T[4] * x + T[5] * y + T[6] * z + T[7];
  const pz = T[8] * x + T[9] * y + T[10] * z + T[11];
  if (pz <= 0) return null;
  const a = px / pz, b = py / pz, r2 = a * a + b * b;
  const radial = 1 + c.k1 * r2 + c.k2 * r2 * r2 + c.k3 * r2 * r2 * r2;
  const xd = a * radial + 2 * c.p1 * a * b + c.p2 * (r2 + 2 * a * a);
  const yd = b * radial + c.p1 * (r2 + 2 * b * b) + 2 * c.p2 * a * b;
  return { u: c.fx * xd + c.cx, v: c.fy * yd + c.cy };
}

// The yaw (radians about the table's z) of a flowput.v1.Pose's rotation.
export function yawOf(pose) {
  const q = pose.rotation;
  return Math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z));
}

// A point of an object's frame through a flowput.v1.Pose (T_table_object) into the table frame.
export function transformPoint(pose, x, y, z) {
  const q = pose.rotation, t = pose.translation;
  // v' = v + 2w(q × v) + 2 q × (q × v)
  const cx = q.y * z - q.z * y, cy = q.z * x - q.x * z, cz = q.x * y - q.y * x;
  const dx = q.y * cz - q.z * cy, dy = q.z * cx - q.x * cz, dz = q.x * cy - q.y * cx;
  return { x: x + 2 * (q.w * cx + dx) + t.x, y: y + 2 * (q.w * cy + dy) + t.y, z: z + 2 * (q.w * cz + dz) + t.z };
}
