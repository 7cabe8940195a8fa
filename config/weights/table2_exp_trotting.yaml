# Table II, column "Exp. Trotting".
name: table2_exp_trotting
stage: {p: [2.0e5, 4.0e5, 1.5e5], v: [50.0, 200.0, 30.0], R: [3.0e3, 4.0e3, 1.0e3], w: [3.0, 6.0, 5.0]}
terminal: {p: [1.2e5, 4.0e5, 2.0e5], v: [50.0, 150.0, 30.0], R: [1.0e3, 8.0e3, 3.0e3], w: [2.0, 2.0, 8.0]}
input: [0.1, 0.18, 0.2]
