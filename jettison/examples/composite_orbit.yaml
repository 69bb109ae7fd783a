name: composite-orbit
description: >
  Upper stage and payload joined by a ball joint, tumbling in a circular orbit for 2000 s.
  After the DLR Modelica CFE study, case I: the upper stage and payload of payload_kickoff.yaml
  joined by a ball joint and tumbling in a circular orbit for 2000 s, a test of the constraint
  drift with and without Baumgarte stabilisation (run it again with baumgarte_eta: 2). The
  bodies' free rotations differ from the composite's, so the joint moves and carries load.
stack:
  position: [1.1378e7, 0, 0]
  velocity: [0, 5918.8, 0]
  attitude: {quaternion: [1, 0, 0, 0]}
  angular_velocity: [0.01, 0.02, 0.03]
environment:
  gravity: {model: point_mass, mu: 3.986004418e14}
bodies:
  - name: upper_stage
    mass: 6000
    cg: [0, 0, 0]
    inertia: [3000, 12000, 12000, 0, 0, 0]
  - name: payload
    mass: 1000
    cg: [3.0, 0, 0]
    inertia: [400, 600, 700, 0, 0, 0]
joints:
  - {name: interface_ring, bodies: [upper_stage, payload], location: [2.0, 0, 0], type: ball}
simulation:
  t_end: 2000.0
  dt: 0.1
  baumgarte_eta: 0.0
  history_every: 100
sampling: {method: random, samples: 10, seed: 3}
