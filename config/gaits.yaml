# Gait presets: everything that belongs to a gait. A run-time switch (the gait_scheduler_node
# `gait` parameter, a scenario's gait_switches) loads all of it.
# - stance_s, swing_s, offsets: leg i is in stance while (c - offset_i) mod 1 < stance_s / T,
#   T = stance_s + swing_s, c the gait clock in cycles (core.gait_schedule runs it; the
#   cycle shortens, duty kept, when foothold_gain T_stance |v| would pass the robot's
#   foothold limit). Offsets are in LEGS order FL, FR, HL, HR. The gait_scheduler_node's
#   live stance_s / swing_s parameters (0: these) retime the running gait from its next
#   stride (core.gait.timed_gait).
# - mpc_dt_s, horizon: the MPC's step and horizon (core.locomotion.GaitMpc; a change rebuilds
#   the QP). Gaits with flight phases run at 0.01 s: at 0.02 s the linearization, held over
#   the horizon, went stale at the pitch/roll rates they reach.
# - weights: the MPC weight preset (config/weights/<name>.yaml), unless a scenario's
#   `weights` (or the mpc_node's) overrides it.
# - swing_height_m: the swing apex above the higher end point (leg_controller_node).
# - foothold_gain k: foothold = shoulder + k T_stance v_d + sqrt(z0 / g) (v - v_d)
#   (core.gait_scheduler).
# - options.vertical_reference: static (weight split over the stance feet, the default) or
#   impulse (impulse scaling, Park, Wensing & Kim 2017); options.alpha_theta: the bound's
#   pitch profile gain (core.reference.GaitProfile).
gaits:
  stand:
    stance_s: 1.0
    swing_s: 0.0
    offsets: {FL: 0.0, FR: 0.0, HL: 0.0, HR: 0.0}
    mpc_dt_s: 0.02
    horizon: 7
    weights: stand
  trot:           # the paper's walking trot (Sec. III-A-1): stance 0.4 s, swing 0.2 s
    stance_s: 0.4
    swing_s: 0.2
    offsets: {FL: 0.0, FR: 0.5, HL: 0.5, HR: 0.0}
    mpc_dt_s: 0.02
    horizon: 7
    weights: trot
    swing_height_m: 0.06
    foothold_gain: 0.5
  bound:          # the paper's bound (Sec. III-A-2): stance 0.1 s, swing 0.2 s
    # MPC step 0.01 s: at 0.02 s (horizon 7) the touchdown pitch did not repeat (0.007-0.04
    # rad between cycles, weights-dependent); a 0.3 s horizon at 0.02 s was worse still.
    stance_s: 0.1
    swing_s: 0.2
    offsets: {FL: 0.0, FR: 0.0, HL: 0.5, HR: 0.5}
    mpc_dt_s: 0.01
    horizon: 14
    weights: bound
    swing_height_m: 0.08
    foothold_gain: 0.5
    options: {vertical_reference: impulse, alpha_theta: 15.0}
  pace:
    stance_s: 0.12
    swing_s: 0.12
    offsets: {FL: 0.0, FR: 0.5, HL: 0.0, HR: 0.5}
    mpc_dt_s: 0.01
    horizon: 14
    weights: pace
    swing_height_m: 0.06
    foothold_gain: 0.5
    options: {vertical_reference: impulse}
  gallop:         # transverse gallop
    stance_s: 0.08
    swing_s: 0.2
    offsets: {FL: 0.6, FR: 0.5, HL: 0.1, HR: 0.0}
    mpc_dt_s: 0.01
    horizon: 14
    weights: gallop
    swing_height_m: 0.08
    foothold_gain: 0.5
    options: {vertical_reference: impulse}
  pronk:
    stance_s: 0.14
    swing_s: 0.14
    offsets: {FL: 0.0, FR: 0.0, HL: 0.0, HR: 0.0}
    mpc_dt_s: 0.01
    horizon: 10
    weights: pronk
    swing_height_m: 0.06
    foothold_gain: 0.5
    options: {vertical_reference: impulse}
  crawl:          # one leg at a time: HL, FL, HR, FR
    stance_s: 0.3
    swing_s: 0.1
    offsets: {FL: 0.75, FR: 0.25, HL: 0.0, HR: 0.5}
    mpc_dt_s: 0.02
    horizon: 7
    weights: trot
    swing_height_m: 0.05
    foothold_gain: 0.5
