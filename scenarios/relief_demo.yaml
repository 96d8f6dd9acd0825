# `flowput demo relief` (docs/DEMO.md): §6.1's photo browser on the cluttered desk. The relief map
# lies among printed documents, a keyboard and a mug; it is recognised and textured with its map
# and the context map grows around it on free surface. The right hand touches three landmarks
# (touch regions: scenarios/regions/relief_map.regions.json; the second peak is not
# touched: from the south the arm lies across the relief and that touch is missed) and their photos appear beside them;
# the left hand then pushes the relief 28 cm to the right (the `pusher` hand rests on it only
# while it moves: the demo keeps it away before and after), and everything follows but the pinned
# photo.
name: relief_demo
description: the closed-loop demo of §6.1 — relief map recognised, landmarks touched, photos laid out, relief moved
frames: 300
table:
  size: [1.6, 1.0]
  base: wood
  items:
    - {kind: document, centre: [0.22, 0.16], angle_deg: 10}
    - {kind: document, centre: [-0.38, -0.17], angle_deg: -14, size: [0.148, 0.21]}
    - {kind: document, centre: [0.06, -0.27], angle_deg: 84}
projector:
  brightness: 1.2
objects:
  - name: relief
    model: relief_map
    color: [235, 235, 228]
    path: {waypoints: [[-0.13, 0.0], [0.14, -0.06]], speed: 0.12, start: 6.6}
clutter:
  - {model: keyboard, pose: [0.02, 0.35, 0], color: [40, 40, 45]}
  - {model: mug, pose: [-0.30, 0.17, 0], color: [200, 60, 50]}
hands:
  - name: right
    side: south
    offset: 0.10
    touches:
      - {target: relief, top: [-0.035, 0.012], start: 1.4, dwell: 0.5}   # the main peak
      - {target: relief, top: [-0.058, -0.030], start: 2.9, dwell: 0.5}  # the western hill
      - {target: relief, top: [0.052, -0.028], start: 4.4, dwell: 0.5}   # the eastern hill
  - name: pusher
    side: west
    carry: relief
