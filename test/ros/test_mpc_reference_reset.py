"""mpc_node in realtime: a restarted estimator's new odom frame restarts the reference."""
import pytest

pytest.importorskip('rclpy')
pytestmark = pytest.mark.ros

from nav_msgs.msg import Odometry  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from trajectory_msgs.msg import JointTrajectory  # noqa: E402

from srbmpc_ros.core.gait import load_gait  # noqa: E402
from srbmpc_ros.core.gait_schedule import sample_gait  # noqa: E402
from srbmpc_ros.nodes import conversions as cv  # noqa: E402
from srbmpc_ros.nodes.mpc_node import MpcNode  # noqa: E402

from ros_harness import REALTIME, standing_joints  # noqa: E402



def _odometry(t_ns, p):
    return cv.odometry_msg(t_ns, p, [0, 0, 0, 1.0], [0, 0, 0], [0, 0, 0])


def test_mpc_reference_restarts_from_an_estimator_that_comes_back_in_a_new_frame(harness):
    """Realtime (issue 8 item 8): the estimator dies (the MPC's watchdog sends the safe
    stance on the node clock) and a restarted one starts its odom frame again, 1 m behind
    the old one: the next solved tick's reference starts from the new estimate, it does not
    chase the old frame's position (which drove the robot into the ground)."""
    from rosgraph_msgs.msg import Clock
    mpc = harness.add(MpcNode(context=harness.context, parameter_overrides=REALTIME))
    harness.record(Odometry, 'mpc/reference')
    clock = harness.publisher(Clock, '/clock')
    odom = harness.publisher(Odometry, 'state_estimate')
    joints = harness.publisher(JointState, 'joint_states')
    plan = harness.publisher(JointTrajectory, 'contact_plan')
    assert harness.wait_matched()

    def tick(t_ns, x_m):
        clock.publish(Clock(clock=cv.to_stamp(t_ns)))
        plan.publish(cv.contact_plan_msg(sample_gait(load_gait('trot'), t_ns, 10_000_000,
                                                     60)))
        harness.spin_until(lambda: mpc.plans.latest == t_ns, 2.0)
        joints.publish(standing_joints(t_ns))
        harness.spin_until(lambda: t_ns in mpc._joints, 2.0)
        odom.publish(_odometry(t_ns, (x_m, 0.0, 0.2)))
        assert harness.spin_until(lambda: any(cv.stamp_ns(m.header.stamp) == t_ns for m in
                                              harness.received['mpc/reference']))
        return next(m for m in harness.received['mpc/reference']
                    if cv.stamp_ns(m.header.stamp) == t_ns)

    assert tick(1_000_000_000, 1.0).pose.pose.position.x == pytest.approx(1.0, abs=0.05)
    safe = mpc.counters['safe_stance']
    clock.publish(Clock(clock=cv.to_stamp(1_500_000_000)))    # no estimate for 0.5 s
    assert harness.spin_until(lambda: mpc.counters['safe_stance'] > safe)
    reference = tick(1_520_000_000, 0.0)                      # the new frame
    assert reference.pose.pose.position.x == pytest.approx(0.0, abs=0.05)
    assert mpc.counters['reference_resets'] == 1
