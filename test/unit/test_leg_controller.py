"""core.leg_controller: stance law, swing start, limits, no NaN."""
from dataclasses import replace

import numpy as np
import pytest

from srbmpc_ros.core import so3
from srbmpc_ros.core.joint_command import command_torque
from srbmpc_ros.core.joint_command import JointCommand
from srbmpc_ros.core.leg_controller import (STANCE_QD_LIMIT_RADPS, LegController,
                                            LegControllerGains, LegInputs, LegOutput)
from srbmpc_ros.core.leg_kinematics import (JOINTS_PER_LEG, LegKinematics, joint_table,
                                            nominal_joint_angles, stance_torques)
from srbmpc_ros.core.legs import NUM_LEGS
from srbmpc_ros.core.swing import swing_samples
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


class _PreRewriteLegController(LegController):
    """PRE-REWRITE REFERENCE: LegController's state and update as they were before update was
    rewritten in plain floats per leg (numpy on (4, 3) arrays, commit 3a820e4), kept
    verbatim to check the rewrite computes the same. Not used by the package."""

    def set_gains(self, gains: LegControllerGains) -> None:
        self.gains = gains
        self._kp = np.asarray(gains.swing_kp_cartesian_npm, dtype=float)
        self._kd = np.asarray(gains.swing_kd_cartesian_nspm, dtype=float)

    def reset(self, t_s: float) -> None:
        self._lift_off = np.zeros((NUM_LEGS, 3))
        self._swinging = np.zeros(NUM_LEGS, dtype=bool)
        self._filtered = None

    def _low_pass(self, t_s, v_world, w_body):
        tau = self.gains.stance_damping_filter_s
        if tau <= 0.0 or self._filtered is None or not t_s >= self._filtered[0]:
            self._filtered = (t_s, v_world, w_body)
        else:
            t0, v0, w0 = self._filtered
            a = (t_s - t0) / (tau + t_s - t0)
            self._filtered = (t_s, v0 + a * (v_world - v0), w0 + a * (w_body - w0))
        return self._filtered[1], self._filtered[2]

    def update(self, t_s, x):
        g = self.gains
        q = np.asarray(x.q_rad, dtype=float)
        qd = np.asarray(x.qd_radps, dtype=float).reshape(NUM_LEGS, JOINTS_PER_LEG)
        R = np.asarray(x.R_world_body, dtype=float)
        p = np.asarray(x.p_world, dtype=float)
        contact = np.asarray(x.contact, dtype=bool)
        feet, J = self.kinematics.kinematics(q)
        f_body = np.asarray(x.forces_world, dtype=float) @ R
        effort = -np.einsum('lij,li->lj', J, f_body)
        kp = np.zeros((NUM_LEGS, 3))
        kd = np.full((NUM_LEGS, 3), g.stance_joint_kd)
        q_des = q.reshape(NUM_LEGS, 3).copy()
        qd_des = np.zeros((NUM_LEGS, 3))
        swing = ~contact
        if contact.any() and g.stance_damping_no_slip > 0.0:
            legs = np.flatnonzero(contact)
            v, w = self._low_pass(t_s, np.asarray(x.v_world, dtype=float),
                                  np.asarray(x.w_body, dtype=float))
            still = -v @ R - feet[legs] @ so3.hat(w).T
            qd_des[legs] = np.clip(g.stance_damping_no_slip * so3.solve3(J[legs], still),
                                   -STANCE_QD_LIMIT_RADPS, STANCE_QD_LIMIT_RADPS)
        starting = swing & ~self._swinging
        if starting.any():
            self._lift_off[starting] = p + feet[starting] @ R.T
        self._swinging = swing
        if swing.any():
            legs = np.flatnonzero(swing)
            target = np.asarray(x.footholds_world, dtype=float)[legs] + \
                [0.0, 0.0, self.foot_radius_m]
            p_d, v_d, _ = swing_samples(self._lift_off[legs], target, x.swing_height_m,
                                        np.maximum(np.asarray(x.swing_duration_s)[legs], 1e-3),
                                        np.asarray(x.swing_progress)[legs])
            r_d = (p_d - p) @ R
            v_rd = (v_d - np.asarray(x.v_world, dtype=float)) @ R - \
                r_d @ so3.hat(np.asarray(x.w_body, dtype=float)).T
            J_s = J[legs]
            v_foot = np.einsum('lij,lj->li', J_s, qd[legs])
            force = self._kp * (r_d - feet[legs]) + self._kd * (v_rd - v_foot)
            effort[legs] = np.einsum('lij,li->lj', J_s, force)
            q_des[legs] = self.kinematics.ik(r_d, legs)[0]
            qd_des[legs] = so3.solve3(self.kinematics.jacobians(q_des)[legs], v_rd)
            kp[legs] = g.swing_joint_kp
            kd[legs] = g.swing_joint_kd
        bad = ~np.isfinite(np.concatenate([effort, q_des, qd_des], axis=1)).all(axis=1)
        if bad.any():
            effort[bad], q_des[bad], qd_des[bad], kp[bad] = 0.0, 0.0, 0.0, 0.0
            q_des[bad] = q.reshape(NUM_LEGS, 3)[bad]
            kd[bad] = max(g.stance_joint_kd, g.swing_joint_kd)
        limit = self.torque_limit_nm.reshape(NUM_LEGS, 3)
        ratio = np.max(np.abs(effort) / limit, axis=1)
        scale = np.where(contact & (ratio > 1.0), 1.0 / np.maximum(ratio, 1.0), 1.0)
        effort = effort.reshape(-1)
        saturated = np.abs(effort) > self.torque_limit_nm
        effort = np.clip((effort.reshape(NUM_LEGS, 3) * scale[:, None]).reshape(-1),
                         -self.torque_limit_nm, self.torque_limit_nm)
        return LegOutput(JointCommand(effort, q_des.reshape(-1), qd_des.reshape(-1),
                                      kp.reshape(-1), kd.reshape(-1)), bad, saturated)


EQUAL_TOL = 1e-9            # rewrite vs pre-rewrite reference, relative and absolute
CALLS_PER_SEQUENCE = 8
SEQUENCES = 48              # 384 calls


def _random_inputs(rng, contact, nan_leg=None):
    q = Q0 + rng.normal(0.0, 0.15, 12)
    p = P0 + rng.normal(0.0, 0.05, 3)
    R = so3.exp(rng.normal(0.0, 0.3, 3))
    feet_world = p + KIN.foot_positions(q) @ R.T
    footholds = feet_world + rng.normal(0.0, 0.05, (4, 3))
    if nan_leg is not None:
        footholds[nan_leg, rng.integers(3)] = np.nan
    forces = np.column_stack([rng.normal(0.0, 20.0, (4, 2)), rng.uniform(0.0, 120.0, 4)])
    forces *= rng.choice([1.0, 1.0, 8.0], size=(4, 1))      # some beyond the torque limits
    progress = rng.choice([0.0, 1.0, -0.2, 1.3, rng.uniform(), rng.uniform()], size=4)
    fast = rng.choice([1.0, 1.0, 1.0, 30.0])        # beyond the stance joint velocity bound
    return LegInputs(q, rng.normal(0.0, 3.0, 12), p, fast * rng.normal(0.0, 0.6, 3), R,
                     fast * rng.normal(0.0, 1.0, 3), np.asarray(contact, dtype=bool), progress,
                     rng.uniform(0.0, 0.4, 4), footholds, forces,
                     float(rng.uniform(0.02, 0.1)))


def test_update_equals_the_pre_rewrite_reference_on_random_inputs():
    """The plain-float update gives the pre-rewrite implementation's command, nonfinite and
    saturated flags (to EQUAL_TOL) over random states, orientations, all 16 contact masks
    (lift-offs between consecutive calls), swing progress at 0, 1 and outside [0, 1], forces
    beyond the torque limits, a NaN foothold on a swing leg, and the stance damping filter
    (stance_damping_filter_s > 0, time running forward and one step back)."""
    rng = np.random.default_rng(11)
    masks = [np.array([(m >> leg) & 1 for leg in range(4)], dtype=bool) for m in range(16)]
    seen_masks, lift_offs, scaled, nonfinite, bounded = set(), 0, 0, 0, 0
    for sequence in range(SEQUENCES):
        gains = GAINS.with_values(
            stance_damping_filter_s=(0.0, 0.05, 0.1)[sequence % 3],
            stance_damping_no_slip=(1.0, 0.5, 0.0, 1.0)[sequence % 4],
            swing_kp_cartesian_npm=tuple(rng.uniform(0.0, 600.0, 3)),
            swing_kd_cartesian_nspm=tuple(rng.uniform(0.0, 12.0, 3)))
        new = LegController(KIN, gains, 0.015, LIMITS)
        reference = _PreRewriteLegController(KIN, gains, 0.015, LIMITS)
        order = rng.permutation(16)
        previous = np.ones(4, dtype=bool)
        for call in range(CALLS_PER_SEQUENCE):
            contact = masks[order[call]]
            swing = np.flatnonzero(~contact)
            nan_leg = swing[0] if call == 5 and len(swing) else None
            x = _random_inputs(rng, contact, nan_leg)
            t = 0.002 * call if call != 6 else 0.001     # call 6 steps back in time
            a, b = new.update(t, x), reference.update(t, x)
            for name in ('effort_nm', 'q_des_rad', 'qd_des_radps', 'kp', 'kd'):
                got, want = getattr(a.command, name), getattr(b.command, name)
                assert got.dtype == want.dtype and got.shape == want.shape, name
                np.testing.assert_allclose(got, want, rtol=EQUAL_TOL, atol=EQUAL_TOL,
                                           err_msg=f'{name} sequence {sequence} call {call}')
            for name in ('nonfinite', 'saturated'):
                got, want = getattr(a, name), getattr(b, name)
                assert got.dtype == want.dtype and got.shape == want.shape, name
                np.testing.assert_array_equal(got, want, err_msg=name)
            assert np.all(np.isfinite(a.command.effort_nm))
            seen_masks.add(int(order[call]))
            lift_offs += int(np.sum(~contact & previous))
            # a stance leg with a saturated joint had its torques scaled down together
            scaled += int(np.sum(contact & b.saturated.reshape(4, 3).any(axis=1)))
            nonfinite += int(b.nonfinite.sum())
            bounded += int(np.sum(contact[:, None] & (np.abs(b.command.qd_des_radps.reshape(
                4, 3)) == STANCE_QD_LIMIT_RADPS)))
            previous = contact
    # the cases the test claims to cover did occur (a NaN foothold height is not seen
    # before mid-swing: the swing curve's apex takes the finite end's height)
    assert len(seen_masks) == 16 and lift_offs > 50 and scaled > 20 and nonfinite >= 20 \
        and bounded > 20, (len(seen_masks), lift_offs, scaled, nonfinite, bounded)
