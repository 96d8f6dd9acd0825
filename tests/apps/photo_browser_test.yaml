# tests/apps: the photo browser's table (§6.1): the relief map turned by 5°, printed matter beside
# it, one hand with no script (the test drives it with the Simulation service).
name: apps_photo_browser
description: relief map for the photo browser test, the hand driven by the test
frames: 100000
table:
  size: [1.6, 1.0]
  base: wood
  items:
    - {kind: document, centre: [0.30, 0.15], angle_deg: -8}
objects:
  - {name: relief, model: relief_map, pose: [0.0, 0.05, 5]}
hands:
  - {name: right, side: south, offset: 0.07}
