# The small tuning (scenarios/tuning/point_gains.small.tune.yaml: the same parameters, cases,
# objective and constraints) on the identified plant instead of the nominal one: the loop that
# bench/bench_identify.py --tune closes (docs/identification.md). Its best gains are not kept.
description: >
  The tuning studies' first target: on held-out flow seeds at 0, 0.5 and 1.0 m/s the best gains
  settle within +-1 N in <= 2 s of contact, peak <= 1.3 F_d = 13 N, no contact loss.
scenario: ../paper/point_inspection.yaml
# the plant the gains are tuned on: the identified one (cosim identify; bench/bench_identify.py
# writes it there)
plant_parameters: ../../results/identification/identified/identified.json
variant: proposed_flow0.0
parameters:
  adm.Kp: {low: 20.0, high: 600.0, log: true}
  adm.Kv: {low: 0.5, high: 60.0, log: true}
  Md_z: {low: 2000.0, high: 50000.0, log: true, targets: ["adm.Md[3]"]}
  Bd_z: {low: 50000.0, high: 2000000.0, log: true, targets: ["adm.Bd[3]"]}
  adm.beta: {low: 4000.0, high: 200000.0, log: true}
  # the inner loop: the loop analysis puts the super-twisting's chatter (its describing-function
  # limit cycle) on every joint, the wrist's included, and its amplitude grows with T1^2 and T2;
  # the ranges take in the paper's printed T1 = 2 / 1, T2 = 6 / 2 (N.m)
  T1_arm: {low: 1.0, high: 120.0, log: true, targets: ["pos.T1[1]", "pos.T1[2]", "pos.T1[3]"]}
  T2_arm: {low: 2.0, high: 150.0, log: true, targets: ["pos.T2[1]", "pos.T2[2]", "pos.T2[3]"]}
  T1_wrist: {low: 0.3, high: 10.0, log: true, targets: ["pos.T1[4]", "pos.T1[5]", "pos.T1[6]"]}
  T2_wrist: {low: 0.5, high: 20.0, log: true, targets: ["pos.T2[4]", "pos.T2[5]", "pos.T2[6]"]}
  pos.control_law: {choices: [ctc_usde_st, ctc_usde_st_implicit]}
cases:
  # the paper scenario's flows (its proposed_flowV variants)
  flow0.0: [flow.mean_speed=0.0, flow.turbulence_intensity=0.0, flow.integral_length_scale=0.0]
  flow0.5: [flow.mean_speed=0.5, flow.turbulence_intensity=0.025, flow.integral_length_scale=0.25]
  flow1.0: [flow.mean_speed=1.0, flow.turbulence_intensity=0.05, flow.integral_length_scale=0.5]
seeds: {flow.seed: [7], plant.seed: [1]}
validation_seeds: {flow.seed: [101], plant.seed: [11]}
objective: settle_time_sensor200Hz_s + 0.05 * peak_force_true_N + steady_error_sensor200Hz_N
aggregate: worst
# the probe must press: gains that never reach half of F_d (they stop above the pipe) lose no
# contact and overshoot nothing, and would otherwise be the best
constraints: [contact_losses == 0, peak_force_true_N <= 13.0, peak_force_true_N >= 5.0]
missing: {settle_time_sensor200Hz_s: 14.0}
pass: settle_time_sensor200Hz_s <= 2.0 and peak_force_true_N <= 13.0 and contact_losses == 0
pareto: [settle_time_sensor200Hz_s, peak_force_true_N]
stop: plant.contact_normal_force > 50.0
sampler: tpe
trials: 8
seed: 12
pm_limit: null  # no loop pre-check: see the note at the top of point_gains.small.tune.yaml
