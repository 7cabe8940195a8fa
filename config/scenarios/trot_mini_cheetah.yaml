# trot.yaml with only the robot changed: the Mini Cheetah (command height, footholds and
# foothold limit from its description).
name: trot_mini_cheetah
controller: mpc
robot: mini_cheetah
reference: gait
gait: trot
weights: trot
formulation: vecR
duration_s: 10.0
ground: {slope_deg: 0.0, mu: 0.6}
command:
  - {t: 0.0, vx: 0.3}
