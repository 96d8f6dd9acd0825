#!/usr/bin/env python3
"""docs/EXTENDING.md's Python app (docs/examples/extending/tap_counter.py) against
`flowput serve --source sim:...` (the server and the app as subprocesses, as apps_test.py runs the
paper's apps): its button is laid out beside the toy car, anchored to it, and the simulated finger
pressing the button wherever the layout put it is counted, once per press.

    FLOWPUT_BIN=build/src/cli/flowput PYTHONPATH=build/python python3 tests/apps/extending_app_test.py -v
"""
import math
import os
import sys
import time
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from apps_test import AppTest, Proc, SOURCE  # noqa: E402

EXAMPLE = os.path.join(SOURCE, "docs", "examples", "extending", "tap_counter.py")


class TapCounterTest(AppTest):
    scenario = "car_configurator_test.yaml"  # the toy car, one hand the test drives

    def test_button_beside_the_car_counts_each_press_on_it(self):
        self.app = Proc([sys.executable, EXAMPLE, "--address", self.address, "--model", os.path.join(self.tmp, "toy_car.ply")],
                        "tap_counter.py")
        button = self.app.wait_for("ready ", 60).split()[1]
        p = self.settled(button)
        self.assertIsNotNone(p, f"no {button} in GetLayout")
        self.assertTrue(p.visible, f"{button} not visible: {p.status} {p.reason}")
        # Anchored to the car: the anchor is the car's origin by the tracked pose, within 1 cm of
        # the simulator's (tracking is ~1 mm on the car, docs/PERCEPTION.md).
        car = self.truth("car").translation
        self.assertLess(math.hypot(p.anchor_table.x - car.x, p.anchor_table.y - car.y), 0.01, f"anchor {p.anchor_table} vs {car}")
        # Two presses on the button's centre, each a new touch: counted 1, then 2.
        for n in (1, 2):
            p = self.settled(button)
            self.tap((p.centre_table.x, p.centre_table.y, 0.0), f"tapped {n}")
        # A press on the table away from the button and the car: a touch the server reports on no
        # element, which the app does not count.
        far = (p.centre_table.x + (0.25 if p.centre_table.x < 0.3 else -0.25), p.centre_table.y - 0.2, 0.0)
        heard = len(self.downs)
        ups = self.ups
        self.press(far)
        end = time.monotonic() + 15
        while len(self.downs) == heard and time.monotonic() < end:
            time.sleep(0.05)
        self.lift()
        self.assertGreater(len(self.downs), heard, "the press on the table was not heard")
        self.assertEqual(self.downs[heard].element_id, "")
        while self.ups == ups and time.monotonic() < end:
            time.sleep(0.05)
        # The app has had the DOWN (it reads the same stream) by the time the UP came.
        self.app.p.terminate()
        self.app.p.wait(10)
        self.app.t.join(5)
        self.assertEqual([line for line in self.app.lines if line.startswith("tapped")], ["tapped 1", "tapped 2"], "\n".join(self.app.lines))


if __name__ == "__main__":
    unittest.main()
