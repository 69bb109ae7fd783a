name: stage-skirt
description: >
  An upper stage leaving an interstage skirt under four springs, one weak: the nozzle may hit.
  Upper stage leaving the interstage skirt of a spent first stage under four kick-off springs,
  one of them weaker than the others: the weak spring tips the upper stage off, and the nozzle
  exit swings towards the skirt wall while it is still inside it.
stack:
  position: [0, 0, 0]
  velocity: [2500, 0, 0]
  attitude: {quaternion: [1, 0, 0, 0]}
  angular_velocity: [0, 0, 0]
environment:
  gravity: {model: none}
  atmosphere: {model: none}
bodies:
  - name: lower_stage            # spent first stage with its interstage
    mass: 3000
    cg: [-5.0, 0, 0]
    inertia: [4000, 30000, 30000, 0, 0, 0]
    geometry:
      - {name: skirt, type: tube, a: [-2.0, 0, 0], b: [0, 0, 0], radius: 1.0}
  - name: upper_stage
    mass: 2500
    cg: [3.0, 0, 0]
    inertia: [1500, 9000, 9000, 0, 0, 0]
    geometry:
      - {name: nozzle_exit, type: ring, center: [-1.6, 0, 0], axis: [1, 0, 0], radius: 0.85, count: 16}
joints:
  - name: separation_plane
    bodies: [lower_stage, upper_stage]
    location: [0, 0, 0]
    type: weld
    release: {at: 0.05}
forces:
  - {name: spring_1, type: spring, bodies: [lower_stage, upper_stage], attach: [0, 0.9, 0],
     direction: [1, 0, 0], preload: 4000, stiffness: 2.0e4, stroke: 0.2}
  - {name: spring_2, type: spring, bodies: [lower_stage, upper_stage], attach: [0, 0, 0.9],
     direction: [1, 0, 0], preload: 4000, stiffness: 2.0e4, stroke: 0.2}
  - {name: spring_3, type: spring, bodies: [lower_stage, upper_stage], attach: [0, -0.9, 0],
     direction: [1, 0, 0], preload: 4000, stiffness: 2.0e4, stroke: 0.2}
  - {name: spring_4, type: spring, bodies: [lower_stage, upper_stage], attach: [0, 0, -0.9],
     direction: [1, 0, 0], preload: 3400, stiffness: 1.7e4, stroke: 0.2}
clearance:
  - {name: nozzle_vs_skirt, between: [upper_stage.nozzle_exit, lower_stage.skirt]}
criteria:
  min_clearance: 0.02
  joint_force_limit: {separation_plane: 2.0e4}
simulation:
  t_end: 2.0
  dt: 1.0e-3
  integrator: rk4
  baumgarte_eta: 0.0
  history_every: 20
dispersions:
  # mass properties: 1 % mass, CG offsets of a few millimetres
  - {target: bodies.lower_stage.mass, distribution: normal, sigma: 0.01, relative: true, truncate: 3}
  - {target: bodies.upper_stage.mass, distribution: normal, sigma: 0.01, relative: true, truncate: 3}
  - {target: "bodies.upper_stage.cg[0]", distribution: normal, sigma: 0.01}
  - {target: "bodies.upper_stage.cg[1]", distribution: uniform, low: -0.005, high: 0.005}
  - {target: "bodies.upper_stage.cg[2]", distribution: uniform, low: -0.005, high: 0.005}
  - {target: "bodies.upper_stage.inertia[1]", distribution: normal, sigma: 0.03, relative: true}
  # springs: 5 % preload and stiffness, preloads of one batch correlated; spring 3 may fail
  - {target: forces.spring_1.preload, distribution: normal, sigma: 0.05, relative: true}
  - {target: forces.spring_2.preload, distribution: normal, sigma: 0.05, relative: true}
  - {target: forces.spring_3.preload, distribution: normal, sigma: 0.05, relative: true}
  - {target: forces.spring_4.preload, distribution: normal, sigma: 0.05, relative: true}
  - {target: forces.spring_1.stiffness, distribution: normal, sigma: 0.05, relative: true}
  - {target: forces.spring_4.stiffness, distribution: normal, sigma: 0.05, relative: true}
  - {target: forces.spring_3.enabled, distribution: bernoulli, p: 0.02}
  # release timing and the attitude rates handed over by the vehicle
  - {target: joints.separation_plane.release.at, distribution: triangular, low: -0.002, mode: 0, high: 0.004}
  - {target: "stack.angular_velocity[1]", distribution: normal, sigma: 0.005}
  - {target: "stack.angular_velocity[2]", distribution: normal, sigma: 0.005}
correlations:
  - {targets: [forces.spring_1.preload, forces.spring_2.preload], rho: 0.5}
sampling: {method: random, samples: 1000, seed: 1}
