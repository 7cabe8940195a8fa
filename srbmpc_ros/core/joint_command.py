"""The joint command law shared by every executing backend (PyBullet sim, CAN hardware).

A command gives, per joint j (in the robot's joint order):
    effort_j  feed-forward torque (N m), always present;
    q_des_j   position target (rad), optional (all joints or none);
    qd_des_j  velocity target (rad/s), optional (all joints or none).
The executing node applies, at its own rate, with q, qd measured there:
    tau_j = clamp(effort_j + kp_j (q_des_j - q_j) + kd_j (qd_des_j - qd_j), +-tau_max_j)
where a missing target contributes nothing, and kp_j, kd_j, tau_max_j come from the robot
description (joints.<name>.command_kp / command_kd / torque_limit_nm).
"""
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from ..errors import MessageError


@dataclass(frozen=True)
class JointCommand:
    """A validated joint command in the robot's joint order. Arrays shape (n_joints,)."""

    effort_nm: np.ndarray
    q_des_rad: Optional[np.ndarray] = None
    qd_des_radps: Optional[np.ndarray] = None


def validate_joint_command(joint_order: Sequence[str], names: Sequence[str],
                           position: Sequence[float], velocity: Sequence[float],
                           effort: Sequence[float]) -> JointCommand:
    """Check a command message's fields and reorder them into `joint_order`.

    Raises MessageError (naming the problem) for unknown or missing joint names, duplicate
    names, arrays whose length is neither 0 (position/velocity) nor len(names), and
    non-finite values. The effort array is required.
    """
    names = list(names)
    if len(set(names)) != len(names):
        raise MessageError(f'duplicate joint names in command: {names}')
    unknown = sorted(set(names) - set(joint_order))
    if unknown:
        raise MessageError(f'unknown joint names in command: {unknown}')
    missing = [n for n in joint_order if n not in names]
    if missing:
        raise MessageError(f'command does not name joints {missing}')
    index = [names.index(n) for n in joint_order]

    def field(values, label, optional):
        values = np.asarray(values, dtype=float)
        if values.size == 0 and optional:
            return None
        if values.shape != (len(names),):
            raise MessageError(f'command {label} has {values.size} entries, expected '
                               f'{len(names)}' + (' or 0' if optional else ''))
        if not np.all(np.isfinite(values)):
            raise MessageError(f'command {label} is not finite: {values.tolist()}')
        return values[index]

    return JointCommand(effort_nm=field(effort, 'effort', False),
                        q_des_rad=field(position, 'position', True),
                        qd_des_radps=field(velocity, 'velocity', True))


def command_torque(command: JointCommand, q_rad: np.ndarray, qd_radps: np.ndarray,
                   kp: np.ndarray, kd: np.ndarray, torque_limit_nm: np.ndarray) -> np.ndarray:
    """The law above: joint torques (N m) from a command and the measured joint state."""
    tau = np.array(command.effort_nm, dtype=float)
    if command.q_des_rad is not None:
        tau += kp * (command.q_des_rad - q_rad)
    if command.qd_des_radps is not None:
        tau += kd * (command.qd_des_radps - qd_radps)
    return np.clip(tau, -torque_limit_nm, torque_limit_nm)
