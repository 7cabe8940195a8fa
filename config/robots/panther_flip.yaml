# panther_flip: NOT the paper's robot's actuators. panther (panther.yaml) with stronger joints
# and wider ranges, for the back flip in PyBullet only. Why: the flip reference
# (config/flip/flip_twist_45.csv, a single-rigid-body optimization with no leg model) needs,
# through the leg IK and tau = -J^T R^T f (tools/flip_feasibility.py), up to 29 / 33 / 22 N m
# (ab/ad, hip, knee) against panther's chosen 8 N m, and 61 of its 204 stance foot samples
# are outside panther's joint ranges (ab/ad up to +-1.76 rad, hip pitch up to 2.59 rad).
# Differences from panther.yaml, nothing else: torque_limit_nm 8 -> 35 on every joint;
# ab/ad range +-0.7 -> +-1.8 rad; hip pitch upper 2.4 -> 2.8 rad (and the same in
# urdf/panther_flip.urdf). Keep the rest in step with panther.yaml.
# The paper's robot (Ding, Pandala & Park 2019, Table I), values from the authors' code.
# Frames: body frame at the CoM, x forward, y left, z up. Legs FL, FR, HL, HR. SI units.
name: panther_flip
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

# ---- Robot model for simulation and the leg layer (issue 4). The paper gives only Table I
# ---- above; every value below marked "chosen" is ours, typical of a 5.5 kg quasi-direct-
# ---- drive quadruped (actuators in the body, light legs). See docs/robot_models.md.
urdf: urdf/panther_flip.urdf            # relative to the package share folder
# Whole-robot CoM at the nominal stance in the URDF base-link frame. The body frame of this
# file is the base link shifted by it; the URDF puts the CoM on the base origin: zero.
com_offset_m: [0.0, 0.0, 0.0]
# Table I's inertia breaks the triangle inequality (Iyy > Ixx + Izz), so no rigid body has
# it; the URDF carries the nearest realizable one (each axis within 10.2 % of Table I), the
# value PyBullet simulates (test_pybullet_world checks it). The MPC keeps inertia_kgm2.
urdf_inertia_kgm2: [0.02865, 0.10057, 0.08265]
urdf_mass_kg: 5.5                  # legs 0.48 kg (8.7 %), body 5.02 kg
foot_radius_m: 0.015               # chosen: rubber foot sphere centred at the shank end
foot_links: {FL: FL_foot, FR: FR_foot, HL: HL_foot, HR: HR_foot}
# Standing joint angles [abad, hip pitch, knee] (rad, URDF convention): the IK of the feet at
# nominal_feet_m x/y with the foot spheres on the ground at nominal_height_m (knees behind).
nominal_joint_angles_rad:
  FL: [0.0, 0.8517, -1.6980]
  FR: [0.0, 0.8517, -1.6980]
  HL: [0.0, 0.8463, -1.6980]
  HR: [0.0, 0.8463, -1.6980]
# Joints in joint order (FL, FR, HL, HR; abad, pitch, knee). axis_sign: the URDF axis is
# axis_sign x the canonical axis (+x abad, +y pitch and knee); angles are the URDF's.
# Chosen, typical QDD values: limits (the URDF's), 8 N m peak torque and 30 rad/s (a ~6:1
# planetary on a 60-80 mm outrunner), command gains of the joint command law (srbmpc_ros/
# core/joint_command.py): kp 20 N m/rad, kd 0.4 N m s/rad (stable at the 1 kHz loop with the
# 5e-4 kg m^2 reflected rotor inertia the URDF lumps into the links).
joints:
  FL_hip_abad:  {order: 0,  urdf_joint: FL_hip_abad,  axis_sign: 1, lower_rad: -1.8, upper_rad: 1.8, torque_limit_nm: 35.0, velocity_limit_radps: 30.0, command_kp: 20.0, command_kd: 0.4}
  FL_hip_pitch: {order: 1,  urdf_joint: FL_hip_pitch, axis_sign: 1, lower_rad: -1.6, upper_rad: 2.8, torque_limit_nm: 35.0, velocity_limit_radps: 30.0, command_kp: 20.0, command_kd: 0.4}
  FL_knee:      {order: 2,  urdf_joint: FL_knee,      axis_sign: 1, lower_rad: -2.7, upper_rad: -0.2, torque_limit_nm: 35.0, velocity_limit_radps: 30.0, command_kp: 20.0, command_kd: 0.4}
  FR_hip_abad:  {order: 3,  urdf_joint: FR_hip_abad,  axis_sign: 1, lower_rad: -1.8, upper_rad: 1.8, torque_limit_nm: 35.0, velocity_limit_radps: 30.0, command_kp: 20.0, command_kd: 0.4}
  FR_hip_pitch: {order: 4,  urdf_joint: FR_hip_pitch, axis_sign: 1, lower_rad: -1.6, upper_rad: 2.8, torque_limit_nm: 35.0, velocity_limit_radps: 30.0, command_kp: 20.0, command_kd: 0.4}
  FR_knee:      {order: 5,  urdf_joint: FR_knee,      axis_sign: 1, lower_rad: -2.7, upper_rad: -0.2, torque_limit_nm: 35.0, velocity_limit_radps: 30.0, command_kp: 20.0, command_kd: 0.4}
  HL_hip_abad:  {order: 6,  urdf_joint: HL_hip_abad,  axis_sign: 1, lower_rad: -1.8, upper_rad: 1.8, torque_limit_nm: 35.0, velocity_limit_radps: 30.0, command_kp: 20.0, command_kd: 0.4}
  HL_hip_pitch: {order: 7,  urdf_joint: HL_hip_pitch, axis_sign: 1, lower_rad: -1.6, upper_rad: 2.8, torque_limit_nm: 35.0, velocity_limit_radps: 30.0, command_kp: 20.0, command_kd: 0.4}
  HL_knee:      {order: 8,  urdf_joint: HL_knee,      axis_sign: 1, lower_rad: -2.7, upper_rad: -0.2, torque_limit_nm: 35.0, velocity_limit_radps: 30.0, command_kp: 20.0, command_kd: 0.4}
  HR_hip_abad:  {order: 9,  urdf_joint: HR_hip_abad,  axis_sign: 1, lower_rad: -1.8, upper_rad: 1.8, torque_limit_nm: 35.0, velocity_limit_radps: 30.0, command_kp: 20.0, command_kd: 0.4}
  HR_hip_pitch: {order: 10, urdf_joint: HR_hip_pitch, axis_sign: 1, lower_rad: -1.6, upper_rad: 2.8, torque_limit_nm: 35.0, velocity_limit_radps: 30.0, command_kp: 20.0, command_kd: 0.4}
  HR_knee:      {order: 11, urdf_joint: HR_knee,      axis_sign: 1, lower_rad: -2.7, upper_rad: -0.2, torque_limit_nm: 35.0, velocity_limit_radps: 30.0, command_kp: 20.0, command_kd: 0.4}
# Leg controller (chosen). Stance: tau = -J^T R^T f (core/leg_kinematics.stance_torques).
# Swing: a Cartesian PD on the foot in the body frame, tau = J^T (kp (p_d - p) + kd (v_d - v))
# plus the joint-space targets of the swing curve sent with the command (command_kp/kd apply).
# The swing apex height belongs to the gait (config/gaits.yaml swing_height_m).
leg_controller:
  swing_kp_cartesian_npm: [300.0, 300.0, 300.0]
  swing_kd_cartesian_nspm: [6.0, 6.0, 6.0]
  swing_joint_kp: 5.0              # N m/rad: joint targets of the swing curve (IK)
  swing_joint_kd: 0.2              # N m s/rad
  stance_joint_kd: 0.1             # N m s/rad: damping on stance joints (qd target 0)
# State estimator (core/state_estimator.py; chosen, checked on test_state_estimator and the
# PyBullet world with the default IMU noise). Densities per sqrt(Hz), stds 1-sigma per axis.
# Contacts: the plan's booleans, or a ramped trust from core.state_estimator.stance_trust.
estimator:
  process_accel_density: 0.5        # m s^-2 / sqrt(Hz)
  process_position_density: 0.002   # m / sqrt(Hz)
  process_foot_stance_density: 0.002  # m / sqrt(Hz)
  process_foot_swing_density: 10.0  # m / sqrt(Hz)
  foot_position_std_m: 0.005
  foot_velocity_std_mps: 0.05
  foot_height_std_m: 0.01
  velocity_gate_chi2: 16.0          # 3 dof 99.9 %: drops planned-stance feet that still move
  ground_height_m: 0.0
