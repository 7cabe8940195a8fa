# Tuned for the walking trot (trot.yaml): isotropic Q_R (positive definite K_p).
name: trot
stage: {p: [5.0e4, 5.0e4, 5.0e4], v: 2.0e3, R: 1.0e3, w: 5.0e1}
terminal: {p: 5.0e4, v: 4.0e3, R: 5.0e3, w: 5.0e1}
input: 0.1
