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
    CoM at h_nom; feet on z = 0 within landing_offset_max_m (x, y) of under the hips', contact_normal: 'ramp
    feet (t < t_hind_liftoff): n; landing feet: (0, 0, 1)'}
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
- [-1.088064182173, -0.388809572503, 0.0]
- [-1.088064181796, -0.022186077725, 0.0]
- [-0.745216786902, -0.43652336076, 0.0]
- [-0.787064181562, -0.070539410344, 0.0]
solver:
  return_status: Solve_Succeeded
  iterations: 373
  wall_time_s: 194.807
  objective: 7.235031100921302
  variables: 3626
  constraints: 5441
  stage:
    body_y_tilt_max_deg: 25.0
    vertical_node: [86, 1.0]
    pitch_fraction: 0.85
  stages:
  - return_status: Solve_Succeeded
    iterations: 184
    wall_time_s: 97.438
    objective: 2.3934781050806233
    variables: 3626
    constraints: 5318
    stage: {body_y_tilt_max_deg: null, vertical_node: null, pitch_fraction: null}
  - return_status: Solve_Succeeded
    iterations: 50
    wall_time_s: 29.791
    objective: 2.424145469600677
    variables: 3626
    constraints: 5379
    stage: {body_y_tilt_max_deg: 40.0, vertical_node: null, pitch_fraction: null}
  - return_status: Solve_Succeeded
    iterations: 53
    wall_time_s: 23.601
    objective: 4.211853333374338
    variables: 3626
    constraints: 5379
    stage: {body_y_tilt_max_deg: 25.0, vertical_node: null, pitch_fraction: null}
  - return_status: Solve_Succeeded
    iterations: 39
    wall_time_s: 20.608
    objective: 5.248952429890256
    variables: 3626
    constraints: 5380
    stage:
      body_y_tilt_max_deg: 25.0
      vertical_node: [86, 1.0]
      pitch_fraction: null
  - return_status: Solve_Succeeded
    iterations: 47
    wall_time_s: 23.369
    objective: 7.235031100921302
    variables: 3626
    constraints: 5441
    stage:
      body_y_tilt_max_deg: 25.0
      vertical_node: [86, 1.0]
      pitch_fraction: 0.85
  casadi: 3.8.2
  nlp: ipopt + mumps
  transcription: multiple shooting, one RK4 step per interval, piecewise-constant world-frame forces
summary:
  max_abs_zyx_pitch_deg: 84.0
  max_abs_zyx_pitch_t_s: 0.43
  flight_max_body_y_tilt_deg: 24.732
  peak_force_per_leg_n: {FL: 163.76, FR: 139.89, HL: 190.67, HR: 166.25}
  peak_body_rate_radps: 31.668
  takeoff_velocity_mps: [-2.0087, -0.6993, 1.227]
  takeoff_w_body_radps: [8.0223, 18.1822, 14.6413]
  touchdown_position_m: [-0.7876, -0.2182, 0.2]
  touchdown_velocity_mps: [-2.0087, -0.6993, -1.716]
  touchdown_w_body_radps: [18.0556, 20.2739, 1.8817]
  final_velocity_mps: [-0.2145, -0.0515, 0.2055]
  final_w_body_radps: [0.0463, 0.1698, -0.0436]
  touchdown_error_deg_for_0p1_radps_takeoff_rate_error_+x-x+y-y+z-z: [0.184, 0.183, 1.847, 1.847, 0.851,
    0.846]
  flight_min_pitch_momentum_fraction: 0.85
parameters:
  alpha_rad: 0.7853981633974483
  x_contact_m: 0.15
  dt_s: 0.005
  t_front_liftoff_s: 0.1
  t_hind_liftoff_s: 0.2
  t_touchdown_s: 0.5
  t_end_s: 0.6
  mu: 0.8
  fn_max_factor: 2.5
  reach_m: 0.27
  leg_below_m: 0.0
  clearance_m: 0.1
  landing_x_max_m: -0.02
  w_max_radps: 40.0
  weight_effort: 1.0
  weight_rate: 0.5
  weight_axis: 10.0
  pitch_fraction: 0.85
  body_y_tilt_schedule_deg: [40.0, 25.0]
  pitch_passage_deg: 84.0
  landing_offset_max_m: 0.15
  weight_final_v: 10.0
  weight_final_w: 0.5
  weight_final_R: 1.0
made_by: python -m srbmpc_ros.tools.flip_trajopt
git_revision: b298838a70f1a45fe4711cb64177fda667a80437
