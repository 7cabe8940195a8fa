# The bound at 1.0 m/s (bound.yaml) pushed sideways mid-bound: 50 N for 0.1 s at t = 3 s
# (world frame, at the CoM; 5 N s, 0.9 m/s on the 5.5 kg body).
name: bound_push
controller: mpc
robot: panther
gait: bound
duration_s: 6.0
ground: {slope_deg: 0.0, mu: 0.6}
command:
  - {t: 0.0, vx: 0.0}
  - {t: 1.5, vx: 1.0}
disturbances:
  - {t: 3.0, duration_s: 0.1, force_n: [0.0, 50.0, 0.0]}
