# tests/apps: the car configurator's table (§6.2): the toy car, one hand with no script (the test
# drives it with the Simulation service).
name: apps_car_configurator
description: toy car for the car configurator test, the hand driven by the test
frames: 100000
table:
  size: [1.6, 1.0]
  base: wood
objects:
  - {name: car, model: toy_car, pose: [0.0, 0.05, 0], color: [225, 225, 220]}
hands:
  - {name: right, side: south, offset: 0.05}
