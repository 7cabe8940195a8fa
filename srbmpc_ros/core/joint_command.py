"""The joint command law shared by every executing backend (PyBullet sim, CAN hardware).

A command gives, per joint j (in the robot's joint order):
    effort_j  feed-forward torque (N m), always present;
    q_des_j   position target (rad), optional (all joints or none);
    qd_des_j  velocity target (rad/s), optional (all joints or none);
    kp_j, kd_j  the gains of this command (N m/rad, N m s/rad), optional (all or none):
              the sender chooses them per joint (a stance leg sends 0, a swing leg its PD).
The executing node applies, at its own rate, with q, qd measured there:
    tau_j = clamp(effort_j + kp_j (q_des_j - q_j) + kd_j (qd_des_j - qd_j), +-tau_max_j)
where a missing target contributes nothing; without command gains kp_j, kd_j come from the
robot description (joints.<name>.command_kp / command_kd), as does tau_max_j
(torque_limit_nm).

On the wire (sensor_msgs/JointState, `joint_commands`): name = the joints, effort = effort,
position = q_des or empty, velocity = qd_des or empty. Command gains travel as one extra
entry per joint named `<joint>/gains` (GAINS_SUFFIX) whose position is kp_j, velocity kd_j
and effort 0; gains need both targets.
"""
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from ..errors import MessageError


GAINS_SUFFIX = '/gains'


@dataclass(frozen=True)
class JointCommand:
    """A validated joint command in the robot's joint order. Arrays shape (n_joints,);
    kp, kd: the command's own gains (None: the backend's description gains)."""

    effort_nm: np.ndarray
    q_des_rad: Optional[np.ndarray] = None
    qd_des_radps: Optional[np.ndarray] = None
    kp: Optional[np.ndarray] = None
    kd: Optional[np.ndarray] = None


def validate_joint_command(joint_order: Sequence[str], names: Sequence[str],
                           position: Sequence[float], velocity: Sequence[float],
                           effort: Sequence[float]) -> JointCommand:
    """Check a command message's fields and reorder them into `joint_order`.

    Raises MessageError (naming the problem) for unknown or missing joint names, duplicate
    names, arrays whose length is neither 0 (position/velocity) nor len(names), non-finite
    values, negative gains, gains without both targets, and gains for some joints only. The
    effort array is required. See the module docstring for the `<joint>/gains` entries.
    """
    names = list(names)
    if len(set(names)) != len(names):
        raise MessageError(f'duplicate joint names in command: {names}')
    gain_names = [n for n in names if n.endswith(GAINS_SUFFIX)]
    expected = set(joint_order) | {n + GAINS_SUFFIX for n in joint_order}
    unknown = sorted(set(names) - expected)
    if unknown:
        raise MessageError(f'unknown joint names in command: {unknown}')
    missing = [n for n in joint_order if n not in names]
    if missing:
        raise MessageError(f'command does not name joints {missing}')
    if gain_names and len(gain_names) != len(joint_order):
        raise MessageError(f'command gains must be given for every joint or none, got '
                           f'{len(gain_names)} of {len(joint_order)}')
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

    command = JointCommand(effort_nm=field(effort, 'effort', False),
                           q_des_rad=field(position, 'position', True),
                           qd_des_radps=field(velocity, 'velocity', True))
    if not gain_names:
        return command
    if command.q_des_rad is None or command.qd_des_radps is None:
        raise MessageError('command gains need position and velocity targets')
    gains = [names.index(n + GAINS_SUFFIX) for n in joint_order]
    kp = np.asarray(position, dtype=float)[gains]
    kd = np.asarray(velocity, dtype=float)[gains]
    if np.any(kp < 0.0) or np.any(kd < 0.0):
        raise MessageError(f'command gains must be >= 0, got kp {kp.tolist()}, '
                           f'kd {kd.tolist()}')
    if np.any(np.asarray(effort, dtype=float)[gains] != 0.0):
        raise MessageError('command gain entries must have effort 0')
    return JointCommand(command.effort_nm, command.q_des_rad, command.qd_des_radps, kp, kd)


def command_message_fields(joint_order: Sequence[str], command: JointCommand):
    """(names, position, velocity, effort) lists of `command` as it travels (the inverse of
    validate_joint_command)."""
    names = list(joint_order)
    position = [] if command.q_des_rad is None else list(map(float, command.q_des_rad))
    velocity = [] if command.qd_des_radps is None else list(map(float, command.qd_des_radps))
    effort = list(map(float, command.effort_nm))
    if command.kp is not None:
        names += [n + GAINS_SUFFIX for n in joint_order]
        position += list(map(float, command.kp))
        velocity += list(map(float, command.kd))
        effort += [0.0] * len(joint_order)
    return names, position, velocity, effort


def command_torque(command: JointCommand, q_rad: np.ndarray, qd_radps: np.ndarray,
                   kp: np.ndarray, kd: np.ndarray, torque_limit_nm: np.ndarray) -> np.ndarray:
    """The law above: joint torques (N m) from a command and the measured joint state.
    kp, kd: the description gains, used when the command carries none."""
    if command.kp is not None:
        kp, kd = command.kp, command.kd
    tau = np.array(command.effort_nm, dtype=float)
    if command.q_des_rad is not None:
        tau += kp * (command.q_des_rad - q_rad)
    if command.qd_des_radps is not None:
        tau += kd * (command.qd_des_radps - qd_radps)
    return np.clip(tau, -torque_limit_nm, torque_limit_nm)
