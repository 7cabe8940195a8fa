"""Lock-step stack in one process, one node joining after the others have started (issue 8:
the separate-process start-up stalled when a node came up, or was discovered, late): the
nodes that gave up waiting for it step on without it, and once it is there the stack steps
on with it, without a single lock-step timeout of the sim (a stall is a 10 s timeout per
step). Judged on sim time and counters; the wall-time bounds are only there to end a stall."""
import numpy as np
import pytest

pytest.importorskip('rclpy')
pytest.importorskip('pybullet')
pytestmark = pytest.mark.ros

from nav_msgs.msg import Odometry  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from trajectory_msgs.msg import JointTrajectory  # noqa: E402

from srbmpc_ros.core.leg_kinematics import joint_names, nominal_joint_angles  # noqa: E402
from srbmpc_ros.core.robot import load_robot  # noqa: E402
from srbmpc_ros.nodes import conversions as cv  # noqa: E402
from srbmpc_ros.nodes.gait_scheduler_node import GaitSchedulerNode  # noqa: E402
from srbmpc_ros.nodes.leg_controller_node import LegControllerNode  # noqa: E402
from srbmpc_ros.nodes.mpc_node import MpcNode  # noqa: E402
from srbmpc_ros.nodes.sim_node import SimNode  # noqa: E402
from srbmpc_ros.nodes.state_estimator_node import StateEstimatorNode  # noqa: E402

from ros_harness import Harness  # noqa: E402

NODES = {'sim_node': SimNode, 'state_estimator_node': StateEstimatorNode,
         'gait_scheduler_node': GaitSchedulerNode, 'mpc_node': MpcNode,
         'leg_controller_node': LegControllerNode}
#: sim seconds the stack must step on after the late node joined: five MPC ticks and a
#: contact-plan period more than the first answers need
AFTER_JOIN_S = 0.12
#: who gave up waiting while the late node was missing (the state a stall started from)
GAVE_UP = {'mpc_node': ('leg_controller_node',),
           'gait_scheduler_node': ('state_estimator_node', 'leg_controller_node')}


@pytest.mark.parametrize('late', sorted(GAVE_UP))
def test_a_node_that_joins_late_does_not_stall_the_lockstep_stack(late):
    harness = Harness()
    try:
        nodes = {name: harness.add(cls(context=harness.context))
                 for name, cls in NODES.items() if name != late}
        sim = nodes['sim_node']
        assert harness.spin_until(lambda: all(nodes[name].counters['timeouts'] >= 1
                                              for name in GAVE_UP[late]), 60.0)
        nodes[late] = harness.add(NODES[late](context=harness.context))
        joined_ns = sim.t_ns
        assert harness.spin_until(lambda: sim.t_ns >= joined_ns + AFTER_JOIN_S * 1e9 or
                                  sim.counters['timeouts'] > 0, 120.0), sim.t_ns
        assert sim.counters['timeouts'] == 0, (sim.t_ns, {n: v.counters for n, v in
                                                          nodes.items()})
        mpc = nodes['mpc_node'].counters
        assert mpc['qp_solved'] >= 3, mpc            # the MPC controls with the plan
        damped = nodes['leg_controller_node'].counters['damping']
        holding = sim.t_ns
        assert harness.spin_until(lambda: sim.t_ns >= holding + 0.04e9, 60.0)
        # the last 0.04 s (20 samples): every command from the inputs, none safe
        assert nodes['leg_controller_node'].counters['damping'] == damped
    finally:
        harness.close()


def test_a_subscriber_that_matched_after_the_plan_went_out_gets_it_at_the_next_resend():
    """Reliable, volatile topics do not deliver what went out before a subscriber matched;
    the plan is periodic, so nothing replaces it before the steps that need it. The sim's
    resend of a waiting step's joint_states makes the scheduler send its last plan again."""
    harness = Harness()
    try:
        scheduler = harness.add(GaitSchedulerNode(context=harness.context))
        estimates = harness.publisher(Odometry, 'state_estimate')
        joints = harness.publisher(JointState, 'joint_states')
        assert harness.wait_matched()
        estimates.publish(cv.odometry_msg(0, (0.0, 0.0, 0.2), [0, 0, 0, 1.0], [0, 0, 0],
                                          [0, 0, 0]))
        assert harness.spin_until(lambda: scheduler.counters['plans'] == 1)
        harness.record(JointTrajectory, 'contact_plan')           # matches only now
        assert harness.spin_until(
            lambda: scheduler.pub_plan.get_subscription_count() >= 1)
        q = nominal_joint_angles(load_robot('panther'))
        sample = cv.joint_state_msg(2_000_000, joint_names(), q, np.zeros(12), np.zeros(12))
        joints.publish(sample)                                    # the step's sensors
        harness.spin_until(lambda: False, 0.2)
        assert harness.received['contact_plan'] == []
        joints.publish(sample)                                    # the same again: a resend
        assert harness.spin_until(lambda: harness.received['contact_plan'])
        assert cv.stamp_ns(harness.received['contact_plan'][0].header.stamp) == 0
        assert scheduler.counters['plans'] == 1                   # resent, not recomputed
    finally:
        harness.close()
