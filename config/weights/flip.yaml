# The flip (flip_twist*.yaml): Table II's "Acro. Maneuver" column as a start.
name: flip
stage: {p: 5.0e6, v: 5.0e3, R: 1.0e6, w: 5.0e3}
input: 0.1
