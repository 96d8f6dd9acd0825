# §9.3's limitation: a hand picks a tracked tangible up, carries it and puts it down elsewhere;
# meanwhile the other hand touches its side in the air. The paper lost an object as soon as it was
# lifted (its points become part of the arm's body cluster); FlowPut keeps tracking it in 6 DoF
# (perception: PipelineConfig::held_*), and touches on it still count.
name: held_box
description: a box lifted 7 cm and tilted 8° by one hand, carried 18 cm, put down; the other hand touches its side in the air
frames: 150
table:
  size: [1.6, 1.0]
  base: wood
objects:
  - name: box
    model: box_10x6x3
    color: [235, 235, 228]
    # [x, y, height, tilt_deg]: up 7 cm (tilting by 8° about its x axis), 18 cm east, down again.
    path: {waypoints: [[0.0, 0.0, 0.0, 0], [0.0, 0.0, 0.07, 8], [0.18, 0.0, 0.07, 8], [0.18, 0.0, 0.0, 0]], speed: 0.1, start: 1.0}
hands:
  - name: carrier
    side: west
    carry: box
    carry_start: 0.6   # the hand takes hold of the resting (tracked) box, lifts it at 1 s...
    carry_end: 4.6     # ...and lets go after putting it down (4.2 s)
  - name: toucher
    side: north
    offset: 0.05
    touches:
      - {target: box, side: {at: [-0.01, 0.0, 0.015], dir: [0, -1]}, start: 2.3, dwell: 0.6}   # its north side, in the air
