# Monte-Carlo robustness campaign of the point inspection: the tuned gains (best/, written by
# `cosim tune scenarios/tuning/point_gains.tune.yaml`) against the paper's (the scenario's own),
# each over the same 70 draws x 3 flows = 210 runs per group (420 in all):
#   cosim sweep --study scenarios/tuning/montecarlo.yaml
# campaign.md gives each group's pass rate. montecarlo.small.yaml is the same campaign, small.
description: >
  Model error of the controller +-30 % (masses, inertias, CoMs, hydrodynamics, buoyancy), F/T
  noise 0.02-0.15 N per force axis, every pipe material, flow turbulence, flow and sensor seeds.
scenario: ../paper/point_inspection.yaml
variant: proposed_flow0.0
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
  flow.seed: choice(1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20)
  plant.seed: choice(1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20)
samples: 70
sampler: lhs
seed: 2026
groups:
  paper: {}
  tuned: {parameters_files: {adm: best/adm.yaml, pos: best/pos.yaml}}
pass: settle_time_sensor200Hz_s <= 2.0 and peak_force_true_N <= 13.0 and contact_losses == 0
stop: plant.contact_normal_force > 50.0
