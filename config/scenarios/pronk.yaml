# Pronking in place then forward at 0.3 m/s (all legs together, stance 0.14 s, flight 0.14 s).
name: pronk
controller: mpc
robot: panther
reference: gait
gait: pronk
weights: pronk
duration_s: 5.0
ground: {slope_deg: 0.0, mu: 0.6}
command:
  - {t: 0.0, vx: 0.0}
  - {t: 1.5, vx: 0.3}
