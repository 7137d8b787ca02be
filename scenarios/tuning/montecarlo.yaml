# Monte-Carlo robustness campaign of the point inspection on the realistic plant (servo drives):
# the scenario's shipped gains (point_gains_margin.tune.yaml's best on trial 133's inner loop,
# rounded), those it shipped before (point_gains.tune.yaml's trial 127, best/), trial 133 itself
# (point_gains_robust.tune.yaml, best_robust/: faster, bounces), the per-millimetre gains it had
# before any tuning (T1 = 40, the printed explicit law) and the paper's printed ones, each over
# the same 70 draws x 3 flows = 210 runs per group (1050 in all):
#   cosim sweep --study scenarios/tuning/montecarlo.yaml
# campaign.md gives each group's pass rate; the results kept for the record are in README.md
# here. montecarlo.small.yaml is the same campaign, small; montecarlo_collocated.yaml the same
# on the collocated servo.
description: >
  Model error of the controller +-30 % (masses, inertias, CoMs, hydrodynamics, buoyancy), F/T
  noise 0.02-0.15 N per force axis, every pipe material (its nominal wall), flow turbulence and
  its length scale, flow and sensor seeds; on the realistic plant.
scenario: ../paper/point_inspection.yaml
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
  # the gains before the tuning on this plant: the paper's Md, Bd, Kd read per millimetre,
  # Kp 120, Kv 10, beta 4e4, T1 = 40 / 3, T2 = 48 / 6, k = 0.1 s, the printed law
  per_millimetre:
    sets: ["adm.Md=[10000.0, 10000.0, 10000.0, 1.0, 1.0, 1.0]",
           "adm.Bd=[400000.0, 400000.0, 400000.0, 40.0, 40.0, 40.0]", adm.Kp=120.0, adm.Kv=10.0,
           adm.beta=40000.0, "pos.T1=[40.0, 40.0, 40.0, 3.0, 3.0, 3.0]",
           "pos.T2=[48.0, 48.0, 48.0, 6.0, 6.0, 6.0]", pos.k=0.1, pos.control_law=ctc_usde_st]
  # the gains the point scenario shipped until 2026-12-24 (point_gains.tune.yaml, trial 127; best/)
  trial127:
    parameters_files: {adm: best/adm.yaml, pos: best/pos.yaml}
  # faster gains, not shipped (point_gains_robust.tune.yaml, trial 133; best_robust/): they
  # bounce on PVC 9 mm and with the drives' velocity gain at +50 % (scenarios/tuning/README.md)
  fast_tuned:
    parameters_files: {adm: best_robust/adm.yaml, pos: best_robust/pos.yaml}
  # the paper's printed gains in SI (the scenario's paper_gains_proposed_* variants)
  paper_printed:
    sets: ["adm.Md=[10.0, 10.0, 10.0, 1.0, 1.0, 1.0]", "adm.Bd=[400.0, 400.0, 400.0, 40.0, 40.0, 40.0]",
           "adm.Kd=[1000.0, 1000.0, 1000.0, 100.0, 100.0, 100.0]", adm.beta=40.0,
           adm.Kp=120.0, adm.Kv=10.0,
           "pos.T1=[2.0, 2.0, 2.0, 1.0, 1.0, 1.0]", "pos.T2=[6.0, 6.0, 6.0, 2.0, 2.0, 2.0]", pos.k=0.05,
           pos.control_law=ctc_usde_st]
# the servo-drive plant's targets on each run (its steady-error bound of 1 m/s, 1 N, for every
# flow: a run's pass rule does not see its flow)
pass: settle_time_sensor200Hz_s <= 4.0 and peak_force_sensor200Hz_N <= 23.9 and contact_losses <= 2 and steady_error_sensor200Hz_N <= 1.0
stop: plant.contact_normal_force > 50.0
