# Run-time gait switches while walking: stand -> trot -> bound -> trot -> stand. Each switch
# loads the gait's preset (MPC step and horizon, weights, profile); the scheduler hands the
# legs over at lift-off / touchdown (no stance leg dropped mid-stance, no swing cut).
name: gait_transitions
controller: mpc
robot: panther
gait: stand
duration_s: 10.0
ground: {slope_deg: 0.0, mu: 0.6}
gait_switches:
  - {t: 1.0, gait: trot}
  - {t: 3.0, gait: bound}
  - {t: 6.0, gait: trot}
  - {t: 8.5, gait: stand}
command:
  - {t: 0.0, vx: 0.0}
  - {t: 1.5, vx: 0.0}
  - {t: 2.5, vx: 0.5}
  - {t: 3.5, vx: 0.5}
  - {t: 4.5, vx: 1.0}
  - {t: 5.5, vx: 1.0}
  - {t: 6.5, vx: 0.5}
  - {t: 7.5, vx: 0.3}
  - {t: 8.0, vx: 0.0}
