description: 'Back flip with twist off a slope (Ding, Pandala & Park 2019, Sec. III-A-3): SRB trajectory
  optimization, srbmpc_ros.tools.flip_trajopt'
robot: panther
alpha_deg: 45.0
alpha_rad: 0.7853981633974483
mu: 0.8
fn_max_n: 134.88750000000002
reach_m: 0.27
x_contact_m: 0.15
dt_s: 0.005
geometry: {frame: 'world x forward/uphill, y left, z up; R = R_world_body; w in body frame', ramp: z =
    x tan(alpha) for x >= 0; flat ground z = 0 for x < 0, ramp_normal: 'n = (-sin a, 0, cos a); tangents
    t = (cos a, 0, sin a), e_y', initial_pose: 'R0 = Ry(-alpha), at rest; CoM = c + h_nom n, c = (x_c,
    0, x_c tan a); feet c + hx t + hy e_y (hip x/y offsets)', touchdown_pose: 'R(t_touchdown) = Rz(pi);
    CoM at h_nom; feet under the hips, z = 0', contact_normal: 'ramp feet (t < t_hind_liftoff): n; landing
    feet: (0, 0, 1)'}
phases_s:
  four_feet_ramp: [0.0, 0.1]
  hind_feet_ramp: [0.1, 0.2]
  flight: [0.2, 0.5]
  four_feet_flat: [0.5, 0.6]
phase_intervals:
  four_ramp: [0, 20]
  hind_ramp: [20, 40]
  flight: [40, 100]
  four_flat: [100, 120]
landing_phase: optimized (braking on four fixed feet), not a hold
row_convention: u, contact, feet of row k act on [t_k, t_k+1); last row repeats; swing feet = nominal
  body-frame feet, zero force
initial_foot_positions_m:
- [0.256419570569, 0.094, 0.256419570569]
- [0.256419570569, -0.094, 0.256419570569]
- [0.043580429431, 0.094, 0.043580429431]
- [0.043580429431, -0.094, 0.043580429431]
landing_foot_positions_m:
- [-0.489602215847, -0.127931647053, 0.0]
- [-0.489602215847, 0.060068352947, 0.0]
- [-0.188602215847, -0.127931647053, 0.0]
- [-0.188602215847, 0.060068352947, 0.0]
solver:
  return_status: Solve_Succeeded
  iterations: 283
  wall_time_s: 100.71
  objective: 17.97475171008113
  variables: 3618
  constraints: 5371
  stage1: {return_status: Solve_Succeeded, iterations: 189, wall_time_s: 47.302, objective: 6.985686311977426,
    variables: 3618, constraints: 5310}
  stage2: {return_status: Solve_Succeeded, iterations: 94, wall_time_s: 53.408, objective: 17.97475171008113,
    variables: 3618, constraints: 5371}
  casadi: 3.8.2
  nlp: ipopt + mumps
  transcription: multiple shooting, one RK4 step per interval, piecewise-constant world-frame forces
summary:
  peak_force_per_leg_n: {FL: 184.17, FR: 151.11, HL: 203.68, HR: 88.52}
  peak_body_rate_radps: 27.502
  takeoff_velocity_mps: [-0.8391, -0.1808, 1.2573]
  takeoff_w_body_radps: [-1.1202, 17.2076, 15.8874]
  touchdown_position_m: [-0.3391, -0.0339, 0.2]
  touchdown_velocity_mps: [-0.8391, -0.1808, -1.6857]
  touchdown_w_body_radps: [11.3671, 18.3151, 12.2191]
  final_velocity_mps: [-0.8912, 0.0159, 0.2481]
  final_w_body_radps: [0.1678, 1.4639, -0.2734]
  touchdown_error_deg_for_0p1_radps_takeoff_rate_error_+x-x+y-y+z-z: [0.159, 0.16, 1.651, 1.639, 0.928,
    0.923]
  flight_min_pitch_momentum_fraction: 0.85
parameters: {alpha_rad: 0.7853981633974483, x_contact_m: 0.15, dt_s: 0.005, t_front_liftoff_s: 0.1, t_hind_liftoff_s: 0.2,
  t_touchdown_s: 0.5, t_end_s: 0.6, mu: 0.8, fn_max_factor: 2.5, reach_m: 0.27, leg_below_m: 0.0, clearance_m: 0.1,
  landing_x_max_m: -0.02, w_max_radps: 40.0, weight_effort: 1.0, weight_rate: 0.5, weight_axis: 10.0,
  pitch_fraction: 0.85, weight_final_v: 10.0, weight_final_w: 0.5, weight_final_R: 1.0}
made_by: python -m srbmpc_ros.tools.flip_trajopt
git_revision: f01d29c9a6721cf9a03dddd205c010e3368dc81e
