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
      - 0.7678
      - 0.4274
      - 0.0
      - -0.05369999999999997
      - -1.5707963267948966
      pipe_enabled: 0
      seed: 37
      preset: realistic
  flow:
    fmu: flow
    step: 0.01
    parameters:
      mean_speed: 0.5
      direction_B:
      - 0.0
      - -1.0
      - 0.0
      turbulence_intensity: 0.025
      turbulence_time_constant: 0.5
      ramp_time: 1.0
      seed: 36
      integral_length_scale: 0.25
  hold:
    fmu: position_controller
    parameters:
      control_law: ctc_usde
      q_c:
      - 0.0
      - 0.7678
      - 0.4274
      - 0.0
      - -0.05369999999999997
      - -1.5707963267948966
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
    - 0.7678
    - 0.6274
    - 0.0
    - 0.14629999999999999
    - -1.5707963267948966
- at: 8.0
  set:
    hold.q_c:
    - 0.0
    - 0.7678
    - 0.8274
    - 0.0
    - 0.34630000000000005
    - -1.5707963267948966
- at: 12.0
  set:
    hold.q_c:
    - 0.0
    - 0.7678
    - 1.0274
    - 0.0
    - 0.5463
    - -1.5707963267948966
- at: 16.0
  set:
    hold.q_c:
    - 0.0
    - 0.7678
    - 1.8274
    - 0.0
    - 1.3463
    - -1.5707963267948966
- at: 20.0
  set:
    hold.q_c:
    - 0.0
    - 0.7678
    - 2.0274
    - 0.0
    - 1.5463
    - -1.5707963267948966
- at: 24.0
  set:
    hold.q_c:
    - 0.0
    - 0.7678
    - 2.2274000000000003
    - 0.0
    - 1.7463000000000002
    - -1.5707963267948966
- at: 28.0
  set:
    hold.q_c:
    - 0.0
    - 0.7678
    - 2.4274
    - 0.0
    - 1.9463
    - -1.5707963267948966
record:
  interval: 0.01
  variables:
  - plant.q
  - plant.ft_raw_S
  - plant.qd
