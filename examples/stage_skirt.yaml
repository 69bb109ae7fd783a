name: stage-skirt
description: >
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
sampling: {method: random, samples: 1000, seed: 1}
