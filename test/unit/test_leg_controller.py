"""core.leg_controller: stance law, swing start, limits, no NaN."""
from dataclasses import replace

import numpy as np
import pytest

from srbmpc_ros.core.joint_command import command_torque
from srbmpc_ros.core.leg_controller import LegController, LegControllerGains, LegInputs
from srbmpc_ros.core.leg_kinematics import (LegKinematics, joint_table, nominal_joint_angles,
                                            stance_torques)
from srbmpc_ros.core.robot import load_robot
from srbmpc_ros.errors import ConfigError

ROBOT = load_robot('panther')
KIN = LegKinematics.from_robot(ROBOT)
GAINS = LegControllerGains.from_robot(ROBOT)
LIMITS = joint_table(ROBOT).torque_limit_nm
Q0 = nominal_joint_angles(ROBOT)
P0 = np.array([0.0, 0.0, ROBOT.nominal_height_m])


def _inputs(contact, forces, qd=np.zeros(12), progress=np.zeros(4), footholds=None):
    feet = P0 + KIN.foot_positions(Q0)
    if footholds is None:
        footholds = feet - [0.0, 0.0, 0.015]
    return LegInputs(Q0, qd, P0, np.zeros(3), np.eye(3), np.zeros(3), np.asarray(contact),
                     progress, np.full(4, 0.2), footholds, forces)


def _applied(command, q=Q0, qd=np.zeros(12)):
    """The torques the backend applies with this command (the joint command law)."""
    return command_torque(command, q, qd, np.zeros(12), np.zeros(12), LIMITS)


def test_stance_is_minus_jacobian_transpose_force_with_damping_on_the_backend():
    controller = LegController(KIN, GAINS, 0.015, LIMITS)
    forces = np.tile([1.0, -0.5, 13.0], (4, 1))
    qd = np.linspace(-1, 1, 12)
    out = controller.update(0.0, _inputs(np.ones(4, bool), forces, qd))
    command = out.command
    expected = stance_torques(KIN.jacobians(Q0), np.eye(3), forces).reshape(-1)
    np.testing.assert_allclose(command.effort_nm, expected, atol=1e-12)
    np.testing.assert_array_equal(command.kp, 0.0)      # stance legs need no joint PD
    np.testing.assert_allclose(_applied(command, qd=qd), expected - GAINS.stance_joint_kd * qd,
                               atol=1e-12)
    assert not out.nonfinite.any()


def test_swing_at_lift_off_holds_the_foot_and_limits_hold():
    controller = LegController(KIN, GAINS, 0.015, LIMITS)
    out = controller.update(0.0, _inputs(np.zeros(4, bool), np.zeros((4, 3))))
    np.testing.assert_allclose(_applied(out.command), 0.0, atol=1e-6)  # at lift-off, at rest
    np.testing.assert_allclose(out.command.q_des_rad, Q0, atol=1e-9)   # IK of the foot
    np.testing.assert_array_equal(out.command.kp, GAINS.swing_joint_kp)
    far = _inputs(np.zeros(4, bool), np.zeros((4, 3)), progress=np.full(4, 0.5),
                  footholds=np.full((4, 3), 5.0))
    out = controller.update(0.01, far)
    tau = _applied(out.command)
    assert np.all(np.abs(out.command.effort_nm) <= LIMITS + 1e-12)
    assert np.all(np.abs(tau) <= LIMITS + 1e-12) and np.all(np.isfinite(tau))


def test_swing_targets_follow_the_swing_curve():
    """Mid-swing the joint targets put the foot on the curve and move it with the curve's
    velocity: FK(q_des) = r_d and J(q_des) qd_des = v_rd (the backend's PD tracks them)."""
    from srbmpc_ros.core.swing import SwingTrajectory
    controller = LegController(KIN, GAINS, 0.015, LIMITS)
    lift = _inputs(np.zeros(4, bool), np.zeros((4, 3)))
    controller.update(0.0, lift)
    footholds = lift.footholds_world + [0.06, 0.0, 0.0]
    x = _inputs(np.zeros(4, bool), np.zeros((4, 3)), progress=np.full(4, 0.3),
                footholds=footholds)
    command = controller.update(0.06, x).command
    feet0 = P0 + KIN.foot_positions(Q0)
    for leg in range(4):
        curve = SwingTrajectory(feet0[leg], footholds[leg] + [0, 0, 0.015],
                                x.swing_height_m, 0.2).sample(0.3)
        q_leg = command.q_des_rad[3 * leg:3 * leg + 3]
        np.testing.assert_allclose(KIN.foot_position(leg, q_leg), curve.p_world - P0,
                                   atol=1e-9)
        np.testing.assert_allclose(KIN.jacobian(leg, q_leg) @
                                   command.qd_des_radps[3 * leg:3 * leg + 3],
                                   curve.v_world_mps, atol=1e-9)


def test_a_non_finite_leg_is_damped_and_reported():
    controller = LegController(KIN, GAINS, 0.015, LIMITS)
    forces = np.tile([0.0, 0.0, 13.0], (4, 1))
    forces[2] = np.nan
    out = controller.update(0.0, _inputs(np.ones(4, bool), forces))
    np.testing.assert_array_equal(out.nonfinite, [False, False, True, False])
    assert np.all(np.isfinite(out.command.effort_nm))
    np.testing.assert_array_equal(out.command.effort_nm[6:9], 0.0)
    assert np.all(out.command.kd[6:9] > 0.0)



def test_stance_damping_acts_on_slip_only():
    """A stance foot that stays put while the body moves over it gets exactly -J^T R^T f
    (the damping targets the no-slip joint velocity); a slipping one is damped."""
    controller = LegController(KIN, GAINS, 0.015, LIMITS)
    v_world, w_body = np.array([0.8, -0.1, 0.2]), np.array([0.3, -1.0, 0.5])
    forces = np.tile([2.0, 1.0, 14.0], (4, 1))
    x = _inputs(np.ones(4, bool), forces)
    x = LegInputs(x.q_rad, x.qd_radps, x.p_world, v_world, x.R_world_body, w_body, x.contact,
                  x.swing_progress, x.swing_duration_s, x.footholds_world, x.forces_world)
    command = controller.update(0.0, x).command
    feet, J = KIN.kinematics(Q0)
    qd_still = command.qd_des_radps.reshape(4, 3)
    # the foot does not move in the world: v + R (w x r + J qd) = 0
    foot_world_velocity = v_world + np.cross(w_body, feet) + np.einsum('lij,lj->li', J, qd_still)
    np.testing.assert_allclose(foot_world_velocity, 0.0, atol=1e-9)
    expected = stance_torques(J, np.eye(3), forces).reshape(-1)
    np.testing.assert_allclose(_applied(command, qd=qd_still.reshape(-1)), expected, atol=1e-9)
    slip = qd_still.reshape(-1) + 1.0
    np.testing.assert_allclose(_applied(command, qd=slip), expected - GAINS.stance_joint_kd,
                               atol=1e-9)


def test_stance_damping_no_slip_zero_damps_towards_rest_and_bad_values_are_refused():
    """stance_damping_no_slip 0 (a robot whose stand needs joint damping): the target is
    qd = 0, so the body moving over a still foot is damped; outside [0, 1] a ConfigError."""
    gains = GAINS.with_values(stance_damping_no_slip=0.0)
    controller = LegController(KIN, gains, 0.015, LIMITS)
    x = _inputs(np.ones(4, bool), np.tile([2.0, 1.0, 14.0], (4, 1)))
    x = LegInputs(x.q_rad, x.qd_radps, x.p_world, np.array([0.8, -0.1, 0.2]), x.R_world_body,
                  np.array([0.3, -1.0, 0.5]), x.contact, x.swing_progress,
                  x.swing_duration_s, x.footholds_world, x.forces_world)
    np.testing.assert_array_equal(controller.update(0.0, x).command.qd_des_radps, 0.0)
    for bad in (-0.1, 1.5, float('nan')):
        with pytest.raises(ConfigError, match='stance_damping_no_slip'):
            GAINS.with_values(stance_damping_no_slip=bad)


def test_a_stance_force_beyond_the_torque_limits_keeps_its_direction():
    """The leg's torques are scaled together: the force the leg applies is parallel to the
    MPC's (inside its friction cone), the most loaded joint at its limit."""
    controller = LegController(KIN, GAINS, 0.015, LIMITS)
    forces = np.tile([30.0, 10.0, 200.0], (4, 1))        # well beyond 8 N m at the knee
    command = controller.update(0.0, _inputs(np.ones(4, bool), forces)).command
    J = KIN.jacobians(Q0)
    effort = command.effort_nm.reshape(4, 3)
    limits = LIMITS.reshape(4, 3)
    for leg in range(4):
        applied_force = -np.linalg.solve(J[leg].T, effort[leg])       # tau = -J^T f
        np.testing.assert_allclose(np.cross(applied_force, forces[leg]), 0.0, atol=1e-6)
        assert applied_force @ forces[leg] > 0.0
        assert abs(np.max(np.abs(effort[leg]) / limits[leg]) - 1.0) < 1e-12


NO_SLIP_TOL_MPS = 1e-3      # the filter has converged after 1 s of a steady velocity
ROCKING_PASS_MAX = 0.05     # the share of a sudden body velocity the damping target follows


def test_stance_damping_follows_the_gait_speed_and_damps_the_body_rocking():
    """With stance_damping_filter_s 0.1 s (mini_cheetah's) the stance damping's target is
    the no-slip joint velocity of the low-passed body velocity: after a steady 0.3 m/s the
    feet's target velocity is the no-slip one (no braking), and a sudden 0.3 m/s sideways
    (the body rocking on its legs, here in one 2 ms tick) is not followed: the backend's kd
    acts against it. Unfiltered (0, the default) the target follows it at once."""
    controller = LegController(KIN, replace(GAINS, stance_damping_filter_s=0.1), 0.015, LIMITS)
    contact, forces = np.ones(4, bool), np.tile([0.0, 0.0, 13.0], (4, 1))

    def target(t, v):
        x = LegInputs(Q0, np.zeros(12), P0, np.asarray(v, float), np.eye(3), np.zeros(3),
                      contact, np.zeros(4), np.full(4, 0.2), P0 + KIN.foot_positions(Q0),
                      forces)
        command = controller.update(t, x).command
        return np.einsum('lij,lj->li', KIN.jacobians(Q0), command.qd_des_radps.reshape(4, 3))

    for k in range(500):
        feet_velocity = target(0.002 * k, [0.3, 0.0, 0.0])
    np.testing.assert_allclose(feet_velocity, np.tile([-0.3, 0.0, 0.0], (4, 1)),
                               atol=NO_SLIP_TOL_MPS)
    feet_velocity = target(1.0, [0.3, 0.3, 0.0])
    assert np.all(np.abs(feet_velocity[:, 1]) < ROCKING_PASS_MAX * 0.3), feet_velocity
    controller = LegController(KIN, GAINS, 0.015, LIMITS)
    target(0.0, [0.3, 0.0, 0.0])
    np.testing.assert_allclose(target(0.002, [0.3, 0.3, 0.0])[:, 1], -0.3, atol=NO_SLIP_TOL_MPS)
    with pytest.raises(ConfigError, match='stance_damping_filter_s'):
        replace(GAINS, stance_damping_filter_s=-0.1)


def test_blend_mixes_the_torque_of_two_commands_at_every_state():
    """core.joint_command.blend: tau(blend(a, b, u)) = (1 - u) tau(a) + u tau(b) for any q,
    qd (the law is linear in both), including joints where one command has no gain."""
    from srbmpc_ros.core.joint_command import JointCommand, blend, command_torque
    rng = np.random.default_rng(4)
    n = 12

    def random_command():
        kp = rng.uniform(0.0, 30.0, n) * (rng.uniform(size=n) > 0.3)
        return JointCommand(rng.normal(0.0, 5.0, n), rng.normal(0.0, 1.0, n),
                            rng.normal(0.0, 3.0, n), kp, rng.uniform(0.0, 2.0, n))

    no_limit = np.full(n, 1e9)
    for _ in range(20):
        a, b, u = random_command(), random_command(), rng.uniform()
        mixed = blend(a, b, u)
        for _ in range(5):
            q, qd = rng.normal(0.0, 1.0, n), rng.normal(0.0, 5.0, n)
            expected = (1.0 - u) * command_torque(a, q, qd, 0, 0, no_limit) + \
                u * command_torque(b, q, qd, 0, 0, no_limit)
            np.testing.assert_allclose(command_torque(mixed, q, qd, 0, 0, no_limit), expected,
                                       rtol=1e-9, atol=1e-9)
    a, b = random_command(), random_command()
    for u, same in ((0.0, a), (1.0, b)):
        q, qd = rng.normal(0.0, 1.0, n), rng.normal(0.0, 5.0, n)
        np.testing.assert_allclose(command_torque(blend(a, b, u), q, qd, 0, 0, no_limit),
                                   command_torque(same, q, qd, 0, 0, no_limit), atol=1e-9)
