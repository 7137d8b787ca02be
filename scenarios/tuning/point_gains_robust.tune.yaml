# The point-inspection gains tuned for the campaign (montecarlo.yaml): the paper's pipe
# (steel 2.8 mm) at the three flows and the softest pipe of the campaign (PVC 6 mm) at 0 and
# 0.5 m/s, 5 cases x 2 seeds per trial, the mean over the runs; the first trial is the gains
# the point scenario ships (start_from_scenario), so the tuner starts from gains known to work.
# `cosim tune scenarios/tuning/point_gains_robust.tune.yaml`; results in README.md here.
# Why: on the spring-damper contact two tunings from scratch (point_gains.tune.yaml, the worst
# run and the mean) found nothing better on held-out seeds than the shipped gains, and the
# campaign fails most on PVC (19 % pass) and at 1 m/s (0 %).
description: >
  The servo-drive plant's targets: on held-out flow seeds at 0, 0.5 and 1.0 m/s the sensor force
  within +-1 N of 10 N for good within 4 s of the touch, peak <= 23.9 N (the paper's proposed-law
  peak), at most 2 contact losses, steady RMS error <= 0.5 N (1 N at 1 m/s).
scenario: ../paper/point_inspection.yaml
variant: proposed_flow0.0
parameters:
  adm.Kp: {low: 10.0, high: 600.0, log: true}
  adm.Kv: {low: 0.5, high: 60.0, log: true}
  Md_z: {low: 2000.0, high: 50000.0, log: true, targets: ["adm.Md[3]"]}
  Bd_z: {low: 50000.0, high: 4000000.0, log: true, targets: ["adm.Bd[3]"]}
  adm.beta: {low: 4000.0, high: 200000.0, log: true}
  # the inner loop (implicit super-twisting); the ranges take in the paper's printed
  # T1 = 2 / 1, T2 = 6 / 2 (N.m) and k = 0.05 s
  T1_arm: {low: 1.0, high: 120.0, log: true, targets: ["pos.T1[1]", "pos.T1[2]", "pos.T1[3]"]}
  T2_arm: {low: 2.0, high: 150.0, log: true, targets: ["pos.T2[1]", "pos.T2[2]", "pos.T2[3]"]}
  T1_wrist: {low: 0.3, high: 10.0, log: true, targets: ["pos.T1[4]", "pos.T1[5]", "pos.T1[6]"]}
  T2_wrist: {low: 0.5, high: 20.0, log: true, targets: ["pos.T2[4]", "pos.T2[5]", "pos.T2[6]"]}
  pos.k: {low: 0.02, high: 2.0, log: true}
cases:
  # the paper scenario's flows (its proposed_flowV variants) on its pipe (steel 2.8 mm, its 2.84 mm wall)
  # at 0 m/s on its pipe the paper's steady target as well (0.5 N; 1 N elsewhere, as the
  # campaign asks of every run), so that the gains can also be the point scenario's
  flow0.0:
    sets: [flow.mean_speed=0.0, flow.turbulence_intensity=0.0, flow.integral_length_scale=0.0]
    constraints: [contact_losses <= 2, peak_force_sensor200Hz_N <= 23.9, peak_force_true_N >= 5.0,
                  steady_error_sensor200Hz_N <= 0.5]
    pass: settle_time_sensor200Hz_s <= 4.0 and peak_force_sensor200Hz_N <= 23.9 and contact_losses <= 2 and steady_error_sensor200Hz_N <= 0.5
  flow0.5: [flow.mean_speed=0.5, flow.turbulence_intensity=0.025, flow.integral_length_scale=0.25]
  flow1.0: [flow.mean_speed=1.0, flow.turbulence_intensity=0.05, flow.integral_length_scale=0.5]
  # the campaign's softest pipe, at its nominal wall as the campaign runs it
  pvc6_flow0.0: [plant.pipe_material=4, plant.pipe_wall_thickness=0.0, flow.mean_speed=0.0, flow.turbulence_intensity=0.0,
                 flow.integral_length_scale=0.0]
  pvc6_flow0.5: [plant.pipe_material=4, plant.pipe_wall_thickness=0.0, flow.mean_speed=0.5, flow.turbulence_intensity=0.025,
                 flow.integral_length_scale=0.25]
seeds: {flow.seed: [7, 8], plant.seed: [1, 2]}
validation_seeds: {flow.seed: [101, 102, 103], plant.seed: [11, 12, 13]}
objective: settle_time_sensor200Hz_s + 2.0 * steady_error_sensor200Hz_N + 0.05 * peak_force_true_N
aggregate: mean
start_from_scenario: true
# the probe must press: gains that never reach half of F_d lose no contact and overshoot
# nothing, and would otherwise be the best
constraints: [contact_losses <= 2, peak_force_sensor200Hz_N <= 23.9, peak_force_true_N >= 5.0]
missing: {settle_time_sensor200Hz_s: 14.0}
# the campaign's pass (montecarlo.yaml); flow0.0 has the paper's, above
pass: settle_time_sensor200Hz_s <= 4.0 and peak_force_sensor200Hz_N <= 23.9 and contact_losses <= 2 and steady_error_sensor200Hz_N <= 1.0
pareto: [settle_time_sensor200Hz_s, steady_error_sensor200Hz_N]
stop: plant.contact_normal_force > 50.0
sampler: tpe
trials: 160
seed: 17
pm_limit: null  # no loop pre-check: see the note at the top
keep_best: best_robust/
