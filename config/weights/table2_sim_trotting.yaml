# Table II, column "Sim. Trotting".
name: table2_sim_trotting
stage: {p: 5.0e4, v: 2.0e3, R: 1.0e4, w: 5.0e2}
terminal: {p: 5.0e4, v: 4.0e3, R: 5.0e4, w: 5.0e2}
input: 0.1
