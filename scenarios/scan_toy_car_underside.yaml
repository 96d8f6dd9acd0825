# scan_toy_car (docs/SCAN.md) and then laid on its roof, to show the underside (issue 3: "the
# underside left open where it was never seen"): the ten rests of scan_toy_car, then the car
# upside down (roll 180°) for 4 frames. flowput scan defers the roof view (no pose explains it)
# and retries it at the end against the model of all other views; at its true pose only ≈ 15 %
# of it lies on that model (the flat underside is new), which is too little to align it, so it is
# left out and the underside stays open (tests/perception/scan_test.cpp, docs/SCAN.md "Limits").
name: scan_toy_car_underside
description: the toy car turned, laid on its sides, then on its roof for flowput scan
fps: 30
frames: 45
table:
  size: [1.6, 1.0]
  base: wood
objects:
  - name: car
    model: toy_car
    color: [225, 225, 220]
    rests:
      - {pose: [0.30, 0.12, 0], duration: 0.134}
      - {pose: [0.30, 0.12, 45], duration: 0.134}
      - {pose: [0.31, 0.12, 90], duration: 0.134}
      - {pose: [0.31, 0.13, 135], duration: 0.134}
      - {pose: [0.30, 0.13, 180], duration: 0.134}
      - {pose: [0.30, 0.12, 225], duration: 0.134}
      - {pose: [0.29, 0.12, 270], duration: 0.134}
      - {pose: [0.29, 0.12, 315], duration: 0.134}
      - {pose: [0.30, 0.12, 0], tilt_deg: [90, 0], duration: 0.134}
      - {pose: [0.30, 0.12, 0], tilt_deg: [-90, 0], duration: 0.134}
      - {pose: [0.30, 0.12, 0], tilt_deg: [180, 0], duration: 0.134}
