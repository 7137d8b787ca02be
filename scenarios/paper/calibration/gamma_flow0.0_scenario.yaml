name: ft_calibration
description: static poses for the F/T tool-parameter calibration (paper Sec. III)
stop_time: 60.0
step: 0.001
components:
  plant:
    fmu: plant
    parameters:
      brake: false
      q0:
      - 0.0
      - 0.3
      - 0.4
      - 0.0
      - -1.5
      - 0.0
      seed: 31
      preset: realistic
  flow:
    fmu: flow
    step: 0.01
    parameters:
      mean_speed: 0.0
      seed: 30
  hold:
    fmu: position_controller
    parameters:
      control_law: ctc_usde
      q_c:
      - 0.0
      - 0.3
      - 0.4
      - 0.0
      - -1.5
      - 0.0
      qd_c: 0.0
      qdd_c: 0.0
      F_ext_B: 0.0
      Kp_joint: 256.0
      Kv_joint: 32.0
connections:
- plant.q -> hold.q
- plant.qd -> hold.qd
- hold.tau -> plant.tau
- flow.v_current_B -> plant.v_current_B
- flow.v_turbulence_B -> plant.v_turbulence_B
- flow.turbulence_std -> plant.turbulence_std
- flow.turbulence_correlation_time -> plant.turbulence_correlation_time
- flow.turbulence_length_scale -> plant.turbulence_length_scale
events:
- at: 5.0
  set:
    hold.q_c:
    - 0.0
    - 0.3
    - 0.4
    - 0.0
    - -1.5
    - 1.5708
- at: 10.0
  set:
    hold.q_c:
    - 0.0
    - 0.3
    - 0.4
    - 0.0
    - -1.5
    - -1.5708
- at: 15.0
  set:
    hold.q_c:
    - 0.0
    - 0.3
    - 0.4
    - 0.0
    - -0.5
    - 0.0
- at: 20.0
  set:
    hold.q_c:
    - 0.0
    - 0.3
    - 0.4
    - 0.0
    - -0.5
    - 1.5708
- at: 25.0
  set:
    hold.q_c:
    - 0.0
    - 0.3
    - 0.4
    - 0.0
    - -0.5
    - -1.5708
- at: 30.0
  set:
    hold.q_c:
    - 0.0
    - 0.3
    - 0.4
    - 0.0
    - 0.5
    - 0.0
- at: 35.0
  set:
    hold.q_c:
    - 0.0
    - 0.3
    - 0.4
    - 0.0
    - 0.5
    - 1.5708
- at: 40.0
  set:
    hold.q_c:
    - 0.0
    - 0.3
    - 0.4
    - 0.0
    - 0.5
    - -1.5708
- at: 45.0
  set:
    hold.q_c:
    - 0.0
    - 0.3
    - 0.4
    - 0.0
    - 1.5
    - 0.0
- at: 50.0
  set:
    hold.q_c:
    - 0.0
    - 0.3
    - 0.4
    - 0.0
    - 1.5
    - 1.5708
- at: 55.0
  set:
    hold.q_c:
    - 0.0
    - 0.3
    - 0.4
    - 0.0
    - 1.5
    - -1.5708
record:
  interval: 0.01
  variables:
  - plant.q
  - plant.ft_raw_S
  - plant.qd
