# Paper III Sec. 4.3: snap-fit assembly of a switch under the same impedance (K = 150 / 15,
# D = 50 / 10) and learning parameters (beta = 0.5, R = 2.5 / 0.92) as the peg-in-hole task.
# The switch (a 20 mm cylinder held by the hand) goes into a housing slot with 1.5 mm clearance
# per side (tighter than the peg's 2.5 mm) and latches only after its tabs overcome a detent: a
# spring-like push-back that rises to 2.5 N over 3 mm of travel and drops to zero when the switch
# clicks (plant-side fixture, pandahrc.experiments.learning.tasks.SnapFitFixture); it bottoms out 4 mm later.
name: snap_fit
description: switch into a housing slot (1.5 mm clearance), latching past a 2.5 N detent
extends: peg_in_hole
kind: snap_fit
scene:
  tool: {name: switch, type: cylinder, size: [0.010, 0.040], pos: [0.0, 0.0, 0.1134], rgba: [0.25, 0.25, 0.28, 1]}
  objects:                  # the housing: a 23 mm square slot, 13 mm deep, top at z = 0.20
    - {name: switch_wall_px, type: box, size: [0.02425, 0.06000, 0.1000], pos: [0.45575, 0.15000, 0.1000], rgba: [0.7, 0.7, 0.72, 1]}
    - {name: switch_wall_nx, type: box, size: [0.02425, 0.06000, 0.1000], pos: [0.38425, 0.15000, 0.1000], rgba: [0.7, 0.7, 0.72, 1]}
    - {name: switch_wall_py, type: box, size: [0.01150, 0.02425, 0.1000], pos: [0.42000, 0.18575, 0.1000], rgba: [0.7, 0.7, 0.72, 1]}
    - {name: switch_wall_ny, type: box, size: [0.01150, 0.02425, 0.1000], pos: [0.42000, 0.11425, 0.1000], rgba: [0.7, 0.7, 0.72, 1]}
    - {name: switch_bottom, type: box, size: [0.01150, 0.01150, 0.0935], pos: [0.42000, 0.15000, 0.0935], rgba: [0.7, 0.7, 0.72, 1]}
hole:
  center: [0.42, 0.15]
  top: 0.20
  half_width: 0.0115
  tip_offset: 0.050
  peg_radius: 0.010
  entry_depth: 0.0005
  insert_depth: 0.009
  contact_prefix: switch_
latch:
  engage_depth: 0.006       # the tabs meet the detent 6 mm into the slot
  click_travel: 0.003       # ... and click 3 mm further (9 mm deep; the slot bottom is at 13 mm)
  peak_force: 2.5           # N, push-back just before the click
  capture_radius: 0.003     # the tabs engage when the switch axis is within 3 mm of the slot axis
demonstration:
  waypoints:                # switch-tip targets [m]; the last one presses 3 mm past the slot bottom
    - {tip: [0.42, 0.15, 0.240], tolerance: 0.003}
    - {tip: [0.42, 0.15, 0.206], tolerance: 0.0005, max_corrections: 6}
    - {tip: [0.42, 0.15, 0.184]}
