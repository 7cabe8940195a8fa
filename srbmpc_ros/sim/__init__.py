"""Simulators: the single-rigid-body closed loop (paper Sec. III-A) and the PyBullet world."""
