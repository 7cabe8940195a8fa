# trot.yaml on a slippery floor: friction coefficient 0.4 (the MPC's friction pyramid).
name: trot_mu04
controller: mpc
robot: panther
reference: gait
gait: trot
weights: trot
formulation: vecR
duration_s: 10.0
ground: {slope_deg: 0.0, mu: 0.4}
command:
  - {t: 0.0, vx: 0.3}
