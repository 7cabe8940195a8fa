# panther on MIT-protocol motors (bgkatz motorcontrol fw 2.0 / CubeMars MIT mode):
# 4 buses, 3 motors each. Schema: docs/hardware.md. mit_ranges are the FIRMWARE's packing
# ranges (motor side) and must match the motor's firmware; gear_ratio is the transmission
# after the motor's output (knee belt 1.5). Values are placeholders [verify].
protocol: mit
bitrate: 1000000
master_id: 0              # CAN_MASTER: replies come on id 0
buses: [can0, can1, can2, can3]
feedback_loss_cycles: 10   # 20 ms at 500 Hz: Python thread jitter on a busy host is ~10 ms
# The firmware's CAN_TIMEOUT (set in its serial setup menu, not over CAN [verify]): the motor
# goes limp (kp = kd = t = 0) this long after the last command. Must be <= 20 ms.
can_timeout_s: 0.02
defaults:
  velocity_limit_radps: 25.0
  damping_kd: 0.8
  command_kp: 20.0
  command_kd: 0.5
  zero_offset_rad: 0.0
  mit_ranges: {p: [-12.5, 12.5], v: [-65.0, 65.0], kp: [0.0, 500.0], kd: [0.0, 5.0], t: [-18.0, 18.0]}
joints:
  FL_hip_abad: {bus: can0, id: 1, sign: 1, gear_ratio: 1.0, torque_limit_nm: 17.0, position_limits_rad: [-0.8, 0.8]}
  FL_hip_pitch: {bus: can0, id: 2, sign: 1, gear_ratio: 1.0, torque_limit_nm: 17.0, position_limits_rad: [-1.6, 1.6]}
  FL_knee: {bus: can0, id: 3, sign: 1, gear_ratio: 1.5, torque_limit_nm: 25.0, position_limits_rad: [-2.7, 0.2]}
  FR_hip_abad: {bus: can1, id: 1, sign: -1, gear_ratio: 1.0, torque_limit_nm: 17.0, position_limits_rad: [-0.8, 0.8]}
  FR_hip_pitch: {bus: can1, id: 2, sign: -1, gear_ratio: 1.0, torque_limit_nm: 17.0, position_limits_rad: [-1.6, 1.6]}
  FR_knee: {bus: can1, id: 3, sign: -1, gear_ratio: 1.5, torque_limit_nm: 25.0, position_limits_rad: [-2.7, 0.2]}
  HL_hip_abad: {bus: can2, id: 1, sign: 1, gear_ratio: 1.0, torque_limit_nm: 17.0, position_limits_rad: [-0.8, 0.8]}
  HL_hip_pitch: {bus: can2, id: 2, sign: 1, gear_ratio: 1.0, torque_limit_nm: 17.0, position_limits_rad: [-1.6, 1.6]}
  HL_knee: {bus: can2, id: 3, sign: 1, gear_ratio: 1.5, torque_limit_nm: 25.0, position_limits_rad: [-2.7, 0.2]}
  HR_hip_abad: {bus: can3, id: 1, sign: -1, gear_ratio: 1.0, torque_limit_nm: 17.0, position_limits_rad: [-0.8, 0.8]}
  HR_hip_pitch: {bus: can3, id: 2, sign: -1, gear_ratio: 1.0, torque_limit_nm: 17.0, position_limits_rad: [-1.6, 1.6]}
  HR_knee: {bus: can3, id: 3, sign: -1, gear_ratio: 1.5, torque_limit_nm: 25.0, position_limits_rad: [-2.7, 0.2]}
