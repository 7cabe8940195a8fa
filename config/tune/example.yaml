# srbmpc_tune example (issue 10): three orientation weights x two gaits, 6 trials of 3 s.
#   srbmpc_tune --config example            (or --config config/tune/example.yaml)
# Schema: srbmpc_ros/tools/tune.py and docs/tools.md. Each trial is recorded into
# OUT/trial_NN/bag; OUT/results.csv and OUT/results.md tabulate the trials.
scenario:
  robot: panther
  duration_s: 3.0                # simulated seconds per trial (about 20 s of wall each here)
  commands:                      # [t_s, vx m/s, vy m/s, yaw_rate rad/s], body frame
    - [0.0, 0.3, 0.0, 0.0]
grid:
  mpc_node:
    # stage weight of the orientation error (roll, pitch, yaw); the trot preset has 1000
    weights.stage.R: [[300.0, 300.0, 300.0], [1000.0, 1000.0, 1000.0], [3000.0, 3000.0, 3000.0]]
  gait_scheduler_node:
    gait: [trot, pace]
