# The teaching cell of `make demo` (scenario teach_session on the peg_in_hole task): the box with
# its hole, the peg in the hand, the camera on its stand and the person's head. `obstacle: true` marks
# the objects the safety filter keeps the robot away from (pandahrc interactive and
# launch/interactive.launch.yaml read them). A test checks this file equals the scenario's scene.
scene:
  floor: true
  tool:
    name: peg
    type: cylinder
    size: [0.01, 0.04]
    pos: [0.0, 0.0, 0.1134]
    rgba: [0.75, 0.75, 0.8, 1]
  objects:
  - name: hole_wall_px
    type: box
    size: [0.02375, 0.06, 0.1]
    pos: [0.45625, 0.15, 0.1]
    rgba: [0.55, 0.45, 0.35, 1]
  - name: hole_wall_nx
    type: box
    size: [0.02375, 0.06, 0.1]
    pos: [0.38375, 0.15, 0.1]
    rgba: [0.55, 0.45, 0.35, 1]
  - name: hole_wall_py
    type: box
    size: [0.0125, 0.02375, 0.1]
    pos: [0.42, 0.18625, 0.1]
    rgba: [0.55, 0.45, 0.35, 1]
  - name: hole_wall_ny
    type: box
    size: [0.0125, 0.02375, 0.1]
    pos: [0.42, 0.11375, 0.1]
    rgba: [0.55, 0.45, 0.35, 1]
  - name: hole_bottom
    type: box
    size: [0.0125, 0.0125, 0.086]
    pos: [0.42, 0.15, 0.086]
    rgba: [0.55, 0.45, 0.35, 1]
  - name: camera
    type: sphere
    size: [0.05]
    pos: [0.6, 0.3, 0.22]
    rgba: [0.15, 0.15, 0.18, 1]
    obstacle: true
  - name: camera_stand
    type: cylinder
    size: [0.012, 0.085]
    pos: [0.6, 0.3, 0.085]
    rgba: [0.3, 0.3, 0.3, 1]
  - name: head
    type: sphere
    size: [0.1]
    pos: [0.06, 0.34, 0.7]
    rgba: [0.9, 0.75, 0.6, 0.7]
    obstacle: true
