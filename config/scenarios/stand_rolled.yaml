# Standing balance from a start rolled 25 degrees, the feet on the ground below the
# shoulders of the rolled body (where a rolled robot's feet are, not under a level body).
name: stand_rolled
controller: mpc
robot: panther
gait: stand
duration_s: 3.0
ground: {slope_deg: 0.0, mu: 0.6}
initial_state: {rpy_deg: [25.0, 0.0, 0.0], feet: under_shoulders}
command:
  - {t: 0.0}
