# panther on Elmo Gold (CiA 402, cyclic synchronous torque): 4 buses, 3 drives each.
# Schema: docs/hardware.md. Joint side: rad, rad/s, N m; rated_torque_nm is the MOTOR's
# rated torque (0x6076). Gear ratios, CPR, torques and offsets are placeholders [verify]:
# calibrate zero_offset_counts on the robot (raw count at the joint's zero).
protocol: cia402
bitrate: 1000000
master_id: 100           # host heartbeat 0x700 + 100
buses: [can0, can1, can2, can3]   # one per leg, FL FR HL HR
feedback_layout: compact   # TPDO1 = statusword + position + torque; velocity on the host
feedback_loss_cycles: 10   # 20 ms at 500 Hz: Python thread jitter on a busy host is ~10 ms
abort_connection_option: 1   # 0x6007: fault on master heartbeat loss (0 'none' is refused)
boot_timeout_s: 1.0
heartbeat:
  master_period_s: 0.005       # the host's heartbeat; at most half the consumer time
  drive_period_s: 0.05         # each drive's heartbeat, judged by the host (host_timeout_s)
  drive_consumer_timeout_s: 0.02   # 0x1016: the drive stops 20 ms after the host (<= 20 ms)
  host_timeout_s: 0.25
defaults:
  counts_per_rev: 16384
  encoder_side: motor
  rated_torque_nm: 0.6
  velocity_limit_radps: 25.0
  damping_kd: 0.8
  command_kp: 20.0
  command_kd: 0.5
  zero_offset_counts: 0
joints:
  FL_hip_abad: {bus: can0, id: 1, sign: 1, gear_ratio: 9.0, torque_limit_nm: 15.0, position_limits_rad: [-0.8, 0.8]}
  FL_hip_pitch: {bus: can0, id: 2, sign: 1, gear_ratio: 9.0, torque_limit_nm: 15.0, position_limits_rad: [-1.6, 1.6]}
  FL_knee: {bus: can0, id: 3, sign: 1, gear_ratio: 13.5, torque_limit_nm: 20.0, position_limits_rad: [-2.7, 0.2]}
  FR_hip_abad: {bus: can1, id: 1, sign: -1, gear_ratio: 9.0, torque_limit_nm: 15.0, position_limits_rad: [-0.8, 0.8]}
  FR_hip_pitch: {bus: can1, id: 2, sign: -1, gear_ratio: 9.0, torque_limit_nm: 15.0, position_limits_rad: [-1.6, 1.6]}
  FR_knee: {bus: can1, id: 3, sign: -1, gear_ratio: 13.5, torque_limit_nm: 20.0, position_limits_rad: [-2.7, 0.2]}
  HL_hip_abad: {bus: can2, id: 1, sign: 1, gear_ratio: 9.0, torque_limit_nm: 15.0, position_limits_rad: [-0.8, 0.8]}
  HL_hip_pitch: {bus: can2, id: 2, sign: 1, gear_ratio: 9.0, torque_limit_nm: 15.0, position_limits_rad: [-1.6, 1.6]}
  HL_knee: {bus: can2, id: 3, sign: 1, gear_ratio: 13.5, torque_limit_nm: 20.0, position_limits_rad: [-2.7, 0.2]}
  HR_hip_abad: {bus: can3, id: 1, sign: -1, gear_ratio: 9.0, torque_limit_nm: 15.0, position_limits_rad: [-0.8, 0.8]}
  HR_hip_pitch: {bus: can3, id: 2, sign: -1, gear_ratio: 9.0, torque_limit_nm: 15.0, position_limits_rad: [-1.6, 1.6]}
  HR_knee: {bus: can3, id: 3, sign: -1, gear_ratio: 13.5, torque_limit_nm: 20.0, position_limits_rad: [-2.7, 0.2]}
