#!/usr/bin/env python3
"""The paper's two applications (python/apps) end to end: `flowput serve --source sim:...` as a
subprocess on a free loopback port, the app as another subprocess against it, and this test
driving the simulated hand with the Simulation service (SetHandPose onto the landmark, the part,
the photo, the swatch) and checking the outcome from the server's state (GetLayout, the
projector frames of serve --render) and the simulator's ground truth (GetSimState).

Environment (set by tests/apps/CMakeLists.txt): FLOWPUT_BIN (the flowput executable),
PYTHONPATH (build/python), FLOWPUT_SOURCE_DIR.

    FLOWPUT_BIN=build/src/cli/flowput PYTHONPATH=build/python python3 tests/apps/apps_test.py [-v] [PhotoBrowserTest]
"""
import math
import os
import queue
import shutil
import struct
import subprocess
import sys
import tempfile
import threading
import time
import unittest

sys.dont_write_bytecode = True  # no __pycache__ in the source tree (the apps' subprocesses: PYTHONDONTWRITEBYTECODE)
os.environ.setdefault("PYTHONDONTWRITEBYTECODE", "1")
SOURCE = os.environ.get("FLOWPUT_SOURCE_DIR", os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
APPS = os.path.join(SOURCE, "python", "apps")
sys.path.insert(0, APPS)

import app_common  # noqa: E402  (after the path: it finds build/python)
import car_configurator  # noqa: E402
import photo_browser  # noqa: E402
from flowput_client import FlowPut  # noqa: E402
import grpc  # noqa: E402
from flowput.v1 import events_pb2, geometry_pb2, simulation_pb2  # noqa: E402

FLOWPUT = os.environ.get("FLOWPUT_BIN", os.path.join(SOURCE, "build", "src", "cli", "flowput"))
FINGER_RADIUS = 0.008  # the simulator's fingertip (src/sim/hand.hpp): its centre is this far off the surface


class Proc:
    """A subprocess whose output lines are collected by a thread, so a test can wait for one."""

    def __init__(self, args, name):
        self.name = name
        self.p = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, bufsize=1)
        self.lines, self.q = [], queue.Queue()
        self.t = threading.Thread(target=self._read, daemon=True)
        self.t.start()

    def _read(self):
        for line in self.p.stdout:
            self.lines.append(line.rstrip("\n"))
            self.q.put(line.rstrip("\n"))

    def wait_for(self, prefix, timeout):
        """The first line from now on that starts with prefix, or AssertionError with all output."""
        end = time.monotonic() + timeout
        while True:
            left = end - time.monotonic()
            if left <= 0 or (self.p.poll() is not None and self.q.empty()):
                raise AssertionError(f"{self.name}: no line '{prefix}...' within {timeout} s; output:\n" + "\n".join(self.lines))
            try:
                line = self.q.get(timeout=min(left, 0.2))
            except queue.Empty:
                continue
            if line.startswith(prefix):
                return line

    def stop(self):
        if self.p.poll() is None:
            self.p.terminate()
            try:
                self.p.wait(10)
            except subprocess.TimeoutExpired:
                self.p.kill()
                self.p.wait()
        self.t.join(5)


def quat_rotate(q, v):
    """Rotates v by the unit quaternion q (geometry_pb2.Quaternion)."""
    w, x, y, z = q.w, q.x, q.y, q.z
    vx, vy, vz = v
    tx, ty, tz = 2 * (y * vz - z * vy), 2 * (z * vx - x * vz), 2 * (x * vy - y * vx)
    return (vx + w * tx + y * tz - z * ty, vy + w * ty + z * tx - x * tz, vz + w * tz + x * ty - y * tx)


def to_table(pose, p):
    r = quat_rotate(pose.rotation, p)
    t = pose.translation
    return (r[0] + t.x, r[1] + t.y, r[2] + t.z)


def vec3(p):
    return geometry_pb2.Vec3(x=p[0], y=p[1], z=p[2])


def polygons_overlap(a, b):
    """Convex polygons (lists of (x, y)) overlap: no separating axis among their edges' normals."""
    for poly in (a, b):
        for k in range(len(poly)):
            (x0, y0), (x1, y1) = poly[k], poly[(k + 1) % len(poly)]
            nx, ny = y0 - y1, x1 - x0
            pa = [nx * x + ny * y for x, y in a]
            pb = [nx * x + ny * y for x, y in b]
            if max(pa) < min(pb) or max(pb) < min(pa):
                return False
    return True


class AppTest(unittest.TestCase):
    scenario = None
    hand = "right"
    render = False

    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="flowput_apps_")
        subprocess.run([FLOWPUT, "models", "--out", self.tmp], check=True, stdout=subprocess.DEVNULL)
        port_file = os.path.join(self.tmp, "port")
        args = [FLOWPUT, "serve", "--source", "sim:" + os.path.join(SOURCE, "tests", "apps", self.scenario),
                "--listen", "127.0.0.1:0", "--port-file", port_file, "--quiet"]
        if self.render:
            self.frames = os.path.join(self.tmp, "frames")
            args += ["--render", self.frames + "/", "--render-fps", "4"]
        self.server = Proc(args, "flowput serve")
        self.app = None
        end = time.monotonic() + 30
        def port():
            if not os.path.exists(port_file):
                return ""
            with open(port_file) as f:
                return f.read().strip()
        while not port():
            self.assertIsNone(self.server.p.poll(), "flowput serve ended:\n" + "\n".join(self.server.lines))
            self.assertLess(time.monotonic(), end, "flowput serve wrote no port file in 30 s")
            time.sleep(0.05)
        self.address = "127.0.0.1:" + port()
        self.fp = FlowPut(self.address)
        self.lift()
        self.watch_touches()

    def tearDown(self):
        self.stream.cancel()
        if self.app:
            self.app.stop()
        self.server.stop()
        shutil.rmtree(self.tmp, ignore_errors=True)

    def start_app(self, script, model):
        self.app = Proc([sys.executable, os.path.join(APPS, script), "--address", self.address,
                         "--model", os.path.join(self.tmp, model), "--seconds", "120"], script)
        return self.app.wait_for("ready object", 60)

    def truth(self, name):
        st = self.fp._call(self.fp.sim.GetSimState, simulation_pb2.GetSimStateRequest())
        return next(o for o in st.objects if o.name == name).T_table_object

    def press(self, point, normal=(0.0, 0.0, 1.0)):
        """The finger on a surface point (table frame) from the south, 50° down, as the simulator's
        scripted top touches come in (src/sim/simulator.cpp)."""
        shoulder = (point[0] + 0.05, -0.85, 0.30)
        h = (point[0] - shoulder[0], point[1] - shoulder[1])
        n = math.hypot(*h)
        down = math.radians(50)
        d = (h[0] / n * math.cos(down), h[1] / n * math.cos(down), -math.sin(down))
        tip = tuple(point[k] + FINGER_RADIUS * normal[k] for k in range(3))
        self.fp._call(self.fp.sim.SetHandPose, simulation_pb2.SetHandPoseRequest(
            name=self.hand, present=True, fingertip=vec3(tip), finger_direction=vec3(d), shoulder=vec3(shoulder)))

    def lift(self):
        self.fp._call(self.fp.sim.SetHandPose, simulation_pb2.SetHandPoseRequest(name=self.hand, present=False))

    def watch_touches(self):
        """Counts the touch UP events this test hears itself (so a tap ends before the next)."""
        self.ups = 0
        self.downs = []
        self.stream = self.fp.events(initial_state=False, objects=False, touches=True)

        def read():
            try:
                for e in self.stream:
                    if e.WhichOneof("kind") == "touch" and e.touch.phase == events_pb2.TouchEvent.UP:
                        self.ups += 1
                    if e.WhichOneof("kind") == "touch" and e.touch.phase == events_pb2.TouchEvent.DOWN:
                        self.downs.append(e.touch)
            except grpc.RpcError:
                pass
        self.watcher = threading.Thread(target=read, daemon=True)
        self.watcher.start()

    def tap(self, point, expect, timeout=15):
        """Press until the app reports `expect` (its reaction to the DOWN), then lift and wait for
        the touch's UP (the tracker's frames without contact), so the next tap is a new touch."""
        ups = self.ups
        self.press(point)
        try:
            return self.app.wait_for(expect, timeout)
        finally:
            self.lift()
            end = time.monotonic() + 10
            while self.ups == ups and time.monotonic() < end:
                time.sleep(0.05)

    def newest_frame_after(self, t0, timeout=10):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            files = sorted(f for f in os.listdir(self.frames) if f.endswith(".png")) if os.path.isdir(self.frames) else []
            fresh = [f for f in files if os.path.getmtime(os.path.join(self.frames, f)) > t0 + 0.5]
            if len(fresh) >= 2:
                return os.path.join(self.frames, fresh[-2])  # the last one may still be being written
            time.sleep(0.2)
        raise AssertionError(f"serve --render wrote no frame after the paint in {timeout} s")

    def settled(self, eid, timeout=8):
        """The element's placement once it is visible and has stopped moving (the layout's history
        eases a new element in over a few updates): within 1 mm over 0.5 s."""
        end = time.monotonic() + timeout
        last = None
        while True:
            p = self.placement(eid)
            ok = p is not None and p.visible and p.status in ("placed", "shrunk")
            if ok and last is not None and math.hypot(p.centre_table.x - last.centre_table.x,
                                                      p.centre_table.y - last.centre_table.y) < 0.001:
                return p
            if time.monotonic() > end:
                return p
            last = p if ok else None
            time.sleep(0.5)

    def placement(self, eid):
        return next((p for p in self.fp.layout().placements if p.element_id == eid), None)


class PhotoBrowserTest(AppTest):
    scenario = "photo_browser_test.yaml"

    def test_landmark_touch_shows_its_photo_near_it_and_a_second_touch_hides_it(self):
        self.start_app("photo_browser.py", "relief_map.ply")
        verts, tris = app_common.read_ply(os.path.join(self.tmp, "relief_map.ply"))
        T = self.truth("relief")

        def landmark_table(name):
            x, y = photo_browser.LANDMARKS[name]["xy"]
            return to_table(T, (x, y, app_common.top_z(verts, tris, x, y)))

        # Touch the main peak: its photo appears, laid out.
        peak = landmark_table("peak")
        self.tap(peak, "shown peak")
        p = self.settled("photo-peak")
        self.assertIsNotNone(p, "no photo-peak element in GetLayout")
        self.assertTrue(p.visible, f"photo-peak not visible: {p.status} {p.reason}")
        # Its anchor is the peak by the tracked pose: within 1 cm of the true peak (tracking is
        # ~mm on this model, docs/PERCEPTION.md; 1 cm is a third of the peak's region).
        self.assertLess(math.hypot(p.anchor_table.x - peak[0], p.anchor_table.y - peak[1]), 0.01,
                        f"anchor {p.anchor_table} vs the true peak {peak}")
        # Near it: within the app's max_distance (the layout hides it beyond).
        d = math.hypot(p.centre_table.x - p.anchor_table.x, p.centre_table.y - p.anchor_table.y)
        self.assertLessEqual(d, photo_browser.MAX_DISTANCE + 1e-3)
        # Off the relief: the photo as shown does not overlap the relief's true footprint (the
        # model's box in x, y at its true pose; the server keeps 1 cm more free).
        xs, ys = [v[0] for v in verts], [v[1] for v in verts]
        footprint = [to_table(T, (x, y, 0))[:2] for x, y in
                     ((min(xs), min(ys)), (max(xs), min(ys)), (max(xs), max(ys)), (min(xs), max(ys)))]
        shown = app_common.element_corners(p, photo_browser.PHOTO_SIZE)
        self.assertFalse(polygons_overlap(shown, footprint), f"photo {shown} over the relief {footprint}")
        self.assertGreaterEqual(p.scale, 0.6 - 1e-6)

        # A touch on the photo hides it.
        line = self.tap((p.centre_table.x, p.centre_table.y, 0.0), "hidden peak")
        self.assertIn("touch on the photo", line)
        self.assertIsNone(self.placement("photo-peak"), "photo-peak still in the layout")

        # The east hill: shown, then hidden by a second touch on the hill itself.
        hill = landmark_table("east_hill")
        self.tap(hill, "shown east_hill")
        self.assertIsNotNone(self.placement("photo-east_hill"))
        line = self.tap(hill, "hidden east_hill")
        self.assertIn("second touch on the landmark", line)
        self.assertIsNone(self.placement("photo-east_hill"))


def rgb_frame(png):
    """An RGB PNG's pixels as bytes (decoded by ffmpeg), with its width and height (from IHDR)."""
    with open(png, "rb") as f:
        w, h = struct.unpack(">II", f.read(24)[16:24])
    out = subprocess.run(["ffmpeg", "-v", "error", "-i", png, "-f", "rawvideo", "-pix_fmt", "rgb24", "-"],
                         check=True, stdout=subprocess.PIPE).stdout
    return out, w, h


def count_colour(data, rgb, tol=12):
    """Pixels within tol of rgb in every channel (per channel a 0/1 byte mask by a lookup table,
    the three ANDed as big integers: fast without numpy)."""
    mask = -1
    for ch, v in enumerate(rgb):
        table = bytes(1 if abs(x - v) <= tol else 0 for x in range(256))
        mask &= int.from_bytes(data[ch::3].translate(table), "little")
    return bin(mask).count("1")


class CarConfiguratorTest(AppTest):
    scenario = "car_configurator_test.yaml"
    render = True

    def test_part_touch_opens_palette_and_swatch_touch_paints_the_part(self):
        self.start_app("car_configurator.py", "toy_car.ply")
        verts, tris = app_common.read_ply(os.path.join(self.tmp, "toy_car.ply"))
        T = self.truth("car")
        roof = to_table(T, (-0.011, 0.0, app_common.top_z(verts, tris, -0.011, 0.0)))
        self.tap(roof, "part roof")
        p = self.settled("palette")
        self.assertTrue(p is not None and p.visible, f"no visible palette: {p}")
        info = self.placement("info")
        self.assertIsNotNone(info, "no info element beside the car")

        # The centre of swatch 1 (blue) in the palette's pixels, to the table by its placement.
        k = 1
        px, py = k * car_configurator.SWATCH_PIXELS + car_configurator.SWATCH_PIXELS / 2 - 0.5, car_configurator.SWATCH_PIXELS / 2 - 0.5
        W, H = car_configurator.PALETTE_PIXELS
        scale = p.scale if p.scale > 0 else 1
        w, h = car_configurator.PALETTE_SIZE[0] * scale, car_configurator.PALETTE_SIZE[1] * scale
        lx, ly = ((px + 0.5) / W - 0.5) * w, (0.5 - (py + 0.5) / H) * h
        c, s = math.cos(p.angle), math.sin(p.angle)
        swatch = (p.centre_table.x + c * lx - s * ly, p.centre_table.y + s * lx + c * ly, 0.0)
        # The hit test the app falls back to agrees: that table point is swatch 1.
        self.assertEqual(car_configurator.swatch_at(app_common.element_pixel(p, car_configurator.PALETTE_SIZE, (W, H), swatch)), k)
        line = self.tap(swatch, "painted roof")
        t_painted = time.time()
        name, rgb = car_configurator.SWATCHES[k]
        self.assertIn(f"painted roof {name} rgba 0x{app_common.rgba_hex(rgb):08x}", line)
        self.assertIsNone(self.placement("palette"), "the palette stays open after the pick")
        # The server's touch named the palette, and its element_pixel is on swatch 1; the app's
        # own hit test (its fallback) puts the touch's table point on the same swatch.
        down = next((t for t in reversed(self.downs) if t.element_id == "palette"), None)
        self.assertIsNotNone(down, "no touch DOWN on the palette heard")
        self.assertEqual(car_configurator.swatch_at((down.element_pixel.x, down.element_pixel.y)), k)
        own = app_common.element_pixel(p, car_configurator.PALETTE_SIZE, (W, H), (down.point_table.x, down.point_table.y))
        self.assertIsNotNone(own)
        self.assertEqual(car_configurator.swatch_at(own), k)

        # What the server projects (serve --render): the roof in the swatch's colour. The palette
        # is closed, so no other swatch colour is on the frame and the blue is the car's roof. A
        # roof of ~4.6 x 6.6 cm is ~1900 projector pixels at the simulator's ~0.8 px/mm; 300 is
        # well above stray anti-aliased edges and well below what is left when the car's pose or
        # the region's triangles are partly off.
        frame = self.newest_frame_after(t_painted)
        if os.environ.get("FLOWPUT_APPS_KEEP"):
            shutil.copy(frame, os.environ["FLOWPUT_APPS_KEEP"])
        data, fw, fh = rgb_frame(frame)
        self.assertEqual(len(data), 3 * fw * fh)
        self.assertGreater(count_colour(data, rgb), 300, f"{frame}: too few roof pixels in {name}")
        for other, orgb in car_configurator.SWATCHES:
            if other != name:
                self.assertLess(count_colour(data, orgb), 30, f"{frame}: {other} pixels on the frame")


if __name__ == "__main__":
    unittest.main()
