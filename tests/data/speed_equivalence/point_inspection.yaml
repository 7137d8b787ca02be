# A frozen copy of scenarios/paper/point_inspection.yaml (commit c81a17c) for
# tests/test_speed_equivalence.py: the speed work (docs/speed.md) compares its runs with the
# ones the code before it made, so this file must not follow later edits of the paper
# scenario. The record list adds the signals between the blocks (pos.tau, ik.q_c, plant.q,
# plant.qd, plant.ft_raw_S, adm.a_c_B) so that a difference shows where it starts.
name: point_inspection
description: >
  Paper Sec. V-D, Figs. 12-13: approach the top of a 40 cm pipe (stainless steel, 2.8 mm wall),
  make contact and press with 10 N along z of {B}. Traditional admittance (eq. 3) against the
  proposed variable admittance with adaptive feedback (eqs. 21-24), on the CTC-USDE-ST inner loop
  (eq. 20; the printed explicit super-twisting, and its implicit discretisation in the
  *_implicit variants), at current speeds of 0.0, 0.5 and 1.0 m/s along -y of {B} (5 %
  turbulence). X_d ends on the pipe surface for both laws (task depth 0); the report sweeps a
  surface-planning error (depth) separately. Every block runs at 1 ms, the flow at 10 ms; the
  recording is at 1 ms, and the contact metrics are given twice: on the true contact force
  (*_true_*) and on that force as a 200 Hz F/T sensor with a 50 Hz anti-aliasing filter would
  report it (*_sensor200Hz_*). Contact losses are counted at 1 ms.
  Gains: the paper's printed values in SI are the paper_gains_* variants. The other variants
  read the translational Md, Bd, Kd per millimetre (x1000: 1e4 kg, 4e5 N.s/m, 1e6 N/m; beta =
  4e4 s/m, the paper gives none) and raise the inner loop's ST gains (T1 = 40, 40, 40, 3, 3, 3;
  T2 = 48, 48, 48, 6, 6, 6; k = 0.1 s); why, and what the loop analysis says: docs/paper/contact.md.
  F_d ramps over the last second of the contact move, so the force law is active at the touch.
stop_time: 14.0
step: 0.001
components:
  task:
    fmu: task
    parameters: {inspection: point, F_d: 10.0, t_start: 0.5, T_approach: 2.0, T_contact: 3.0, T_Fd: 1.0,
                 Fd_delay: -1.0, depth: 0.0}
  adm:
    fmu: admittance
    # (m_tool_T 0: the safety retraction on the estimate alone, as it was; the servo-drive
    # work added the tool's inertial force to it)
    parameters: {m_tool_T: 0.0, law: variable, Md: [10000.0, 10000.0, 10000.0, 1.0, 1.0, 1.0],
                 Bd: [400000.0, 400000.0, 400000.0, 40.0, 40.0, 40.0],
                 Kd: [1000000.0, 1000000.0, 1000000.0, 100.0, 100.0, 100.0],
                 Kp: 120.0, Kv: 10.0, beta: 40000.0}
  ik:
    fmu: ik
  pos:
    fmu: position_controller
    parameters: {control_law: ctc_usde_st, mass_error_pct: 10.0, hydro_error_pct: 30.0, eta: 8.0, k: 0.1,
                 T1: [40.0, 40.0, 40.0, 3.0, 3.0, 3.0], T2: [48.0, 48.0, 48.0, 6.0, 6.0, 6.0]}
  est:
    fmu: ft_estimator
    parameters_file: calibration/gamma_flow0.0.yaml
  plant:
    fmu: plant
    # The realistic plant preset (sensing, actuation, friction, contact, flow) is selected here
    # once the plant FMU provides it; until then this is the ideal plant.
    # (qd_ref, q_ref: inputs the plant got later, for its servo drives; these presets ignore them)
    parameters: {brake: false, qd_ref: 0.0, q_ref: 0.0, pipe_material: steel_2_8mm, pipe_wall_thickness: 0.00284, physics_dt: 0.001, n_substeps: 1}
  flow:
    fmu: flow
    step: 0.01
    parameters: {mean_speed: 0.0, direction_B: [0.0, -1.0, 0.0], ramp_time: 1.0,
                 turbulence_intensity: 0.0, turbulence_time_constant: 0.5, seed: 7}
  gauge:
    fmu: gauge
    parameters: {sound_velocity: 5740.0, measurement_interval: 1.0}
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
  variables: [plant.contact_normal_force, plant.in_contact, plant.F_contact_B, est.F_ext_B,
              task.F_d_B, task.p_d_B, plant.p_ee_B, plant.v_ee_B, adm.p_c_B, adm.lambda,
              adm.delta_F, adm.retract, task.phase, gauge.thickness_mm, gauge.new_reading,
              flow.v_current_B, pos.tau, ik.q_c, ik.qdd_c, plant.q, plant.qd,
              plant.ft_raw_S, adm.a_c_B]
metrics:
  # the normal force of the pipe on the probe, as it is (true) and as a 200 Hz F/T sensor
  # behind a 50 Hz anti-aliasing low-pass reports it
  peak_force_true_N: {type: max_abs, signal: plant.contact_normal_force}
  peak_force_sensor200Hz_N: {type: max_abs, signal: plant.contact_normal_force,
                             sensor_rate_hz: 200.0}
  settle_time_true_s: {type: contact_settle_time, signal: plant.contact_normal_force,
                       contact: plant.in_contact, target: 10.0, band: 1.0}
  settle_time_sensor200Hz_s: {type: contact_settle_time, signal: plant.contact_normal_force,
                              contact: plant.in_contact, target: 10.0, band: 1.0,
                              sensor_rate_hz: 200.0}
  steady_error_true_N: {type: rms_error, signal: plant.contact_normal_force, reference: 10.0,
                        last: 2.0}
  steady_error_sensor200Hz_N: {type: rms_error, signal: plant.contact_normal_force,
                               reference: 10.0, last: 2.0, sensor_rate_hz: 200.0}
  contact_losses: {type: falls, signal: plant.in_contact}  # at 1 ms
variants:
  traditional_flow0.0: {adm.law: traditional, flow.mean_speed: 0.0}
  proposed_flow0.0: {adm.law: variable, flow.mean_speed: 0.0}
  proposed_flow0.5: {adm.law: variable, flow.mean_speed: 0.5, flow.turbulence_intensity: 0.025}
  proposed_flow1.0: {adm.law: variable, flow.mean_speed: 1.0, flow.turbulence_intensity: 0.05}
  # the same gains, super-twisting discretised by implicit Euler
  traditional_implicit_flow0.0: {adm.law: traditional, flow.mean_speed: 0.0,
                                 pos.control_law: ctc_usde_st_implicit}
  proposed_implicit_flow0.0: {adm.law: variable, flow.mean_speed: 0.0,
                              pos.control_law: ctc_usde_st_implicit}
  proposed_implicit_flow0.5: {adm.law: variable, flow.mean_speed: 0.5,
                              flow.turbulence_intensity: 0.025,
                              pos.control_law: ctc_usde_st_implicit}
  proposed_implicit_flow1.0: {adm.law: variable, flow.mean_speed: 1.0,
                              flow.turbulence_intensity: 0.05,
                              pos.control_law: ctc_usde_st_implicit}
  # the paper's printed gains, in SI: Md, Bd, Kd, Kp, Kv of Sec. V-D, beta = 40 s/m (the
  # admittance's default: lambda = Bd_z at 10 N; the paper gives none), T1, T2, k of Sec. V-C
  paper_gains_traditional_flow0.0:
    adm.law: traditional
    flow.mean_speed: 0.0
    adm.Md: [10.0, 10.0, 10.0, 1.0, 1.0, 1.0]
    adm.Bd: [400.0, 400.0, 400.0, 40.0, 40.0, 40.0]
    adm.Kd: [1000.0, 1000.0, 1000.0, 100.0, 100.0, 100.0]
    adm.beta: 40.0
    pos.T1: [2.0, 2.0, 2.0, 1.0, 1.0, 1.0]
    pos.T2: [6.0, 6.0, 6.0, 2.0, 2.0, 2.0]
    pos.k: 0.05
  paper_gains_proposed_flow0.0:
    adm.law: variable
    flow.mean_speed: 0.0
    adm.Md: [10.0, 10.0, 10.0, 1.0, 1.0, 1.0]
    adm.Bd: [400.0, 400.0, 400.0, 40.0, 40.0, 40.0]
    adm.Kd: [1000.0, 1000.0, 1000.0, 100.0, 100.0, 100.0]
    adm.beta: 40.0
    pos.T1: [2.0, 2.0, 2.0, 1.0, 1.0, 1.0]
    pos.T2: [6.0, 6.0, 6.0, 2.0, 2.0, 2.0]
    pos.k: 0.05
  paper_gains_proposed_flow0.5:
    adm.law: variable
    flow.mean_speed: 0.5
    flow.turbulence_intensity: 0.025
    adm.Md: [10.0, 10.0, 10.0, 1.0, 1.0, 1.0]
    adm.Bd: [400.0, 400.0, 400.0, 40.0, 40.0, 40.0]
    adm.Kd: [1000.0, 1000.0, 1000.0, 100.0, 100.0, 100.0]
    adm.beta: 40.0
    pos.T1: [2.0, 2.0, 2.0, 1.0, 1.0, 1.0]
    pos.T2: [6.0, 6.0, 6.0, 2.0, 2.0, 2.0]
    pos.k: 0.05
  paper_gains_proposed_flow1.0:
    adm.law: variable
    flow.mean_speed: 1.0
    flow.turbulence_intensity: 0.05
    adm.Md: [10.0, 10.0, 10.0, 1.0, 1.0, 1.0]
    adm.Bd: [400.0, 400.0, 400.0, 40.0, 40.0, 40.0]
    adm.Kd: [1000.0, 1000.0, 1000.0, 100.0, 100.0, 100.0]
    adm.beta: 40.0
    pos.T1: [2.0, 2.0, 2.0, 1.0, 1.0, 1.0]
    pos.T2: [6.0, 6.0, 6.0, 2.0, 2.0, 2.0]
    pos.k: 0.05
