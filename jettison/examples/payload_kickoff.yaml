name: payload-kickoff
description: >
  A 1000 kg payload kicked off a 6000 kg upper stage in orbit by springs.
  After the DLR Modelica CFE study (Acquatella and Reiner), case II: a 6000 kg upper stage and a
  1000 kg payload in a circular orbit of radius 1.1378e7 m at 5918.8 m/s, held by a weld that
  is released at 10 s, pushed apart by a kick-off spring; 20 s in all. The inertias are
  representative values for bodies of these masses (the paper's figures could not be checked
  here), the spring sits slightly off the axis so the payload leaves with a small tip-off rate.
stack:
  position: [1.1378e7, 0, 0]
  velocity: [0, 5918.8, 0]
  attitude: {yaw_deg: 90}
  angular_velocity: [0, 0, 0]
environment:
  gravity: {model: point_mass, mu: 3.986004418e14}
bodies:
  - name: upper_stage
    mass: 6000
    cg: [0, 0, 0]
    inertia: [3000, 12000, 12000, 0, 0, 0]
    geometry:
      - {name: adapter, type: tube, a: [1.0, 0, 0], b: [2.0, 0, 0], radius: 0.6}   # adapter shell
  - name: payload
    mass: 1000
    cg: [3.0, 0, 0]
    inertia: [400, 600, 600, 0, 0, 0]
    geometry:
      - {name: base, type: ring, center: [2.05, 0, 0], axis: [1, 0, 0], radius: 0.55, count: 12}
joints:
  - name: interface_ring
    bodies: [upper_stage, payload]
    location: [2.0, 0, 0]
    type: weld
    release: {at: 10.0}
forces:
  - {name: kickoff_spring, type: spring, bodies: [upper_stage, payload], attach: [2.0, 0.02, 0],
     direction: [1, 0, 0], preload: 2000, stiffness: 1.0e4, stroke: 0.1, damping: 0}
clearance:
  - {name: payload_vs_adapter, between: [payload.base, upper_stage.adapter]}
criteria:
  min_clearance: 0.01
  joint_force_limit: {interface_ring: 5000}
simulation:
  t_end: 20.0
  dt: 1.0e-3
  history_every: 50
dispersions:
  - {target: bodies.upper_stage.mass, distribution: normal, sigma: 0.01, relative: true, truncate: 3}
  - {target: bodies.payload.mass, distribution: normal, sigma: 0.005, relative: true, truncate: 3}
  - {target: "bodies.payload.cg[0]", distribution: normal, sigma: 0.01}
  - {target: "bodies.payload.cg[1]", distribution: uniform, low: -0.005, high: 0.005}
  - {target: "bodies.payload.cg[2]", distribution: uniform, low: -0.005, high: 0.005}
  - {target: "bodies.payload.inertia[1]", distribution: normal, sigma: 0.05, relative: true}
  - {target: "bodies.payload.inertia[2]", distribution: normal, sigma: 0.05, relative: true}
  - {target: forces.kickoff_spring.preload, distribution: normal, sigma: 0.05, relative: true}
  - {target: forces.kickoff_spring.stiffness, distribution: normal, sigma: 0.05, relative: true}
  - {target: "forces.kickoff_spring.attach[1]", distribution: normal, sigma: 0.005}
  - {target: forces.kickoff_spring.enabled, distribution: bernoulli, p: 0.001}
  - {target: joints.interface_ring.release.at, distribution: triangular, low: -0.01, mode: 0, high: 0.02}
correlations:
  - {targets: [forces.kickoff_spring.preload, forces.kickoff_spring.stiffness], rho: 0.3}
sampling: {method: random, samples: 1000, seed: 2}
