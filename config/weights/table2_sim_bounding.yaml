# Table II, column "Sim. Bounding" (values in parentheses are the terminal weights).
name: table2_sim_bounding
stage: {p: 4.0e5, v: 1.0e3, R: 3.0e4, w: 5.0e2}
terminal: {p: 5.0e5, v: 4.0e3, R: 5.0e4, w: 5.0e2}
input: 0.1
