"""Leg kinematics of a 3-DoF quadruped leg (ab/ad, hip pitch, knee): FK, Jacobian, IK.

Frames and conventions (the URDF of every robot of this project follows them):
- body frame: the robot's base link, x forward, y left, z up (metres);
- the ab/ad joint sits at the leg's hip position (robot description `hip_positions_m`) and
  turns about the body x axis; the hip-pitch joint is offset by `abad` metres along the body
  y axis (+ for left legs, - for right legs) and turns about y; the knee is `thigh` metres
  below the hip-pitch joint and turns about y; the foot point (centre of the foot sphere) is
  `shank` metres below the knee. All offsets are expressed at zero joint angles, where the
  leg hangs straight down.
- joint angles are the URDF's (what JointState messages carry). The URDF joint axis is
  `axis_sign` times the canonical axis (+x for ab/ad, +y for pitch and knee), so the canonical
  rotation angle is theta = axis_sign * q.

Joint vectors for the whole robot have shape (12,), LEGS order, each leg (abad, pitch, knee).
"""
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from .legs import LEGS, NUM_LEGS
from .robot import RobotModel

JOINTS_PER_LEG = 3
NUM_JOINTS = NUM_LEGS * JOINTS_PER_LEG
JOINT_SUFFIXES = ('hip_abad', 'hip_pitch', 'knee')
# IK keeps the knee this far (rad) from the fully stretched and fully folded singularities.
_IK_KNEE_MARGIN_RAD = 1e-6


def joint_names() -> list:
    """The project's joint names in joint order: FL_hip_abad, FL_hip_pitch, FL_knee, FR_..."""
    return [f'{leg}_{suffix}' for leg in LEGS for suffix in JOINT_SUFFIXES]


def leg_slice(leg_index: int) -> slice:
    """The slice of leg `leg_index` (LEGS order) in a (12,) joint vector."""
    return slice(JOINTS_PER_LEG * leg_index, JOINTS_PER_LEG * (leg_index + 1))


def stance_torques(J: np.ndarray, R_world_body: np.ndarray, f_world: np.ndarray) -> np.ndarray:
    """Joint torques (N m) that make a stance foot push on the ground with the GRF f.

    tau = -J^T R^T f, with f (N, world frame) the force the ground applies on the robot, J the
    foot Jacobian in the body frame (d p_foot_body / d q). Shapes: J (3, 3) and f (3,) for one
    leg, or J (4, 3, 3) and f (4, 3) for all legs (result (4, 3)).
    """
    J = np.asarray(J, dtype=float)
    f_body = np.asarray(f_world, dtype=float) @ np.asarray(R_world_body, dtype=float)
    if J.ndim == 2:
        return -J.T @ f_body
    return -np.einsum('lij,li->lj', J, f_body)


@dataclass(frozen=True)
class LegGeometry:
    """Geometry of one leg. hip_body (3,) m; abad_offset_m signed (+ left, - right);
    axis_signs (3,) of +-1 (abad, pitch, knee); knee_sign: sign of the canonical knee angle
    the IK returns (-1: knee behind the hip when the leg points down, as on both robots)."""

    hip_body: np.ndarray
    abad_offset_m: float
    thigh_m: float
    shank_m: float
    axis_signs: np.ndarray
    knee_sign: float


class LegKinematics:
    """Forward/inverse kinematics and Jacobians of the four legs (body frame, metres, rad)."""

    def __init__(self, legs: tuple) -> None:
        if len(legs) != NUM_LEGS:
            raise ConfigError(f'LegKinematics needs {NUM_LEGS} legs, got {len(legs)}')
        for leg, geometry in zip(LEGS, legs):
            if not (geometry.thigh_m > 0.0 and geometry.shank_m > 0.0):
                raise ConfigError(f'leg {leg}: thigh and shank lengths must be > 0, got '
                                  f'{geometry.thigh_m}, {geometry.shank_m}')
            if not set(np.abs(geometry.axis_signs).tolist()) <= {1.0}:
                raise ConfigError(f'leg {leg}: axis signs must be +-1, got '
                                  f'{geometry.axis_signs.tolist()}')
        self.legs = tuple(legs)

    @classmethod
    def from_robot(cls, robot: RobotModel) -> 'LegKinematics':
        """Build from a robot description: hips, link_lengths_m (abad, thigh, shank), the
        `joints` section's axis_sign and the knee branch of `nominal_joint_angles_rad`."""
        source = f'robot {robot.name!r}'
        joints = robot.description.get('joints')
        if not isinstance(joints, dict):
            raise ConfigError(f'{source}: missing the joints section')
        nominal = nominal_joint_angles(robot)
        links = robot.link_lengths_m
        for key in ('thigh', 'shank'):
            if key not in links:
                raise ConfigError(f'{source}: link_lengths_m has no {key!r}')
        legs = []
        for index, leg in enumerate(LEGS):
            signs = []
            for suffix in JOINT_SUFFIXES:
                name = f'{leg}_{suffix}'
                if name not in joints or 'axis_sign' not in joints[name]:
                    raise ConfigError(f'{source}: joints.{name}.axis_sign is missing')
                signs.append(float(joints[name]['axis_sign']))
            hip = robot.hip_positions_body[index]
            side = 1.0 if hip[1] > 0.0 else -1.0
            knee_theta = signs[2] * nominal[leg_slice(index)][2]
            legs.append(LegGeometry(
                hip_body=hip.copy(), abad_offset_m=side * links.get('abad', 0.0),
                thigh_m=links['thigh'], shank_m=links['shank'], axis_signs=np.array(signs),
                knee_sign=-1.0 if knee_theta < 0.0 else 1.0))
        return cls(tuple(legs))

    # ---- one leg -------------------------------------------------------------------------
    def _angles(self, leg: int, q_leg: np.ndarray):
        geometry = self.legs[leg]
        theta = geometry.axis_signs * np.asarray(q_leg, dtype=float)
        return geometry, theta

    def foot_position(self, leg: int, q_leg: np.ndarray) -> np.ndarray:
        """Foot-sphere centre (3,) in the body frame (m) of leg index `leg` at angles (3,)."""
        geometry, (t0, t1, t2) = self._angles(leg, q_leg)
        x = -geometry.thigh_m * np.sin(t1) - geometry.shank_m * np.sin(t1 + t2)
        z = -geometry.thigh_m * np.cos(t1) - geometry.shank_m * np.cos(t1 + t2)
        a = geometry.abad_offset_m
        c0, s0 = np.cos(t0), np.sin(t0)
        return geometry.hip_body + np.array([x, a * c0 - z * s0, a * s0 + z * c0])

    def jacobian(self, leg: int, q_leg: np.ndarray) -> np.ndarray:
        """J (3, 3) = d foot_position / d q_leg, body frame, m/rad (URDF joint angles)."""
        geometry, (t0, t1, t2) = self._angles(leg, q_leg)
        l1, l2, a = geometry.thigh_m, geometry.shank_m, geometry.abad_offset_m
        z = -l1 * np.cos(t1) - l2 * np.cos(t1 + t2)
        c0, s0 = np.cos(t0), np.sin(t0)
        d_theta0 = np.array([0.0, -a * s0 - z * c0, a * c0 - z * s0])
        # Pitch and knee move the foot in the leg plane; R_x(theta0) maps it to the body.
        dx1 = -l1 * np.cos(t1) - l2 * np.cos(t1 + t2)
        dz1 = l1 * np.sin(t1) + l2 * np.sin(t1 + t2)
        dx2 = -l2 * np.cos(t1 + t2)
        dz2 = l2 * np.sin(t1 + t2)
        d_theta1 = np.array([dx1, -dz1 * s0, dz1 * c0])
        d_theta2 = np.array([dx2, -dz2 * s0, dz2 * c0])
        return np.column_stack([d_theta0, d_theta1, d_theta2]) * geometry.axis_signs

    def shank_angular_velocity(self, leg: int, q_leg: np.ndarray,
                               qd_leg: np.ndarray) -> np.ndarray:
        """Angular velocity (3,) of the shank (and the foot sphere fixed to it) relative to
        the body, in the body frame (rad/s): ab/ad about x, then pitch + knee about the
        ab/ad-rotated y axis."""
        geometry, (t0, _t1, _t2) = self._angles(leg, q_leg)
        rates = geometry.axis_signs * np.asarray(qd_leg, dtype=float)
        return np.array([rates[0], (rates[1] + rates[2]) * np.cos(t0),
                         (rates[1] + rates[2]) * np.sin(t0)])

    def reachable(self, leg: int, p_foot_body: np.ndarray) -> bool:
        """Whether the IK can place the foot-sphere centre exactly at p_foot_body."""
        return self._solve(leg, p_foot_body)[1]

    def inverse(self, leg: int, p_foot_body: np.ndarray) -> np.ndarray:
        """Joint angles (3,) (URDF convention, rad) placing the foot centre at p_foot_body.

        The branch: foot below the ab/ad axis, knee on the side of the nominal stance. An
        unreachable target gives the angles of the nearest point of the workspace along the
        hip-to-foot direction (check with `reachable`). Angles are not clipped to the limits.
        """
        return self._solve(leg, p_foot_body)[0]

    def _solve(self, leg: int, p_foot_body: np.ndarray):
        geometry = self.legs[leg]
        l1, l2, a = geometry.thigh_m, geometry.shank_m, geometry.abad_offset_m
        r = np.asarray(p_foot_body, dtype=float) - geometry.hip_body
        reachable = True
        plane_sq = r[1] ** 2 + r[2] ** 2 - a ** 2
        if plane_sq < 0.0:
            reachable, plane_sq = False, 0.0
        z = -np.sqrt(plane_sq)
        t0 = np.arctan2(r[2], r[1]) - np.arctan2(z, a)
        t0 = (t0 + np.pi) % (2.0 * np.pi) - np.pi
        x = r[0]
        cos_knee = (x ** 2 + z ** 2 - l1 ** 2 - l2 ** 2) / (2.0 * l1 * l2)
        limit = np.cos(_IK_KNEE_MARGIN_RAD)
        if abs(cos_knee) > limit:
            reachable = False
            cos_knee = float(np.clip(cos_knee, -limit, limit))
        t2 = geometry.knee_sign * np.arccos(cos_knee)
        k1, k2 = l1 + l2 * np.cos(t2), l2 * np.sin(t2)
        t1 = np.arctan2(-x, -z) - np.arctan2(k2, k1)
        theta = np.array([t0, (t1 + np.pi) % (2.0 * np.pi) - np.pi, t2])
        return geometry.axis_signs * theta, reachable

    # ---- all legs ------------------------------------------------------------------------
    def foot_positions(self, q_rad: np.ndarray) -> np.ndarray:
        """Foot centres (4, 3), body frame (m), from the (12,) joint vector."""
        q_rad = np.asarray(q_rad, dtype=float)
        return np.array([self.foot_position(i, q_rad[leg_slice(i)]) for i in range(NUM_LEGS)])

    def jacobians(self, q_rad: np.ndarray) -> np.ndarray:
        """Foot Jacobians (4, 3, 3), body frame, from the (12,) joint vector."""
        q_rad = np.asarray(q_rad, dtype=float)
        return np.array([self.jacobian(i, q_rad[leg_slice(i)]) for i in range(NUM_LEGS)])

    def foot_velocities(self, q_rad: np.ndarray, qd_radps: np.ndarray) -> np.ndarray:
        """Foot velocities relative to the body (4, 3), body frame (m/s): J qd per leg."""
        qd = np.asarray(qd_radps, dtype=float).reshape(NUM_LEGS, JOINTS_PER_LEG)
        return np.einsum('lij,lj->li', self.jacobians(q_rad), qd)

    def inverse_all(self, feet_body: np.ndarray) -> np.ndarray:
        """(12,) joint vector placing the four foot centres (4, 3) (body frame)."""
        feet_body = np.asarray(feet_body, dtype=float).reshape(NUM_LEGS, 3)
        return np.concatenate([self.inverse(i, feet_body[i]) for i in range(NUM_LEGS)])


def nominal_joint_angles(robot: RobotModel) -> np.ndarray:
    """The (12,) standing joint vector of the description's `nominal_joint_angles_rad`
    (a mapping joint name -> angle, or LEGS -> [abad, pitch, knee])."""
    table = robot.description.get('nominal_joint_angles_rad')
    if not isinstance(table, dict):
        raise ConfigError(f'robot {robot.name!r}: missing nominal_joint_angles_rad')
    if set(table) == set(LEGS):
        values = [table[leg] for leg in LEGS]
    else:
        missing = [name for name in joint_names() if name not in table]
        if missing:
            raise ConfigError(f'robot {robot.name!r}: nominal_joint_angles_rad lacks {missing}')
        values = [table[name] for name in joint_names()]
    q = np.asarray(values, dtype=float).reshape(-1)
    if q.shape != (NUM_JOINTS,) or not np.all(np.isfinite(q)):
        raise ConfigError(f'robot {robot.name!r}: nominal_joint_angles_rad must give '
                          f'{NUM_JOINTS} finite angles, got {table!r}')
    return q


@dataclass(frozen=True)
class JointTable:
    """The `joints` section of a robot description as arrays in joint order, shape (12,).

    names: project joint names; urdf_names: the URDF's joint names; angles rad, speeds rad/s,
    torques N m; command_kp (N m/rad) and command_kd (N m s/rad) are the gains of the joint
    command law (srbmpc_ros.core.joint_command).
    """

    names: tuple
    urdf_names: tuple
    axis_signs: np.ndarray
    lower_rad: np.ndarray
    upper_rad: np.ndarray
    torque_limit_nm: np.ndarray
    velocity_limit_radps: np.ndarray
    command_kp: np.ndarray
    command_kd: np.ndarray


_JOINT_FIELDS = ('order', 'axis_sign', 'lower_rad', 'upper_rad', 'torque_limit_nm',
                 'velocity_limit_radps', 'command_kp', 'command_kd')


def joint_table(robot: RobotModel) -> JointTable:
    """Validate and read the `joints` section (raises ConfigError naming the bad entry)."""
    source = f'robot {robot.name!r}'
    joints = robot.description.get('joints')
    names = joint_names()
    if not isinstance(joints, dict) or set(joints) != set(names):
        raise ConfigError(f'{source}: joints must map exactly {names}, got '
                          f'{sorted(joints) if isinstance(joints, dict) else joints!r}')
    rows = []
    for index, name in enumerate(names):
        entry = joints[name]
        missing = [key for key in _JOINT_FIELDS if key not in entry]
        if missing:
            raise ConfigError(f'{source}: joints.{name} lacks {missing}')
        if int(entry['order']) != index:
            raise ConfigError(f'{source}: joints.{name}.order is {entry["order"]}, expected '
                              f'{index} (order FL, FR, HL, HR; abad, pitch, knee)')
        if float(entry['axis_sign']) not in (-1.0, 1.0):
            raise ConfigError(f'{source}: joints.{name}.axis_sign must be +1 or -1, got '
                              f'{entry["axis_sign"]}')
        if not float(entry['lower_rad']) < float(entry['upper_rad']):
            raise ConfigError(f'{source}: joints.{name}: lower_rad {entry["lower_rad"]} must be '
                              f'below upper_rad {entry["upper_rad"]}')
        for key in ('torque_limit_nm', 'velocity_limit_radps'):
            if not float(entry[key]) > 0.0:
                raise ConfigError(f'{source}: joints.{name}.{key} must be > 0, got {entry[key]}')
        for key in ('command_kp', 'command_kd'):
            if not float(entry[key]) >= 0.0:
                raise ConfigError(f'{source}: joints.{name}.{key} must be >= 0, got {entry[key]}')
        rows.append(entry)

    def column(key):
        return np.array([float(row[key]) for row in rows])

    return JointTable(
        names=tuple(names), urdf_names=tuple(str(row.get('urdf_joint', name))
                                             for name, row in zip(names, rows)),
        axis_signs=column('axis_sign'), lower_rad=column('lower_rad'),
        upper_rad=column('upper_rad'), torque_limit_nm=column('torque_limit_nm'),
        velocity_limit_radps=column('velocity_limit_radps'), command_kp=column('command_kp'),
        command_kd=column('command_kd'))
