# montecarlo.yaml on the collocated servo (scenarios/paper/collocated/point_inspection.yaml), the
# tuned group with the gains of point_gains_collocated.tune.yaml (best_collocated/):
#   cosim sweep --study scenarios/tuning/montecarlo_collocated.yaml
description: >
  Model error of the controller +-30 % (masses, inertias, CoMs, hydrodynamics, buoyancy), F/T
  noise 0.02-0.15 N per force axis, every pipe material (its nominal wall), flow turbulence and
  its length scale, flow and sensor seeds; on the realistic plant.
scenario: ../paper/collocated/point_inspection.yaml
variant: proposed_flow0.0
# each material at its nominal wall (the scenario's is the 2.8 mm specimen's 2.84 mm)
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
  scenario: {}
  # the paper's printed gains in SI (the scenario's paper_gains_proposed_* variants)
  paper_printed:
    sets: ["adm.Md=[10.0, 10.0, 10.0, 1.0, 1.0, 1.0]", "adm.Bd=[400.0, 400.0, 400.0, 40.0, 40.0, 40.0]",
           "adm.Kd=[1000.0, 1000.0, 1000.0, 100.0, 100.0, 100.0]", adm.beta=40.0,
           adm.Kp=120.0, adm.Kv=10.0,
           "pos.T1=[2.0, 2.0, 2.0, 1.0, 1.0, 1.0]", "pos.T2=[6.0, 6.0, 6.0, 2.0, 2.0, 2.0]", pos.k=0.05,
           pos.control_law=ctc_usde_st]
  tuned: {parameters_files: {adm: best_collocated/adm.yaml, pos: best_collocated/pos.yaml}}
pass: settle_time_sensor200Hz_s <= 2.0 and peak_force_true_N <= 13.0 and contact_losses == 0
stop: plant.contact_normal_force > 50.0
