# point_path_gains.tune.yaml with the path's contact losses also counted at 1 ms (the
# evidence script's path verdict asks both counts <= 10; the first tuning constrained the
# sensor's only and its best dips 13 / 29 times at 0.5 / 1 m/s), the path at 0.5 m/s as well,
# over ranges about 3x either side of that tuning's best; 100 trials.
# `cosim tune scenarios/tuning/point_path_gains_1ms.tune.yaml`
description: >
  Gains for both contact tasks: the point inspection's targets (settled within +-1 N of 10 N
  within 4 s, peak <= 23.9 N, at most 2 losses, steady error <= 0.5 N) at 0, 0.5 and 1 m/s,
  and the path's (at most 10 losses on the 200 Hz sensor, RMS force error <= 5 N in each
  segment, path RMSE <= 1 mm) at 0 and 1 m/s.
scenario: ../paper/point_inspection.yaml
variant: proposed_flow0.0
parameters:
  # about 3x either side of point_path_gains.tune.yaml's best (trial 96)
  adm.Kp: {low: 9.0, high: 85.0, log: true}
  adm.Kv: {low: 7.0, high: 65.0, log: true}
  Md_z: {low: 7000.0, high: 64000.0, log: true, targets: ["adm.Md[3]"]}
  Bd_z: {low: 64000.0, high: 570000.0, log: true, targets: ["adm.Bd[3]"]}
  adm.beta: {low: 5000.0, high: 44000.0, log: true}
  T1_arm: {low: 5.4, high: 48.0, log: true, targets: ["pos.T1[1]", "pos.T1[2]", "pos.T1[3]"]}
  T2_arm: {low: 1.5, high: 13.5, log: true, targets: ["pos.T2[1]", "pos.T2[2]", "pos.T2[3]"]}
  T1_wrist: {low: 0.12, high: 1.06, log: true, targets: ["pos.T1[4]", "pos.T1[5]", "pos.T1[6]"]}
  T2_wrist: {low: 0.19, high: 1.75, log: true, targets: ["pos.T2[4]", "pos.T2[5]", "pos.T2[6]"]}
  pos.k: {low: 1.0, high: 8.8, log: true}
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
      + 0.05 * contact_losses
    constraints:
      - contact_losses_sensor200Hz <= 10
      - contact_losses <= 10
      - force_rms_error_sensor200Hz_N[1] <= 5.0
      - force_rms_error_sensor200Hz_N[2] <= 5.0
      - force_rms_error_sensor200Hz_N[3] <= 5.0
      - path_rmse_mm <= 1.0
    pass: >
      contact_losses_sensor200Hz <= 10 and contact_losses <= 10 and force_rms_error_sensor200Hz_N[1] <= 5.0
      and force_rms_error_sensor200Hz_N[2] <= 5.0 and force_rms_error_sensor200Hz_N[3] <= 5.0
      and path_rmse_mm <= 1.0
  path0.5:
    <<: *path
    variant: proposed_flow0.5
    sets: [flow.mean_speed=0.5, flow.turbulence_intensity=0.025, flow.integral_length_scale=0.25]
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
trials: 100
seed: 31
pm_limit: null
keep_best: best_point_path_1ms/
