"""Leg kinematics: FK against the URDFs in PyBullet, Jacobian against finite differences,
IK round trip, stance torque sign convention, and the core staying free of PyBullet."""
import subprocess
import sys

import numpy as np
import pytest

from srbmpc_ros.core.leg_kinematics import (NUM_JOINTS, LegKinematics, joint_table,
                                            leg_slice, nominal_joint_angles, stance_torques)
from srbmpc_ros.core.robot import load_robot
from srbmpc_ros.core.so3 import exp

ROBOTS = ('panther', 'mini_cheetah')
FK_TOL_M = 1e-6            # PyBullet stores poses in float64; URDF numbers are exact
JACOBIAN_TOL = 1e-7        # central differences, step 1e-6 rad
IK_TOL_RAD = 1e-9
SAMPLES = 25


def random_angles(robot, rng, samples):
    """Joint vectors (samples, 12) drawn inside the description's joint limits."""
    table = joint_table(robot)
    return rng.uniform(table.lower_rad, table.upper_rad, size=(samples, NUM_JOINTS))


@pytest.mark.parametrize('name', ROBOTS)
def test_forward_kinematics_matches_the_urdf_in_pybullet(name):
    from srbmpc_ros.sim.pybullet_world import PyBulletWorld, ImuNoise
    rng = np.random.default_rng(7)
    with PyBulletWorld(name, imu_noise=ImuNoise.perfect()) as world:
        kinematics = world.kinematics
        for q in random_angles(world.robot, rng, SAMPLES):
            R = exp(rng.normal(0.0, 0.5, 3))
            p = rng.normal(0.0, 0.3, 3) + np.array([0.0, 0.0, 2.0])  # in the air
            world.reset(q, p, quat_xyzw=_quat(R))
            expected = p + kinematics.foot_positions(q) @ R.T
            np.testing.assert_allclose(world.foot_positions_world(), expected, atol=FK_TOL_M)


def _quat(R):
    from scipy.spatial.transform import Rotation
    return Rotation.from_matrix(R).as_quat()


@pytest.mark.parametrize('name', ROBOTS)
def test_jacobian_matches_central_differences(name):
    robot = load_robot(name)
    kinematics = LegKinematics.from_robot(robot)
    rng = np.random.default_rng(3)
    step = 1e-6
    for q in random_angles(robot, rng, SAMPLES):
        for leg in range(4):
            q_leg = q[leg_slice(leg)]
            numeric = np.column_stack([
                (kinematics.foot_position(leg, q_leg + step * e)
                 - kinematics.foot_position(leg, q_leg - step * e)) / (2 * step)
                for e in np.eye(3)])
            np.testing.assert_allclose(kinematics.jacobian(leg, q_leg), numeric,
                                       atol=JACOBIAN_TOL)


@pytest.mark.parametrize('name', ROBOTS)
def test_inverse_kinematics_round_trip(name):
    robot = load_robot(name)
    kinematics = LegKinematics.from_robot(robot)
    rng = np.random.default_rng(11)
    checked = 0
    for q in random_angles(robot, rng, 4 * SAMPLES):
        for leg in range(4):
            q_leg = q[leg_slice(leg)]
            geometry = kinematics.legs[leg]
            t1, t2 = geometry.axis_signs[1:] * q_leg[1:]
            # The IK's branch: foot below the ab/ad axis in the leg plane.
            if -geometry.thigh_m * np.cos(t1) - geometry.shank_m * np.cos(t1 + t2) >= -0.02:
                continue
            target = kinematics.foot_position(leg, q_leg)
            assert kinematics.reachable(leg, target)
            np.testing.assert_allclose(kinematics.inverse(leg, target), q_leg, atol=IK_TOL_RAD)
            checked += 1
    assert checked > SAMPLES


@pytest.mark.parametrize('name', ROBOTS)
def test_nominal_angles_put_the_feet_on_the_nominal_footholds(name):
    robot = load_robot(name)
    kinematics = LegKinematics.from_robot(robot)
    feet = kinematics.foot_positions(nominal_joint_angles(robot))
    radius = robot.description['foot_radius_m']
    expected = robot.nominal_feet_body + np.array([0.0, 0.0, radius])
    np.testing.assert_allclose(feet, expected, atol=2e-4)  # angles stored to 1e-4 rad


@pytest.mark.parametrize('name', ROBOTS)
def test_shank_angular_velocity_matches_the_rotation_of_the_shank(name):
    """Against d/dt of the shank orientation R_x(theta0) R_y(theta1 + theta2)."""
    from srbmpc_ros.core.so3 import log, rot_x, rot_y
    robot = load_robot(name)
    kinematics = LegKinematics.from_robot(robot)
    rng = np.random.default_rng(9)
    step_s = 1e-6

    def shank(leg, q_leg):
        t0, t1, t2 = kinematics.legs[leg].axis_signs * q_leg
        return rot_x(t0) @ rot_y(t1 + t2)

    for q in random_angles(robot, rng, 10):
        qd = rng.normal(0.0, 3.0, 12)
        for leg in range(4):
            q_leg, qd_leg = q[leg_slice(leg)], qd[leg_slice(leg)]
            before = shank(leg, q_leg - step_s * qd_leg)
            after = shank(leg, q_leg + step_s * qd_leg)
            w_shank_frame = log(before.T @ after) / (2 * step_s)
            np.testing.assert_allclose(kinematics.shank_angular_velocity(leg, q_leg, qd_leg),
                                       shank(leg, q_leg) @ w_shank_frame, atol=1e-6)


def test_unreachable_target_gives_the_nearest_stretched_leg():
    robot = load_robot('panther')
    kinematics = LegKinematics.from_robot(robot)
    hip = robot.hip_positions_body[0]
    far = hip + np.array([0.0, 0.0, -1.0])
    assert not kinematics.reachable(0, far)
    q = kinematics.inverse(0, far)
    reach = robot.link_lengths_m['thigh'] + robot.link_lengths_m['shank']
    np.testing.assert_allclose(kinematics.foot_position(0, q), hip + [0.0, 0.0, -reach],
                               atol=1e-6)


def test_stance_torques_deliver_the_power_of_the_foot_pushing_on_the_ground():
    robot = load_robot('mini_cheetah')
    kinematics = LegKinematics.from_robot(robot)
    rng = np.random.default_rng(5)
    q = nominal_joint_angles(robot) + rng.normal(0.0, 0.1, NUM_JOINTS)
    J = kinematics.jacobians(q)
    R = exp(rng.normal(0.0, 0.2, 3))
    f_world = rng.normal(0.0, 20.0, (4, 3))
    tau = stance_torques(J, R, f_world)
    for leg in range(4):
        np.testing.assert_allclose(tau[leg], stance_torques(J[leg], R, f_world[leg]))
        np.testing.assert_allclose(tau[leg], -J[leg].T @ R.T @ f_world[leg])
        # Motor power tau . qd equals the power of the foot's force on the ground (-f) along
        # the foot's velocity relative to the body, R J qd.
        qd = rng.normal(0.0, 1.0, 3)
        assert tau[leg] @ qd == pytest.approx(-f_world[leg] @ (R @ J[leg] @ qd))


def test_core_modules_import_without_pybullet():
    code = ('import sys\n'
            'for name in ("pybullet", "pybullet_data", "rclpy", "can"):\n'
            '    sys.modules[name] = None\n'
            'import srbmpc_ros.core.leg_kinematics, srbmpc_ros.core.swing\n'
            'import srbmpc_ros.core.state_estimator\n')
    subprocess.run([sys.executable, '-c', code], check=True)
