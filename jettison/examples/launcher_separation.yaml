name: launcher-separation
description: >
  A VEGA-class upper composite leaving its spent stage under four retro motors.
  After the seed study of a VEGA-class launcher: the upper composite (an AVUM-like liquid upper
  stage with its payload, 2400 kg) leaves the spent third stage (1600 kg, interstage included) on a
  suborbital arc at 180 km. A linear charge cuts the weld at 0.2 s; 20 ms later four retro motors on
  the spent stage's interstage fire, canted 15 degrees outward, and burn the 7.8 kg of propellant
  they share (isp 235 s) - the nominal burn exhausts it during the tail-off, a dispersed one earlier
  or not at all. The composite's engine nozzle sits inside the interstage at separation and must
  leave it without contact; 30 s of flight show the two stages' trajectories apart. Masses,
  inertias and motor figures are representative of the class, not of a flight.
stack:
  position: [0, 0, 6.558e6]
  velocity: [6900, 0, 300]
  attitude: {quaternion: [1, 0, 0, 0]}
  angular_velocity: [0, 0, 0]
environment:
  gravity: {model: point_mass, mu: 3.986004418e14}
  atmosphere: {model: none}
bodies:
  - name: spent_stage              # third stage burnt out, with the interstage and the retro motors
    mass: 1600
    cg: [-3.0, 0, 0]
    inertia: [1800, 9000, 9000, 0, 0, 0]
    propellant:                    # the four retro motors' grains, one tank in the model
      mass: 7.8
      cg: [1.0, 0, 0]
      inertia: [8.6, 4.3, 4.3, 0, 0, 0]
    geometry:
      - {name: interstage, type: tube, a: [0, 0, 0], b: [1.2, 0, 0], radius: 1.0}
  - name: upper_composite
    mass: 2400
    cg: [2.2, 0, 0]
    inertia: [1100, 3800, 3800, 0, 0, 0]
    geometry:
      - {name: nozzle_exit, type: ring, center: [0.3, 0, 0], axis: [1, 0, 0], radius: 0.8, count: 16}
joints:
  - name: linear_charge
    bodies: [spent_stage, upper_composite]
    location: [0, 0, 0]
    type: weld
    release: {at: 0.2}
forces:
  - name: retro_1
    type: thruster
    body: spent_stage
    point: [1.0, 1.05, 0]
    direction: [-0.9659, -0.2588, 0.0000]
    thrust: {time: [0, 0.05, 1.6, 1.8], force: [0, 2800, 2600, 0]}
    start: {after_release_of: linear_charge, delay: 0.02}
    isp: 235
  - name: retro_2
    type: thruster
    body: spent_stage
    point: [1.0, 0, 1.05]
    direction: [-0.9659, 0.0000, -0.2588]
    thrust: {time: [0, 0.05, 1.6, 1.8], force: [0, 2800, 2600, 0]}
    start: {after_release_of: linear_charge, delay: 0.02}
    isp: 235
  - name: retro_3
    type: thruster
    body: spent_stage
    point: [1.0, -1.05, 0]
    direction: [-0.9659, 0.2588, 0.0000]
    thrust: {time: [0, 0.05, 1.6, 1.8], force: [0, 2800, 2600, 0]}
    start: {after_release_of: linear_charge, delay: 0.02}
    isp: 235
  - name: retro_4
    type: thruster
    body: spent_stage
    point: [1.0, 0, -1.05]
    direction: [-0.9659, 0.0000, 0.2588]
    thrust: {time: [0, 0.05, 1.6, 1.8], force: [0, 2800, 2600, 0]}
    start: {after_release_of: linear_charge, delay: 0.02}
    isp: 235
clearance:
  - {name: nozzle_vs_interstage, between: [upper_composite.nozzle_exit, spent_stage.interstage]}
criteria:
  min_clearance: 0.05
simulation:
  t_end: 30.0
  dt: 1.0e-3
  history_every: 100
dispersions:
  - {target: "forces.retro_1.thrust.force[1]", distribution: normal, sigma: 0.03, relative: true, truncate: 3}
  - {target: "forces.retro_1.thrust.force[2]", distribution: normal, sigma: 0.03, relative: true, truncate: 3}
  - {target: forces.retro_1.isp, distribution: normal, sigma: 0.01, relative: true, truncate: 3}
  - {target: forces.retro_1.start.delay, distribution: uniform, low: -0.01, high: 0.02}
  - {target: "forces.retro_2.thrust.force[1]", distribution: normal, sigma: 0.03, relative: true, truncate: 3}
  - {target: "forces.retro_2.thrust.force[2]", distribution: normal, sigma: 0.03, relative: true, truncate: 3}
  - {target: forces.retro_2.isp, distribution: normal, sigma: 0.01, relative: true, truncate: 3}
  - {target: forces.retro_2.start.delay, distribution: uniform, low: -0.01, high: 0.02}
  - {target: "forces.retro_3.thrust.force[1]", distribution: normal, sigma: 0.03, relative: true, truncate: 3}
  - {target: "forces.retro_3.thrust.force[2]", distribution: normal, sigma: 0.03, relative: true, truncate: 3}
  - {target: forces.retro_3.isp, distribution: normal, sigma: 0.01, relative: true, truncate: 3}
  - {target: forces.retro_3.start.delay, distribution: uniform, low: -0.01, high: 0.02}
  - {target: "forces.retro_4.thrust.force[1]", distribution: normal, sigma: 0.03, relative: true, truncate: 3}
  - {target: "forces.retro_4.thrust.force[2]", distribution: normal, sigma: 0.03, relative: true, truncate: 3}
  - {target: forces.retro_4.isp, distribution: normal, sigma: 0.01, relative: true, truncate: 3}
  - {target: forces.retro_4.start.delay, distribution: uniform, low: -0.01, high: 0.02}
  - {target: bodies.spent_stage.propellant.mass, distribution: normal, sigma: 0.02, relative: true, truncate: 3}
  - {target: "bodies.spent_stage.propellant.cg[0]", distribution: normal, sigma: 0.02}
  - {target: "bodies.spent_stage.cg[0]", distribution: normal, sigma: 0.03}
  - {target: "bodies.spent_stage.cg[1]", distribution: normal, sigma: 0.005}
  - {target: "bodies.spent_stage.cg[2]", distribution: normal, sigma: 0.005}
  - {target: "bodies.upper_composite.cg[1]", distribution: normal, sigma: 0.003}
  - {target: "bodies.upper_composite.cg[2]", distribution: normal, sigma: 0.003}
  - {target: joints.linear_charge.release.at, distribution: uniform, low: -0.01, high: 0.01}
correlations:
  - {targets: ["forces.retro_1.thrust.force[1]", "forces.retro_1.thrust.force[2]"], rho: 0.9}
  - {targets: ["forces.retro_2.thrust.force[1]", "forces.retro_2.thrust.force[2]"], rho: 0.9}
  - {targets: ["forces.retro_3.thrust.force[1]", "forces.retro_3.thrust.force[2]"], rho: 0.9}
  - {targets: ["forces.retro_4.thrust.force[1]", "forces.retro_4.thrust.force[2]"], rho: 0.9}
sampling: {method: random, samples: 1000, seed: 5}
