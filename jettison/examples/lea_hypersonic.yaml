name: lea-hypersonic
description: >
  A scramjet vehicle leaving its interstage at Mach 6, with interaction aerodynamics.
  A LEA-like scramjet vehicle leaving its interstage at Mach 6 and about 30 kPa of dynamic
  pressure (30 km, 1810 m/s, 2 deg of incidence). The weld releases at 50 ms and a pneumatic pusher
  drives the vehicle forward over 0.15 m; the interstage's flare drag pulls it back. The flare's
  shock on the vehicle's aft body is a synthetic interaction table: a normal force and a nose-down
  pitching moment that are strongest mated and fade within about a metre of gap, growing as the
  vehicle pitches nose-up relative to the interstage. Free-body tables for both bodies (linear in
  alpha, weakly Mach dependent) are synthetic too.
stack:
  position: [0, 0, 0]
  velocity: [1810, 0, 0]
  attitude: {roll_deg: 0, pitch_deg: 2.0, yaw_deg: 0}
  angular_velocity: [0, 0, 0]
environment:
  gravity: {model: uniform, vector: [0, 0, 9.80665]}
  atmosphere: {model: us1976}
  origin_altitude: 30000
bodies:
  - name: interstage
    mass: 320
    cg: [-0.8, 0, 0]
    inertia: [60, 110, 110, 0, 0, 0]
    geometry:
      - {name: shell, type: tube, a: [-1.5, 0, 0], b: [0, 0, 0], radius: 0.36}
    aero:
      reference: {area: 0.8, length: 1.5, moment_point: [-0.8, 0, 0]}
      free:
        axes: {mach: [4.0, 6.0, 8.0], alpha_deg: [-4.0, 0.0, 4.0, 8.0]}
        coefficients:
          CA: [[0.57, 0.57, 0.57, 0.57], [0.55, 0.55, 0.55, 0.55], [0.53, 0.53, 0.53, 0.53]]
          CN: [[-0.08, 0.0, 0.08, 0.16], [-0.08, 0.0, 0.08, 0.16], [-0.08, 0.0, 0.08, 0.16]]
          Cm: [[0.012, 0.0, -0.012, -0.024], [0.012, 0.0, -0.012, -0.024], [0.012, 0.0, -0.012, -0.024]]
  - name: vehicle
    mass: 1100
    cg: [2.1, 0, 0]
    inertia: [90, 1500, 1500, 0, 0, 0]
    geometry:
      - {name: base, type: ring, center: [0.05, 0, 0], axis: [1, 0, 0], radius: 0.3, count: 16}
    aero:
      reference: {area: 0.5, length: 4.0, moment_point: [2.1, 0, 0]}
      free:
        axes: {mach: [4.0, 6.0, 8.0], alpha_deg: [-4.0, 0.0, 4.0, 8.0]}
        coefficients:
          CA: [[0.039, 0.039, 0.039, 0.039], [0.035, 0.035, 0.035, 0.035], [0.031, 0.031, 0.031, 0.031]]
          CN: [[-0.14, 0.0, 0.14, 0.28], [-0.14, 0.0, 0.14, 0.28], [-0.14, 0.0, 0.14, 0.28]]
          Cm: [[0.016, 0.0, -0.016, -0.032], [0.016, 0.0, -0.016, -0.032], [0.016, 0.0, -0.016, -0.032]]
      interaction:
        relative_to: interstage
        axes: {dx: [0.0, 0.25, 0.5, 1.0, 2.0, 4.0], dtheta_deg: [-4.0, 0.0, 4.0]}
        coefficients:
          CN: [[0.0408, 0.06, 0.0792], [0.02985, 0.0439, 0.05794], [0.02184, 0.03212, 0.04239], [0.01169, 0.01719, 0.02269], [0.00335, 0.00493, 0.0065], [0.0, 0.0, 0.0]]
          Cm: [[-0.01428, -0.021, -0.02772], [-0.01045, -0.01537, -0.02028], [-0.00764, -0.01124, -0.01484], [-0.00409, -0.00602, -0.00794], [-0.00117, -0.00173, -0.00227], [-0.0, -0.0, -0.0]]
joints:
  - name: interface
    bodies: [interstage, vehicle]
    location: [0, 0, 0]
    type: weld
    release: {at: 0.05}
forces:
  - name: pusher
    type: pusher
    bodies: [interstage, vehicle]
    attach: [0, 0, 0]
    direction: [1, 0, 0]
    force_vs_extension: {extension: [0, 0.05, 0.15], force: [6.0e4, 5.0e4, 3.0e4]}
    stroke: 0.15
clearance:
  - {name: base_vs_shell, between: [vehicle.base, interstage.shell]}
criteria:
  min_clearance: 0.02
  joint_force_limit: {interface: 1.5e5}
simulation:
  t_end: 0.6
  dt: 1.0e-3
  history_every: 10
dispersions:
  - {target: bodies.vehicle.aero.interaction.scale, distribution: normal, sigma: 0.2, relative: true}
  - {target: bodies.vehicle.aero.free.Cm.scale, distribution: normal, sigma: 0.1, relative: true}
  - {target: "forces.pusher.force_vs_extension.force[0]", distribution: normal, sigma: 0.05, relative: true}
  - {target: "forces.pusher.force_vs_extension.force[1]", distribution: normal, sigma: 0.05, relative: true}
  - {target: "forces.pusher.force_vs_extension.force[2]", distribution: normal, sigma: 0.05, relative: true}
  - {target: stack.attitude.pitch_deg, distribution: normal, sigma: 0.5}
  - {target: joints.interface.release.at, distribution: triangular, low: -0.002, mode: 0, high: 0.005}
  - {target: bodies.vehicle.mass, distribution: normal, sigma: 0.01, relative: true, truncate: 3}
  - {target: "bodies.vehicle.cg[0]", distribution: normal, sigma: 0.02}
correlations:
  - {targets: ["forces.pusher.force_vs_extension.force[0]", "forces.pusher.force_vs_extension.force[1]"], rho: 0.8}
  - {targets: ["forces.pusher.force_vs_extension.force[1]", "forces.pusher.force_vs_extension.force[2]"], rho: 0.8}
  - {targets: ["forces.pusher.force_vs_extension.force[0]", "forces.pusher.force_vs_extension.force[2]"], rho: 0.64}
sampling: {method: random, samples: 2000, seed: 6}
