# The paper's walking trot (Sec. III-A-1) at 0.3 m/s, stance 0.4 s, swing 0.2 s, our weights.
name: trot
controller: mpc
robot: panther
reference: gait
gait: trot
weights: trot
formulation: vecR
duration_s: 10.0
ground: {slope_deg: 0.0, mu: 0.6}
command:
  - {t: 0.0, vx: 0.3}
