name: msd_pid
description: >
  A mass-spring-damper (m x'' + c x' + k x = F) under discrete PID position control at 1 kHz:
  a set-point step to 0.1 m at t = 0.5 s. Both blocks are CasADi functions exported as FMUs.
stop_time: 5.0
step: 0.001
algorithm: gauss-seidel
components:
  plant:
    fmu: msd_plant
    parameters: {m: 1.0, c: 2.0, k: 20.0}
  ctrl:
    fmu: pid
    parameters: {kp: 400.0, ki: 200.0, kd: 40.0, r: 0.0}
connections:
  - plant.pos -> ctrl.y
  - ctrl.u -> plant.F
events:
  - {at: 0.5, set: {ctrl.r: 0.1}}
record:
  interval: 0.01
  variables: [plant.pos, plant.vel, ctrl.u, ctrl.r]
metrics:  # named for what they compute (the set-point is 0.1 m)
  final_position_m: {type: final, signal: plant.pos}
  peak_position_m: {type: max, signal: plant.pos}
  settle_time_2mm_s: {type: settle_time, signal: plant.pos, target: 0.1, band: 0.002}
  tracking_rms_error_m: {type: rms_error, signal: plant.pos, reference: ctrl.r, from: 0.5}
variants:
  soft: {plant.k: 5.0}
  stiff: {plant.k: 100.0, ctrl.kd: 60.0}
