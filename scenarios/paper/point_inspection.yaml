name: point_inspection
description: >
  Paper Sec. V-D, Figs. 12-13: approach the top of a 40 cm pipe (stainless steel, 2.8 mm wall),
  make contact and track a 10 N pressing force along z of {B}. Traditional admittance (eq. 3)
  against the proposed variable admittance with adaptive feedback (eqs. 21-24), with the
  CTC-USDE-ST inner loop (eq. 20), at current speeds of 0.0, 0.5 and 1.0 m/s along -y of {B}.
  Every block runs at a 1 ms communication step, the flow at 10 ms.
stop_time: 14.0
step: 0.001
components:
  task:
    fmu: task
    parameters: {mode: 0, F_d: 10.0, t_start: 0.5, T_approach: 2.0, T_contact: 3.0, T_Fd: 1.0}
  adm:
    fmu: admittance
    parameters: {mode: 1}
  ik:
    fmu: ik
  pos:
    fmu: position_controller
    parameters: {mode: 2, mass_error_pct: 10.0, hydro_error_pct: 30.0}
  est:
    fmu: ft_estimator
    parameters_file: calibration/gamma_flow0.0.yaml
  plant:
    fmu: plant
    parameters: {pipe_material: 2, physics_dt: 0.001, n_substeps: 1}
  flow:
    fmu: flow
    step: 0.01
    parameters: {mean_speed: 0.0, direction_B: [0.0, -1.0, 0.0], ramp_time: 1.0,
                 turbulence_intensity: 0.0, seed: 7}
  gauge:
    fmu: gauge
    parameters: {sound_velocity: 5740.0, wall_thickness_mm: 2.84, measurement_interval: 1.0}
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
  - plant.ft_raw_S -> est.ft_raw_S
  - plant.q -> est.q
  - plant.contact_force_n -> gauge.contact_force_n
  - plant.probe_tilt -> gauge.probe_tilt
  - plant.in_contact -> gauge.in_contact
record:
  interval: 0.005
  variables: [plant.contact_force_n, plant.in_contact, plant.F_contact_B, est.F_ext_B,
              task.F_d_B, task.p_d_B, plant.p_ee_B, plant.v_ee_B, adm.p_c_B, adm.lambda,
              adm.delta_F, adm.retract, task.phase, gauge.thickness_mm, gauge.new_reading,
              flow.v_current_B]
metrics:
  peak_force_N: {type: max_abs, signal: plant.contact_force_n}
  settle_time_s: {type: contact_settle_time, signal: plant.contact_force_n,
                  contact: plant.in_contact, target: 10.0, band: 1.0}
  steady_error_N: {type: rms_error, signal: plant.contact_force_n, reference: 10.0, last: 2.0}
  contact_losses: {type: falls, signal: plant.in_contact}
variants:
  traditional_flow0.0: {adm.mode: 0, flow.mean_speed: 0.0}
  proposed_flow0.0: {adm.mode: 1, flow.mean_speed: 0.0}
  proposed_flow0.5: {adm.mode: 1, flow.mean_speed: 0.5}
  proposed_flow1.0: {adm.mode: 1, flow.mean_speed: 1.0}
