# point_gains.tune.yaml at half the physics step: MuJoCo's step 0.5 ms instead of the
# scenarios' 1 ms (over 24 seeds the shipped gains' median steady error is the same at 1, 0.5
# and 0.25 ms; their settle times are bimodal, with more fast settles at smaller steps:
# `python bench/servo_plant_evidence.py --only ensemble`, docs/paper/contact.md "Over seeds").
# The same parameters, ranges, cases, objective, constraints and pass; 100 trials.
# `cosim tune scenarios/tuning/point_gains_dt05.tune.yaml`
description: >
  The servo-drive plant's targets: on held-out flow seeds at 0, 0.5 and 1.0 m/s the sensor force
  within +-1 N of 10 N for good within 4 s of the touch, peak <= 23.9 N (the paper's proposed-law
  peak), at most 2 contact losses, steady RMS error <= 0.5 N (1 N at 1 m/s).
scenario: ../paper/point_inspection.yaml
variant: proposed_flow0.0
# half the scenarios' physics step (docs/paper/contact.md, "Over seeds"); the drives keep 62.5 us
sets: [plant.physics_dt=0.0005, plant.n_substeps=2]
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
  # the paper scenario's flows (its proposed_flowV variants)
  flow0.0: [flow.mean_speed=0.0, flow.turbulence_intensity=0.0, flow.integral_length_scale=0.0]
  flow0.5: [flow.mean_speed=0.5, flow.turbulence_intensity=0.025, flow.integral_length_scale=0.25]
  flow1.0: [flow.mean_speed=1.0, flow.turbulence_intensity=0.05, flow.integral_length_scale=0.5]
seeds: {flow.seed: [7, 8], plant.seed: [1, 2]}
validation_seeds: {flow.seed: [101, 102, 103], plant.seed: [11, 12, 13]}
objective: settle_time_sensor200Hz_s + 2.0 * steady_error_sensor200Hz_N + 0.05 * peak_force_true_N
aggregate: worst
# the probe must press: gains that never reach half of F_d lose no contact and overshoot
# nothing, and would otherwise be the best
constraints: [contact_losses <= 2, peak_force_sensor200Hz_N <= 23.9, peak_force_true_N >= 5.0]
missing: {settle_time_sensor200Hz_s: 14.0}
pass: settle_time_sensor200Hz_s <= 4.0 and peak_force_sensor200Hz_N <= 23.9 and contact_losses <= 2 and steady_error_sensor200Hz_N <= 0.5
pareto: [settle_time_sensor200Hz_s, steady_error_sensor200Hz_N]
stop: plant.contact_normal_force > 50.0
sampler: tpe
trials: 100
seed: 29
pm_limit: null  # no loop pre-check: see the note at the top
keep_best: best_dt05/
