# The default rates (issue 8 item 3): the leg loop (joint_states -> estimator and leg
# controller) at 250 / 500 / 1000 Hz x the trot's MPC step 0.01 / 0.02 / 0.04 s, lock-step
# (IMU at 1 kHz in every trial; tracking only; what each rate costs is srbmpc_bench_stack's). 9 trials of 5 s.
#   srbmpc_tune --config rates --out out/tune_rates
scenario:
  robot: panther
  duration_s: 5.0
  commands:
    - [0.0, 0.3, 0.0, 0.0]
grid:
  sim_node:
    joint_state_rate_hz: [250.0, 500.0, 1000.0]
    imu_rate_hz: [1000.0]          # lock-step needs an IMU sample at every joint-state stamp
  mpc_node:
    dt_s: [0.01, 0.02, 0.04]
