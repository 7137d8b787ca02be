name: path_inspection
description: >
  Paper Sec. V-D, Figs. 14-15: continuous path inspection on the 40 cm pipe (stainless steel,
  2.8 mm wall): contact on the top line as in point_inspection.yaml, hold 5 s at 10 N, then three
  segments on the surface with two changes of direction (10 cm along the pipe axis +y, 5 cm
  around the circumference, 15 cm back along -y; 5, 5 and 7.5 s: segments 10.5-15.5, 15.5-20.5,
  20.5-28.0 s) with the proposed variable admittance on z of {B} (eq. 3 on the other axes) and
  the CTC-USDE-ST inner loop (explicit as printed; implicit in the *_implicit variants), at
  0.0, 0.5 and 1.0 m/s along -y of {B}. Gains as point_inspection.yaml (paper_gains_*: the
  printed ones in SI). X_d follows straight chords between waypoints on the surface; on the
  circumferential segment the chord runs up to 1.6 mm inside the pipe, so X_d is not the tip's
  path there (path_rmse_mm includes that chord error). Force errors are those of f_z of the pipe
  on the probe, true and as a 200 Hz sensor reports it; contact losses are counted at 1 ms.
stop_time: 29.0
step: 0.001
components:
  task:
    fmu: task
    parameters: {inspection: path, F_d: 10.0, t_start: 0.5, T_approach: 2.0, T_contact: 3.0, T_Fd: 1.0,
                 Fd_delay: -1.0, depth: 0.0, T_dwell: 5.0}
  adm:
    fmu: admittance
    # the force axis (z) and the inner loop's gains from the tuning on this plant over the
    # point and the path inspection together (scenarios/tuning/point_path_gains.tune.yaml,
    # trial 96, rounded; point_inspection.yaml keeps those tuned on the point alone); x, y and
    # the rotations keep the paper's values read per millimetre (docs/paper/contact.md)
    parameters: {law: variable, Md: [10000.0, 10000.0, 21400.0, 1.0, 1.0, 1.0],
                 Bd: [400000.0, 400000.0, 191000.0, 40.0, 40.0, 40.0],
                 Kd: [1000000.0, 1000000.0, 1000000.0, 100.0, 100.0, 100.0],
                 Kp: 27.6, Kv: 21.9, beta: 14700.0}
  ik:
    fmu: ik
  pos:
    fmu: position_controller
    # implicit super-twisting, as point_inspection.yaml (the printed law: *_explicit_*)
    parameters: {control_law: ctc_usde_st_implicit, mass_error_pct: 10.0, hydro_error_pct: 30.0, eta: 8.0, k: 2.94,
                 T1: [16.1, 16.1, 16.1, 0.355, 0.355, 0.355], T2: [4.52, 4.52, 4.52, 0.581, 0.581, 0.581]}
  est:
    fmu: ft_estimator
    parameters_file: calibration/gamma_flow0.0.yaml
  plant:
    fmu: plant
    # the realistic plant: every realism term on (fmus/plant/README.md, "The realistic preset")
    parameters: {preset: realistic, drive_mode: velocity, brake: false, pipe_material: steel_2_8mm, pipe_wall_thickness: 0.00284, physics_dt: 0.001, n_substeps: 1}
  flow:
    fmu: flow
    step: 0.01
    parameters: {mean_speed: 0.0, direction_B: [0.0, -1.0, 0.0], ramp_time: 1.0,
                 turbulence_intensity: 0.0, turbulence_time_constant: 0.5,
                 integral_length_scale: 0.0, seed: 7}
  gauge:
    fmu: gauge
    parameters: {sound_velocity: 5740.0, measurement_interval: 3.0}
connections:
  - task.p_d_B -> adm.p_d_B
  - task.R_d_B -> adm.R_d_B
  - task.v_d_B -> adm.v_d_B
  - task.a_d_B -> adm.a_d_B
  - task.F_d_B -> adm.F_d_B
  - est.F_ext_B -> adm.F_ext_B
  - plant.p_ee_B -> adm.p_ee_B
  - plant.v_ee_B -> adm.v_ee_B
  - adm.p_c_B -> ik.p_c_B
  - adm.R_c_B -> ik.R_c_B
  - adm.v_c_B -> ik.v_c_B
  - adm.a_c_B -> ik.a_c_B
  - plant.q -> ik.q
  - ik.q_c -> pos.q_c
  - ik.qd_c -> pos.qd_c
  - ik.qdd_c -> pos.qdd_c
  - plant.q -> pos.q
  - plant.qd -> pos.qd
  - est.F_ext_B -> pos.F_ext_B
  - pos.tau -> plant.tau
  # the drives in CSV mode (plant.drive_mode velocity): the law's torque as their torque
  # offset beside the IK's joint rates as velocity reference (fmus/plant/README.md, "Servo drives")
  - ik.qd_c -> plant.qd_ref
  - ik.q_c -> plant.q_ref
  - flow.v_current_B -> plant.v_current_B
  - flow.v_turbulence_B -> plant.v_turbulence_B
  - flow.turbulence_std -> plant.turbulence_std
  - flow.turbulence_correlation_time -> plant.turbulence_correlation_time
  - flow.turbulence_length_scale -> plant.turbulence_length_scale
  - plant.ft_raw_S -> est.ft_raw_S
  - plant.q -> est.q
  - plant.contact_normal_force -> gauge.contact_normal_force
  - plant.probe_tilt -> gauge.probe_tilt
  - plant.in_contact -> gauge.in_contact
  - plant.echo_time -> gauge.echo_time
  - plant.echo_amplitude -> gauge.echo_amplitude
record:
  interval: 0.001
  variables: [plant.contact_normal_force, plant.in_contact, plant.F_contact_B, est.F_ext_B, plant.q,
              task.F_d_B, task.p_d_B, plant.p_ee_B, plant.v_ee_B, adm.p_c_B, adm.lambda,
              adm.delta_F, adm.retract, task.phase, task.segment, gauge.thickness_mm, gauge.new_reading,
              flow.v_current_B]
metrics:
  # f_z of the pipe on the probe (the tracked component, Fig. 15) against 10 N, per segment
  # [seg1, seg2, seg3]: true, and as a 200 Hz F/T sensor (50 Hz anti-aliasing) reports it
  force_rms_error_true_N: {type: rms_error, signal: "plant.F_contact_B[3]", reference: 10.0,
                           windows: [[10.5, 15.5], [15.5, 20.5], [20.5, 28.0]]}
  force_rms_error_sensor200Hz_N: {type: rms_error, signal: "plant.F_contact_B[3]",
                                  reference: 10.0, sensor_rate_hz: 200.0,
                                  windows: [[10.5, 15.5], [15.5, 20.5], [20.5, 28.0]]}
  # the largest f_z per segment (the paper: about 20 N in segment 2, 22 N at the start of
  # segment 3) and when f_z is back within 10 +- 1 N for good after segment 3 starts (s)
  force_max_sensor200Hz_N: {type: max, signal: "plant.F_contact_B[3]", sensor_rate_hz: 200.0,
                            windows: [[10.5, 15.5], [15.5, 20.5], [20.5, 28.0]]}
  seg3_settle_sensor200Hz_s: {type: settle_time, signal: "plant.F_contact_B[3]", target: 10.0,
                              band: 1.0, from: 20.5, to: 28.0, sensor_rate_hz: 200.0}
  peak_force_true_N: {type: max_abs, signal: plant.contact_normal_force}
  peak_force_sensor200Hz_N: {type: max_abs, signal: plant.contact_normal_force,
                             sensor_rate_hz: 200.0}
  path_rmse_mm: {type: rmse_vector, signals: ["plant.p_ee_B[1]", "plant.p_ee_B[2]", "plant.p_ee_B[3]"],
                 references: ["task.p_d_B[1]", "task.p_d_B[2]", "task.p_d_B[3]"],
                 from: 10.5, to: 28.0, scale: 1000.0,
                 description: "RMS distance of the tip from the planned path, mm (target <= 1)"}
  contact_losses: {type: falls, signal: plant.in_contact,  # at 1 ms
                   description: "times the probe left the pipe after the first touch, at 1 ms"}
  # the losses an operator sees: the 200 Hz sensor's normal force falling to 1 N (a tenth of
  # F_d; assumed) or below; dips of a few ms, which the 1 ms count above takes in, it smooths away
  contact_losses_sensor200Hz: {type: falls, signal: plant.contact_normal_force, threshold: 1.0,
                               sensor_rate_hz: 200.0,
                               description: "times the 200 Hz sensor's force fell to 1 N or below"}
# what each variant should give (Sec. V-D, Figs. 14-15; docs/paper/contact.md); `cosim run`
# prints a verdict line per variant
expect:
  - {variants: ["proposed*"], check: contact_losses <= 10 and contact_losses_sensor200Hz <= 10,
     paper: "contact kept along the whole path",
     known: "with realism_spring_damper_contact=false, dips of 1-2 ms while sliding (8-29 at 1 ms): the contact took in the arm's free acceleration"}
  - {variants: ["proposed*"], check: path_rmse_mm <= 1.0, paper: "the path followed within 1 mm"}
  - {variants: ["paper_gains_*"], check: contact_losses <= 10,
     known: "with the paper's gains in SI the force loop is unstable against the pipe"}
variants:
  proposed_flow0.0: {adm.law: variable, flow.mean_speed: 0.0}
  proposed_flow0.5: {adm.law: variable, flow.mean_speed: 0.5, flow.turbulence_intensity: 0.025, flow.integral_length_scale: 0.25}
  proposed_flow1.0: {adm.law: variable, flow.mean_speed: 1.0, flow.turbulence_intensity: 0.05, flow.integral_length_scale: 0.5}
  proposed_explicit_flow0.0: {adm.law: variable, flow.mean_speed: 0.0,
                              pos.control_law: ctc_usde_st}
  proposed_explicit_flow1.0: {adm.law: variable, flow.mean_speed: 1.0,
                              flow.turbulence_intensity: 0.05, flow.integral_length_scale: 0.5,
                              pos.control_law: ctc_usde_st}
  # the paper's printed gains in SI (as point_inspection.yaml's paper_gains_*)
  paper_gains_proposed_flow0.0:
    adm.law: variable
    flow.mean_speed: 0.0
    adm.Md: [10.0, 10.0, 10.0, 1.0, 1.0, 1.0]
    adm.Bd: [400.0, 400.0, 400.0, 40.0, 40.0, 40.0]
    adm.Kd: [1000.0, 1000.0, 1000.0, 100.0, 100.0, 100.0]
    adm.beta: 40.0
    adm.Kp: 120.0
    adm.Kv: 10.0
    pos.T1: [2.0, 2.0, 2.0, 1.0, 1.0, 1.0]
    pos.T2: [6.0, 6.0, 6.0, 2.0, 2.0, 2.0]
    pos.k: 0.05
    pos.control_law: ctc_usde_st
