name: hil_identification_excitation
description: >
  Hardware in the loop: scenarios/identification/excitation.yaml with the plant behind a DCP 1.0
  link (hil_plant for plant, the one line that differs); run it with `cosim hil run
  scenarios/identification/hil_excitation.yaml --variant fit`, which serves plant.fmu with the
  emulator (`--serve FMU` for another one, `--endpoint HOST:PORT` for a real slave). The
  recording has the same columns, for `cosim identify`.
stop_time: 20.0
step: 0.001
components:
  exc:
    fmu: excitation
    parameters: {f_base: 0.2, phase_shift: 0.0, t_start: 0.5, T_ramp: 1.0, duration: 19.0}
  plant:
    fmu: hil_plant
    parameters: {preset: realistic, drive_mode: velocity, brake: false, pipe_enabled: 0,
                 physics_dt: 0.001, n_substeps: 1, tau: 0.0}
  flow:
    fmu: flow
    step: 0.01
    parameters: {mean_speed: 0.0, direction_B: [0.0, -1.0, 0.0], ramp_time: 1.0,
                 turbulence_intensity: 0.0, turbulence_time_constant: 0.5,
                 integral_length_scale: 0.0, seed: 7}
connections:
  - exc.q_ref -> plant.q_ref
  - exc.qd_ref -> plant.qd_ref
  - flow.v_current_B -> plant.v_current_B
  - flow.v_turbulence_B -> plant.v_turbulence_B
  - flow.turbulence_std -> plant.turbulence_std
  - flow.turbulence_correlation_time -> plant.turbulence_correlation_time
  - flow.turbulence_length_scale -> plant.turbulence_length_scale
record:
  interval: 0.001
  variables: [exc.q_ref, exc.qd_ref, flow.v_current_B, flow.v_turbulence_B, flow.turbulence_std,
              flow.turbulence_correlation_time, flow.turbulence_length_scale,
              plant.q, plant.qd, plant.q_motor, plant.qd_motor, plant.tau_motor]
variants:
  fit: {flow.mean_speed: 0.0}
  heldout: {exc.phase_shift: 1.3, exc.f_base: 0.15, flow.mean_speed: 0.5,
            flow.turbulence_intensity: 0.025, flow.integral_length_scale: 0.25}
