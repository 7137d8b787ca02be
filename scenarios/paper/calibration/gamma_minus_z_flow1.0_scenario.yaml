name: ft_calibration
description: static poses for the F/T tool-parameter calibration (paper Sec. III)
stop_time: 32.0
step: 0.001
components:
  plant:
    fmu: plant
    parameters:
      brake: false
      q0:
      - 0.0
      - -0.23219999999999996
      - 0.4274
      - 1.5707963267948966
      - 1.5707963267948966
      - 0.0
      pipe_enabled: 0
      seed: 35
      preset: realistic
  flow:
    fmu: flow
    step: 0.01
    parameters:
      mean_speed: 1.0
      direction_B:
      - 0.0
      - -1.0
      - 0.0
      turbulence_intensity: 0.05
      turbulence_time_constant: 0.5
      ramp_time: 1.0
      seed: 34
      integral_length_scale: 0.5
  hold:
    fmu: position_controller
    parameters:
      control_law: ctc_usde
      q_c:
      - 0.0
      - -0.23219999999999996
      - 0.4274
      - 1.5707963267948966
      - 1.5707963267948966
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
- at: 4.0
  set:
    hold.q_c:
    - 0.0
    - -0.032200000000000006
    - 0.6274
    - 1.5707963267948966
    - 1.5707963267948966
    - 0.0
- at: 8.0
  set:
    hold.q_c:
    - 0.0
    - 0.16780000000000006
    - 0.8274
    - 1.5707963267948966
    - 1.5707963267948966
    - 0.0
- at: 12.0
  set:
    hold.q_c:
    - 0.0
    - 0.3678
    - 1.0274
    - 1.5707963267948966
    - 1.5707963267948966
    - 0.0
- at: 16.0
  set:
    hold.q_c:
    - 0.0
    - 1.1678000000000002
    - 1.8274
    - 1.5707963267948966
    - 1.5707963267948966
    - 0.0
- at: 20.0
  set:
    hold.q_c:
    - 0.0
    - 1.3678
    - 2.0274
    - 1.5707963267948966
    - 1.5707963267948966
    - 0.0
- at: 24.0
  set:
    hold.q_c:
    - 0.0
    - 1.5678
    - 2.2274000000000003
    - 1.5707963267948966
    - 1.5707963267948966
    - 0.0
- at: 28.0
  set:
    hold.q_c:
    - 0.0
    - 1.7678
    - 2.4274
    - 1.5707963267948966
    - 1.5707963267948966
    - 0.0
record:
  interval: 0.01
  variables:
  - plant.q
  - plant.ft_raw_S
  - plant.qd
