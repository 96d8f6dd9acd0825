# §9.3, the other half: a known tangible that arrives in a hand. The box is carried in from beyond
# the camera's view at 6 cm above the table (tilted 6°), set down and let go; the other hand
# touches its side while it is in the air. It is never seen resting before it is held, so it is
# part of the arm's body cluster from the first frame it is in view: FlowPut finds it in the body
# (perception: PipelineConfig::body_split, body_split.hpp) and tracks it held, in 6 DoF.
name: carry_in
description: a box carried in from outside the view 6 cm above the table (tilted 6°), set down and released; the other hand touches its side in the air
frames: 135
table:
  size: [1.6, 1.0]
  base: wood
objects:
  - name: box
    model: box_10x6x3
    color: [235, 235, 228]
    # [x, y, height, tilt_deg]: from beyond the west edge of the view (it ends at x ≈ -0.6 m at
    # this height) 75 cm east at 6 cm, then down onto the table.
    path: {waypoints: [[-0.75, 0.05, 0.06, 6], [0.0, 0.05, 0.06, 6], [0.0, 0.05, 0.0, 0]], speed: 0.25, start: 0.0}
hands:
  - name: carrier
    side: west
    carry: box
    carry_end: 3.7     # the box is down at 3.24 s; the hand lets go (and is gone) at 3.7 s
  - name: toucher
    side: north
    offset: 0.05
    touches:
      - {target: box, side: {at: [-0.01, 0.0, 0.015], dir: [0, -1]}, start: 2.2, dwell: 0.5}   # its north side, in the air
