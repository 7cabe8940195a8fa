# Table II, column "Exp. Bounding". Q_R = diag(1e3, 0, 0) makes K_p indefinite (eq. 22):
# loading it with the vecR formulation warns.
name: table2_exp_bounding
stage: {p: [5.0e4, 5.0e4, 7.0e4], v: 5.0e2, R: [1.0e3, 0.0, 0.0], w: [1.0e2, 0.0, 2.0e2]}
input: 0.1
