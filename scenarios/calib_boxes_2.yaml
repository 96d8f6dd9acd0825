# The second view of the calibration targets: the same boxes and ramps moved and turned
# (calibrating from several views spreads the points further; docs/CALIBRATION.md).
name: calib_boxes_2
description: calibration targets moved - the second view for calib_boxes
frames: 44
table:
  size: [1.6, 1.0]
  base: wood
projector:
  brightness: 0.5   # the camera's exposure set so that white does not saturate (docs/CALIBRATION.md)
objects:
  - {name: box_low, color: [150, 150, 150], model: calib/box_20x20x10.ply, pose: [0.38, 0.05, -30]}
  - {name: box_mid, color: [150, 150, 150], model: calib/box_15x15x20.ply, pose: [-0.45, 0.20, 40]}
  - {name: box_high, color: [150, 150, 150], model: calib/box_12x25x30.ply, pose: [-0.10, -0.22, 80]}
  - {name: ramp, color: [150, 150, 150], model: calib/ramp_30x20x20.ply, pose: [0.10, 0.25, 90]}
  - {name: ramp_2, color: [150, 150, 150], model: calib/ramp_30x20x20.ply, pose: [0.35, -0.25, 200]}
