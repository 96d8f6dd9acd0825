# Projector calibration: boxes of three heights and a tilted board (a ramp) spread over the
# projected area, so that the decoded points are far from one plane (docs/CALIBRATION.md).
# Project Gray codes onto it with `flowput calibrate --source sim:calib_boxes`.
name: calib_boxes
description: calibration targets - boxes 10, 20, 30 cm high and a ramp on the table
frames: 44
table:
  size: [1.6, 1.0]
  base: wood
projector:
  brightness: 0.5   # the camera's exposure set so that white does not saturate (docs/CALIBRATION.md)
objects:
  - {name: box_low, color: [150, 150, 150], model: calib/box_20x20x10.ply, pose: [-0.40, 0.18, 20]}
  - {name: box_mid, color: [150, 150, 150], model: calib/box_15x15x20.ply, pose: [0.30, -0.22, -15]}
  - {name: box_high, color: [150, 150, 150], model: calib/box_12x25x30.ply, pose: [0.05, 0.22, 5]}
  - {name: ramp, color: [150, 150, 150], model: calib/ramp_30x20x20.ply, pose: [0.42, 0.18, 180]}
  - {name: ramp_2, color: [150, 150, 150], model: calib/ramp_30x20x20.ply, pose: [-0.30, -0.20, 0]}
