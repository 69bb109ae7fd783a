name: ground-test
description: >
  The LEA vehicle pushed up a rail on a vertical test stand, with its measured histories.
  After the MBDA LEA ground tests: the vehicle of lea_pusher.yaml on its rail, the rail fixed to a
  vertical test stand (the ground) and the pneumatic pusher mounted on the stand, gravity along the
  rig, no aerodynamics. The vehicle is pushed up 0.3 m, leaves the rail and flies up and back.
  ground_test_measured.csv beside this file holds the "measured" histories of a run with another
  vehicle mass (1230 kg) and a weaker first pusher point (76 kN), with noise of 0.5 mm, 5 mm/s
  and 20 N m; `jettison calibrate` recovers them (README).
stack:
  position: [0, 0, 0]
  velocity: [0, 0, 0]
  attitude: {quaternion: [1, 0, 0, 0]}
  angular_velocity: [0, 0, 0]
environment:
  gravity: {model: uniform, vector: [-9.81, 0, 0]}
  atmosphere: {model: none}
bodies:
  - name: stand
    fixed: true
  - name: vehicle
    mass: 1200
    cg: [1.5, 0, 0.02]
    inertia: [150, 1800, 1800, 0, 0, 0]
joints:
  - name: rail
    bodies: [stand, vehicle]
    location: [0, 0, 0.1]
    type: slider
    axis: [1, 0, 0]
    release: {travel_limit: 0.3}
forces:
  - name: pusher
    type: pusher
    bodies: [stand, vehicle]
    attach: [-0.5, 0, 0.15]
    direction: [1, 0, 0]
    force_vs_extension: {extension: [0, 0.1, 0.3], force: [8.0e4, 7.0e4, 6.0e4]}
    stroke: 0.30
simulation:
  t_end: 0.5
  dt: 1.0e-3
  history_every: 5
sampling: {method: random, samples: 1, seed: 1}
