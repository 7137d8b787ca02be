name: hil_point_inspection
description: >
  Hardware in the loop: the paper's point inspection (scenarios/paper/point_inspection.yaml) with
  the plant behind a DCP 1.0 link, hil_plant in place of plant (the one line that differs, with
  the calibration file's path); run it with `cosim hil run scenarios/hil/point_inspection.yaml`,
  which serves plant.fmu with the emulator (or --endpoint HOST:PORT for a real slave).
  Paper Sec. V-D, Figs. 12-13: approach the top of a 40 cm pipe (stainless steel, 2.8 mm wall,
  contact stiffness 5.8e4 N/m), make contact and track a 10 N pressing force along z of {B}.
  Traditional admittance (eq. 3) against the proposed variable admittance with adaptive feedback
  (eqs. 21-24), both with the CTC-USDE-ST inner loop (eq. 20), at current speeds of 0.0, 0.5 and
  1.0 m/s along -y of {B} (turbulence as in tracking.yaml). Every block runs at a 1 ms
  communication step, the flow at 10 ms.
  Deviations from the paper's numbers (why: docs/paper/contact.md):
  (1) admittance Md, Bd, Kd of the translational axes read per millimetre (x1000: 1e4 kg,
  4e5 N.s/m, 1e6 N/m), the same for both laws; with them read as SI the proposed law's force loop
  is unstable against this pipe (crossover ~ k Kv / Md = 6e3 rad/s, far above the inner loop).
  Rotational Md, Bd, Kd and Kp = 120, Kv = 10 s are the paper's; beta = 4e4 s/m (paper: none;
  the admittance's default 40 s/m read per millimetre, lambda = Bd_z at 10 N).
  (2) inner loop T1 = (40, 40, 40, 3, 3, 3), T2 = (48, 48, 48, 6, 6, 6), k = 0.1 s (paper:
  T1 = (2, 2, 2, 1, 1, 1), T2 = (6, 6, 6, 2, 2, 2), k = 0.05 s): with the paper's torque-level
  ST gains the joints' dry friction leaves a stick-slip limit cycle of ~0.4 mm at the tip, i.e.
  +-20 N on this pipe. eta = 8 is the paper's.
  (3) task: X_d ends 0.5 mm inside the pipe (a surface-position error of the plan, the same for
  both laws) and F_d ramps over the last second of the contact move, so the force law is active
  when the probe touches.
  Known disagreement: at 1.0 m/s the proposed law holds the force within +-1 N 99.6 % of the
  time after 2 s of contact (RMS error 0.3 N) but brief excursions to about 1.3 N, from the
  turbulent drag on the whole arm moving the tip by micrometres against a 5.8e4 N/m pipe, push
  the +-1 N settling time past 5 s; without turbulence the same run settles in 0.8 s.
stop_time: 14.0
step: 0.001
components:
  task:
    fmu: task
    parameters: {mode: 0, F_d: 10.0, t_start: 0.5, T_approach: 2.0, T_contact: 3.0, T_Fd: 1.0,
                 Fd_delay: -1.0, depth: 0.0005}
  adm:
    fmu: admittance
    parameters: {mode: 1, Md: [10000.0, 10000.0, 10000.0, 1.0, 1.0, 1.0],
                 Bd: [400000.0, 400000.0, 400000.0, 40.0, 40.0, 40.0],
                 Kd: [1000000.0, 1000000.0, 1000000.0, 100.0, 100.0, 100.0],
                 Kp: 120.0, Kv: 10.0, beta: 40000.0}
  ik:
    fmu: ik
  pos:
    fmu: position_controller
    parameters: {mode: 2, mass_error_pct: 10.0, hydro_error_pct: 30.0, eta: 8.0, k: 0.1,
                 T1: [40.0, 40.0, 40.0, 3.0, 3.0, 3.0], T2: [48.0, 48.0, 48.0, 6.0, 6.0, 6.0]}
  est:
    fmu: ft_estimator
    parameters_file: ../paper/calibration/gamma_flow0.0.yaml
  plant:
    fmu: hil_plant
    parameters: {pipe_material: 2, physics_dt: 0.001, n_substeps: 1}
  flow:
    fmu: flow
    step: 0.01
    parameters: {mean_speed: 0.0, direction_B: [0.0, -1.0, 0.0], ramp_time: 1.0,
                 turbulence_intensity: 0.0, turbulence_time_constant: 0.5, seed: 7}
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
  proposed_flow0.5: {adm.mode: 1, flow.mean_speed: 0.5, flow.turbulence_intensity: 0.025}
  proposed_flow1.0: {adm.mode: 1, flow.mean_speed: 1.0, flow.turbulence_intensity: 0.05}
