# The paper's bound (Sec. III-A-2): from the static nominal pose, accelerating to 1.0 m/s;
# stance 0.1 s, swing 0.2 s, alpha_theta = 15 (impulse-scaling reference), our weights.
name: bound
controller: mpc
robot: panther
reference: gait
gait: bound
weights: bound
formulation: vecR
duration_s: 5.0
ground: {slope_deg: 0.0, mu: 0.6}
command:
  - {t: 0.0, vx: 0.0}
  - {t: 1.5, vx: 1.0}
