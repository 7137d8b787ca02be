# point_gains_friction.tune.yaml with the force loop's shape searched too: the force-derivative
# filter tau_f and the admittance's mass Md_z beside Kp, Kv and Bd_z. Why: without dry friction
# the shipped gains chatter at 26-36 Hz, and over Kp, Kv and Bd_z alone the margin there and the
# fast settle with the friction were the same Kv (trial 24 of point_gains_friction); a slower
# derivative filter (tau_f 20 ms) or a heavier Md_z (x2) held contact without friction on the
# shipped seed (bench/force_loop_margin.py --friction). Does a shape exist that holds without
# friction and still settles fast with it? `cosim tune scenarios/tuning/point_gains_filter.tune.yaml`;
# results in README.md here. Not what the scenarios ship.
description: >
  The servo-drive plant's targets, with margin and without dry friction: the paper pipe, PVC 9 mm and the drives' velocity
  gain at +50 % at 0 / 0.5 / 1 m/s, PVC 6 mm at 0.5 m/s; sensor force within +-1 N of 10 N for
  good within 4 s of the touch, peak <= 23.9 N, at most 2 contact losses, steady RMS error
  <= 0.5 N at 0 m/s on the paper pipe (1 N elsewhere).
scenario: ../paper/point_inspection.yaml
variant: proposed_flow0.0
# trial 133's gains that stay (best_robust/adm.yaml, pos.yaml); its Md_z is searched here
sets: [adm.beta=58635.6,
       "pos.T1=[12.5619, 12.5619, 12.5619, 1.05742, 1.05742, 1.05742]",
       "pos.T2=[26.6254, 26.6254, 26.6254, 2.64092, 2.64092, 2.64092]", pos.k=1.50202]
parameters:
  adm.Kp: {low: 10.0, high: 300.0, log: true}
  adm.Kv: {low: 1.0, high: 60.0, log: true}
  Bd_z: {low: 50000.0, high: 2000000.0, log: true, targets: ["adm.Bd[3]"]}
  adm.tau_f: {low: 0.002, high: 0.08, log: true}
  Md_z: {low: 3000.0, high: 80000.0, log: true, targets: ["adm.Md[3]"]}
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
trials: 60
start_from_scenario: true
seed: 17
pm_limit: null
keep_best: best_filter/
