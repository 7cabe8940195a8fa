# MIT Mini Cheetah as shipped with pybullet_data (mini_cheetah/mini_cheetah.urdf), in the
# schema of panther.yaml. Geometry, masses and inertias are read from that URDF; limits and
# gains the URDF does not give are marked "chosen" (MIT's published actuator figures where
# they exist: Katz, Di Carlo & Kim, ICRA 2019). See docs/robot_models.md.
# Frames: body frame axes of the URDF base link `body` (x forward, y left, z up), origin at
# the whole-robot CoM at the nominal stance (com_offset_m from the base-link origin). SI.
name: mini_cheetah
urdf: pybullet_data://mini_cheetah/mini_cheetah.urdf   # from the pybullet_data package
# Whole-robot CoM at the nominal stance in the URDF base-link frame. Not zero: that URDF puts
# its ab/ad and thigh link CoMs off-centre (+y on both sides) and its legs are 63 % of the mass.
com_offset_m: [-0.00309, 0.01337, -0.03165]
mass_kg: 8.852                     # URDF: body 3.3 + 4 x (0.54 + 0.634 + 0.064 + 0.15)
# The MPC's inertia, about the whole-robot CoM at the nominal stance, body frame: the body,
# ab/ad and thigh links (composite, as PyBullet loads them), without the shanks and toes,
# which stay on the ground in stance and do not turn with the body (0.86 kg, 10 % of the mass,
# but 0.26 m below the CoM: half the whole robot's roll inertia). With the whole composite
# (urdf_inertia_kgm2) the MPC over-corrected the body's roll and pitch in PyBullet (a
# two-tick oscillation of the diagonal feet's forces, the body rose 6 cm and fell); MIT's
# convex MPC uses diag(0.07, 0.26, 0.242) for this robot. test_pybullet_world checks both.
inertia_kgm2: [[0.05708, 0.00028, -0.00012], [0.00028, 0.21443, -0.00026], [-0.00012, -0.00026, 0.25242]]
# The whole robot as one rigid body (every link) about its CoM, body frame. PyBullet zeroes
# the thighs' rotational inertia (their URDF tensor breaks the triangle inequality; it warns).
urdf_inertia_kgm2: [[0.12217, 0.00039, 0.00250], [0.00039, 0.30044, -0.00313], [0.00250, -0.00313, 0.29486]]
gravity_mps2: 9.81
nominal_height_m: 0.26             # chosen: CoM (body-frame origin) height standing; base link ~0.29 m
# Hip (ab/ad joint) centres from the CoM, body frame: URDF (+-0.19, +-0.049, 0) - com_offset_m.
hip_positions_m:
  FL: [0.19309, 0.03563, 0.03165]
  FR: [0.19309, -0.06237, 0.03165]
  HL: [-0.18691, 0.03563, 0.03165]
  HR: [-0.18691, -0.06237, 0.03165]
# Standing feet (ground contact points) from the CoM: under the hip-pitch joints
# (y +-0.111 in the base-link frame), on the ground (z = -nominal_height_m).
nominal_feet_m:
  FL: [0.19309, 0.09763, -0.26000]
  FR: [0.19309, -0.12437, -0.26000]
  HL: [-0.18691, 0.09763, -0.26000]
  HR: [-0.18691, -0.12437, -0.26000]
link_lengths_m:                    # URDF: abad -> thigh joint 0.062 m (y), thigh 0.209 m,
  abad: 0.062                      # knee -> toe 0.18 m
  thigh: 0.209
  shank: 0.18
body_size_m: [0.276, 0.197, 0.099]  # bounding box of meshes/mini_body.obj
foot_radius_m: 0.015               # URDF: toe sphere
foot_links: {FL: toe_fl, FR: toe_fr, HL: toe_hl, HR: toe_hr}
nominal_joint_angles_rad:          # IK of nominal_feet_m (URDF convention: knee > 0)
  FL: [0.0000, -0.7084, 1.5648]
  FR: [0.0000, -0.7084, 1.5648]
  HL: [0.0000, -0.7084, 1.5648]
  HR: [0.0000, -0.7084, 1.5648]
# axis_sign: the URDF axes are +x (ab/ad) and -y (thigh, knee), so -1 for pitch and knee.
# The URDF's joints are continuous: limits chosen (the knee cannot pass straight). Torque and
# speed: MIT's actuator (17 N m, 40 rad/s), the knee through its 1.55:1 belt (26 N m, 25.8
# rad/s). Command gains chosen: kp 40 N m/rad, kd 1.0 N m s/rad.
joints:
  FL_hip_abad:  {order: 0,  urdf_joint: torso_to_abduct_fl_j,    axis_sign: 1,  lower_rad: -0.8, upper_rad: 0.8, torque_limit_nm: 17.0, velocity_limit_radps: 40.0, command_kp: 40.0, command_kd: 1.0}
  FL_hip_pitch: {order: 1,  urdf_joint: abduct_fl_to_thigh_fl_j, axis_sign: -1, lower_rad: -2.0, upper_rad: 1.6, torque_limit_nm: 17.0, velocity_limit_radps: 40.0, command_kp: 40.0, command_kd: 1.0}
  FL_knee:      {order: 2,  urdf_joint: thigh_fl_to_knee_fl_j,   axis_sign: -1, lower_rad: 0.4,  upper_rad: 2.7, torque_limit_nm: 26.0, velocity_limit_radps: 25.8, command_kp: 40.0, command_kd: 1.0}
  FR_hip_abad:  {order: 3,  urdf_joint: torso_to_abduct_fr_j,    axis_sign: 1,  lower_rad: -0.8, upper_rad: 0.8, torque_limit_nm: 17.0, velocity_limit_radps: 40.0, command_kp: 40.0, command_kd: 1.0}
  FR_hip_pitch: {order: 4,  urdf_joint: abduct_fr_to_thigh_fr_j, axis_sign: -1, lower_rad: -2.0, upper_rad: 1.6, torque_limit_nm: 17.0, velocity_limit_radps: 40.0, command_kp: 40.0, command_kd: 1.0}
  FR_knee:      {order: 5,  urdf_joint: thigh_fr_to_knee_fr_j,   axis_sign: -1, lower_rad: 0.4,  upper_rad: 2.7, torque_limit_nm: 26.0, velocity_limit_radps: 25.8, command_kp: 40.0, command_kd: 1.0}
  HL_hip_abad:  {order: 6,  urdf_joint: torso_to_abduct_hl_j,    axis_sign: 1,  lower_rad: -0.8, upper_rad: 0.8, torque_limit_nm: 17.0, velocity_limit_radps: 40.0, command_kp: 40.0, command_kd: 1.0}
  HL_hip_pitch: {order: 7,  urdf_joint: abduct_hl_to_thigh_hl_j, axis_sign: -1, lower_rad: -2.0, upper_rad: 1.6, torque_limit_nm: 17.0, velocity_limit_radps: 40.0, command_kp: 40.0, command_kd: 1.0}
  HL_knee:      {order: 8,  urdf_joint: thigh_hl_to_knee_hl_j,   axis_sign: -1, lower_rad: 0.4,  upper_rad: 2.7, torque_limit_nm: 26.0, velocity_limit_radps: 25.8, command_kp: 40.0, command_kd: 1.0}
  HR_hip_abad:  {order: 9,  urdf_joint: torso_to_abduct_hr_j,    axis_sign: 1,  lower_rad: -0.8, upper_rad: 0.8, torque_limit_nm: 17.0, velocity_limit_radps: 40.0, command_kp: 40.0, command_kd: 1.0}
  HR_hip_pitch: {order: 10, urdf_joint: abduct_hr_to_thigh_hr_j, axis_sign: -1, lower_rad: -2.0, upper_rad: 1.6, torque_limit_nm: 17.0, velocity_limit_radps: 40.0, command_kp: 40.0, command_kd: 1.0}
  HR_knee:      {order: 11, urdf_joint: thigh_hr_to_knee_hr_j,   axis_sign: -1, lower_rad: 0.4,  upper_rad: 2.7, torque_limit_nm: 26.0, velocity_limit_radps: 25.8, command_kp: 40.0, command_kd: 1.0}
leg_controller:                    # chosen, as panther's scaled to the heavier robot
  swing_kp_cartesian_npm: [500.0, 500.0, 500.0]
  swing_kd_cartesian_nspm: [10.0, 10.0, 10.0]
  swing_joint_kp: 10.0             # N m/rad
  swing_joint_kd: 0.5              # N m s/rad
  stance_joint_kd: 2.0             # N m s/rad: at 0.2 the robot cannot stand under torque control (roll diverges in 0.1 s); 1.0 still rolled
  stance_damping_filter_s: 0.1     # s: the no-slip damping target from the low-passed body velocity (unfiltered: rocks at ~10 Hz and falls standing)
estimator:                         # chosen, as panther's
  process_accel_density: 0.5        # m s^-2 / sqrt(Hz)
  process_position_density: 0.002   # m / sqrt(Hz)
  process_foot_stance_density: 0.002  # m / sqrt(Hz)
  process_foot_swing_density: 10.0  # m / sqrt(Hz)
  foot_position_std_m: 0.005
  foot_velocity_std_mps: 0.05
  foot_height_std_m: 0.01
  velocity_gate_chi2: 16.0          # 3 dof 99.9 %: drops planned-stance feet that still move
  ground_height_m: 0.0
