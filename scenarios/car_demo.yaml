# `flowput demo car` (docs/DEMO.md): §6.2's car configurator. The right hand touches the toy car's
# roof, then a front tire (on its side); each opens a colour palette beside the car, and a second
# hand (`picker`, from the user's side, scripted by the demo) touches a swatch on it wherever the layout put it, which
# paints that part. An info card beside the car lists the configuration.
name: car_demo
description: the closed-loop demo of §6.2 — the toy car's parts touched, a palette laid out, parts painted
frames: 240
table:
  size: [1.6, 1.0]
  base: wood
  items:
    - {kind: document, centre: [0.26, 0.12], angle_deg: -9}
projector:
  brightness: 1.2
objects:
  - {name: car, model: toy_car, pose: [-0.05, 0.02, 0], color: [235, 235, 228]}
clutter:
  - {model: mug, pose: [-0.30, 0.20, 0], color: [200, 60, 50]}
hands:
  - name: right
    side: south
    offset: 0.08
    touches:
      - {target: car, top: [-0.011, 0.0], start: 1.4, dwell: 0.5}                          # roof
      - {target: car, side: {at: [0.046, 0.0, 0.009], dir: [0, 1]}, start: 4.4, dwell: 0.5} # front tire, user side
  - name: picker
    side: south
    offset: 0.12
