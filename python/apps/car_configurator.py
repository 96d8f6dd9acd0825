#!/usr/bin/env python3
"""car_configurator.py: the car configurator of the paper's §6.2, written against the FlowPut API.

    flowput serve --source sim:toy_car --render /tmp/frames &
    flowput models --out /tmp/models
    PYTHONPATH=build/python python3 python/apps/car_configurator.py --model /tmp/models/toy_car.ply \
        [--regions scenarios/regions/toy_car.regions.json] [--address A] [--seconds S]

Registers the toy car with its touch regions (roof, tire, bonnet) and paints it plain white. A
touch on a part opens a palette element beside the car (four colour swatches in a row) and an
info element with the part's name; a touch on a swatch paints that part in the swatch's colour
(SetObjectTexture with a colour per region), closes the palette and writes the choice in the
info element. The swatch is found from the touch's element_id and element_pixel when the server
fills them, else by hit-testing the touch against the palette's placement from GetLayout.

Prints one line per thing it does ("ready object 2", "part roof ...", "painted roof red ...").
"""
import sys

from app_common import app_arguments, register_model, run_app, serve_events, wait_placed, Canvas, log, rgba_hex, text_width, touched_element

from flowput_client import FlowPut
from flowput.v1 import events_pb2

SWATCHES = [("red", (220, 30, 40)), ("blue", (30, 80, 220)), ("green", (30, 170, 60)), ("yellow", (240, 200, 20))]
SWATCH_PIXELS = 60                       # each swatch is 60 x 60 pixels, in one row
PALETTE_PIXELS = (SWATCH_PIXELS * len(SWATCHES), SWATCH_PIXELS)
PALETTE_SIZE = (0.16, 0.04)              # metres on the table: 4 cm a swatch
INFO_PIXELS = (240, 60)
INFO_SIZE = (0.12, 0.03)
BODY_RGB = (240, 240, 240)               # every part before it is configured
# The layout's weights (§5.2): proto3 leaves an unset weight at 0, so an app states all of them.
WEIGHTS = dict(weight_distance=2.0, weight_projectability=1.0, weight_facing=0.5)
MAX_DISTANCE = 0.3                       # metres from the part


def palette_png():
    c = Canvas(*PALETTE_PIXELS, (255, 255, 255))
    for k, (_, rgb) in enumerate(SWATCHES):
        c.fill(k * SWATCH_PIXELS + 4, 4, (k + 1) * SWATCH_PIXELS - 4, SWATCH_PIXELS - 4, rgb)
    return c.png()


def info_png(lines):
    c = Canvas(*INFO_PIXELS, (30, 30, 40))
    for k, s in enumerate(lines):
        c.text((INFO_PIXELS[0] - text_width(s)) // 2, 10 + 24 * k, s, (255, 255, 255))
    return c.png()


def swatch_at(px):
    """The swatch under a palette pixel (x right from the left pixel centre), or None between swatches."""
    k = int((px[0] + 0.5) // SWATCH_PIXELS)
    if k < 0 or k >= len(SWATCHES):
        return None
    return k


class CarConfigurator:
    def __init__(self, fp, model_path, regions_path, unit="m", name="car"):
        self.fp, self.name = fp, name
        self.model_path, self.regions_path, self.unit = model_path, regions_path, unit
        self.model_id = 0
        self.object_id = 0
        self.regions = []
        self.colours = {}       # region -> swatch name
        self.part = None        # the part the open palette is for
        self.palette = palette_png()

    def register(self):
        m = register_model(self.fp, self.name, self.model_path, self.unit, self.regions_path)
        self.model_id = m.id
        self.regions = [r.name for r in m.regions]
        log(f"registered model {m.id} '{m.name}' with regions {', '.join(self.regions)}")

    def paint(self):
        rgb = dict(SWATCHES)
        colours = {r: rgba_hex(rgb[self.colours[r]] if r in self.colours else BODY_RGB) for r in self.regions}
        self.fp.set_region_colours(self.object_id, colours)

    def wait_placed(self, eid, seconds=5.0):
        return wait_placed(self.fp, eid, seconds)

    def info(self, lines, anchor):
        self.fp.put_element("info", info_png(lines), *INFO_SIZE, object_id=self.object_id, point_object=anchor,
                            max_distance=MAX_DISTANCE, **WEIGHTS, priority=5)

    def open_palette(self, part, point_object):
        self.part = part
        self.anchor = point_object
        self.fp.put_element("palette", self.palette, *PALETTE_SIZE, object_id=self.object_id, point_object=point_object,
                            draw_line=True, max_distance=MAX_DISTANCE, **WEIGHTS, priority=10)
        self.info(["PART: " + part.upper(), "NOW: " + self.colours.get(part, "white").upper()], point_object)
        p = self.wait_placed("palette")
        log(f"part {part} palette status {p.status} at x {p.centre_table.x:.3f} y {p.centre_table.y:.3f} "
            f"angle {p.angle:.3f} scale {p.scale:.3f} visible {p.visible}")

    def pick(self, k, px):
        name = SWATCHES[k][0]
        self.colours[self.part] = name
        self.fp.remove_element("palette")
        self.paint()
        self.info(["PART: " + self.part.upper(), "NOW: " + name.upper()], self.anchor)
        log(f"painted {self.part} {name} rgba 0x{rgba_hex(SWATCHES[k][1]):08x} (swatch {k}, palette pixel {px[0]:.0f}, {px[1]:.0f})")
        self.part = None

    def on_touch(self, t):
        if t.phase != events_pb2.TouchEvent.DOWN:
            return
        if self.part is not None:
            eid, px = touched_element(t, self.fp.layout(), {"palette": (PALETTE_SIZE, PALETTE_PIXELS)})
            if eid == "palette":
                k = swatch_at(px)
                if k is not None:
                    self.pick(k, px)
                return
        if t.object_id == self.object_id and t.object_id != 0 and t.region in self.regions:
            p = t.point_object
            self.open_palette(t.region, (p.x, p.y, p.z))
        else:
            log(f"touch on {'the table' if t.object_id == 0 else t.model_name} region '{t.region}': nothing to do")

    def run(self, seconds=0.0):
        def on_event(kind, e):
            if kind == "object_recognised":
                o = e.object_recognised.object
                if o.model_id == self.model_id and self.object_id == 0:
                    self.object_id = o.object_id
                    self.paint()
                    log(f"ready object {o.object_id}")
            elif kind == "touch" and self.object_id:
                self.on_touch(e.touch)

        serve_events(self.fp, seconds, on_event)


def main():
    ap = app_arguments(__doc__, "the toy car's PLY (flowput models --out DIR writes toy_car.ply)", "toy_car.regions.json")
    args = ap.parse_args()
    app = CarConfigurator(FlowPut(args.address, args.token), args.model, args.regions, args.unit)
    return run_app("car_configurator.py", app, lambda: app.run(args.seconds))


if __name__ == "__main__":
    sys.exit(main())
