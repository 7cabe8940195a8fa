# bound.yaml with Table II's "Sim. Bounding" weights (same gait, MPC step and horizon).
name: bound_table2
controller: mpc
robot: panther
reference: gait
gait: bound
weights: table2_sim_bounding
formulation: vecR
duration_s: 5.0
ground: {slope_deg: 0.0, mu: 0.6}
command:
  - {t: 0.0, vx: 0.0}
  - {t: 1.5, vx: 1.0}
