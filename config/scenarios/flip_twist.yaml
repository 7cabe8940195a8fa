# Back flip with twist off a ramp (Sec. III-A-3). Reference: trajectory optimization of the
# SRB model for a 45 degree ramp (config/flip/flip_twist_45.*, srbmpc_flip_trajopt). The robot
# starts at rest on a 45.0 degree ramp facing up it; all feet in contact until 0.1 s, hind
# feet until 0.2 s, lands at 0.5 s on the flat ground behind the ramp facing away from it
# (R_d = Rz(pi)); the run ends at 0.6 s. The MPC knows the real ramp (its contact normals).
# controller: mpc
name: flip_twist
controller: mpc
robot: panther
reference: flip
weights: flip
formulation: vecR
mpc_dt_s: 0.005
horizon: 3
duration_s: 0.6
metrics_after_s: 0.0
ground: {slope_deg: 45.0, mu: 0.8}
fz_max_n: 215.8      # 4 m g per foot (the optimization kept 2.5 m g: the margin is for feedback)
flip: {file: flip/flip_twist_45.csv, slope_deg: 45.0}
