description: >
  Paper VI Sec. 6.5. The simulated guidance force of Eq. 79, f_s = -30 sin(2 pi (t - 2) / 3) N
  along -z for t in [2, 3.5] s, applied at the TCP while the reference descends through the
  obstacle; MPVI vs the 1-step baseline (compliance variation; the force-applied variant reported too): past the obstacle or not, final distance, min h.
  The obstacle is a real ball of 2.5 cm radius (protect: the hand, finger and link 7 capsules keep off it, beyond
  Paper VI; pass = h >= 0 and no contact). Paper VI's form, the EE point and a virtual
  obstacle: --set protect.robot=tcp --set scene.objects.0.collide=false.
kind: mpvi_guidance
sensing: panda_measured   # the thesis experiments run the imperfect robot (config/sensing/profiles.yaml)
duration: 10.0
settle: 2.0
start: [0.357, -0.2, 0.395]
end: [0.357, -0.2, 0.1]
force: {amplitude: 30.0, period: 3.0, start: 2.0, end: 3.5, direction: [0.0, 0.0, -1.0]}
params:
  gamma: 5.0
  predictor: linear
plant: {}
protect:                   # what the barrier keeps apart: drives the scene object, the law and the metric
  robot: hand              # hand: link 7 + hand + finger capsules, R_i = r_i + r_o + clearance (beyond Paper VI); tcp: Paper VI's EE point
  tcp_radius: 0.025        # r_rb [m] of the EE sphere (robot: tcp: R = r_o + r_rb + clearance = 0.05 m, Paper VI's D_s)
  clearance: 0.0           # surface distance kept to the object [m]
  objects: [obstacle]
scene:
  floor: true
  objects:
    - {name: obstacle, type: sphere, size: [0.025], pos: [0.357, -0.2, 0.2], rgba: [0.85, 0.3, 0.25, 1], collide: true}
