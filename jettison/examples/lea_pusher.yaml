name: lea-pusher
description: >
  A vehicle on a hinged rail carriage under a pneumatic pusher; its rail misaligned.
  After the MBDA LEA separation: the vehicle rides forward on a rail carriage (a slider) under
  a pneumatic pusher and is released at 0.3 m of travel; the carriage itself is hinged at its
  tip to the interstage and swings away, released at 30 degrees. No aerodynamics yet: pusher,
  joints and inertia alone. The vehicle sits on its rail with a dispersed misalignment (pitch and
  height of its shoes against the rail), as the LEA sensitivity study varied it.
stack:
  velocity: [1800, 0, 0]
bodies:
  - name: interstage
    mass: 600
    cg: [-1.0, 0, 0]
    inertia: [300, 700, 700, 0, 0, 0]
    geometry:
      - {name: cradle, type: capsule, a: [-1.5, 0, 0.45], b: [0.5, 0, 0.45], radius: 0.05}
  - name: carriage
    mass: 40
    cg: [0.0, 0, 0.2]
    inertia: [2, 8, 8, 0, 0, 0]
  - name: vehicle
    mass: 1200
    cg: [1.5, 0, 0]
    inertia: [150, 1800, 1800, 0, 0, 0]
    geometry:
      - {name: belly, type: capsule, a: [-0.5, 0, 0.3], b: [3.5, 0, 0.3], radius: 0.05}
joints:
  - name: rail
    bodies: [carriage, vehicle]
    location: [0, 0, 0.1]
    type: slider
    axis: [1, 0, 0]
    release: {travel_limit: 0.3}
    misalignment: {offset: [0, 0, 0], rotation_deg: [0, 0, 0]}
  - name: tip_hinge
    bodies: [interstage, carriage]
    location: [0.5, 0, 0.25]
    type: hinge
    axis: [0, 1, 0]
    release: {angle_limit_deg: 30}
forces:
  - name: pusher
    type: pusher
    bodies: [carriage, vehicle]
    attach: [-0.5, 0, 0.15]
    direction: [1, 0, 0]
    force_vs_extension: {extension: [0, 0.1, 0.3], force: [8.0e4, 7.0e4, 6.0e4]}
    stroke: 0.30
clearance:
  - {name: belly_vs_cradle, between: [vehicle.belly, interstage.cradle]}
criteria:
  min_clearance: 0.0           # m: the belly touches the cradle
simulation:
  t_end: 1.0
  dt: 1.0e-3
  history_every: 10
dispersions:
  - {target: "joints.rail.misalignment.rotation_deg[1]", distribution: normal, sigma: 0.2}
  - {target: "joints.rail.misalignment.offset[2]", distribution: normal, sigma: 0.002}
sampling: {method: random, samples: 1000, seed: 4}
