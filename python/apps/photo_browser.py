#!/usr/bin/env python3
"""photo_browser.py: the relief-map photo browser of the paper's §6.1, written against the FlowPut API.

    flowput serve --source sim:relief_map &
    flowput models --out /tmp/models
    PYTHONPATH=build/python python3 python/apps/photo_browser.py --model /tmp/models/relief_map.ply \
        [--regions scenarios/regions/relief_map.regions.json] [--address A] [--seconds S] [--replay]

Registers the 3D-printed relief map with its landmark regions (main peak, second peak, east and west hills),
binds a map to the table around it (the context layer) and colours its landmarks, then listens
to touches: a touch on a landmark puts that landmark's photo (a PNG made here) as an element
anchored at the landmark's point on the relief, in object coordinates, with a line to it, on free
surface that FlowPut's layout finds; a second touch on the same landmark, or a touch on the photo,
hides it again. --replay restarts the simulated scenario once the relief is tracked, so its
scripted touches (sim:relief_map touches all three landmarks) happen while the app listens.

Prints one line per thing it does ("ready object 3", "shown peak ...", "hidden peak ...").
"""
import sys

from app_common import app_arguments, register_model, run_app, serve_events, wait_placed, Canvas, log, read_ply, rgba_hex, text_width, top_z, touched_element

from flowput_client import FlowPut
from flowput.v1 import events_pb2

# The relief's landmarks (object frame, metres; the heights come from the mesh) and their photos.
LANDMARKS = {
    "peak": {"xy": (-0.035, 0.012), "title": "MAIN PEAK", "sky": (120, 170, 230), "ground": (110, 100, 90)},
    "second_peak": {"xy": (0.030, 0.022), "title": "SECOND PEAK", "sky": (250, 180, 120), "ground": (90, 80, 100)},
    "east_hill": {"xy": (0.052, -0.028), "title": "EAST HILL", "sky": (150, 200, 240), "ground": (80, 140, 70)},
    "west_hill": {"xy": (-0.058, -0.030), "title": "WEST HILL", "sky": (200, 210, 160), "ground": (120, 110, 60)},
}
PHOTO_SIZE = (0.09, 0.07)      # metres on the table
PHOTO_PIXELS = (180, 140)
# The layout's weights (§5.2): proto3 leaves an unset weight at 0, so an app states all of them.
WEIGHTS = dict(weight_distance=2.0, weight_projectability=1.0, weight_facing=0.5)
MAX_DISTANCE = 0.25            # metres: a photo is kept within this of its landmark (hidden otherwise)
LANDMARK_RGB = (235, 235, 228)  # a landmark's colour on the relief, and while its photo shows:
SHOWN_RGB = (255, 200, 40)


def photo_png(name):
    """A landmark's 'photo': a sky, a mountain silhouette and the landmark's name."""
    lm = LANDMARKS[name]
    w, h = PHOTO_PIXELS
    c = Canvas(w, h, lm["sky"])
    horizon = int(h * 0.62)
    peak_x = {"peak": 0.45, "second_peak": 0.6, "east_hill": 0.5, "west_hill": 0.4}[name] * w
    height = {"peak": 0.5, "second_peak": 0.4, "east_hill": 0.2, "west_hill": 0.25}[name] * h
    for x in range(w):
        top = horizon - max(0.0, height * (1 - abs(x - peak_x) / (0.45 * w)))
        c.fill(x, top, x + 1, h, lm["ground"])
    c.fill(0, 0, w, 4, (255, 255, 255)); c.fill(0, h - 4, w, h, (255, 255, 255))
    c.fill(0, 0, 4, h, (255, 255, 255)); c.fill(w - 4, 0, w, h, (255, 255, 255))
    c.fill(4, h - 26, w - 4, h - 4, (255, 255, 255))
    c.text((w - text_width(lm["title"])) // 2, h - 22, lm["title"], (20, 20, 20))
    return c.png()


def context_png():
    """The map around the relief: land with a grid and the river the relief's valley continues."""
    w, h = 240, 160  # at 2 mm a pixel: 48 x 32 cm
    c = Canvas(w, h, (200, 225, 190))
    for x in range(0, w, 20):
        c.fill(x, 0, x + 1, h, (150, 170, 150))
    for y in range(0, h, 20):
        c.fill(0, y, w, y + 1, (150, 170, 150))
    import math
    for x in range(w):
        y = h / 2 + 6 + 5 * math.sin(x * 0.09)  # the river: across the map, through the valley
        c.fill(x, y - 3, x + 1, y + 3, (60, 120, 210))
    c.text(8, 8, "RELIEF MAP", (40, 60, 40))
    return c.png()


class PhotoBrowser:
    def __init__(self, fp, model_path, regions_path, unit="m", name="relief"):
        self.fp, self.name = fp, name
        self.model_path, self.regions_path, self.unit = model_path, regions_path, unit
        verts, tris = read_ply(model_path, {"m": 1.0, "cm": 0.01, "mm": 0.001}[unit])
        self.points = {}
        for k, lm in LANDMARKS.items():
            z = top_z(verts, tris, *lm["xy"])
            if z is None:
                raise ValueError(f"{model_path}: landmark '{k}' at {lm['xy']} is not on the model")
            self.points[k] = (lm["xy"][0], lm["xy"][1], z)
        self.photos = {k: photo_png(k) for k in LANDMARKS}
        self.object_id = 0
        self.model_id = 0
        self.shown = {}  # landmark -> element id
        self.dressed = set()

    def register(self):
        m = register_model(self.fp, self.name, self.model_path, self.unit, self.regions_path)
        self.model_id = m.id
        log(f"registered model {m.id} '{m.name}' with {len(m.regions)} touch regions")

    def dress(self, object_id):
        """The relief's own content: the map around it, its landmarks coloured."""
        if object_id in self.dressed:
            return
        self.dressed.add(object_id)
        self.fp.set_context_layer(object_id, context_png(), 0.002)
        self.paint(object_id)

    def paint(self, object_id):
        # The relief mesh has no UV coordinates: a colour per landmark region instead of a UV texture.
        colours = {k: rgba_hex(SHOWN_RGB if k in self.shown else LANDMARK_RGB) for k in LANDMARKS}
        self.fp.set_region_colours(object_id, colours)

    def show(self, landmark):
        eid = "photo-" + landmark
        self.fp.put_element(eid, self.photos[landmark], *PHOTO_SIZE, object_id=self.object_id,
                            point_object=self.points[landmark], draw_line=True, max_distance=MAX_DISTANCE, **WEIGHTS, priority=10)
        self.shown[landmark] = eid
        p = self.wait_placed(eid)
        log(f"shown {landmark} element {eid} status {p.status} at x {p.centre_table.x:.3f} y {p.centre_table.y:.3f} "
            f"anchor x {p.anchor_table.x:.3f} y {p.anchor_table.y:.3f} visible {p.visible}")
        self.paint(self.object_id)

    def hide(self, landmark, why):
        eid = self.shown.pop(landmark)
        self.fp.remove_element(eid)
        log(f"hidden {landmark} element {eid} ({why})")
        self.paint(self.object_id)

    def wait_placed(self, eid, seconds=5.0):
        return wait_placed(self.fp, eid, seconds)

    def on_touch(self, t):
        if t.phase != events_pb2.TouchEvent.DOWN:
            return
        elements = {eid: (PHOTO_SIZE, PHOTO_PIXELS) for eid in self.shown.values()}
        eid, px = touched_element(t, self.fp.layout(), elements) if elements else (None, None)
        if eid:
            landmark = next(k for k, v in self.shown.items() if v == eid)
            self.hide(landmark, f"touch on the photo at pixel ({px[0]:.0f}, {px[1]:.0f})")
            return
        if t.object_id == 0 or t.object_id != self.object_id or t.region not in LANDMARKS:
            log(f"touch on {'the table' if t.object_id == 0 else t.model_name} region '{t.region}': nothing to do")
            return
        if t.region in self.shown:
            self.hide(t.region, "second touch on the landmark")
        else:
            self.show(t.region)

    def run(self, seconds=0.0, replay=False):
        ready = False

        def on_event(kind, e):
            nonlocal ready
            if kind in ("object_recognised", "object_moved"):
                o = getattr(e, kind).object
                if o.model_id == self.model_id and (self.object_id == 0 or kind == "object_recognised"):
                    self.object_id = o.object_id
                    self.dress(o.object_id)
                    if not ready:
                        ready = True
                        log(f"ready object {o.object_id}")
                        if replay:
                            self.fp.restart_source()
            elif kind == "object_lost":
                log(f"lost object {e.object_lost.object.object_id}")
            elif kind == "touch" and ready:
                self.on_touch(e.touch)

        serve_events(self.fp, seconds, on_event)


def main():
    ap = app_arguments(__doc__, "the relief map's PLY (flowput models --out DIR writes relief_map.ply)", "relief_map.regions.json")
    ap.add_argument("--replay", action="store_true", help="sim: restart the scenario once the relief is tracked")
    args = ap.parse_args()
    app = PhotoBrowser(FlowPut(args.address, args.token), args.model, args.regions, args.unit)
    return run_app("photo_browser.py", app, lambda: app.run(args.seconds, args.replay))


if __name__ == "__main__":
    sys.exit(main())
