description: 'Back flip with twist off a slope (Ding, Pandala & Park 2019, Sec. III-A-3): SRB trajectory
  optimization, srbmpc_ros.tools.flip_trajopt'
robot: panther
alpha_deg: 45.0
alpha_rad: 0.7853981633974483
mu: 0.8
fn_max_n: 215.82000000000002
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
- [-0.459603642541, -0.057324754346, 0.0]
- [-0.459603642541, 0.130675245654, 0.0]
- [-0.158603642541, -0.057324754346, 0.0]
- [-0.158603642541, 0.130675245654, 0.0]
solver:
  return_status: Solve_Succeeded
  iterations: 283
  wall_time_s: 68.91
  objective: 13.155286726956884
  variables: 3618
  constraints: 5371
  stage1: {return_status: Solve_Succeeded, iterations: 166, wall_time_s: 47.867, objective: 6.668346775975654,
    variables: 3618, constraints: 5310}
  stage2: {return_status: Solve_Succeeded, iterations: 117, wall_time_s: 21.043, objective: 13.155286726956884,
    variables: 3618, constraints: 5371}
  casadi: 3.8.2
  nlp: ipopt + mumps
  transcription: multiple shooting, one RK4 step per interval, piecewise-constant world-frame forces
summary:
  peak_force_per_leg_n: {FL: 230.52, FR: 235.02, HL: 289.15, HR: 100.33}
  peak_body_rate_radps: 27.99
  takeoff_velocity_mps: [-0.7629, 0.0379, 1.2476]
  takeoff_w_body_radps: [-2.4175, 17.3211, 15.8406]
  touchdown_position_m: [-0.3091, 0.0367, 0.2]
  touchdown_velocity_mps: [-0.7629, 0.0379, -1.6954]
  touchdown_w_body_radps: [10.7528, 18.2693, 12.7463]
  final_velocity_mps: [-0.6711, 0.0326, 0.2588]
  final_w_body_radps: [0.1243, 0.9492, -0.1799]
  touchdown_error_deg_for_0p1_radps_takeoff_rate_error_+x-x+y-y+z-z: [0.177, 0.178, 1.641, 1.629, 0.922,
    0.917]
  flight_min_pitch_momentum_fraction: 0.85
parameters: {alpha_rad: 0.7853981633974483, x_contact_m: 0.15, dt_s: 0.005, t_front_liftoff_s: 0.1, t_hind_liftoff_s: 0.2,
  t_touchdown_s: 0.5, t_end_s: 0.6, mu: 0.8, fn_max_factor: 4.0, reach_m: 0.27, leg_below_m: 0.0, clearance_m: 0.1,
  landing_x_max_m: -0.02, w_max_radps: 40.0, weight_effort: 1.0, weight_rate: 0.5, weight_axis: 10.0,
  pitch_fraction: 0.85, weight_final_v: 10.0, weight_final_w: 0.5, weight_final_R: 1.0}
made_by: python -m srbmpc_ros.tools.flip_trajopt
git_revision: 38da4ada65fbbd5e7259b5d6f85117ef5b21a3c1
