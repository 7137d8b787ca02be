# Tuning of the contact gains on the point AND the path inspection at once, on the realistic
# plant with its servo drives: `cosim tune scenarios/tuning/point_path_gains.tune.yaml`.
# point_gains.tune.yaml saw the point inspection only; its gains hold the probe against the
# vortex shedding but make it chatter when it slides along the path (docs/paper/contact.md,
# "Why"). Here every candidate runs both tasks; the path cases are scored by the path's own
# metrics (per segment). The ranges are the point tuning's, narrowed to about a decade around
# its best (trial 127, the shipped gains) where that tuning's trials were feasible, so that
# 120 trials go further than 160 over the wide ranges.
# No loop pre-check (pm_limit): as in point_gains.tune.yaml.
description: >
  Gains for both contact tasks: the point inspection's targets (settled within +-1 N of 10 N
  within 4 s, peak <= 23.9 N, at most 2 losses, steady error <= 0.5 N) at 0, 0.5 and 1 m/s,
  and the path's (at most 10 losses on the 200 Hz sensor, RMS force error <= 5 N in each
  segment, path RMSE <= 1 mm) at 0 and 1 m/s.
scenario: ../paper/point_inspection.yaml
variant: proposed_flow0.0
parameters:
  adm.Kp: {low: 15.0, high: 250.0, log: true}
  adm.Kv: {low: 3.0, high: 50.0, log: true}
  Md_z: {low: 2000.0, high: 40000.0, log: true, targets: ["adm.Md[3]"]}
  Bd_z: {low: 70000.0, high: 1200000.0, log: true, targets: ["adm.Bd[3]"]}
  adm.beta: {low: 10000.0, high: 150000.0, log: true}
  T1_arm: {low: 5.0, high: 120.0, log: true, targets: ["pos.T1[1]", "pos.T1[2]", "pos.T1[3]"]}
  T2_arm: {low: 4.0, high: 150.0, log: true, targets: ["pos.T2[1]", "pos.T2[2]", "pos.T2[3]"]}
  T1_wrist: {low: 0.2, high: 4.0, log: true, targets: ["pos.T1[4]", "pos.T1[5]", "pos.T1[6]"]}
  T2_wrist: {low: 0.3, high: 8.0, log: true, targets: ["pos.T2[4]", "pos.T2[5]", "pos.T2[6]"]}
  pos.k: {low: 0.3, high: 4.0, log: true}
cases:
  flow0.0: [flow.mean_speed=0.0, flow.turbulence_intensity=0.0, flow.integral_length_scale=0.0]
  flow0.5: [flow.mean_speed=0.5, flow.turbulence_intensity=0.025, flow.integral_length_scale=0.25]
  flow1.0: [flow.mean_speed=1.0, flow.turbulence_intensity=0.05, flow.integral_length_scale=0.5]
  path0.0: &path
    scenario: ../paper/path_inspection.yaml
    variant: proposed_flow0.0
    sets: [flow.mean_speed=0.0, flow.turbulence_intensity=0.0, flow.integral_length_scale=0.0]
    # the mean RMS force error of the three segments, and the losses an operator sees
    objective: >
      2.0 * (force_rms_error_sensor200Hz_N[1] + force_rms_error_sensor200Hz_N[2]
      + force_rms_error_sensor200Hz_N[3]) / 3 + 0.1 * contact_losses_sensor200Hz
    constraints:
      - contact_losses_sensor200Hz <= 10
      - force_rms_error_sensor200Hz_N[1] <= 5.0
      - force_rms_error_sensor200Hz_N[2] <= 5.0
      - force_rms_error_sensor200Hz_N[3] <= 5.0
      - path_rmse_mm <= 1.0
    pass: >
      contact_losses_sensor200Hz <= 10 and force_rms_error_sensor200Hz_N[1] <= 5.0
      and force_rms_error_sensor200Hz_N[2] <= 5.0 and force_rms_error_sensor200Hz_N[3] <= 5.0
      and path_rmse_mm <= 1.0
  path1.0:
    <<: *path
    variant: proposed_flow1.0
    sets: [flow.mean_speed=1.0, flow.turbulence_intensity=0.05, flow.integral_length_scale=0.5]
seeds: {flow.seed: [7, 8], plant.seed: [1, 2]}
validation_seeds: {flow.seed: [101, 102, 103], plant.seed: [11, 12, 13]}
# the point cases' scoring (the path cases have their own, above); mean over every run, so
# that the path's runs weigh beside the point's
objective: settle_time_sensor200Hz_s + 2.0 * steady_error_sensor200Hz_N + 0.05 * peak_force_true_N
aggregate: mean
constraints: [contact_losses <= 2, peak_force_sensor200Hz_N <= 23.9, peak_force_true_N >= 5.0]
missing: {settle_time_sensor200Hz_s: 14.0}
pass: settle_time_sensor200Hz_s <= 4.0 and peak_force_sensor200Hz_N <= 23.9 and contact_losses <= 2 and steady_error_sensor200Hz_N <= 0.5
pareto: [settle_time_sensor200Hz_s, steady_error_sensor200Hz_N]
stop: plant.contact_normal_force > 50.0
sampler: tpe
trials: 120
seed: 23
pm_limit: null
keep_best: best_point_path/
