# Trot from rest to 1.5 m/s at 1 m/s^2, then held (issue 9, item 3). The scheduler shortens
# the trot's cycle (duty kept) once half a stance times the speed would pass the robot's
# foothold limit, so the stance stride stays within the legs' reach.
name: trot_speed_1_5
controller: mpc
robot: panther
gait: trot
duration_s: 5.5
ground: {slope_deg: 0.0, mu: 0.6}
command:
  - {t: 0.0, vx: 0.0}
  - {t: 1.5, vx: 1.5}
