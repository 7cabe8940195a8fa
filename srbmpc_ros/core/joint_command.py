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
import math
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


def blend(a: JointCommand, b: JointCommand, alpha: float) -> JointCommand:
    """The command whose torque is (1 - alpha) tau_a + alpha tau_b at every q, qd (alpha in
    [0, 1]): the law is linear in q and qd, so efforts and gains mix linearly and each target
    is the gain-weighted mean of the two (where the mixed gain is 0 the target does nothing
    and is a's). Both commands need targets and gains (the leg controller's have them)."""
    if any(x is None for c in (a, b) for x in (c.q_des_rad, c.qd_des_radps, c.kp, c.kd)):
        raise ValueError('blend needs commands with targets and gains')
    u = float(np.clip(alpha, 0.0, 1.0))

    def mixed(gain_a, gain_b, target_a, target_b):
        gain = (1.0 - u) * gain_a + u * gain_b
        weighted = (1.0 - u) * gain_a * target_a + u * gain_b * target_b
        target = np.divide(weighted, gain, out=np.array(target_a, dtype=float),
                           where=gain > 0.0)
        return gain, target

    kp, q_des = mixed(a.kp, b.kp, a.q_des_rad, b.q_des_rad)
    kd, qd_des = mixed(a.kd, b.kd, a.qd_des_radps, b.qd_des_radps)
    return JointCommand((1.0 - u) * a.effort_nm + u * b.effort_nm, q_des, qd_des, kp, kd)


@dataclass(frozen=True)
class CommandLayout:
    """Where a command message's entries go: index (n,) of each joint of joint_order in the
    message arrays, gains (n,) of its `<joint>/gains` entry or None, size of the arrays.
    Built once per distinct name list (receivers cache it), validated on construction."""

    index: np.ndarray
    gains: Optional[np.ndarray]
    size: int
    identity: bool = False      # the joints come first and in joint order (this stack's)

    @staticmethod
    def of(joint_order: Sequence[str], names: Sequence[str]) -> 'CommandLayout':
        """Raises MessageError for unknown, missing or duplicate names and for gains given
        for some joints only."""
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
        index = np.array([names.index(n) for n in joint_order])
        gains = np.array([names.index(n + GAINS_SUFFIX) for n in joint_order]) \
            if gain_names else None
        return CommandLayout(index, gains, len(names),
                             bool(np.array_equal(index, np.arange(len(index)))))

    def command(self, position, velocity, effort) -> JointCommand:
        """The command of one message's arrays. Raises MessageError for arrays whose length
        is neither 0 (position/velocity) nor the number of names, non-finite values,
        negative gains, gains without both targets, gain entries with a nonzero effort."""
        fields = {}
        for label, values, optional in (('effort', effort, False),
                                        ('position', position, True),
                                        ('velocity', velocity, True)):
            values = np.asarray(values, dtype=float)
            if values.size == 0 and optional:
                fields[label] = None
                continue
            if values.shape != (self.size,):
                raise MessageError(f'command {label} has {values.size} entries, expected '
                                   f'{self.size}' + (' or 0' if optional else ''))
            # one sum is a cheap finiteness test; the exact test names the field
            if not math.isfinite(float(values.sum())) and not np.isfinite(values).all():
                raise MessageError(f'command {label} is not finite: {values.tolist()}')
            fields[label] = values
        effort, position, velocity = fields['effort'], fields['position'], fields['velocity']
        i = None if self.identity else self.index
        command = JointCommand(effort_nm=_take(effort, i, self.n),
                               q_des_rad=None if position is None else _take(position, i, self.n),
                               qd_des_radps=None if velocity is None else _take(velocity, i,
                                                                               self.n))
        if self.gains is None:
            return command
        if position is None or velocity is None:
            raise MessageError('command gains need position and velocity targets')
        kp, kd = position[self.gains], velocity[self.gains]
        if kp.min() < 0.0 or kd.min() < 0.0:
            raise MessageError(f'command gains must be >= 0, got kp {kp.tolist()}, '
                               f'kd {kd.tolist()}')
        if np.any(effort[self.gains] != 0.0):
            raise MessageError('command gain entries must have effort 0')
        return JointCommand(command.effort_nm, command.q_des_rad, command.qd_des_radps, kp, kd)

    @property
    def n(self) -> int:
        return len(self.index)


def _take(values: np.ndarray, index, n: int) -> np.ndarray:
    return values[:n].copy() if index is None else values[index]


def validate_joint_command(joint_order: Sequence[str], names: Sequence[str],
                           position: Sequence[float], velocity: Sequence[float],
                           effort: Sequence[float]) -> JointCommand:
    """Check a command message's fields and reorder them into `joint_order`
    (CommandLayout.of + CommandLayout.command; raises MessageError naming the problem)."""
    return CommandLayout.of(joint_order, names).command(position, velocity, effort)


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
