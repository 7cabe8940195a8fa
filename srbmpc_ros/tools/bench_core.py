"""The `core_only` row of srbmpc_bench_stack: the stack's core computations and PyBullet in
a plain Python loop, no ROS (the floor of the node stack's cost).

What runs, in the lock-step order of the node stack and at the rates the nodes declare as
their defaults (nodes/parameters.py; nothing here repeats a rate): PyBullet stepped at
physics_dt_s with the joint command law (PyBulletWorld.step), the IMU read at imu_rate_hz and
the encoders at joint_state_rate_hz, the ground truth read at
ground_truth_rate_hz (the sim node publishes it; its foot forces only when subscribed,
which nothing is here), and per joint-state sample at t:
core.sensor_fusion (estimator with the plan stamped before t) -> the gait scheduler's plan
and footholds when due (core.gait_scheduler.GaitScheduler) -> core.locomotion.GaitMpc on
that plan, its footholds and the ground plane under the stance feet when an MPC step is due
-> core.leg_controller.LegController -> the command applied until the next sample.
Latency = wall time from the sensor read to the command (the answer time; lock-step, so no
deadline is ever missed).
"""
import time
from typing import Dict, Sequence

import numpy as np

from ..core.contact_trust import ContactTrust
from ..core.gait import load_gait
from ..core.gait_scheduler import GaitScheduler, SchedulerInputs
from ..core.ground_plane import GroundPlaneEstimator, contact_points_world
from ..core.leg_controller import LegController, LegControllerGains, LegInputs
from ..core.leg_kinematics import LegKinematics, joint_names, joint_table
from ..core.locomotion import GaitMpc, GaitMpcConfig, LocomotionInputs
from ..core.mpc import MpcSettings
from ..core.reference import Command
from ..core.robot import load_robot
from ..core.sensor_fusion import FusionSettings, SensorFusion
from ..core.srb_dynamics import RigidBodyState
from ..core.weights import load_weights
from ..core.state_estimator import StateEstimator
from ..nodes import parameters
from ..sim.pybullet_world import ImuNoise, PyBulletWorld
from .run_data import fallen, ground_relative

NS_PER_S = 1_000_000_000


def defaults(table: Sequence[parameters.Param]) -> Dict[str, object]:
    """{name: declared default} of a node's parameter table."""
    return {param.name: param.default for param in table}


def _steps(physics_dt_s: float, rate_hz: float) -> int:
    return max(1, int(round(1.0 / (rate_hz * physics_dt_s))))


def run_core(duration_s: float, vx: float = 0.3, robot_name: str = '') -> dict:
    """Trot at vx for duration_s sim seconds; the row's figures (rtf, latency, distance)."""
    sim, est = defaults(parameters.SIM), defaults(parameters.ESTIMATOR)
    sch, mpc_p = defaults(parameters.SCHEDULER), defaults(parameters.MPC)
    leg_p = defaults(parameters.LEG_CONTROLLER)
    robot = load_robot(robot_name or sim['robot'])
    dt = float(sim['physics_dt_s'])
    noise = ImuNoise(float(np.deg2rad(sim['imu_orientation_noise_deg'])),
                     sim['imu_gyro_noise_radps'], sim['imu_accel_noise_mps2'],
                     tuple(np.deg2rad(sim['imu_orientation_bias_deg'])),
                     tuple(sim['imu_gyro_bias_radps']), tuple(sim['imu_accel_bias_mps2']))
    world = PyBulletWorld(robot, dt_s=dt, slope_rad=sim['slope_rad'],
                          friction=sim['friction'], seed=sim['seed'], imu_noise=noise)
    try:
        if list(world.joints.names) != joint_names():
            raise RuntimeError('core_only assumes the world joints in the project joint order')
        js_steps = _steps(dt, sim['joint_state_rate_hz'])
        imu_steps = _steps(dt, sim['imu_rate_hz'])
        truth_steps = _steps(dt, sim['ground_truth_rate_hz'])
        estimator = StateEstimator.from_robot(robot)
        trust = ContactTrust(estimator.settings.contact_trust_ramp_s)
        fusion = SensorFusion(estimator, FusionSettings(
            imu_period_s=1.0 / est['imu_rate_hz'], imu_timeout_s=est['imu_timeout_s']))
        gait = load_gait(sch['gait'])
        scheduler = GaitScheduler(robot, gait, sch['plan_step_s'], sch['plan_horizon_s'])
        plan_step_ns = scheduler.step_ns
        settings = MpcSettings(formulation=mpc_p['formulation'], solver=mpc_p['solver'],
                               mu=mpc_p['mu'], fz_max_factor=mpc_p['fz_max_factor'])
        mpc = GaitMpc(robot, gait, GaitMpcConfig(
            settings, mpc_p['horizon'] or None, mpc_p['dt_s'] or None,
            load_weights(mpc_p['weights']) if mpc_p['weights'] else None))
        mpc_step_ns = int(round(mpc.dt_s * NS_PER_S))
        ground_plane = None
        kinematics = LegKinematics.from_robot(robot)
        foot_radius = float(robot.description.get('foot_radius_m', 0.0))
        controller = LegController(kinematics, LegControllerGains.from_robot(robot),
                                   foot_radius, joint_table(robot).torque_limit_nm)
        swing_height = leg_p['swing_height_m'] or gait.swing_height_m
        height = mpc_p['height_m'] or robot.nominal_height_m
        command = Command(vx=vx, height_m=height)
        plan, footholds, grf, grf_t = None, None, None, None
        plan_due, mpc_due, mpc_reset = 0, 0, False
        latencies = []
        n_steps = int(round(duration_s / dt))
        p0 = world.ground_truth().p_world
        start, start_cpu = time.monotonic(), time.process_time()
        step = 0
        while True:
            t_ns = int(round(step * dt * NS_PER_S))
            wall0 = time.monotonic()
            fusion.add_imu(world.imu())
            js = world.joint_state()
            # the estimator: stance trust from the plan stamped before t (all feet without one)
            contact, trusted = np.ones(4, dtype=bool), np.ones(4)
            if plan is not None and plan.t_ns < t_ns < plan.t_ns + plan.horizon_ns:
                planned = plan.at(t_ns)
                contact, trusted = planned.contact, trust.update(t_ns / NS_PER_S, planned)
            estimate = fusion.add_joints(t_ns / NS_PER_S, js.q_rad, js.qd_radps, trusted)
            if estimate is None:
                raise RuntimeError(f'core_only: no estimate at t = {t_ns} ns')
            # the scheduler's and the MPC's ground: a plane through the feet's contacts
            feet = contact_points_world(estimate.p_world, estimate.R_world_body,
                                        kinematics.foot_positions(js.q_rad), foot_radius)
            if ground_plane is None:
                ground_plane = GroundPlaneEstimator(feet)
            elif t_ns >= plan_due or t_ns >= mpc_due:
                ground_plane.update(t_ns / NS_PER_S, feet, contact)
            if t_ns >= plan_due:
                if plan is None:
                    scheduler.reset(t_ns / NS_PER_S)
                scheduled = scheduler.update(t_ns / NS_PER_S, SchedulerInputs(
                    estimate.p_world, estimate.v_world, estimate.R_world_body, command,
                    ground_plane.plane))
                plan, footholds = scheduled.plan, scheduled.footholds_world
                plan_due = t_ns + plan_step_ns
            if t_ns >= mpc_due:
                state = RigidBodyState(estimate.p_world, estimate.v_world,
                                       estimate.R_world_body, estimate.w_body)
                if not mpc_reset:
                    mpc.reset(t_ns / NS_PER_S, state)
                    mpc_reset = True
                out = mpc.update(t_ns / NS_PER_S, LocomotionInputs(
                    state, feet, command, plan, footholds, ground_plane.plane))
                grf = out.mpc.force_horizon(mpc.settings.horizon)
                grf_t = t_ns
                mpc_due = t_ns + mpc_step_ns
            now = plan.at(t_ns)
            k = min((t_ns - grf_t) // mpc_step_ns, grf.shape[0] - 1)
            joint_command = controller.update(t_ns / NS_PER_S, LegInputs(
                js.q_rad, js.qd_radps, estimate.p_world, estimate.v_world,
                estimate.R_world_body, estimate.w_body, now.contact, now.swing_progress,
                now.swing_duration_s, footholds, np.where(now.contact[:, None], grf[k], 0.0),
                swing_height)).command
            latencies.append(time.monotonic() - wall0)
            if step >= n_steps:
                break
            for _ in range(js_steps):
                world.step(joint_command)
                step += 1
                if step % imu_steps == 0 and step % js_steps:
                    fusion.add_imu(world.imu())
                if step % truth_steps == 0:   # the sim node's foot contacts: only when
                    world.ground_truth()      # subscribed, which nothing is in the benchmark
        wall = time.monotonic() - start
        cpu = time.process_time() - start_cpu
        truth = world.ground_truth()
        latency_ms = np.array(latencies) * 1e3
        return {'sim_s': n_steps * dt, 'wall_s': wall, 'rtf': n_steps * dt / wall,
                'latency_median_ms': float(np.median(latency_ms)),
                'latency_p99_ms': float(np.percentile(latency_ms, 99)),
                'deadline_miss_fraction': 0.0, 'samples': len(latencies), 'cpu_s': cpu,
                'distance_m': float(truth.p_world[0] - p0[0]),
                'final_height_m': float(truth.p_world[2]),
                'fell': bool(fallen(*ground_relative(truth.p_world[None],
                                                     truth.R_world_body[None, :, 2]),
                                    robot.nominal_height_m)[0])}
    finally:
        world.close()
