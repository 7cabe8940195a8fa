"""PyBullet world: a robot of config/robots/ on a plane, joint torques from the command law,
AHRS-type IMU, encoders, contact and ground-truth read-outs, pushes. No ROS.

Frames and units: world z up, gravity -z; the robot's *body frame* is the description's body
frame: axes of the URDF base link, origin at the whole-robot CoM at the nominal stance
(the base link origin shifted by `com_offset_m`, zero for panther). The IMU sits at that
origin with the body's axes. Quaternions are (x, y, z, w) as in PyBullet and geometry_msgs.
SI units throughout; joint vectors (12,) in the robot's joint order (LEGS, abad/pitch/knee).

PyBullet reports and resets the base by its *inertial* frame (the base link's CoM and
principal axes); every pose here is converted to and from the body frame above.
"""
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional, Union

import numpy as np
import pybullet
import pybullet_data

from ..core import so3
from ..core.joint_command import JointCommand, command_torque
from ..core.footholds import shoulders_body
from ..core.leg_kinematics import (NUM_JOINTS, LegKinematics, joint_table,
                                   nominal_joint_angles)
from ..core.legs import LEGS, NUM_LEGS
from ..core.robot import RobotModel, load_robot
from ..core.state_estimator import ImuReading
from ..errors import ConfigError, MessageError
from ..resources import share_dir

PYBULLET_DATA_SCHEME = 'pybullet_data://'
#: the start poses of PyBulletWorld.reset_start
STARTS = ('stand', 'crouch', 'rolled')


@dataclass(frozen=True)
class ImuNoise:
    """AHRS-type IMU error model: white noise (1 sigma, per axis, per sample) plus a constant
    bias. orientation: rotation error applied in the body frame (rad); gyro rad/s;
    accelerometer m/s^2. Defaults: noise on at typical MEMS AHRS levels, no bias."""

    orientation_noise_rad: float = float(np.deg2rad(0.5))
    gyro_noise_radps: float = 0.01
    accel_noise_mps2: float = 0.05
    orientation_bias_rad: tuple = (0.0, 0.0, 0.0)
    gyro_bias_radps: tuple = (0.0, 0.0, 0.0)
    accel_bias_mps2: tuple = (0.0, 0.0, 0.0)

    @staticmethod
    def perfect() -> 'ImuNoise':
        """A noise-free, bias-free IMU."""
        return ImuNoise(0.0, 0.0, 0.0)


@dataclass(frozen=True)
class JointStateReading:
    """Encoders and drive torque at t_s. Arrays (12,), joint order: rad, rad/s, N m (the
    torque the command law applied over the last step, as a drive's current sensor says)."""

    t_s: float
    q_rad: np.ndarray
    qd_radps: np.ndarray
    tau_nm: np.ndarray


@dataclass(frozen=True)
class GroundTruth:
    """Simulator truth at t_s, for evaluation only. Body frame pose and twist (p_world m,
    v_world m/s of the body-frame origin, w_body rad/s), and the instantaneous whole-robot
    CoM (com_world m, v_com_world m/s)."""

    t_s: float
    p_world: np.ndarray
    quat_xyzw: np.ndarray
    R_world_body: np.ndarray
    v_world: np.ndarray
    w_body: np.ndarray
    com_world: np.ndarray
    v_com_world: np.ndarray


@dataclass(frozen=True)
class FootContacts:
    """Feet touching the ground (4,) bool, LEGS order, and the total force the ground applies
    on each foot (4, 3), world frame, N (normal plus friction)."""

    in_contact: np.ndarray
    force_world_n: np.ndarray


@dataclass(frozen=True)
class CompositeInertia:
    """Whole robot: mass (kg), CoM (world, m), inertia about the CoM in the body frame."""

    mass_kg: float
    com_world: np.ndarray
    inertia_body: np.ndarray


@dataclass
class _Push:
    force_world_n: np.ndarray = field(default_factory=lambda: np.zeros(3))
    until_s: float = -1.0


def urdf_path(robot: RobotModel) -> Path:
    """The URDF file of a description's `urdf` key: a path relative to the package share
    folder, or 'pybullet_data://<path>' for a model shipped with pybullet_data."""
    value = robot.description.get('urdf')
    if not isinstance(value, str) or not value:
        raise ConfigError(f'robot {robot.name!r}: missing the urdf key')
    if value.startswith(PYBULLET_DATA_SCHEME):
        path = Path(pybullet_data.getDataPath()) / value[len(PYBULLET_DATA_SCHEME):]
    else:
        path = share_dir() / value
    if not path.is_file():
        raise ConfigError(f'robot {robot.name!r}: URDF {value!r} not found at {path}')
    return path


def _matrix(quat_xyzw) -> np.ndarray:
    return so3.matrix_from_quat(quat_xyzw)


def _quat(R: np.ndarray) -> np.ndarray:
    return so3.quat_from_matrix(R)


class PyBulletWorld:
    """A robot in PyBullet, stepped at dt_s with torques from the joint command law.

    robot: a RobotModel or a robot name / YAML path. slope_rad tilts the ground about the world
    y axis through the origin (uphill towards +x; R_world_ground its axes). friction: the
    foot-ground Coulomb coefficient (PyBullet multiplies the two bodies' coefficients; the
    feet get 1.0, the plane `friction`).
    seed fixes the sensor noise; the physics is deterministic by itself.
    Raises ConfigError for invalid arguments or descriptions.
    """

    def __init__(self, robot: Union[RobotModel, str], gui: bool = False, dt_s: float = 0.001,
                 slope_rad: float = 0.0, friction: float = 0.8, seed: int = 0,
                 imu_noise: ImuNoise = ImuNoise()) -> None:
        self.robot = robot if isinstance(robot, RobotModel) else load_robot(robot)
        if not 0.0 < dt_s <= 0.01:
            raise ConfigError(f'dt_s must be in (0, 0.01] s, got {dt_s}')
        if not abs(slope_rad) < 0.5:
            raise ConfigError(f'slope_rad must be within +-0.5 rad, got {slope_rad}')
        if not friction > 0.0:
            raise ConfigError(f'friction must be > 0, got {friction}')
        self.dt_s = float(dt_s)
        self.slope_rad = float(slope_rad)
        # world <- ground: the plane's axes (x up the slope, z its normal); it passes through
        # the world origin
        self.R_world_ground = so3.rot_y(-self.slope_rad)
        self.kinematics = LegKinematics.from_robot(self.robot)
        self.joints = joint_table(self.robot)
        self.foot_radius_m = float(self.robot.description.get('foot_radius_m', 0.0))
        self.imu_noise = imu_noise
        self._imu_constants = None         # (noise, its arrays, gravity) for imu()
        self._masses = None                # _link_masses()
        self._seed = int(seed)
        self._com_offset_link = np.asarray(self.robot.description.get('com_offset_m',
                                                                      [0.0, 0.0, 0.0]), float)
        self._client = pybullet.connect(pybullet.GUI if gui else pybullet.DIRECT)
        if self._client < 0:
            raise ConfigError(f'cannot connect to PyBullet in {"GUI" if gui else "DIRECT"} '
                              f'mode (the GUI needs a display)')
        try:
            self._build(urdf_path(self.robot), self.slope_rad, friction)
        except pybullet.error as err:
            pybullet.disconnect(self._client)
            raise ConfigError(f'robot {self.robot.name!r}: PyBullet cannot load it: {err}') \
                from err
        except Exception:
            pybullet.disconnect(self._client)
            raise
        self.reset()

    # ---- set-up --------------------------------------------------------------------------
    def _pb(self, name, *args, **kwargs):
        return getattr(pybullet, name)(*args, physicsClientId=self._client, **kwargs)

    def _build(self, path: Path, slope_rad: float, friction: float) -> None:
        self._pb('setGravity', 0.0, 0.0, -self.robot.gravity_mps2)
        self._pb('setPhysicsEngineParameter', fixedTimeStep=self.dt_s,
                 deterministicOverlappingPairs=1)
        # A rotation of -slope about world y raises the plane towards +x (uphill).
        plane_orientation = pybullet.getQuaternionFromEuler([0.0, -slope_rad, 0.0])
        self._plane = self._pb('loadURDF', str(Path(pybullet_data.getDataPath()) / 'plane.urdf'),
                               [0.0, 0.0, 0.0], plane_orientation)
        self._pb('changeDynamics', self._plane, -1, lateralFriction=friction,
                 restitution=0.0)
        self._grounds = [self._plane]      # every static body the feet may stand on
        self._body = self._pb('loadURDF', str(path), [0.0, 0.0, 1.0],
                              flags=pybullet.URDF_USE_INERTIA_FROM_FILE)
        by_name = {}
        for index in range(self._pb('getNumJoints', self._body)):
            info = self._pb('getJointInfo', self._body, index)
            by_name[info[1].decode()] = index
            by_name['link:' + info[12].decode()] = index
        missing = [n for n in self.joints.urdf_names if n not in by_name]
        if missing:
            raise ConfigError(f'robot {self.robot.name!r}: URDF {path} has no joints {missing}')
        self._joint_ids = [by_name[n] for n in self.joints.urdf_names]
        feet = self.robot.description.get('foot_links')
        if not isinstance(feet, dict) or set(feet) != set(LEGS):
            raise ConfigError(f'robot {self.robot.name!r}: foot_links must map {LEGS} to '
                              f'URDF link names')
        missing = [feet[leg] for leg in LEGS if 'link:' + str(feet[leg]) not in by_name]
        if missing:
            raise ConfigError(f'robot {self.robot.name!r}: URDF {path} has no links {missing}')
        self._foot_ids = [by_name['link:' + str(feet[leg])] for leg in LEGS]
        # The links carrying the foot spheres (the shanks) touch no ground: the feet are the
        # spheres, as the leg layer and the estimator model them. mini_cheetah's shank mesh
        # reaches 2 mm above its sphere's bottom along the shank and 2 cm to either side, so
        # at its standing knee angle it already touches the plane, and trotting it carried up
        # to 55 N (the body rose 6 cm and fell).
        self._shank_ids = sorted({self._pb('getJointInfo', self._body, foot)[16]
                                  for foot in self._foot_ids} - {-1})
        self._no_shank_contact(self._plane)
        # Joint motors off: PyBullet's default velocity motors would hold the joints.
        self._pb('setJointMotorControlArray', self._body, self._joint_ids,
                 pybullet.VELOCITY_CONTROL, forces=[0.0] * NUM_JOINTS)
        for link in [-1, *range(self._pb('getNumJoints', self._body))]:
            self._pb('changeDynamics', self._body, link, linearDamping=0.0,
                     angularDamping=0.0, jointDamping=0.0)
        # the robot description's limits, not the URDF's (one source: a variant robot that
        # extends another with wider ranges needs no URDF of its own). They are joint angles
        # as the URDF and the encoders count them (the description's nominal angles and
        # tools.flip_feasibility use them so), not canonical ones: no axis_sign
        for joint, limit, lower, upper in zip(
                self._joint_ids, self.joints.velocity_limit_radps, self.joints.lower_rad,
                self.joints.upper_rad):
            self._pb('changeDynamics', self._body, joint, maxJointVelocity=float(limit))
            self._pb('changeDynamics', self._body, joint, jointLowerLimit=float(lower),
                     jointUpperLimit=float(upper))
        for foot in self._foot_ids:
            self._pb('changeDynamics', self._body, foot, lateralFriction=1.0, restitution=0.0)
        info = self._pb('getDynamicsInfo', self._body, -1)
        self._link_to_inertial = (info[3], info[4])  # base inertial frame in the link frame
        # the same as arrays: inertial position in the link frame, link <- inertial rotation
        self._inertial_in_link = np.asarray(info[3], dtype=float)
        self._R_link_inertial = _matrix(info[4])

    def _no_shank_contact(self, ground: int) -> None:
        for link in self._shank_ids:
            self._pb('setCollisionFilterPair', self._body, ground, link, -1, 0)

    def close(self) -> None:
        """Disconnect from PyBullet (the world is unusable afterwards)."""
        if self._client is not None and pybullet.isConnected(self._client):
            pybullet.disconnect(self._client)
        self._client = None

    def __enter__(self) -> 'PyBulletWorld':
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ---- poses ---------------------------------------------------------------------------
    def stance_joint_angles(self, height_m: Optional[float] = None) -> np.ndarray:
        """(12,) joint angles putting the feet under the nominal footholds (x, y of
        nominal_feet_m) with the foot spheres touching the ground at body height height_m
        (default: nominal), body level. Raises ConfigError if a foot cannot reach."""
        height = self.robot.nominal_height_m if height_m is None else float(height_m)
        feet = self.robot.nominal_feet_body.copy()
        feet[:, 2] = -height + self.foot_radius_m
        for i, leg in enumerate(LEGS):
            if not self.kinematics.reachable(i, feet[i]):
                raise ConfigError(f'leg {leg} cannot stand at body height {height} m')
        return self.kinematics.inverse_all(feet)

    def reset(self, q_joints_rad: Optional[np.ndarray] = None,
              p_world: Optional[np.ndarray] = None,
              quat_xyzw: Optional[np.ndarray] = None,
              v_world: Optional[np.ndarray] = None,
              w_body: Optional[np.ndarray] = None) -> None:
        """Put the robot at a state with zero joint speeds and t = 0; reseeds the noise.

        Defaults: nominal joint angles, standing on the ground at the origin at rest: the
        body the nominal height above the ground along its normal, its axes the ground's
        (level on flat ground, pitched with a slope), so the feet touch the plane.
        p_world, v_world: body-frame origin (m, m/s); w_body rad/s.
        """
        q = nominal_joint_angles(self.robot) if q_joints_rad is None else \
            np.asarray(q_joints_rad, dtype=float)
        if q.shape != (NUM_JOINTS,) or not np.all(np.isfinite(q)):
            raise ConfigError(f'q_joints_rad must be {NUM_JOINTS} finite angles, got {q}')
        p = self.R_world_ground @ [0.0, 0.0, self.robot.nominal_height_m] if p_world is None \
            else np.asarray(p_world, dtype=float)
        quat = _quat(self.R_world_ground) if quat_xyzw is None else \
            np.asarray(quat_xyzw, dtype=float) / np.linalg.norm(quat_xyzw)
        v = np.zeros(3) if v_world is None else np.asarray(v_world, dtype=float)
        w = np.zeros(3) if w_body is None else np.asarray(w_body, dtype=float)
        R = _matrix(quat)
        link_position = p - R @ self._com_offset_link
        inertial_position, inertial_quat = pybullet.multiplyTransforms(
            link_position, quat, *self._link_to_inertial)
        w_world = R @ w
        v_inertial = v + so3.cross(w_world, np.asarray(inertial_position) - p)
        self._pb('resetBasePositionAndOrientation', self._body, inertial_position,
                 inertial_quat)
        self._pb('resetBaseVelocity', self._body, v_inertial.tolist(), w_world.tolist())
        for joint, angle in zip(self._joint_ids, q):
            self._pb('resetJointState', self._body, joint, float(angle), 0.0)
        self._t_s = 0.0
        self._rng = np.random.default_rng(self._seed)
        self._push = _Push()
        self._tau_nm = np.zeros(NUM_JOINTS)
        self._accel_world = np.zeros(3)
        self._refresh()
        self._v_previous = self._v_world.copy()
        self._draw_imu_noise()

    def add_ramp(self, slope_rad: float, friction: float, length_m: float = 1.0,
                 width_m: float = 1.0, thickness_m: float = 0.1) -> int:
        """A static ramp (a box) whose top face is the plane z = x tan(slope) for
        0 <= x <= length cos(slope), its lower edge on the line x = 0, z = 0 (the flat plane
        stays for x < 0: core.flip_reference's geometry). Returns its body id."""
        if not 0.0 < slope_rad < 0.5 * np.pi or not friction > 0.0:
            raise ConfigError(f'ramp needs a slope in (0, 90) deg and friction > 0, got '
                              f'{np.degrees(slope_rad)} deg, {friction}')
        tangent = np.array([np.cos(slope_rad), 0.0, np.sin(slope_rad)])
        normal = np.array([-np.sin(slope_rad), 0.0, np.cos(slope_rad)])
        half = [0.5 * length_m, 0.5 * width_m, 0.5 * thickness_m]
        shape = self._pb('createCollisionShape', pybullet.GEOM_BOX, halfExtents=half)
        visual = self._pb('createVisualShape', pybullet.GEOM_BOX, halfExtents=half,
                          rgbaColor=[0.6, 0.6, 0.65, 1.0])
        centre = 0.5 * length_m * tangent - 0.5 * thickness_m * normal
        ramp = self._pb('createMultiBody', baseMass=0.0, baseCollisionShapeIndex=shape,
                        baseVisualShapeIndex=visual, basePosition=centre.tolist(),
                        baseOrientation=pybullet.getQuaternionFromEuler([0.0, -slope_rad,
                                                                         0.0]))
        self._pb('changeDynamics', ramp, -1, lateralFriction=float(friction), restitution=0.0)
        self._no_shank_contact(ramp)
        self._grounds.append(ramp)
        return ramp

    def reset_crouched(self, height_fraction: float = 0.5) -> None:
        """Reset at rest with the body at height_fraction x the nominal height above the
        ground (along its normal, axes the ground's), feet on the ground under the nominal
        footholds (the crouch start)."""
        height = height_fraction * self.robot.nominal_height_m
        self.reset(self.stance_joint_angles(height), self.R_world_ground @ [0.0, 0.0, height])

    def reset_rolled(self, roll_rad: float) -> None:
        """Reset at rest with the body the nominal height above the ground at the origin,
        rolled by roll_rad about its x axis from the ground's axes, and every foot on the
        ground vertically below its shoulder (core.footholds.shoulders_body) as the rolled
        body holds it: where a rolled robot's feet are. Raises ConfigError if a leg cannot
        reach its point."""
        if not abs(roll_rad) < 0.5 * np.pi:
            raise ConfigError(f'roll_rad must be within +-pi/2, got {roll_rad}')
        R = self.R_world_ground @ so3.rot_x(float(roll_rad))
        p = self.R_world_ground @ [0.0, 0.0, self.robot.nominal_height_m]
        shoulders = p + shoulders_body(self.robot) @ R.T
        normal = self.R_world_ground[:, 2]
        contact = shoulders.copy()          # on the plane n . x = 0, below each shoulder
        contact[:, 2] = -(normal[0] * shoulders[:, 0] + normal[1] * shoulders[:, 1]) / normal[2]
        feet_body = (contact + self.foot_radius_m * normal - p) @ R
        angles, reachable = self.kinematics.ik(feet_body)
        if not reachable.all():
            raise ConfigError(f'rolled start {np.degrees(roll_rad):.1f} deg: legs '
                              f'{[leg for leg, ok in zip(LEGS, reachable) if not ok]} cannot '
                              f'reach the ground below their shoulders')
        self.reset(angles.reshape(-1), p, _quat(R))

    def reset_start(self, start: str, crouch_height_fraction: float = 0.5,
                    roll_rad: float = 0.0) -> None:
        """The start poses (STARTS): 'stand' (reset()), 'crouch' (reset_crouched) or
        'rolled' (reset_rolled). Raises ConfigError for another name."""
        if start == 'stand':
            self.reset()
        elif start == 'crouch':
            self.reset_crouched(crouch_height_fraction)
        elif start == 'rolled':
            self.reset_rolled(roll_rad)
        else:
            raise ConfigError(f'start must be one of {list(STARTS)}, got {start!r}')

    # ---- stepping ------------------------------------------------------------------------
    @property
    def t_s(self) -> float:
        """Simulated time since the last reset (s)."""
        return self._t_s

    def step(self, command: JointCommand) -> np.ndarray:
        """Apply the command law (core.joint_command.command_torque) with the measured joint
        state, advance dt_s, and return the applied torques (12,) N m. Raises MessageError
        (before stepping) if the command gives non-finite torques."""
        tau = command_torque(command, self._q, self._qd, self.joints.command_kp,
                             self.joints.command_kd, self.joints.torque_limit_nm)
        if not np.isfinite(tau).all():
            raise MessageError(f'joint command gives non-finite torques: {tau.tolist()}')
        client = self._client
        pybullet.setJointMotorControlArray(self._body, self._joint_ids, pybullet.TORQUE_CONTROL,
                                           forces=tau.tolist(), physicsClientId=client)
        if self._t_s < self._push.until_s - 1e-12:
            self._pb('applyExternalForce', self._body, -1, self._push.force_world_n.tolist(),
                     self._p_world.tolist(), pybullet.WORLD_FRAME)
        pybullet.stepSimulation(physicsClientId=client)
        self._t_s += self.dt_s
        self._tau_nm = tau
        self._refresh()
        self._accel_world = (self._v_world - self._v_previous) / self.dt_s
        self._v_previous = self._v_world
        self._draw_imu_noise()
        return tau.copy()

    def apply_push(self, force_world_n: np.ndarray, duration_s: float) -> None:
        """Push the body at its frame origin with a constant world-frame force (N) for
        duration_s from now (replaces a push in progress)."""
        force = np.asarray(force_world_n, dtype=float)
        if force.shape != (3,) or not np.all(np.isfinite(force)) or not duration_s >= 0.0:
            raise ConfigError(f'push needs a finite (3,) force and a duration >= 0, got '
                              f'{force_world_n!r}, {duration_s!r}')
        self._push = _Push(force, self._t_s + float(duration_s))

    # ---- read-outs -----------------------------------------------------------------------
    def _refresh(self) -> None:
        """Read the joints and the base once per step (every read-out below uses these)."""
        client = self._client
        states = pybullet.getJointStates(self._body, self._joint_ids, physicsClientId=client)
        q, qd = zip(*((state[0], state[1]) for state in states))
        self._q, self._qd = np.array(q), np.array(qd)
        position, quat = pybullet.getBasePositionAndOrientation(self._body,
                                                                physicsClientId=client)
        v_inertial, w_world = pybullet.getBaseVelocity(self._body, physicsClientId=client)
        R_inertial = _matrix(quat)
        R = R_inertial @ self._R_link_inertial.T
        link_position = np.asarray(position) - R @ self._inertial_in_link
        self._inertial_position = np.asarray(position)
        self._R = R
        self._p_world = link_position + R @ self._com_offset_link
        self._w_world = np.asarray(w_world)
        self._v_world = np.asarray(v_inertial) + so3.cross(self._w_world,
                                                          self._p_world - self._inertial_position)

    def _joint_positions_velocities(self):
        return self._q.copy(), self._qd.copy()

    def _body_pose(self):
        return self._p_world.copy(), _quat(self._R), self._R.copy()

    def _body_twist(self):
        """(v_world of the body-frame origin, w_world)."""
        return self._v_world.copy(), self._w_world.copy()

    def joint_state(self) -> JointStateReading:
        """Encoder positions/velocities and the last applied torques (noise-free)."""
        q, qd = self._joint_positions_velocities()
        return JointStateReading(self._t_s, q, qd, self._tau_nm.copy())

    def _draw_imu_noise(self) -> None:
        # One draw per step, so readings do not depend on how often imu() is called.
        noise = self.imu_noise
        draw = self._rng.normal(0.0, 1.0, 9).reshape(3, 3)
        self._imu_draw = (draw[0] * noise.orientation_noise_rad,
                          draw[1] * noise.gyro_noise_radps, draw[2] * noise.accel_noise_mps2)

    def imu(self) -> ImuReading:
        """The IMU at the body-frame origin: AHRS orientation (world <- body, with noise and
        bias), gyro (body frame), accelerometer specific force R^T (a - g) (body frame; reads
        +g up at rest). The acceleration is the finite difference of the last step."""
        R, w_world = self._R, self._w_world
        noise = self.imu_noise
        if self._imu_constants is None or self._imu_constants[0] is not noise:
            self._imu_constants = (noise, np.asarray(noise.orientation_bias_rad),
                                   np.asarray(noise.gyro_bias_radps),
                                   np.asarray(noise.accel_bias_mps2),
                                   np.array([0.0, 0.0, -self.robot.gravity_mps2]))
        _, orientation_bias, gyro_bias, accel_bias, gravity_world = self._imu_constants
        rotation_error = orientation_bias + self._imu_draw[0]
        R_measured = R @ so3.exp(rotation_error)
        specific_force = R.T @ (self._accel_world - gravity_world)
        return ImuReading(
            t_s=self._t_s, quat_xyzw=_quat(R_measured),
            w_body_radps=R.T @ w_world + gyro_bias + self._imu_draw[1],
            specific_force_body_mps2=specific_force + accel_bias + self._imu_draw[2])

    def ground_truth(self) -> GroundTruth:
        """Body pose and twist and the whole-robot CoM, from the simulator state."""
        p, quat, R = self._body_pose()
        v, w_world = self._body_twist()
        masses = self._link_masses()
        positions, velocities = [], []
        position, _ = self._pb('getBasePositionAndOrientation', self._body)
        positions.append(position)
        velocities.append(self._pb('getBaseVelocity', self._body)[0])
        for link in range(len(masses) - 1):
            state = self._pb('getLinkState', self._body, link, computeLinkVelocity=1,
                             computeForwardKinematics=1)
            positions.append(state[0])
            velocities.append(state[6])
        com = masses @ np.asarray(positions) / masses.sum()
        v_com = masses @ np.asarray(velocities) / masses.sum()
        return GroundTruth(self._t_s, p, quat, R, v, R.T @ w_world, com, v_com)

    def _link_masses(self) -> np.ndarray:
        """(1 + links,) masses (kg) of the base and every link as PyBullet loaded them (read
        once: nothing here changes a mass after the build)."""
        if self._masses is None:
            self._masses = np.asarray(
                [self._pb('getDynamicsInfo', self._body, link)[0]
                 for link in [-1, *range(self._pb('getNumJoints', self._body))]])
        return self._masses

    def foot_contacts(self) -> FootContacts:
        """Which feet touch the ground and the ground's force on each (world frame, N)."""
        in_contact = np.zeros(NUM_LEGS, dtype=bool)
        forces = np.zeros((NUM_LEGS, 3))
        for i, foot in enumerate(self._foot_ids):
            points = [point for ground in self._grounds for point in self._pb(
                'getContactPoints', bodyA=self._body, bodyB=ground, linkIndexA=foot)]
            for point in points:
                # The normal on B (the plane) points towards A (the foot); PyBullet reports
                # the friction along its directions as acting on B, so A gets the opposite.
                forces[i] += point[9] * np.asarray(point[7])
                forces[i] -= point[10] * np.asarray(point[11]) + point[12] * np.asarray(point[13])
                in_contact[i] = True
        return FootContacts(in_contact, forces)

    def foot_positions_world(self) -> np.ndarray:
        """Foot-sphere centres (4, 3) in the world frame (m), from PyBullet's link states."""
        return np.array([self._pb('getLinkState', self._body, foot,
                                  computeForwardKinematics=1)[4] for foot in self._foot_ids])

    def composite_inertia(self, without_feet_and_shanks: bool = False) -> CompositeInertia:
        """Mass, CoM and inertia about the CoM (body frame) of the whole robot as PyBullet
        simulates it (masses and principal inertias PyBullet loaded).

        without_feet_and_shanks: the inertia (about the same whole-robot CoM; mass and CoM
        unchanged) leaves out the foot links and the links carrying them, which stay on the
        ground in stance and do not turn with the body: what the body's orientation dynamics
        feel (the MPC's model for robots with heavy legs, e.g. mini_cheetah's inertia_kgm2)."""
        bodies = []
        position, quat = self._pb('getBasePositionAndOrientation', self._body)
        bodies.append((self._pb('getDynamicsInfo', self._body, -1), position, quat, True))
        skipped = set(self._foot_ids) | set(self._shank_ids) if without_feet_and_shanks \
            else set()
        for link in range(self._pb('getNumJoints', self._body)):
            state = self._pb('getLinkState', self._body, link, computeForwardKinematics=1)
            bodies.append((self._pb('getDynamicsInfo', self._body, link), state[0], state[1],
                           link not in skipped))
        mass = sum(info[0] for info, _, _, _ in bodies)
        com = sum(info[0] * np.asarray(pos) for info, pos, _, _ in bodies) / mass
        inertia = np.zeros((3, 3))
        for info, pos, quat, kept in bodies:
            if not kept:
                continue
            R = _matrix(quat)
            d = np.asarray(pos) - com
            inertia += R @ np.diag(info[2]) @ R.T + info[0] * (d @ d * np.eye(3) - np.outer(d, d))
        R_body = self._body_pose()[2]
        return CompositeInertia(float(mass), com, R_body.T @ inertia @ R_body)
