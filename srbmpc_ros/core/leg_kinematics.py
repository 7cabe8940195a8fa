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
import math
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


def _wrap(angle: float) -> float:
    """Angle in [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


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
        # the four legs as plain floats for the kernels below
        self._knee_sign = [float(g.knee_sign) for g in self.legs]
        self._legs_flat = [(*g.hip_body.tolist(), g.thigh_m, g.shank_m, g.abad_offset_m,
                            *g.axis_signs.tolist()) for g in self.legs]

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

    # ---- the kernels: all four legs at once ---------------------------------------------
    def kinematics(self, q_rad: np.ndarray):
        """(foot centres (4, 3), Jacobians (4, 3, 3)) in the body frame from the (12,)
        joint vector: one pass over the shared trigonometry. The hot path of the estimator
        and the leg controller: plain float arithmetic per leg (numpy costs ~1.5 us per call
        on arrays this small; this is ~5x faster than the vectorized form)."""
        q = np.asarray(q_rad, dtype=float).reshape(-1).tolist()
        feet, J = [], []
        for leg, (hx, hy, hz, l1, l2, a, g0, g1, g2) in enumerate(self._legs_flat):
            t0, t1 = g0 * q[3 * leg], g1 * q[3 * leg + 1]
            t12 = t1 + g2 * q[3 * leg + 2]
            c0, s0 = math.cos(t0), math.sin(t0)
            s1, c1, s12, c12 = math.sin(t1), math.cos(t1), math.sin(t12), math.cos(t12)
            x = -l1 * s1 - l2 * s12                # in the leg plane (before the ab/ad roll)
            z = -l1 * c1 - l2 * c12
            ry, rz = a * c0 - z * s0, a * s0 + z * c0
            d2 = l2 * s12
            feet += (hx + x, hy + ry, hz + rz)
            J += (0.0, g1 * z, -g2 * l2 * c12,     # d foot / d (q0, q1, q2), axis signs in
                  -g0 * rz, g1 * x * s0, -g2 * d2 * s0,
                  g0 * ry, -g1 * x * c0, g2 * d2 * c0)
        return (np.array(feet).reshape(NUM_LEGS, 3),
                np.array(J).reshape(NUM_LEGS, 3, 3))

    def foot_positions(self, q_rad: np.ndarray) -> np.ndarray:
        """Foot centres (4, 3), body frame (m), from the (12,) joint vector."""
        return self.kinematics(q_rad)[0]

    def jacobians(self, q_rad: np.ndarray) -> np.ndarray:
        """Foot Jacobians (4, 3, 3), body frame, from the (12,) joint vector."""
        return self.kinematics(q_rad)[1]

    def foot_velocities(self, q_rad: np.ndarray, qd_radps: np.ndarray) -> np.ndarray:
        """Foot velocities relative to the body (4, 3), body frame (m/s): J qd per leg."""
        qd = np.asarray(qd_radps, dtype=float).reshape(NUM_LEGS, JOINTS_PER_LEG)
        return np.einsum('lij,lj->li', self.jacobians(q_rad), qd)

    def shank_angular_velocities(self, q_rad: np.ndarray, qd_radps: np.ndarray) -> np.ndarray:
        """Angular velocity (4, 3) of each shank (and the foot sphere fixed to it) relative
        to the body, body frame (rad/s): ab/ad about x, then pitch + knee about the
        ab/ad-rotated y axis."""
        q = np.asarray(q_rad, dtype=float).reshape(-1).tolist()
        qd = np.asarray(qd_radps, dtype=float).reshape(-1).tolist()
        out = []
        for leg, (*_, g0, g1, g2) in enumerate(self._legs_flat):
            t0 = g0 * q[3 * leg]
            pitch = g1 * qd[3 * leg + 1] + g2 * qd[3 * leg + 2]
            out += (g0 * qd[3 * leg], pitch * math.cos(t0), pitch * math.sin(t0))
        return np.array(out).reshape(NUM_LEGS, 3)

    def inverse_all(self, feet_body: np.ndarray):
        """(12,) joint vector placing the four foot centres (4, 3) (body frame). The branch:
        foot below the ab/ad axis, knee on the side of the nominal stance. An unreachable
        target gives the angles of the nearest point of the workspace along the
        hip-to-foot direction (`reachable_all`). Angles are not clipped to the limits."""
        return self.ik(feet_body)[0].reshape(-1)

    def reachable_all(self, feet_body: np.ndarray) -> np.ndarray:
        """(4,) bool: whether the IK places each foot centre exactly."""
        return self.ik(feet_body)[1]

    def ik(self, feet_body: np.ndarray, legs=None):
        """(angles (k, 3), reachable (k,)) for the legs `legs` (indices; default all four)
        and their foot-centre targets feet_body (k, 3), body frame."""
        legs = range(NUM_LEGS) if legs is None else [int(i) for i in np.atleast_1d(legs)]
        targets = np.asarray(feet_body, dtype=float).reshape(-1, 3).tolist()
        limit = math.cos(_IK_KNEE_MARGIN_RAD)
        angles, reachable = [], []
        for leg, (px, py, pz) in zip(legs, targets):
            hx, hy, hz, l1, l2, a, g0, g1, g2 = self._legs_flat[leg]
            rx, ry, rz = px - hx, py - hy, pz - hz
            plane_sq = ry * ry + rz * rz - a * a
            ok = plane_sq >= 0.0
            z = -math.sqrt(max(plane_sq, 0.0))
            t0 = _wrap(math.atan2(rz, ry) - math.atan2(z, a))
            cos_knee = (rx * rx + z * z - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
            if abs(cos_knee) > limit:
                ok, cos_knee = False, min(max(cos_knee, -limit), limit)
            t2 = self._knee_sign[leg] * math.acos(cos_knee)
            t1 = _wrap(math.atan2(-rx, -z) - math.atan2(l2 * math.sin(t2),
                                                         l1 + l2 * math.cos(t2)))
            angles += (g0 * t0, g1 * t1, g2 * t2)
            reachable.append(ok)
        return np.array(angles).reshape(-1, 3), np.array(reachable, dtype=bool)

    # ---- one leg (views of the kernel) ---------------------------------------------------
    def _one(self, leg: int, q_leg: np.ndarray) -> np.ndarray:
        q = np.zeros(NUM_JOINTS)
        q[leg_slice(leg)] = q_leg
        return q

    def foot_position(self, leg: int, q_leg: np.ndarray) -> np.ndarray:
        """Foot-sphere centre (3,) in the body frame (m) of leg index `leg` at angles (3,)."""
        return self.kinematics(self._one(leg, q_leg))[0][leg]

    def jacobian(self, leg: int, q_leg: np.ndarray) -> np.ndarray:
        """J (3, 3) = d foot_position / d q_leg, body frame, m/rad (URDF joint angles)."""
        return self.kinematics(self._one(leg, q_leg))[1][leg]

    def shank_angular_velocity(self, leg: int, q_leg: np.ndarray,
                               qd_leg: np.ndarray) -> np.ndarray:
        """One leg of shank_angular_velocities (3,)."""
        return self.shank_angular_velocities(self._one(leg, q_leg),
                                             self._one(leg, qd_leg))[leg]

    def reachable(self, leg: int, p_foot_body: np.ndarray) -> bool:
        """Whether the IK can place the foot-sphere centre exactly at p_foot_body."""
        return bool(self.ik(p_foot_body, [leg])[1][0])

    def inverse(self, leg: int, p_foot_body: np.ndarray) -> np.ndarray:
        """Joint angles (3,) (URDF convention, rad) placing the foot centre at p_foot_body
        (see inverse_all)."""
        return self.ik(p_foot_body, [leg])[0][0]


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
