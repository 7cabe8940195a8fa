# The flip (flip_twist*.yaml, MPC step 5 ms, horizon 3). Table II's "Acro. Maneuver" column
# (p 5e6, v 5e3, R 1e6, w 5e3) landed 5.8 deg (45 deg ramp) / 12.4 deg (53.6 deg) here but
# OSQP failed to converge on 12-23 ticks at that cost scale; these lower weights solve every
# tick and land closer (see README).
name: flip
stage: {p: 1.0e4, v: 1.0e3, R: 1.0e4, w: 1.0e2}
input: 0.1
