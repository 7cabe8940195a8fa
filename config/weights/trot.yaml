# Tuned for the trot (trot.yaml, trot_speed.yaml): isotropic Q_R (positive definite K_p).
# Q_R 2e3 (terminal 1e4): the model's lever arms, held over the horizon, bias the pitch at
# speed (steady nose-down, about 1/Q_R): at 1 m/s 2.7 deg with Q_R 1e3 / 5e3, 1.5 deg here.
name: trot
stage: {p: [5.0e4, 5.0e4, 5.0e4], v: 2.0e3, R: 2.0e3, w: 5.0e1}
terminal: {p: 5.0e4, v: 4.0e3, R: 1.0e4, w: 5.0e1}
input: 0.1
