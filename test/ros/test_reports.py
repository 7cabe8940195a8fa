"""What the nodes report is the truth: a safe stance is not 'solved', a tick with no stance
foot in the horizon is not a solved QP, a non-finite leg command is damped and counted."""
import math

import numpy as np
import pytest

pytest.importorskip('rclpy')
pytestmark = pytest.mark.ros

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from trajectory_msgs.msg import JointTrajectory  # noqa: E402

from srbmpc_ros.core.contact_plan import ContactPlan  # noqa: E402
from srbmpc_ros.core.gait import load_gait  # noqa: E402
from srbmpc_ros.core.gait_schedule import sample_gait  # noqa: E402
from srbmpc_ros.core.leg_kinematics import (LegKinematics, joint_names,  # noqa: E402
                                            nominal_joint_angles)
from srbmpc_ros.core import so3  # noqa: E402
from srbmpc_ros.core.robot import load_robot  # noqa: E402
from srbmpc_ros.nodes import conversions as cv  # noqa: E402
from srbmpc_ros.nodes.leg_controller_node import LegControllerNode  # noqa: E402
from srbmpc_ros.nodes.mpc_node import MpcNode  # noqa: E402

from ros_harness import REALTIME, standing_joints  # noqa: E402

ROBOT = load_robot('panther')
NAMES = joint_names()
HEIGHT_M = 0.2


def _odometry(t_ns, yaw_rad=0.0):
    quat = [0.0, 0.0, math.sin(yaw_rad / 2.0), math.cos(yaw_rad / 2.0)]
    return cv.odometry_msg(t_ns, (0.0, 0.0, HEIGHT_M), quat, [0, 0, 0], [0, 0, 0])


def _status(array):
    return {kv.key: kv.value for kv in array.status[0].values}


def _statuses_at(harness, t_ns):
    return [_status(a) for a in harness.received['mpc/status']
            if cv.stamp_ns(a.header.stamp) == t_ns]


def test_a_safe_stance_on_a_stale_estimate_is_reported_as_such(harness):
    """Realtime: the estimator goes silent while the clock runs on. The status of the safe
    stance says so: not 'solved', no solve time, no iterations (not the last tick's)."""
    from rosgraph_msgs.msg import Clock
    mpc = harness.add(MpcNode(context=harness.context, parameter_overrides=REALTIME))
    harness.record(JointTrajectory, 'grf')
    harness.record(DiagnosticArray, 'mpc/status')
    odom = harness.publisher(Odometry, 'state_estimate')
    joints = harness.publisher(JointState, 'joint_states')
    plan = harness.publisher(JointTrajectory, 'contact_plan')
    clock = harness.probe.create_publisher(Clock, '/clock', 10)
    assert harness.wait_matched()
    t = 1_000_000_000
    plan.publish(cv.contact_plan_msg(sample_gait(load_gait('trot'), t, 10_000_000, 60)))
    joints.publish(standing_joints(t))
    harness.spin_until(lambda: mpc.plans.messages and mpc._joints, 2.0)
    odom.publish(_odometry(t))
    assert harness.spin_until(lambda: _statuses_at(harness, t))
    solved = _statuses_at(harness, t)[0]
    assert solved['qp_status'] == '0' and float(solved['solve_ms']) > 0.0
    stale = t + 500_000_000
    assert harness.spin_until(lambda: clock.publish(cv.clock_msg(stale)) or
                              _statuses_at(harness, stale))
    status = _statuses_at(harness, stale)[0]
    assert status['safe_stance'] == 'True' and status['qp_status'] == 'none'
    assert float(status['solve_ms']) == 0.0 and int(status['iterations']) == 0
    assert mpc.counters['safe_stance'] >= 1 and mpc.counters['qp_solved'] == 1
    array = [a for a in harness.received['mpc/status']
             if cv.stamp_ns(a.header.stamp) == stale][0]
    assert array.status[0].message == 'safe stance'
    # the safe stance's GRF is stamped now (not the stale estimate's time): weight / 4 each
    safe = [g for g in map(cv.grf_from_msg, harness.received['grf']) if g.t_ns == stale]
    assert safe, [cv.grf_from_msg(g).t_ns for g in harness.received['grf']]
    np.testing.assert_allclose(safe[0].forces_world[0, :, 2], ROBOT.weight_n / 4.0)


def test_a_tick_with_no_stance_foot_is_no_qp_counted_apart(harness):
    """A flight plan (no foot on the ground over the whole horizon): no solver call; the
    status says qp_status -1 and the tick is counted as no_qp_ticks, never as solved."""
    mpc = harness.add(MpcNode(context=harness.context))
    harness.record(JointTrajectory, 'grf')
    harness.record(DiagnosticArray, 'mpc/status')
    odom = harness.publisher(Odometry, 'state_estimate')
    joints = harness.publisher(JointState, 'joint_states')
    plan = harness.publisher(JointTrajectory, 'contact_plan')
    assert harness.wait_matched()
    t, points = 1_000_000_000, 60
    flight = ContactPlan(t, 'trot', 10_000_000, np.zeros((points, 4), bool),
                         np.zeros((points, 4)), np.full((points, 4), 0.3))
    plan.publish(cv.contact_plan_msg(flight))
    joints.publish(standing_joints(t))
    odom.publish(_odometry(t))
    assert harness.spin_until(lambda: _statuses_at(harness, t))
    status = _statuses_at(harness, t)[0]
    assert status['qp_status'] == '-1' and float(status['solve_ms']) == 0.0
    assert status['safe_stance'] == 'False'
    assert mpc.counters['no_qp_ticks'] == 1
    assert mpc.counters['qp_solved'] == 0 and mpc.counters['qp_failures'] == 0
    grf = cv.grf_from_msg(harness.received['grf'][0])
    np.testing.assert_allclose(grf.forces_world, 0.0)     # nothing to push on


def test_a_non_finite_leg_command_is_damped_and_counted(harness):
    """GRFs that overflow in the body frame (finite on the wire, 1.5e308 N along x and y, the
    body yawed 45 deg): each leg gets joint damping instead of inf, and the substitution is
    counted, never silently zeroed."""
    legs = harness.add(LegControllerNode(context=harness.context,
                                         parameter_overrides=REALTIME))
    harness.record(JointState, 'joint_commands')
    odom = harness.publisher(Odometry, 'state_estimate')
    joints = harness.publisher(JointState, 'joint_states')
    plan = harness.publisher(JointTrajectory, 'contact_plan')
    grf = harness.publisher(JointTrajectory, 'grf')
    from geometry_msgs.msg import PoseArray
    footholds = harness.publisher(PoseArray, 'footholds')
    assert harness.wait_matched()
    t = 1_000_000_000
    stand = sample_gait(load_gait('stand'), t, 10_000_000, 60)
    feet = LegKinematics.from_robot(ROBOT).foot_positions(nominal_joint_angles(ROBOT))
    feet = feet @ so3.rot_z(math.pi / 4.0).T + [0.0, 0.0, HEIGHT_M]
    forces = np.zeros((2, 4, 3))
    forces[:, :, :2] = 1.5e308
    plan.publish(cv.contact_plan_msg(stand))
    footholds.publish(cv.footholds_msg(t, feet))
    grf.publish(cv.grf_msg(cv.GrfPlan(t, 20_000_000, forces)))
    odom.publish(_odometry(t, math.pi / 4.0))
    assert harness.spin_until(lambda: legs.plans.messages and legs.grfs.messages and
                              legs._estimates and legs._footholds)
    joints.publish(standing_joints(t + 2_000_000))
    assert harness.spin_until(lambda: harness.received['joint_commands'])
    msg = harness.received['joint_commands'][0]
    assert all(math.isfinite(v) for v in (*msg.position, *msg.velocity, *msg.effort))
    assert legs.counters['nonfinite_legs'] == 4
    assert legs.counters['damping'] == 0 and legs.counters['holding'] == 0
