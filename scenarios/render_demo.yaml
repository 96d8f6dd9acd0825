# The projector renderer's showcase (docs/RENDER.md): the relief map slides towards the user's
# right at 25 cm/s while a touch lands on a box; the projector is bright enough to read in room
# light. `flowput render render_demo --texture relief=MAP.png ...` draws on it.
name: render_demo
description: relief map sliding at 25 cm/s, a box touched, for the projector renderer
frames: 60
table:
  size: [1.6, 1.0]
  base: wood
  items:
    - {kind: document, centre: [0.35, 0.2], angle_deg: -8}
projector:
  brightness: 1.2
objects:
  - name: relief
    model: relief_map
    color: [235, 235, 228]
    path: {waypoints: [[-0.30, 0.02], [0.30, 0.02]], speed: 0.25, start: 0.3}
  - {name: box, model: box_10x6x3, pose: [-0.25, -0.2, 20], color: [235, 235, 228]}
hands:
  - name: right
    side: south
    offset: 0.10
    touches:
      - {target: box, top: [0.02, 0.0], start: 1.2, dwell: 0.6}
