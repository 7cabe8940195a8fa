# trot.yaml with Table II's "Sim. Trotting" weights.
name: trot_table2
controller: mpc
robot: panther
reference: gait
gait: trot
weights: table2_sim_trotting
formulation: vecR
duration_s: 10.0
ground: {slope_deg: 0.0, mu: 0.6}
command:
  - {t: 0.0, vx: 0.3}
