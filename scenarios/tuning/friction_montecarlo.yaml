# Which gains hold across the joints' dry friction, which no data here identify: montecarlo.yaml's
# draws (70 x 3 flows), each gain set under four friction hypotheses. The friction as modelled
# (the gear's motor-side no-load running torque of the CHA catalogue and the WALK-MAN joint's
# Stribeck friction at the output, both kept as the issue asks); the motor side off or the
# output's dry part off (the gear's friction counted once: fmus/plant/README.md, "Servo drives");
# no dry friction at all (the viscous parts of the output stay). Gains: the shipped ones (trial
# 56 of point_gains_margin.tune.yaml); trial 24 of point_gains_friction.tune.yaml (best_friction/:
# Kp, Kv, Bd_z tuned with two no-friction guard cases); trial 52 of point_gains_filter.tune.yaml
# (best_filter/: the derivative filter tau_f and Md_z searched too); trial 130 of
# point_gains_inner.tune.yaml (best_inner/: the arm's super-twisting T1, T2 and the USDE filter k
# searched too, with guard cases without the motor-side friction); trial 63 of
# point_gains_usde.tune.yaml (best_usde/: the same cases on the plain USDE inner loop, no
# super-twisting). Each group 210 runs.
#   cosim sweep --study scenarios/tuning/friction_montecarlo.yaml --out results/mc_friction
#   python bench/campaign_rates.py results/mc_friction/sweep.csv
# The rates are in README.md here.
description: >
  montecarlo.yaml's model errors, noise, pipes and turbulence, under four hypotheses of the
  joints' dry friction (as modelled, motor side off, output's dry part off, none), for the
  shipped gains and four gain sets tuned to hold without dry friction.
scenario: ../paper/point_inspection.yaml
variant: proposed_flow0.0
sets: [plant.pipe_wall_thickness=0.0]
grid: {flow.mean_speed: [0.0, 0.5, 1.0]}
vary:
  pos.mass_error_pct: uniform(-30, 30)
  pos.inertia_error_pct: uniform(-30, 30)
  pos.com_error_pct: uniform(-30, 30)
  pos.hydro_error_pct: uniform(-30, 30)
  pos.buoyancy_error_pct: uniform(-30, 30)
  "plant.ft_noise_std[1]": uniform(0.02, 0.15)
  "plant.ft_noise_std[2]": uniform(0.02, 0.15)
  "plant.ft_noise_std[3]": uniform(0.02, 0.15)
  plant.pipe_material: choice(1, 2, 3, 4, 5)
  flow.turbulence_intensity: uniform(0.0, 0.05)
  flow.integral_length_scale: uniform(0.0, 0.5)
  flow.seed: choice(1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20)
  plant.seed: choice(1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20)
samples: 70
sampler: lhs
seed: 2026
groups:
  shipped_modelled: {}
  shipped_no_motor: {sets: [plant.realism_motor_friction=false]}
  shipped_no_output: {sets: [plant.friction_coulomb=0.0, plant.friction_breakaway=0.0]}
  shipped_none: {sets: [plant.realism_motor_friction=false, plant.friction_coulomb=0.0, plant.friction_breakaway=0.0]}
  friction24_modelled: {parameters_files: {adm: best_friction/adm.yaml}}
  friction24_no_motor: {sets: [plant.realism_motor_friction=false], parameters_files: {adm: best_friction/adm.yaml}}
  friction24_no_output: {sets: [plant.friction_coulomb=0.0, plant.friction_breakaway=0.0], parameters_files: {adm: best_friction/adm.yaml}}
  friction24_none: {sets: [plant.realism_motor_friction=false, plant.friction_coulomb=0.0, plant.friction_breakaway=0.0], parameters_files: {adm: best_friction/adm.yaml}}
  filter52_modelled: {parameters_files: {adm: best_filter/adm.yaml}}
  filter52_no_motor: {sets: [plant.realism_motor_friction=false], parameters_files: {adm: best_filter/adm.yaml}}
  filter52_no_output: {sets: [plant.friction_coulomb=0.0, plant.friction_breakaway=0.0], parameters_files: {adm: best_filter/adm.yaml}}
  filter52_none: {sets: [plant.realism_motor_friction=false, plant.friction_coulomb=0.0, plant.friction_breakaway=0.0], parameters_files: {adm: best_filter/adm.yaml}}
  inner_modelled: {parameters_files: {adm: best_inner/adm.yaml, pos: best_inner/pos.yaml}}
  inner_no_motor: {sets: [plant.realism_motor_friction=false], parameters_files: {adm: best_inner/adm.yaml, pos: best_inner/pos.yaml}}
  inner_no_output: {sets: [plant.friction_coulomb=0.0, plant.friction_breakaway=0.0], parameters_files: {adm: best_inner/adm.yaml, pos: best_inner/pos.yaml}}
  inner_none: {sets: [plant.realism_motor_friction=false, plant.friction_coulomb=0.0, plant.friction_breakaway=0.0], parameters_files: {adm: best_inner/adm.yaml, pos: best_inner/pos.yaml}}
  # the paper's CTC-USDE without its super-twisting term
  usde_modelled: {sets: [pos.control_law=ctc_usde], parameters_files: {adm: best_usde/adm.yaml, pos: best_usde/pos.yaml}}
  usde_no_motor: {sets: [pos.control_law=ctc_usde, plant.realism_motor_friction=false], parameters_files: {adm: best_usde/adm.yaml, pos: best_usde/pos.yaml}}
  usde_no_output: {sets: [pos.control_law=ctc_usde, plant.friction_coulomb=0.0, plant.friction_breakaway=0.0], parameters_files: {adm: best_usde/adm.yaml, pos: best_usde/pos.yaml}}
  usde_none: {sets: [pos.control_law=ctc_usde, plant.realism_motor_friction=false, plant.friction_coulomb=0.0, plant.friction_breakaway=0.0], parameters_files: {adm: best_usde/adm.yaml, pos: best_usde/pos.yaml}}
pass: settle_time_sensor200Hz_s <= 4.0 and peak_force_sensor200Hz_N <= 23.9 and contact_losses <= 2 and steady_error_sensor200Hz_N <= 1.0
stop: plant.contact_normal_force > 50.0
