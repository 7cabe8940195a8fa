# panther_flip: NOT the paper's robot's actuators. panther (panther.yaml) with stronger joints
# and wider ranges, for the back flip in PyBullet only. Why: the flip reference
# (config/flip/flip_twist_45.csv, a single-rigid-body optimization with no leg model) needs,
# through the leg IK and tau = -J^T R^T f (tools/flip_feasibility.py), up to 29 / 33 / 22 N m
# (ab/ad, hip, knee) against panther's chosen 8 N m, and 61 of its 204 stance foot samples
# are outside panther's joint ranges (ab/ad up to +-1.76 rad, hip pitch up to 2.59 rad).
# Only the differences are here (core.robot.load_robot merges them onto panther's; the
# PyBullet world applies the description's joint ranges, not the URDF's):
# torque_limit_nm 8 -> 35 on every joint; ab/ad range +-0.7 -> +-1.8 rad; hip pitch upper
# 2.4 -> 2.8 rad.
extends: panther
name: panther_flip
joints:
  FL_hip_abad:  {lower_rad: -1.8, upper_rad: 1.8, torque_limit_nm: 35.0}
  FL_hip_pitch: {upper_rad: 2.8, torque_limit_nm: 35.0}
  FL_knee:      {torque_limit_nm: 35.0}
  FR_hip_abad:  {lower_rad: -1.8, upper_rad: 1.8, torque_limit_nm: 35.0}
  FR_hip_pitch: {upper_rad: 2.8, torque_limit_nm: 35.0}
  FR_knee:      {torque_limit_nm: 35.0}
  HL_hip_abad:  {lower_rad: -1.8, upper_rad: 1.8, torque_limit_nm: 35.0}
  HL_hip_pitch: {upper_rad: 2.8, torque_limit_nm: 35.0}
  HL_knee:      {torque_limit_nm: 35.0}
  HR_hip_abad:  {lower_rad: -1.8, upper_rad: 1.8, torque_limit_nm: 35.0}
  HR_hip_pitch: {upper_rad: 2.8, torque_limit_nm: 35.0}
  HR_knee:      {torque_limit_nm: 35.0}
