"""Message <-> numpy conversions of the node stack: pure functions, round-trip tested.

Quaternions are (x, y, z, w) everywhere: geometry_msgs, PyBullet and scipy agree on it.
Time is integer nanoseconds (`stamp_ns`), so stamps compare exactly in lock-step.
Every `*_from_msg` validates (lengths, names, finiteness) and raises MessageError.

Carriers (the contract; docs/ros_stack.md has the full table):
- joint_states, joint_commands: sensor_msgs/JointState, names = the robot's joint names,
  position rad, velocity rad/s, effort N m. A command's position/velocity may be empty.
- imu/data: sensor_msgs/Imu, orientation world <- body (AHRS), angular_velocity body rad/s,
  linear_acceleration = specific force R^T (a - g) in the body frame (m/s^2, +g up at rest).
- state_estimate, ground_truth/odom: nav_msgs/Odometry per REP 105: pose of the body frame
  in `odom` (position m, orientation), twist in the body frame (child_frame_id): linear =
  R^T v_world m/s, angular = w_body rad/s. Pose/twist covariance diagonals carry variances.
- contact_plan: trajectory_msgs/JointTrajectory. joint_names = legs (FL, FR, HL, HR);
  header.frame_id = the gait preset name the plan samples (config/gaits.yaml); point k at
  time_from_start k * step: positions[i] = 1.0 stance / 0.0 swing, velocities[i] = progress
  through the current stance or swing in [0, 1], effort[i] = duration of that stance or
  swing (s). The plan is republished every `step` (points[1].time_from_start).
- footholds: geometry_msgs/PoseArray in `odom`, poses in LEGS order: the ground point of each
  leg's next touchdown (orientation identity).
- grf: trajectory_msgs/JointTrajectory, header.frame_id `odom` (world axes), joint_names
  FL/fx, FL/fy, FL/fz, FR/fx, ... (12); point k (time_from_start k * MPC step) effort = the
  MPC's forces (N, world frame, the ground on the robot) for step k of its horizon; point 0
  is applied now, and the next MPC tick is at stamp + points[1].time_from_start.
- cmd_vel: geometry_msgs/Twist (heading frame: linear.x, linear.y m/s, angular.z rad/s).
- sim/push: geometry_msgs/WrenchStamped, force N in the world frame at the body origin.
"""
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import Pose, PoseArray, Twist, WrenchStamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import Imu, JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from ..core.joint_command import JointCommand, command_message_fields, validate_joint_command
from ..core.legs import LEGS, NUM_LEGS
from ..core.reference import Command
from ..core.state_estimator import ImuReading
from ..errors import MessageError
from .contact_plan import ContactPlan

NS_PER_S = 1_000_000_000
ODOM_FRAME = 'odom'
BODY_FRAME = 'base_link'
GRF_NAMES = tuple(f'{leg}/{axis}' for leg in LEGS for axis in ('fx', 'fy', 'fz'))


# ---- time ---------------------------------------------------------------------------------
def stamp_ns(stamp: Time) -> int:
    """builtin_interfaces/Time -> integer nanoseconds."""
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def to_stamp(t_ns: int) -> Time:
    """Integer nanoseconds (>= 0) -> builtin_interfaces/Time."""
    t_ns = int(t_ns)
    if t_ns < 0:
        raise MessageError(f'time {t_ns} ns is negative')
    return Time(sec=t_ns // NS_PER_S, nanosec=t_ns % NS_PER_S)


def duration_ns(duration: Duration) -> int:
    return int(duration.sec) * NS_PER_S + int(duration.nanosec)


def to_duration(t_ns: int) -> Duration:
    return Duration(sec=int(t_ns) // NS_PER_S, nanosec=int(t_ns) % NS_PER_S)


def seconds_to_ns(t_s: float) -> int:
    return int(round(float(t_s) * NS_PER_S))


def clock_msg(t_ns: int) -> Clock:
    return Clock(clock=to_stamp(t_ns))


def _finite(values, label: str, shape: tuple) -> np.ndarray:
    array = np.asarray(values, dtype=float)
    if array.shape != shape:
        raise MessageError(f'{label} has shape {array.shape}, expected {shape}')
    if not np.all(np.isfinite(array)):
        raise MessageError(f'{label} is not finite: {array.tolist()}')
    return array


def _require_finite_out(label: str, *arrays) -> None:
    """Refuse to build a message holding NaN or inf (nothing NaN is ever published)."""
    for array in arrays:
        if array is not None and not np.all(np.isfinite(np.asarray(array, dtype=float))):
            raise MessageError(f'refusing to publish non-finite {label}')


# ---- joint states and commands ------------------------------------------------------------
@dataclass(frozen=True)
class JointStateArrays:
    """A joint state in the robot's joint order: (12,) rad, rad/s, N m at stamp t_ns."""

    t_ns: int
    q_rad: np.ndarray
    qd_radps: np.ndarray
    tau_nm: np.ndarray


def joint_state_msg(t_ns: int, names: Sequence[str], q_rad, qd_radps, tau_nm) -> JointState:
    _require_finite_out('joint state', q_rad, qd_radps, tau_nm)
    msg = JointState()
    msg.header.stamp = to_stamp(t_ns)
    msg.name = list(names)
    msg.position = [float(x) for x in q_rad]
    msg.velocity = [float(x) for x in qd_radps]
    msg.effort = [float(x) for x in tau_nm]
    return msg


def joint_state_from_msg(msg: JointState, joint_order: Sequence[str]) -> JointStateArrays:
    """Reorder into joint_order; position and velocity required, effort optional."""
    names = list(msg.name)
    if sorted(names) != sorted(joint_order) or len(set(names)) != len(names):
        raise MessageError(f'joint state names {names} are not the joints {list(joint_order)}')
    n = len(names)
    index = [names.index(name) for name in joint_order]
    q = _finite(msg.position, 'joint state position', (n,))[index]
    qd = _finite(msg.velocity, 'joint state velocity', (n,))[index]
    tau = np.zeros(n) if len(msg.effort) == 0 else \
        _finite(msg.effort, 'joint state effort', (n,))[index]
    return JointStateArrays(stamp_ns(msg.header.stamp), q, qd, tau)


def joint_command_msg(t_ns: int, names: Sequence[str], effort_nm,
                      q_des_rad=None, qd_des_radps=None, kp=None, kd=None) -> JointState:
    """A joint command (see core.joint_command): effort required, targets optional; kp, kd
    (all joints, both targets needed) travel as `<joint>/gains` entries."""
    _require_finite_out('joint command', effort_nm, q_des_rad, qd_des_radps, kp, kd)
    command = JointCommand(np.asarray(effort_nm, float),
                           None if q_des_rad is None else np.asarray(q_des_rad, float),
                           None if qd_des_radps is None else np.asarray(qd_des_radps, float),
                           None if kp is None else np.asarray(kp, float),
                           None if kd is None else np.asarray(kd, float))
    msg = JointState()
    msg.header.stamp = to_stamp(t_ns)
    msg.name, msg.position, msg.velocity, msg.effort = command_message_fields(names, command)
    return msg


def joint_command_from_msg(msg: JointState, joint_order: Sequence[str]):
    """(t_ns, JointCommand) in joint_order; raises MessageError."""
    command = validate_joint_command(joint_order, msg.name, msg.position, msg.velocity,
                                     msg.effort)
    return stamp_ns(msg.header.stamp), command


# ---- IMU ----------------------------------------------------------------------------------
def imu_msg(t_ns: int, reading: ImuReading, frame_id: str = BODY_FRAME) -> Imu:
    _require_finite_out('IMU', reading.quat_xyzw, reading.w_body_radps,
                        reading.specific_force_body_mps2)
    msg = Imu()
    msg.header.stamp = to_stamp(t_ns)
    msg.header.frame_id = frame_id
    x, y, z, w = (float(v) for v in reading.quat_xyzw)
    msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w = x, y, z, w
    a, b, c = (float(v) for v in reading.w_body_radps)
    msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = a, b, c
    a, b, c = (float(v) for v in reading.specific_force_body_mps2)
    msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z = a, b, c
    return msg


def imu_from_msg(msg: Imu) -> ImuReading:
    """Validated IMU reading. Raises MessageError when the orientation is not provided
    (orientation_covariance[0] == -1, the sensor_msgs/Imu convention), not finite, or not a
    unit quaternion within 1e-3 (an all-zero quaternion is no orientation), or when the
    angular velocity or linear acceleration is not finite."""
    o, w, a = msg.orientation, msg.angular_velocity, msg.linear_acceleration
    if msg.orientation_covariance[0] == -1.0:
        raise MessageError('IMU orientation not provided (orientation_covariance[0] = -1)')
    quat = _finite([o.x, o.y, o.z, o.w], 'IMU orientation', (4,))
    norm = np.linalg.norm(quat)
    if abs(norm - 1.0) > 1e-3:
        raise MessageError(f'IMU orientation {quat.tolist()} is not a unit quaternion')
    return ImuReading(stamp_ns(msg.header.stamp) / NS_PER_S, quat / norm,
                      _finite([w.x, w.y, w.z], 'IMU angular velocity', (3,)),
                      _finite([a.x, a.y, a.z], 'IMU linear acceleration', (3,)))


# ---- odometry (estimate, ground truth) ----------------------------------------------------
@dataclass(frozen=True)
class BodyState:
    """Body pose and twist at t_ns: p_world m, quat_xyzw world <- body, R_world_body,
    v_world m/s (world frame), w_body rad/s; 1-sigma of p and v (3,) each (0: unknown)."""

    t_ns: int
    p_world: np.ndarray
    quat_xyzw: np.ndarray
    R_world_body: np.ndarray
    v_world: np.ndarray
    w_body: np.ndarray
    position_std_m: np.ndarray
    velocity_std_mps: np.ndarray


def odometry_msg(t_ns: int, p_world, quat_xyzw, v_world, w_body, position_std_m=None,
                 velocity_std_mps=None, frame_id: str = ODOM_FRAME,
                 child_frame_id: str = BODY_FRAME) -> Odometry:
    """REP 105 odometry: pose in frame_id, twist in the body frame (v_world rotated)."""
    _require_finite_out('odometry', p_world, quat_xyzw, v_world, w_body, position_std_m,
                        velocity_std_mps)
    quat = np.asarray(quat_xyzw, dtype=float)
    R = Rotation.from_quat(quat).as_matrix()
    v_body = R.T @ np.asarray(v_world, dtype=float)
    msg = Odometry()
    msg.header.stamp = to_stamp(t_ns)
    msg.header.frame_id = frame_id
    msg.child_frame_id = child_frame_id
    pose = msg.pose.pose
    pose.position.x, pose.position.y, pose.position.z = (float(v) for v in p_world)
    (pose.orientation.x, pose.orientation.y, pose.orientation.z,
     pose.orientation.w) = (float(v) for v in quat)
    twist = msg.twist.twist
    twist.linear.x, twist.linear.y, twist.linear.z = (float(v) for v in v_body)
    twist.angular.x, twist.angular.y, twist.angular.z = (float(v) for v in w_body)
    pose_cov = np.zeros(36)
    twist_cov = np.zeros(36)
    if position_std_m is not None:
        pose_cov[[0, 7, 14]] = np.square(position_std_m)
    if velocity_std_mps is not None:
        twist_cov[[0, 7, 14]] = np.square(velocity_std_mps)
    msg.pose.covariance = pose_cov.tolist()
    msg.twist.covariance = twist_cov.tolist()
    return msg


def odometry_from_msg(msg: Odometry) -> BodyState:
    pose, twist = msg.pose.pose, msg.twist.twist
    p = _finite([pose.position.x, pose.position.y, pose.position.z], 'odometry position', (3,))
    quat = _finite([pose.orientation.x, pose.orientation.y, pose.orientation.z,
                    pose.orientation.w], 'odometry orientation', (4,))
    norm = np.linalg.norm(quat)
    if abs(norm - 1.0) > 1e-3:
        raise MessageError(f'odometry orientation {quat.tolist()} is not a unit quaternion')
    quat = quat / norm
    v_body = _finite([twist.linear.x, twist.linear.y, twist.linear.z], 'odometry linear twist',
                     (3,))
    w_body = _finite([twist.angular.x, twist.angular.y, twist.angular.z],
                     'odometry angular twist', (3,))
    pose_cov = _finite(msg.pose.covariance, 'odometry pose covariance', (36,))
    twist_cov = _finite(msg.twist.covariance, 'odometry twist covariance', (36,))
    R = Rotation.from_quat(quat).as_matrix()
    return BodyState(stamp_ns(msg.header.stamp), p, quat, R, R @ v_body, w_body,
                     np.sqrt(np.abs(pose_cov[[0, 7, 14]])),
                     np.sqrt(np.abs(twist_cov[[0, 7, 14]])))


# ---- contact plan -------------------------------------------------------------------------
def contact_plan_msg(plan: ContactPlan) -> JointTrajectory:
    _require_finite_out('contact plan', plan.progress, plan.duration_s)
    msg = JointTrajectory()
    msg.header.stamp = to_stamp(plan.t_ns)
    msg.header.frame_id = plan.gait
    msg.joint_names = list(LEGS)
    for k in range(plan.stance.shape[0]):
        point = JointTrajectoryPoint()
        point.positions = [1.0 if s else 0.0 for s in plan.stance[k]]
        point.velocities = [float(x) for x in plan.progress[k]]
        point.effort = [float(x) for x in plan.duration_s[k]]
        point.time_from_start = to_duration(k * plan.step_ns)
        msg.points.append(point)
    return msg


def contact_plan_from_msg(msg: JointTrajectory) -> ContactPlan:
    if list(msg.joint_names) != list(LEGS):
        raise MessageError(f'contact plan joint_names {list(msg.joint_names)} must be '
                           f'{list(LEGS)}')
    if not msg.header.frame_id:
        raise MessageError('contact plan names no gait (header.frame_id is empty)')
    if len(msg.points) < 2:
        raise MessageError(f'contact plan has {len(msg.points)} points, expected >= 2')
    stance, progress, duration = [], [], []
    for k, point in enumerate(msg.points):
        flags = _finite(point.positions, f'contact plan point {k} positions', (NUM_LEGS,))
        if not np.all((flags == 0.0) | (flags == 1.0)):
            raise MessageError(f'contact plan point {k} stance flags {flags.tolist()} '
                               f'must be 0 or 1')
        values = _finite(point.velocities, f'contact plan point {k} velocities', (NUM_LEGS,))
        if np.any(values < 0.0) or np.any(values > 1.0):
            raise MessageError(f'contact plan point {k} progress {values.tolist()} outside '
                               f'[0, 1]')
        lengths = _finite(point.effort, f'contact plan point {k} effort', (NUM_LEGS,))
        if np.any(lengths <= 0.0):
            raise MessageError(f'contact plan point {k} durations {lengths.tolist()} must '
                               f'be > 0')
        if duration_ns(point.time_from_start) != k * duration_ns(msg.points[1].time_from_start):
            raise MessageError('contact plan points must be evenly spaced from 0')
        stance.append(flags > 0.5)
        progress.append(values)
        duration.append(lengths)
    step = duration_ns(msg.points[1].time_from_start)
    if step <= 0:
        raise MessageError('contact plan step must be > 0')
    return ContactPlan(stamp_ns(msg.header.stamp), msg.header.frame_id, step,
                       np.array(stance), np.array(progress), np.array(duration))


# ---- footholds ----------------------------------------------------------------------------
def footholds_msg(t_ns: int, footholds_world, frame_id: str = ODOM_FRAME) -> PoseArray:
    points = np.asarray(footholds_world, dtype=float)
    _require_finite_out('footholds', points)
    msg = PoseArray()
    msg.header.stamp = to_stamp(t_ns)
    msg.header.frame_id = frame_id
    for point in points.reshape(NUM_LEGS, 3):
        pose = Pose()
        pose.position.x, pose.position.y, pose.position.z = (float(v) for v in point)
        pose.orientation.w = 1.0
        msg.poses.append(pose)
    return msg


def footholds_from_msg(msg: PoseArray):
    """(t_ns, (4, 3) world points)."""
    if len(msg.poses) != NUM_LEGS:
        raise MessageError(f'footholds has {len(msg.poses)} poses, expected {NUM_LEGS}')
    points = _finite([[p.position.x, p.position.y, p.position.z] for p in msg.poses],
                     'footholds', (NUM_LEGS, 3))
    return stamp_ns(msg.header.stamp), points


# ---- ground reaction forces ---------------------------------------------------------------
@dataclass(frozen=True)
class GrfPlan:
    """MPC forces at stamp t_ns: forces_world (K, 4, 3) N, for steps k of step_ns each;
    forces_world[0] applies now; the next MPC tick is at t_ns + step_ns."""

    t_ns: int
    step_ns: int
    forces_world: np.ndarray

    @property
    def next_tick_ns(self) -> int:
        return self.t_ns + self.step_ns


def grf_msg(plan: GrfPlan, frame_id: str = ODOM_FRAME) -> JointTrajectory:
    forces = np.asarray(plan.forces_world, dtype=float)
    _require_finite_out('GRFs', forces)
    if forces.ndim != 3 or forces.shape[0] < 2 or forces.shape[1:] != (NUM_LEGS, 3):
        raise MessageError(f'GRF plan must have shape (K >= 2, 4, 3), got {forces.shape}')
    msg = JointTrajectory()
    msg.header.stamp = to_stamp(plan.t_ns)
    msg.header.frame_id = frame_id
    msg.joint_names = list(GRF_NAMES)
    for k, step in enumerate(forces):
        point = JointTrajectoryPoint()
        point.effort = [float(x) for x in step.reshape(-1)]
        point.time_from_start = to_duration(k * plan.step_ns)
        msg.points.append(point)
    return msg


def grf_from_msg(msg: JointTrajectory) -> GrfPlan:
    if tuple(msg.joint_names) != GRF_NAMES:
        raise MessageError(f'GRF joint_names {list(msg.joint_names)} must be {list(GRF_NAMES)}')
    if len(msg.points) < 2:
        raise MessageError(f'GRF message has {len(msg.points)} points, expected >= 2')
    step = duration_ns(msg.points[1].time_from_start)
    if step <= 0:
        raise MessageError('GRF step (points[1].time_from_start) must be > 0')
    forces = np.array([_finite(p.effort, f'GRF point {k} effort', (3 * NUM_LEGS,))
                       for k, p in enumerate(msg.points)]).reshape(-1, NUM_LEGS, 3)
    return GrfPlan(stamp_ns(msg.header.stamp), step, forces)


# ---- commands and pushes ------------------------------------------------------------------
def command_from_twist(msg: Twist, height_m: float) -> Command:
    values = _finite([msg.linear.x, msg.linear.y, msg.angular.z], 'cmd_vel', (3,))
    return Command(vx=float(values[0]), vy=float(values[1]), yaw_rate=float(values[2]),
                   height_m=float(height_m))


def twist_msg(vx: float = 0.0, vy: float = 0.0, yaw_rate: float = 0.0) -> Twist:
    _require_finite_out('cmd_vel', [vx, vy, yaw_rate])
    msg = Twist()
    msg.linear.x, msg.linear.y, msg.angular.z = float(vx), float(vy), float(yaw_rate)
    return msg


def push_msg(t_ns: int, force_world_n, frame_id: str = ODOM_FRAME) -> WrenchStamped:
    _require_finite_out('push', force_world_n)
    msg = WrenchStamped()
    msg.header.stamp = to_stamp(t_ns)
    msg.header.frame_id = frame_id
    msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z = (float(v)
                                                                  for v in force_world_n)
    return msg


def push_from_msg(msg: WrenchStamped) -> np.ndarray:
    """(3,) world-frame force (N); the torque is ignored (the push acts at the body origin)."""
    force = msg.wrench.force
    return _finite([force.x, force.y, force.z], 'push force', (3,))
