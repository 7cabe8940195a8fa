"""core.leg_controller: stance law, swing start, limits, no NaN."""
import numpy as np

from srbmpc_ros.core.leg_controller import LegController, LegControllerGains, LegInputs
from srbmpc_ros.core.leg_kinematics import (LegKinematics, joint_table, nominal_joint_angles,
                                            stance_torques)
from srbmpc_ros.core.robot import load_robot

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


def test_stance_is_minus_jacobian_transpose_force_minus_damping():
    controller = LegController(KIN, GAINS, 0.015, LIMITS)
    forces = np.tile([1.0, -0.5, 13.0], (4, 1))
    qd = np.linspace(-1, 1, 12)
    tau = controller.update(0.0, _inputs(np.ones(4, bool), forces, qd))
    expected = stance_torques(KIN.jacobians(Q0), np.eye(3), forces).reshape(-1) \
        - GAINS.stance_joint_kd * qd
    np.testing.assert_allclose(tau, expected, atol=1e-12)


def test_swing_at_lift_off_holds_the_foot_and_limits_hold():
    controller = LegController(KIN, GAINS, 0.015, LIMITS)
    tau = controller.update(0.0, _inputs(np.zeros(4, bool), np.zeros((4, 3))))
    np.testing.assert_allclose(tau, 0.0, atol=1e-6)    # at the lift-off point, at rest
    far = _inputs(np.zeros(4, bool), np.zeros((4, 3)), progress=np.full(4, 0.5),
                  footholds=np.full((4, 3), 5.0))
    tau = controller.update(0.01, far)
    assert np.all(np.abs(tau) <= LIMITS + 1e-12) and np.all(np.isfinite(tau))
