name: tracking
description: >
  Paper Sec. V-C, Fig. 10, Table I: the tool tip tracks a minimum-jerk Cartesian trajectory in
  free space (pipe contact disabled) through five waypoints (a closed 3-D loop of 5-15 cm legs),
  under a current along -y of {B} of 0.0 / 0.5 / 1.0 m/s (5 % Gauss-Markov turbulence, 1 s
  ramp), with the position controllers CTC (eq. 2), CTC-USDE and CTC-USDE-ST (eq. 20, explicit
  as printed, and its implicit discretisation: ctc_usde_st_implicit_*). Chain task -> ik -> pos
  -> plant (no admittance in free space: X_c = X_d). Every controller uses the same deliberately
  wrong nominal model (10 % mass, 30 % hydrodynamic error). CTC and CTC-USDE share one PID with
  the integral action a joint servo has (Kp_joint 192, Kv_joint 24, Ki_joint 512: a triple pole
  at -8 rad/s, the rate eta gives the sliding surface); CTC-USDE-ST uses eta 8, k 0.05 s (the
  paper's) and T1, T2 at 3x the paper's; paper_gains_ctc_usde_st_* uses the printed T1, T2.
  rmse_mm is the tool-tip position RMSE against X_d over the motion
  (docs/paper/free_and_gauge.md).
stop_time: 16.0
step: 0.001
components:
  task:
    fmu: task
    parameters:
      inspection: path
      follow_pipe: 0   # free space: straight legs, orientation held
      F_d: 0.0
      t_start: 0.5
      T_approach: 2.0
      d_standoff: 0.0
      T_contact: 0.5
      T_dwell: 0.5
      n_wp: 5
      p_wp: [0.60, 0.00, -0.05,
             0.60, 0.10, -0.05,
             0.68, 0.10, 0.00,
             0.68, -0.05, 0.00,
             0.60, 0.00, -0.05,
             0.60, 0.00, -0.05,   # unused (n_wp = 5)
             0.60, 0.00, -0.05,
             0.60, 0.00, -0.05]
      T_wp: [3.0, 3.0, 3.0, 3.0, 1.0, 1.0, 1.0]
  ik:
    fmu: ik
  pos:
    fmu: position_controller
    # the PID (CTC and CTC-USDE) and eta (CTC-USDE-ST) both put the error dynamics at 8 rad/s;
    # k = 0.05 s and eta = 8 are the paper's; T1, T2 are 3x the paper's (see the notes)
    parameters: {control_law: ctc_usde_st, mass_error_pct: 10.0, hydro_error_pct: 30.0,
                 Kp_joint: 192.0, Kv_joint: 24.0, Ki_joint: 512.0, eta: 8.0, k: 0.05,
                 T1: [6.0, 6.0, 6.0, 3.0, 3.0, 3.0], T2: [18.0, 18.0, 18.0, 6.0, 6.0, 6.0]}
  est:
    fmu: ft_estimator
    parameters_file: calibration/gamma_flow0.0.yaml
  plant:
    fmu: plant
    # the realistic plant: every realism term on (fmus/plant/README.md, "The realistic preset")
    parameters: {preset: realistic, drive_mode: velocity, brake: false, pipe_enabled: 0, physics_dt: 0.001, n_substeps: 1}
  flow:
    fmu: flow
    step: 0.01
    parameters: {mean_speed: 0.0, direction_B: [0.0, -1.0, 0.0], ramp_time: 1.0,
                 turbulence_intensity: 0.0, turbulence_time_constant: 0.5,
                 integral_length_scale: 0.0, seed: 7}
connections:
  - task.p_d_B -> ik.p_c_B
  - task.R_d_B -> ik.R_c_B
  - task.v_d_B -> ik.v_c_B
  - task.a_d_B -> ik.a_c_B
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
record:
  interval: 0.005
  variables: [task.p_d_B, plant.p_ee_B, plant.q, ik.q_c, pos.tau, pos.tau_dist_hat, pos.e,
              task.phase, task.segment, flow.v_current_B]
metrics:
  rmse_mm:
    type: rmse_vector
    signals: ["plant.p_ee_B[1]", "plant.p_ee_B[2]", "plant.p_ee_B[3]"]
    references: ["task.p_d_B[1]", "task.p_d_B[2]", "task.p_d_B[3]"]
    from: 0.5
    to: 15.5
    scale: 1000.0
  rmse_axis_mm:  # [x, y, z] of the tool-tip position error, mm
    type: rmse_axes
    signals: ["plant.p_ee_B[1]", "plant.p_ee_B[2]", "plant.p_ee_B[3]"]
    references: ["task.p_d_B[1]", "task.p_d_B[2]", "task.p_d_B[3]"]
    from: 0.5
    to: 15.5
    scale: 1000.0
variants:
  # paper_gains_*: T1, T2 as printed (Sec. V-C)
  ctc_flow0.0: {pos.control_law: ctc, flow.mean_speed: 0.0, flow.turbulence_intensity: 0.0}
  ctc_usde_flow0.0: {pos.control_law: ctc_usde, flow.mean_speed: 0.0, flow.turbulence_intensity: 0.0}
  ctc_usde_st_flow0.0: {pos.control_law: ctc_usde_st, flow.mean_speed: 0.0, flow.turbulence_intensity: 0.0}
  ctc_usde_st_implicit_flow0.0: {pos.control_law: ctc_usde_st_implicit, flow.mean_speed: 0.0, flow.turbulence_intensity: 0.0}
  paper_gains_ctc_usde_st_flow0.0: {pos.control_law: ctc_usde_st, flow.mean_speed: 0.0,
                                 flow.turbulence_intensity: 0.0,
                                 pos.T1: [2.0, 2.0, 2.0, 1.0, 1.0, 1.0],
                                 pos.T2: [6.0, 6.0, 6.0, 2.0, 2.0, 2.0]}
  ctc_flow0.5: {pos.control_law: ctc, flow.mean_speed: 0.5, flow.turbulence_intensity: 0.025, flow.integral_length_scale: 0.25}
  ctc_usde_flow0.5: {pos.control_law: ctc_usde, flow.mean_speed: 0.5, flow.turbulence_intensity: 0.025, flow.integral_length_scale: 0.25}
  ctc_usde_st_flow0.5: {pos.control_law: ctc_usde_st, flow.mean_speed: 0.5, flow.turbulence_intensity: 0.025, flow.integral_length_scale: 0.25}
  ctc_usde_st_implicit_flow0.5: {pos.control_law: ctc_usde_st_implicit, flow.mean_speed: 0.5, flow.turbulence_intensity: 0.025, flow.integral_length_scale: 0.25}
  paper_gains_ctc_usde_st_flow0.5: {pos.control_law: ctc_usde_st, flow.mean_speed: 0.5,
                                 flow.turbulence_intensity: 0.025, flow.integral_length_scale: 0.25,
                                 pos.T1: [2.0, 2.0, 2.0, 1.0, 1.0, 1.0],
                                 pos.T2: [6.0, 6.0, 6.0, 2.0, 2.0, 2.0]}
  ctc_flow1.0: {pos.control_law: ctc, flow.mean_speed: 1.0, flow.turbulence_intensity: 0.05, flow.integral_length_scale: 0.5}
  ctc_usde_flow1.0: {pos.control_law: ctc_usde, flow.mean_speed: 1.0, flow.turbulence_intensity: 0.05, flow.integral_length_scale: 0.5}
  ctc_usde_st_flow1.0: {pos.control_law: ctc_usde_st, flow.mean_speed: 1.0, flow.turbulence_intensity: 0.05, flow.integral_length_scale: 0.5}
  ctc_usde_st_implicit_flow1.0: {pos.control_law: ctc_usde_st_implicit, flow.mean_speed: 1.0, flow.turbulence_intensity: 0.05, flow.integral_length_scale: 0.5}
  paper_gains_ctc_usde_st_flow1.0: {pos.control_law: ctc_usde_st, flow.mean_speed: 1.0,
                                 flow.turbulence_intensity: 0.05, flow.integral_length_scale: 0.5,
                                 pos.T1: [2.0, 2.0, 2.0, 1.0, 1.0, 1.0],
                                 pos.T2: [6.0, 6.0, 6.0, 2.0, 2.0, 2.0]}
