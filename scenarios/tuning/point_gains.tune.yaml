# Tuning of the point-inspection gains (admittance force axis and the inner loop's proximal
# super-twisting gains), for every flow at once: `cosim tune scenarios/tuning/point_gains.tune.yaml`
# (about 60 trials x 6 runs; results/point_gains.tune-tune-<hash>/tune.md). To be run after the
# realistic plant lands; point_gains.small.tune.yaml is the same study, small.
description: >
  Issue 12's target: on held-out flow seeds at 0, 0.5 and 1.0 m/s the best gains settle within
  +-1 N in <= 2 s of contact, peak <= 1.3 F_d = 13 N, no contact loss.
scenario: ../paper/point_inspection.yaml
variant: proposed_flow0.0
parameters:
  adm.Kp: {low: 20.0, high: 600.0, log: true}
  adm.Kv: {low: 0.5, high: 60.0, log: true}
  Md_z: {low: 2000.0, high: 50000.0, log: true, targets: ["adm.Md[3]"]}
  Bd_z: {low: 50000.0, high: 2000000.0, log: true, targets: ["adm.Bd[3]"]}
  adm.beta: {low: 4000.0, high: 200000.0, log: true}
  T1_arm: {low: 8.0, high: 120.0, log: true, targets: ["pos.T1[1]", "pos.T1[2]", "pos.T1[3]"]}
  T2_arm: {low: 8.0, high: 150.0, log: true, targets: ["pos.T2[1]", "pos.T2[2]", "pos.T2[3]"]}
cases:
  flow0.0: [flow.mean_speed=0.0, flow.turbulence_intensity=0.0]
  flow0.5: [flow.mean_speed=0.5, flow.turbulence_intensity=0.025]
  flow1.0: [flow.mean_speed=1.0, flow.turbulence_intensity=0.05]
seeds: {flow.seed: [7, 8], plant.seed: [1, 2]}
validation_seeds: {flow.seed: [101, 102, 103], plant.seed: [11, 12, 13]}
objective: settle_time_sensor200Hz_s + 0.05 * peak_force_true_N + steady_error_sensor200Hz_N
aggregate: worst
constraints: [contact_losses == 0, peak_force_true_N <= 13.0]
missing: {settle_time_sensor200Hz_s: 14.0}
pass: settle_time_sensor200Hz_s <= 2.0 and peak_force_true_N <= 13.0 and contact_losses == 0
pareto: [settle_time_sensor200Hz_s, peak_force_true_N]
stop: plant.contact_normal_force > 50.0
sampler: tpe
trials: 60
seed: 12
pm_limit: 30.0
keep_best: best/
