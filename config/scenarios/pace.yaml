# Pace at 0.4 m/s (lateral pairs, stance 0.12 s, swing 0.12 s).
name: pace
controller: mpc
robot: panther
reference: gait
gait: pace
weights: pace
duration_s: 5.0
ground: {slope_deg: 0.0, mu: 0.6}
command:
  - {t: 0.0, vx: 0.0}
  - {t: 1.0, vx: 0.4}
