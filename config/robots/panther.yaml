# The paper's robot (Ding, Pandala & Park 2019, Table I), values from the authors' code.
# Frames: body frame at the CoM, x forward, y left, z up. Legs FL, FR, HL, HR. SI units.
name: panther
mass_kg: 5.5                       # Table I
inertia_kgm2: [0.026, 0.112, 0.075]  # Table I, body frame, principal axes
gravity_mps2: 9.81
nominal_height_m: 0.2              # CoM height standing (authors' code)
hip_positions_m:                   # hip joint centres from the CoM, body frame
  FL: [0.1505, 0.094, 0.0]
  FR: [0.1505, -0.094, 0.0]
  HL: [-0.1505, 0.094, 0.0]
  HR: [-0.1505, -0.094, 0.0]
nominal_feet_m:                    # standing feet from the CoM, body frame (z = -height)
  FL: [0.15, 0.094, -0.2]
  FR: [0.15, -0.094, -0.2]
  HL: [-0.15, 0.094, -0.2]
  HR: [-0.15, -0.094, -0.2]
link_lengths_m:                    # Table I: 0.14 m links; no ab/ad offset in the paper
  abad: 0.0
  thigh: 0.14
  shank: 0.14
body_size_m: [0.3, 0.2, 0.06]      # Table I length x width; the height is our choice
