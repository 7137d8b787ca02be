# point_gains_inner.tune.yaml on the plain USDE inner loop (pos.control_law ctc_usde: the paper's
# CTC-USDE without its super-twisting term), Kp, Kv, Bd_z and the USDE filter k searched. Why:
# the inner-loop tuning drove the super-twisting's T1 to its lower bound and still left a
# 0.7-0.9 N chatter without dry friction, and with ctc_usde trial 24's gains settle within 0.3 s
# without friction (bench/force_loop_margin.py --friction). A deviation from the paper's
# inner loop, measured for the record: `cosim tune scenarios/tuning/point_gains_usde.tune.yaml`;
# results in README.md here.
description: >
  The servo-drive plant's targets, with margin, without dry friction and without the motor side's, the plain USDE inner loop: the paper pipe, PVC 9 mm and the drives' velocity
  gain at +50 % at 0 / 0.5 / 1 m/s, PVC 6 mm at 0.5 m/s; sensor force within +-1 N of 10 N for
  good within 4 s of the touch, peak <= 23.9 N, at most 2 contact losses, steady RMS error
  <= 0.5 N at 0 m/s on the paper pipe (1 N elsewhere).
scenario: ../paper/point_inspection.yaml
variant: proposed_flow0.0
# trial 133's gains that stay (best_robust/adm.yaml); no super-twisting
sets: ["adm.Md=[10000.0, 10000.0, 13396.4, 1.0, 1.0, 1.0]", adm.beta=58635.6,
       pos.control_law=ctc_usde]
parameters:
  adm.Kp: {low: 10.0, high: 300.0, log: true}
  adm.Kv: {low: 1.0, high: 60.0, log: true}
  Bd_z: {low: 50000.0, high: 2000000.0, log: true, targets: ["adm.Bd[3]"]}
  pos.k: {low: 0.05, high: 5.0, log: true}
cases:
  flow0.0:
    sets: [flow.mean_speed=0.0, flow.turbulence_intensity=0.0, flow.integral_length_scale=0.0]
    constraints: [contact_losses <= 2, peak_force_sensor200Hz_N <= 23.9, peak_force_true_N >= 5.0,
                  steady_error_sensor200Hz_N <= 0.5]
    pass: settle_time_sensor200Hz_s <= 4.0 and peak_force_sensor200Hz_N <= 23.9 and contact_losses <= 2 and steady_error_sensor200Hz_N <= 0.5
  flow0.5: [flow.mean_speed=0.5, flow.turbulence_intensity=0.025, flow.integral_length_scale=0.25]
  pvc6_flow0.5: [plant.pipe_material=4, plant.pipe_wall_thickness=0.0,
                 flow.mean_speed=0.5, flow.turbulence_intensity=0.025, flow.integral_length_scale=0.25]
  pvc9_flow0.0: [plant.pipe_material=5, plant.pipe_wall_thickness=0.0,
                 flow.mean_speed=0.0, flow.turbulence_intensity=0.0, flow.integral_length_scale=0.0]
  pvc9_flow0.5: [plant.pipe_material=5, plant.pipe_wall_thickness=0.0,
                 flow.mean_speed=0.5, flow.turbulence_intensity=0.025, flow.integral_length_scale=0.25]
  # the drives' velocity gain at +50 % (realism_values.DRIVE_VELOCITY_GAIN x 1.5)
  kv1.5_flow0.0: ["plant.drive_velocity_gain=[282.743, 282.743, 282.743, 47.1239, 47.1239, 47.1239]",
                  flow.mean_speed=0.0, flow.turbulence_intensity=0.0, flow.integral_length_scale=0.0]
  kv1.5_flow0.5: ["plant.drive_velocity_gain=[282.743, 282.743, 282.743, 47.1239, 47.1239, 47.1239]",
                  flow.mean_speed=0.5, flow.turbulence_intensity=0.025, flow.integral_length_scale=0.25]
  # no dry friction at all: the drives' velocity loops and the viscous friction only
  nofric_flow0.0: [plant.realism_motor_friction=false, plant.friction_coulomb=0.0,
                   plant.friction_breakaway=0.0,
                   flow.mean_speed=0.0, flow.turbulence_intensity=0.0, flow.integral_length_scale=0.0]
  pvc6_nofric_flow0.0: [plant.pipe_material=4, plant.pipe_wall_thickness=0.0,
                        plant.realism_motor_friction=false, plant.friction_coulomb=0.0,
                        plant.friction_breakaway=0.0,
                        flow.mean_speed=0.0, flow.turbulence_intensity=0.0, flow.integral_length_scale=0.0]
  # without the gears' motor-side running friction (the gear's friction counted once)
  nomotor_flow0.0: [plant.realism_motor_friction=false,
                    flow.mean_speed=0.0, flow.turbulence_intensity=0.0, flow.integral_length_scale=0.0]
  nomotor_flow0.5: [plant.realism_motor_friction=false,
                    flow.mean_speed=0.5, flow.turbulence_intensity=0.025, flow.integral_length_scale=0.25]
  # at 1 m/s no gain set tried settles for good (the shedding's wander: docs/paper/contact.md),
  # so these cases are scored by their steady error and peak only, and guard against the bounce
  # (trial 48 of a first run of this study bounced with the velocity gain at +50 % at 1 m/s)
  flow1.0:
    sets: [flow.mean_speed=1.0, flow.turbulence_intensity=0.05, flow.integral_length_scale=0.5]
    objective: 2.0 * steady_error_sensor200Hz_N + 0.05 * peak_force_true_N
  kv1.5_flow1.0:
    sets: ["plant.drive_velocity_gain=[282.743, 282.743, 282.743, 47.1239, 47.1239, 47.1239]",
           flow.mean_speed=1.0, flow.turbulence_intensity=0.05, flow.integral_length_scale=0.5]
    objective: 2.0 * steady_error_sensor200Hz_N + 0.05 * peak_force_true_N
  # a gain margin of 2 on the drives' velocity gain where the bounce comes first (1 m/s): trial
  # 14 of the run before this case bounced on 2 of 12 seeds at x1.5, 10 of 12 at x2
  kv2.0_flow1.0:
    sets: ["plant.drive_velocity_gain=[376.991, 376.991, 376.991, 62.8319, 62.8319, 62.8319]",
           flow.mean_speed=1.0, flow.turbulence_intensity=0.05, flow.integral_length_scale=0.5]
    objective: 2.0 * steady_error_sensor200Hz_N + 0.05 * peak_force_true_N
  pvc9_flow1.0:
    sets: [plant.pipe_material=5, plant.pipe_wall_thickness=0.0,
           flow.mean_speed=1.0, flow.turbulence_intensity=0.05, flow.integral_length_scale=0.5]
    objective: 2.0 * steady_error_sensor200Hz_N + 0.05 * peak_force_true_N
seeds: {flow.seed: [7, 8, 9], plant.seed: [1, 2, 3]}
validation_seeds: {flow.seed: [101, 102, 103], plant.seed: [11, 12, 13]}
objective: settle_time_sensor200Hz_s + 2.0 * steady_error_sensor200Hz_N + 0.05 * peak_force_true_N
aggregate: mean
constraints: [contact_losses <= 2, peak_force_sensor200Hz_N <= 23.9, peak_force_true_N >= 5.0]
missing: {settle_time_sensor200Hz_s: 14.0}
pass: settle_time_sensor200Hz_s <= 4.0 and peak_force_sensor200Hz_N <= 23.9 and contact_losses <= 2 and steady_error_sensor200Hz_N <= 1.0
pareto: [settle_time_sensor200Hz_s, steady_error_sensor200Hz_N]
stop: plant.contact_normal_force > 50.0
sampler: tpe
trials: 100
start_from_scenario: true
seed: 17
pm_limit: null
keep_best: best_usde/
