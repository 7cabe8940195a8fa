# Table II, column "Acro. Maneuver".
name: table2_acro_maneuver
stage: {p: 5.0e6, v: 5.0e3, R: 1.0e6, w: 5.0e3}
input: 0.1
