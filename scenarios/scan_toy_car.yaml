# Scanning a new tangible ad hoc (§3, docs/SCAN.md): the user puts the toy car on the empty
# table off the centre of the view (so that the camera sees its sides at ≈ 20°), turns it in
# eight yaw steps of 45°, then lays it on its left and on its right side. The underside is never
# seen and stays open in the scan. Each rest
# lasts 0.134 s (4 frames); the hand that turns the car is left out (flowput scan would ignore it
# as a body reaching the image border, but it would cover the car while turning it).
name: scan_toy_car
description: the toy car turned and laid on its sides for flowput scan
fps: 30
frames: 40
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
