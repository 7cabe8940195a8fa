# stand_push.yaml at friction coefficient 0.4: standing balance, a lateral push of 20 N for
# 0.1 s at t = 1 s and a yaw torque pulse.
name: stand_push_mu04
controller: mpc
robot: panther
reference: gait
gait: stand
weights: stand
duration_s: 4.0
ground: {slope_deg: 0.0, mu: 0.4}
initial_state: {p: [0.0, 0.0, 0.18], rpy_deg: [3.0, -2.0, 0.0]}
command:
  - {t: 0.0, height: 0.2}
disturbances:
  - {t: 1.0, duration_s: 0.1, force_n: [0.0, 20.0, 0.0]}
  - {t: 2.5, duration_s: 0.1, torque_nm: [0.0, 0.0, 1.0]}
