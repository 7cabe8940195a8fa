# Tuned for the trot (trot.yaml, the speed, slope and transition scenarios): isotropic Q_R
# (positive definite K_p). Q_R 2e3 (terminal 1e4): the model's lever arms, held over the
# horizon, bias the pitch at speed (a steady nose-down, about 1/Q_R): at 1 m/s 2.9 deg with
# Q_R 1e3 / 5e3, 1.7 deg here. Height 2e5: with 5e4 a 3 cm sag (after a bound -> trot switch)
# took a second to recover, against the input weight.
name: trot
stage: {p: [5.0e4, 5.0e4, 2.0e5], v: 2.0e3, R: 2.0e3, w: 5.0e1}
terminal: {p: [5.0e4, 5.0e4, 2.0e5], v: 4.0e3, R: 1.0e4, w: 5.0e1}
input: 0.1
