# Trot down a 10 degree ramp at 0.3 m/s: flat ground for x < 0, the ramp z = -x tan(10 deg)
# from x = 0; the robot starts 0.5 m before it. The height and attitude references follow
# the ground plane estimated from the feet (core.ground_plane).
name: trot_slope_down
controller: mpc
robot: panther
gait: trot
duration_s: 10.0
ground: {slope_deg: -10.0, mu: 0.6}
initial_state: {p: [-0.5, 0.0, 0.2]}
command:
  - {t: 0.0, vx: 0.3}
