name: force_estimation
description: >
  Paper Sec. V-B, Figs. 7-9: the arm is held still by the position controller (CTC-USDE-ST, a
  fixed joint reference) in a current along -y of {B} (the tank's current in every paper
  scenario here), in two postures that put the flow along -z of {S} (minus_z: j4 = j5 = pi/2,
  probe pointing along +y_B, z_S = +y_B) and along +x of {S} (plus_x: the home pose with
  j6 = -pi/2, probe down, x_S = -y_B). Mean speeds 0.0 / 0.5 / 1.0 m/s with 5 % turbulence
  (Gauss-Markov, sigma = 0.05 U on each axis of {B}, correlation time 0.5 s), 1 s ramp.
  est0 is the estimator with the 0.0 m/s calibration (Fig. 8: raw force after removing the
  still-water tool load and offsets); est is the paper's "designed estimation method" (Fig. 9):
  the calibration of eqs. 7-12 repeated under the same flow, with poses that turn the sensor
  about the flow axis, so that the flow load on the tool becomes part of the identified offsets
  (gamma files calibration/gamma_<posture>_flow<V>.yaml, copied into the variants below). At
  0.0 m/s both use calibration/gamma_flow0.0.yaml. Every calibration is held out from this
  evaluation: no calibration pose within 0.4 rad (per joint) of the evaluated posture, and flow
  and sensor-noise seeds other than the ones below. Metrics are the force along the flow
  direction, -F_ext_B[2] (N; drag positive; = -f_z^S in minus_z, +f_x^S in plus_x), from 3 s to
  the end; est_peak_N is the paper's "within +-X N". See docs/paper/free_and_gauge.md.
stop_time: 13.0
step: 0.001
components:
  pos:
    fmu: position_controller
    parameters: {control_law: ctc_usde_st, mass_error_pct: 10.0, hydro_error_pct: 30.0,
                 q_c: [0.0, 0.7678, 1.4274, 1.5707963, 1.5707963, 0.0], qd_c: 0.0, qdd_c: 0.0}
  est0:
    fmu: ft_estimator
    parameters_file: calibration/gamma_flow0.0.yaml
  est:
    fmu: ft_estimator
    parameters_file: calibration/gamma_flow0.0.yaml
  plant:
    fmu: plant
    # the realistic plant: every realism term on (fmus/plant/README.md, "The realistic preset")
    # the drives in CSV mode holding the pose (qd_ref 0; q_ref is read in CSP only)
    parameters: {preset: realistic, drive_mode: velocity, qd_ref: 0.0, q_ref: 0.0, brake: false,
                 pipe_enabled: 0, physics_dt: 0.001, n_substeps: 1, seed: 1,
                 q0: [0.0, 0.7678, 1.4274, 1.5707963, 1.5707963, 0.0]}
  flow:
    fmu: flow
    step: 0.01
    parameters: {mean_speed: 0.0, direction_B: [0.0, -1.0, 0.0], ramp_time: 1.0,
                 turbulence_intensity: 0.0, turbulence_time_constant: 0.5,
                 integral_length_scale: 0.0, seed: 11}
connections:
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
  - plant.ft_raw_S -> est0.ft_raw_S
  - plant.q -> est0.q
record:
  interval: 0.005
  variables: [plant.ft_raw_S, est.F_ext_B, est0.F_ext_B, flow.v_current_B, plant.q]
metrics:
  raw_bias_N: {type: mean, signal: "est0.F_ext_B[2]", scale: -1.0, from: 3.0}
  est_bias_N: {type: mean, signal: "est.F_ext_B[2]", scale: -1.0, from: 3.0}
  est_min_N: {type: max, signal: "est.F_ext_B[2]", scale: -1.0, from: 3.0}
  est_max_N: {type: min, signal: "est.F_ext_B[2]", scale: -1.0, from: 3.0}
  est_range_N: {type: half_range, signal: "est.F_ext_B[2]", from: 3.0}
  est_peak_N: {type: max_abs, signal: "est.F_ext_B[2]", from: 3.0}
variants:
  minus_z_flow0.0:
    flow.mean_speed: 0.0
    flow.turbulence_intensity: 0
  minus_z_flow0.5:
    flow.mean_speed: 0.5
    flow.turbulence_intensity: 0.025
    flow.integral_length_scale: 0.25
    # est.gamma = calibration/gamma_minus_z_flow0.5.yaml (made under this flow, held-out poses and seeds)
    est.gamma: [0.424202, 0.835865, -0.62002, 0.504987, 0.0570552, -0.0209989, 0.216609, 0.0288189, -0.024948, 0.0104092]
  minus_z_flow1.0:
    flow.mean_speed: 1.0
    flow.turbulence_intensity: 0.05
    flow.integral_length_scale: 0.5
    # est.gamma = calibration/gamma_minus_z_flow1.0.yaml (made under this flow, held-out poses and seeds)
    est.gamma: [0.424034, 0.836917, -0.618065, -2.66274, 0.0569947, -0.0207727, 0.216992, 0.0223803, -0.0374878, 0.0102618]
  plus_x_flow0.0:
    flow.mean_speed: 0.0
    flow.turbulence_intensity: 0
    plant.q0: [0.0, 0.7678, 1.4274, 0.0, 0.9463, -1.5707963]
    pos.q_c: [0.0, 0.7678, 1.4274, 0.0, 0.9463, -1.5707963]
  plus_x_flow0.5:
    flow.mean_speed: 0.5
    flow.turbulence_intensity: 0.025
    flow.integral_length_scale: 0.25
    plant.q0: [0.0, 0.7678, 1.4274, 0.0, 0.9463, -1.5707963]
    pos.q_c: [0.0, 0.7678, 1.4274, 0.0, 0.9463, -1.5707963]
    # est.gamma = calibration/gamma_plus_x_flow0.5.yaml (made under this flow, held-out poses and seeds)
    est.gamma: [0.427499, 1.59688, -0.608719, 1.55269, 0.0565078, -0.0216541, 0.217344, 0.0310068, 0.00647876, 0.00895966]
  plus_x_flow1.0:
    flow.mean_speed: 1.0
    flow.turbulence_intensity: 0.05
    flow.integral_length_scale: 0.5
    plant.q0: [0.0, 0.7678, 1.4274, 0.0, 0.9463, -1.5707963]
    pos.q_c: [0.0, 0.7678, 1.4274, 0.0, 0.9463, -1.5707963]
    # est.gamma = calibration/gamma_plus_x_flow1.0.yaml (made under this flow, held-out poses and seeds)
    est.gamma: [0.426373, 3.8252, -0.571386, 1.57719, 0.0565589, -0.0209754, 0.217036, 0.0307134, 0.0867631, 0.00499712]
