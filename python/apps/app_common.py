"""What the two paper applications (photo_browser.py, car_configurator.py) share: PNG images made
with the standard library (the apps render their own UI, as any toolkit would), a 5 x 7 bitmap
font for labels, the model's surface height from its PLY file, a hit test of a touch against an
element's placement (for servers that do not fill TouchEvent.element_id), and the event loop's
plumbing. Needs build/python (the generated flowput/v1 code and flowput_client.py) on the path.
"""
import argparse
import math
import os
import signal
import struct
import sys
import threading
import time
import zlib

_here = os.path.dirname(os.path.abspath(__file__))
for _p in (os.path.join(_here, ".."), os.path.join(_here, "..", "..", "build", "python")):
    if os.path.exists(os.path.join(_p, "flowput_client.py")) and _p not in sys.path:
        sys.path.append(_p)


# ---- images ----

class Canvas:
    """An RGB image in a bytearray (row 0 at the top), written out as PNG."""

    def __init__(self, width, height, rgb=(255, 255, 255)):
        self.width, self.height = width, height
        self.data = bytearray(bytes(rgb) * (width * height))

    def fill(self, x0, y0, x1, y1, rgb):
        """Pixels x0 <= x < x1, y0 <= y < y1 (clipped)."""
        x0, x1 = max(0, int(x0)), min(self.width, int(x1))
        y0, y1 = max(0, int(y0)), min(self.height, int(y1))
        if x0 >= x1:
            return
        row = bytes(rgb) * (x1 - x0)
        for y in range(y0, y1):
            o = 3 * (y * self.width + x0)
            self.data[o:o + len(row)] = row

    def text(self, x, y, s, rgb=(0, 0, 0), scale=2):
        """s in the 5 x 7 font (upper case, digits, a few signs), top-left at (x, y)."""
        for ch in s.upper():
            glyph = FONT.get(ch, FONT["?"])
            for r, bits in enumerate(glyph):
                for c in range(5):
                    if bits & (0x10 >> c):
                        self.fill(x + c * scale, y + r * scale, x + (c + 1) * scale, y + (r + 1) * scale, rgb)
            x += 6 * scale

    def png(self):
        def chunk(kind, data):
            return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
        stride = 3 * self.width
        raw = b"".join(b"\x00" + bytes(self.data[y * stride:(y + 1) * stride]) for y in range(self.height))
        return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", self.width, self.height, 8, 2, 0, 0, 0)) +
                chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


def text_width(s, scale=2):
    return 6 * scale * len(s) - scale


# 5 x 7 glyphs, one int per row, bit 4 = leftmost column.
FONT = {
    " ": [0, 0, 0, 0, 0, 0, 0],
    "A": [0x0E, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11], "B": [0x1E, 0x11, 0x11, 0x1E, 0x11, 0x11, 0x1E],
    "C": [0x0E, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0E], "D": [0x1E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x1E],
    "E": [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x1F], "F": [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x10],
    "G": [0x0E, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0F], "H": [0x11, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11],
    "I": [0x0E, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E], "J": [0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0C],
    "K": [0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11], "L": [0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F],
    "M": [0x11, 0x1B, 0x15, 0x15, 0x11, 0x11, 0x11], "N": [0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11],
    "O": [0x0E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E], "P": [0x1E, 0x11, 0x11, 0x1E, 0x10, 0x10, 0x10],
    "Q": [0x0E, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0D], "R": [0x1E, 0x11, 0x11, 0x1E, 0x14, 0x12, 0x11],
    "S": [0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E], "T": [0x1F, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04],
    "U": [0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E], "V": [0x11, 0x11, 0x11, 0x11, 0x11, 0x0A, 0x04],
    "W": [0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0A], "X": [0x11, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x11],
    "Y": [0x11, 0x11, 0x0A, 0x04, 0x04, 0x04, 0x04], "Z": [0x1F, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1F],
    "0": [0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E], "1": [0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E],
    "2": [0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F], "3": [0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E],
    "4": [0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02], "5": [0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E],
    "6": [0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E], "7": [0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08],
    "8": [0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E], "9": [0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C],
    ".": [0, 0, 0, 0, 0, 0x0C, 0x0C], ",": [0, 0, 0, 0, 0x0C, 0x04, 0x08], ":": [0, 0x0C, 0x0C, 0, 0x0C, 0x0C, 0],
    "-": [0, 0, 0, 0x1F, 0, 0, 0], "/": [0x01, 0x01, 0x02, 0x04, 0x08, 0x10, 0x10], "'": [0x04, 0x04, 0x08, 0, 0, 0, 0],
    "(": [0x02, 0x04, 0x08, 0x08, 0x08, 0x04, 0x02], ")": [0x08, 0x04, 0x02, 0x02, 0x02, 0x04, 0x08],
    "?": [0x0E, 0x11, 0x01, 0x02, 0x04, 0, 0x04], "%": [0x18, 0x19, 0x02, 0x04, 0x08, 0x13, 0x03],
}


def rgba_hex(rgb, a=255):
    """(r, g, b) -> 0xRRGGBBAA, the API's RegionColor.rgba."""
    r, g, b = rgb
    return (r << 24) | (g << 16) | (b << 8) | a


# ---- the model's geometry ----

def read_ply(path, scale=1.0):
    """Vertices [(x, y, z)] and triangles [(a, b, c)] of a PLY (ascii or binary little endian,
    float x y z first, faces as a list), coordinates times `scale` (to metres)."""
    with open(path, "rb") as f:
        data = f.read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode("ascii", "replace").splitlines()
    fmt, elements = None, []
    for line in header:
        w = line.split()
        if not w:
            continue
        if w[0] == "format":
            fmt = w[1]
        elif w[0] == "element":
            elements.append([w[1], int(w[2]), []])
        elif w[0] == "property":
            elements[-1][2].append(w[1:])
    sizes = {"float": 4, "float32": 4, "double": 8, "float64": 8, "uchar": 1, "uint8": 1, "char": 1, "int8": 1,
             "short": 2, "int16": 2, "ushort": 2, "uint16": 2, "int": 4, "int32": 4, "uint": 4, "uint32": 4}
    codes = {"float": "f", "float32": "f", "double": "d", "float64": "d", "uchar": "B", "uint8": "B", "char": "b",
             "int8": "b", "short": "h", "int16": "h", "ushort": "H", "uint16": "H", "int": "i", "int32": "i",
             "uint": "I", "uint32": "I"}
    verts, tris = [], []
    if fmt == "ascii":
        tokens = data[end:].split()
        pos = 0
        for name, count, props in elements:
            for _ in range(count):
                row = []
                for p in props:
                    if p[0] == "list":
                        n = int(tokens[pos]); pos += 1
                        row.append([int(t) for t in tokens[pos:pos + n]]); pos += n
                    else:
                        row.append(float(tokens[pos])); pos += 1
                if name == "vertex":
                    verts.append(tuple(scale * v for v in row[:3]))
                elif name == "face":
                    f = row[0]
                    tris.extend((f[0], f[k], f[k + 1]) for k in range(1, len(f) - 1))
        return verts, tris
    if fmt != "binary_little_endian":
        raise ValueError(f"{path}: PLY format {fmt} not read here")
    pos = end
    for name, count, props in elements:
        if name == "vertex" and all(p[0] != "list" for p in props):
            rec = "<" + "".join(codes[p[0]] for p in props)
            size = struct.calcsize(rec)
            for k in range(count):
                v = struct.unpack_from(rec, data, pos + k * size)
                verts.append((scale * v[0], scale * v[1], scale * v[2]))
            pos += count * size
        else:
            for _ in range(count):
                for p in props:
                    if p[0] == "list":
                        n = struct.unpack_from("<" + codes[p[1]], data, pos)[0]
                        pos += sizes[p[1]]
                        idx = struct.unpack_from("<%d%s" % (n, codes[p[2]]), data, pos)
                        pos += n * sizes[p[2]]
                        if name == "face":
                            tris.extend((idx[0], idx[k], idx[k + 1]) for k in range(1, n - 1))
                    else:
                        pos += sizes[p[0]]
    return verts, tris


def top_z(verts, tris, x, y):
    """The highest surface point of the mesh above (x, y) (object frame, metres): a ray from above,
    or None when it misses."""
    best = None
    for a, b, c in tris:
        (x0, y0, z0), (x1, y1, z1), (x2, y2, z2) = verts[a], verts[b], verts[c]
        d = (y1 - y2) * (x0 - x2) + (x2 - x1) * (y0 - y2)
        if abs(d) < 1e-15:
            continue
        l0 = ((y1 - y2) * (x - x2) + (x2 - x1) * (y - y2)) / d
        l1 = ((y2 - y0) * (x - x2) + (x0 - x2) * (y - y2)) / d
        l2 = 1.0 - l0 - l1
        if min(l0, l1, l2) < -1e-9:
            continue
        z = l0 * z0 + l1 * z1 + l2 * z2
        if best is None or z > best:
            best = z
    return best


# ---- elements ----

def element_pixel(placement, size, content_wh, point_table):
    """A table point (x, y) in an element's own pixels (x right, y down from the content's top-left
    pixel centre), or None when it is not on the shown element: the server's own hit test
    (src/server/scene_state.cpp element_pixel), for servers whose touch events carry no element_id."""
    if not placement.visible:
        return None
    dx = point_table[0] - placement.centre_table.x
    dy = point_table[1] - placement.centre_table.y
    c, s = math.cos(placement.angle), math.sin(placement.angle)
    lx, ly = c * dx + s * dy, -s * dx + c * dy
    scale = placement.scale if placement.scale > 0 else 1.0
    w, h = size[0] * scale, size[1] * scale
    if abs(lx) > w / 2 or abs(ly) > h / 2:
        return None
    u, v = lx / w + 0.5, 0.5 - ly / h
    return (u * content_wh[0] - 0.5, v * content_wh[1] - 0.5)


def element_corners(placement, size):
    """The four corners (table frame) of an element as shown."""
    scale = placement.scale if placement.scale > 0 else 1.0
    w, h = size[0] * scale / 2, size[1] * scale / 2
    c, s = math.cos(placement.angle), math.sin(placement.angle)
    cx, cy = placement.centre_table.x, placement.centre_table.y
    return [(cx + c * x - s * y, cy + s * x + c * y) for x, y in ((-w, -h), (w, -h), (w, h), (-w, h))]


def touched_element(touch, layout, elements):
    """(element_id, (px, py)) of the element a touch is on, or (None, None). Uses the server's
    TouchEvent.element_id / element_pixel when it fills them, else the hit test above over the
    layout. elements: {element_id: ((width, height) metres, (width, height) pixels)}."""
    if touch.element_id:
        if touch.element_id in elements:
            return touch.element_id, (touch.element_pixel.x, touch.element_pixel.y)
        return None, None
    p = (touch.point_table.x, touch.point_table.y)
    for pl in layout.placements:
        if pl.element_id in elements:
            size, wh = elements[pl.element_id]
            px = element_pixel(pl, size, wh, p)
            if px is not None:
                return pl.element_id, px
    return None, None


def log(*args):
    print(*args, flush=True)


def serve_events(fp, seconds, on_event):
    """Calls on_event(kind, event) for every event of the server's stream (objects and touches,
    the tracked objects first) until `seconds` have passed (0: until SIGTERM or SIGINT)."""
    import grpc
    stream = fp.events(initial_state=True, objects=True, touches=True)
    timer = threading.Timer(seconds, stream.cancel) if seconds > 0 else None
    if timer:
        timer.start()
    signal.signal(signal.SIGTERM, lambda *_: stream.cancel())
    try:
        for e in stream:
            on_event(e.WhichOneof("kind"), e)
    except grpc.RpcError as err:
        if err.code() != grpc.StatusCode.CANCELLED:
            raise
    finally:
        if timer:
            timer.cancel()


def app_arguments(doc, model_help, regions_file):
    """The options every app takes: the server, the model and its regions, how long to run."""
    ap = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    here = os.path.dirname(os.path.abspath(__file__))
    ap.add_argument("--address", default="127.0.0.1:50151")
    ap.add_argument("--token")
    ap.add_argument("--model", required=True, help=model_help)
    ap.add_argument("--unit", default="m", choices=["m", "cm", "mm"])
    ap.add_argument("--regions", default=os.path.join(here, "..", "..", "scenarios", "regions", regions_file))
    ap.add_argument("--seconds", type=float, default=0.0, help="stop after this long (0: until SIGINT / SIGTERM)")
    return ap


def run_app(name, app, run):
    """Registers the app's model and runs it; a gRPC error is printed with the app's name (exit 1)."""
    import grpc
    try:
        app.register()
        run()
    except grpc.RpcError as e:
        print(f"{name}: {e.code().name}: {e.details()}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        pass
    return 0


def register_model(fp, name, model_path, unit, regions_path):
    """Registers the app's model with its touch regions (a region file's text), or takes the one
    already registered under that name (a restarted app); returns the Model."""
    import grpc
    regions = open(regions_path).read() if regions_path else ""
    try:
        return fp.register_model_file(name, os.path.abspath(model_path), unit, regions_json=regions)
    except grpc.RpcError as e:
        if e.code() != grpc.StatusCode.ALREADY_EXISTS:
            raise
        return next(x for x in fp.list_models() if x.name == name)


def wait_placed(fp, eid, seconds=5.0):
    """The element's placement from GetLayout once an update has laid it out (None after `seconds`)."""
    end = time.monotonic() + seconds
    while True:
        p = next((q for q in fp.layout().placements if q.element_id == eid), None)
        if (p is not None and p.status != "pending") or time.monotonic() > end:
            return p
        time.sleep(0.05)
