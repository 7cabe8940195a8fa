# Transverse gallop at 0.8 m/s (stance 0.08 s, swing 0.2 s).
name: gallop
controller: mpc
robot: panther
reference: gait
gait: gallop
weights: gallop
duration_s: 5.0
ground: {slope_deg: 0.0, mu: 0.6}
command:
  - {t: 0.0, vx: 0.0}
  - {t: 1.5, vx: 0.8}
