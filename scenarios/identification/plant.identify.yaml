# cosim identify: the realistic plant's link masses, gear stiffness, motor-side friction and
# command delay from the excitation runs (docs/identification.md). The logs are those of
#   cosim run scenarios/identification/excitation.yaml --variant fit --out results/identification/sim
#   cosim run scenarios/identification/excitation.yaml --variant heldout --out results/identification/sim
# (or cosim hil run scenarios/identification/hil_excitation.yaml ...; the same columns)
description: the excitation's drive references replayed into the realistic plant (CSV drives)
scenario: excitation.yaml
component: plant
variant: fit
inputs:
  q_ref: exc.q_ref
  qd_ref: exc.qd_ref
  v_current_B: flow.v_current_B
  v_turbulence_B: flow.v_turbulence_B
  turbulence_std: flow.turbulence_std
  turbulence_correlation_time: flow.turbulence_correlation_time
  turbulence_length_scale: flow.turbulence_length_scale
measured:
  # noise: estimated from the logs' third differences (the encoders' quanta, the drives'
  # current ripple) when not given
  q: plant.q
  q_motor: plant.q_motor
  tau_motor: plant.tau_motor
fit:
  mass: {scale: [arm_mass_scale], bounds: [0.5, 2.0]}
  stiffness: {scale: [gear_K1, gear_K2, gear_K3], bounds: [0.3, 3.0]}
  motor_friction: {scale: [motor_friction_coulomb, motor_friction_viscous], bounds: [0.2, 5.0]}
  command_delay: {variable: command_delay, bounds: [0.0, 0.005], grid: 0.001}
logs: [../../results/identification/sim/fit/recording.npz]
validate: [../../results/identification/sim/heldout/recording.npz]
skip: 0.5
global_start: {trials: 8, seed: 0}
