# Standing balance (stand_push.yaml), same as trot: isotropic Q_R (positive definite K_p).
name: stand
stage: {p: [5.0e4, 5.0e4, 5.0e4], v: 2.0e3, R: 1.0e3, w: 5.0e1}
terminal: {p: 5.0e4, v: 4.0e3, R: 5.0e3, w: 5.0e1}
input: 0.1
