"""The stack's topics, declared once: name (relative, as the nodes use it), ROS type, who
publishes it, and what it carries. The recorder's default topic list, the echo tool and the
topic table of docs/topics.md come from here (a test checks the table). Pure Python.

Message layouts (units, frames, encodings) are documented in nodes/conversions.py.
"""
from dataclasses import dataclass
from typing import Tuple


@dataclass(frozen=True)
class Topic:
    name: str
    type: str                 # 'pkg/msg/Type'
    publishers: Tuple[str, ...]
    meaning: str
    control: bool = True      # part of the control loop (False: evaluation, tuning, debug)


TOPICS = (
    Topic('joint_states', 'sensor_msgs/msg/JointState', ('sim_node', 'hardware_interface_node'),
          'measured joint positions rad, velocities rad/s, torques N m, stamped at the '
          'encoder sample'),
    Topic('imu/data', 'sensor_msgs/msg/Imu', ('sim_node', 'IMU driver'),
          'AHRS orientation, body rate rad/s, specific force m/s^2 (body frame)'),
    Topic('joint_commands', 'sensor_msgs/msg/JointState', ('leg_controller_node',),
          'feed-forward torques N m, optional position/velocity targets and per-joint gains '
          '(<joint>/gains entries), stamped with the joint_states sample they answer'),
    Topic('state_estimate', 'nav_msgs/msg/Odometry', ('state_estimator_node',),
          'body pose in odom, twist in the body frame (REP 105), with variances'),
    Topic('contact_plan', 'trajectory_msgs/msg/JointTrajectory', ('gait_scheduler_node',),
          'per-leg stance flag, phase progress and phase duration over the plan horizon; '
          'frame_id names the gait'),
    Topic('footholds', 'geometry_msgs/msg/PoseArray', ('gait_scheduler_node',),
          "ground point of each leg's next touchdown (odom)"),
    Topic('grf', 'trajectory_msgs/msg/JointTrajectory', ('mpc_node',),
          'ground reaction forces N (world axes) over the MPC horizon, point 0 applies now'),
    Topic('cmd_vel', 'geometry_msgs/msg/Twist', ('user',),
          'commanded velocity: linear.x, linear.y m/s (heading frame), angular.z rad/s'),
    Topic('mpc/status', 'diagnostic_msgs/msg/DiagnosticArray', ('mpc_node',),
          'per MPC tick: qp_status (0 solved, 1/2 fallback, -1 no QP), solve ms, '
          'iterations, gait, safe stance', control=False),
    Topic('mpc/reference', 'nav_msgs/msg/Odometry', ('mpc_node',),
          'the MPC reference state at each tick (pose in odom, twist in the body frame)',
          control=False),
    Topic('mpc/predicted_path', 'nav_msgs/msg/Path', ('mpc_node',),
          'the body poses the MPC predicts over its horizon (<= 10 Hz, only when subscribed)',
          control=False),
    Topic('mpc/markers', 'visualization_msgs/msg/MarkerArray', ('mpc_node',),
          'GRF arrows, footholds, contact states, friction cones (<= 10 Hz, only when '
          'subscribed)', control=False),
    Topic('ground_truth/odom', 'nav_msgs/msg/Odometry', ('sim_node',),
          'simulator truth of the body, for evaluation only', control=False),
    Topic('ground_truth/foot_forces', 'trajectory_msgs/msg/JointTrajectory', ('sim_node',),
          'simulator truth: the ground force on each foot N (world axes, grf layout, one '
          'point); zero = no contact', control=False),
    Topic('diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', ('every node',),
          'per node: state, rates against expected, counters', control=False),
    Topic('/clock', 'rosgraph_msgs/msg/Clock', ('sim_node',), 'simulated time'),
    Topic('sim/push', 'geometry_msgs/msg/WrenchStamped', ('user',),
          'a push on the simulated body (N, world frame)', control=False),
    Topic('estop', 'std_msgs/msg/Bool', ('user',), 'latched e-stop of the hardware node'),
)

BY_NAME = {topic.name: topic for topic in TOPICS}


def fully_qualified(name: str, namespace: str = '/') -> str:
    """'/joint_states' for 'joint_states' in the root namespace."""
    if name.startswith('/'):
        return name
    return namespace.rstrip('/') + '/' + name
