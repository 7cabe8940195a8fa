# gallop: starts from the bound weights (MPC step 0.01-0.02 s).
# so the body may pitch (NOTES.md); heavier height weight keeps the mean height.
name: gallop
stage: {p: [1.0e5, 1.0e5, 3.0e5], v: 2.0e3, R: 3.0e3, w: 2.0e1}
terminal: {p: [1.0e5, 1.0e5, 3.0e5], v: 4.0e3, R: 6.0e3, w: 4.0e1}
input: 0.1
