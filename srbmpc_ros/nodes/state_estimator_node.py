"""state_estimator_node: IMU + joint encoders -> nav_msgs/Odometry (core.state_estimator).

Subscribes joint_states, imu/data, contact_plan (which feet are down); publishes
state_estimate (REP 105: pose in odom, twist in the body frame). Lock-step: the estimate for
step t uses the joint states and IMU stamped t and the newest plan stamped before t.
"""
import time

import numpy as np
from nav_msgs.msg import Odometry
from sensor_msgs.msg import Imu, JointState
from trajectory_msgs.msg import JointTrajectory

from ..core.leg_kinematics import joint_names
from ..core.robot import load_robot
from ..core.state_estimator import StateEstimator
from . import conversions as cv
from . import parameters
from .lockstep import PeriodicInput
from .node_base import RELIABLE, StackNode, run


class StateEstimatorNode(StackNode):
    TABLE = parameters.ESTIMATOR

    def __init__(self, **kwargs) -> None:
        super().__init__('state_estimator_node', **kwargs)
        self.robot = load_robot(self.params['robot'])
        self.estimator = StateEstimator.from_robot(self.robot)
        self.names = joint_names()
        self.lockstep = self.params['lockstep']
        self._joints, self._imu = {}, {}
        self.plans = PeriodicInput(strict=True)
        self._last_t = None
        self._last_msg = None
        self._blocked_since = None
        self.counters.update(estimates=0)
        self.pub = self.create_publisher(Odometry, 'state_estimate', RELIABLE)
        self.create_subscription(JointState, 'joint_states',
                                 self.guarded('joint_states', self.on_joints), RELIABLE)
        self.create_subscription(Imu, 'imu/data', self.guarded('imu/data', self.on_imu),
                                 RELIABLE)
        self.create_subscription(JointTrajectory, 'contact_plan',
                                 self.guarded('contact_plan', self.on_plan), RELIABLE)
        self.create_timer(0.02, self.watchdog, clock=self.wall_clock)

    def on_joints(self, msg: JointState) -> None:
        state = cv.joint_state_from_msg(msg, self.names)
        if self._duplicate(state.t_ns):
            return
        self._joints[state.t_ns] = state
        self.process()

    def on_imu(self, msg: Imu) -> None:
        reading = cv.imu_from_msg(msg)
        t_ns = cv.stamp_ns(msg.header.stamp)
        if self._duplicate(t_ns):
            return
        self._imu[t_ns] = reading
        self.process()

    def on_plan(self, msg: JointTrajectory) -> None:
        plan = cv.contact_plan_from_msg(msg)
        self.plans.add(plan.t_ns, plan.step_ns, plan)
        self.process()

    def _duplicate(self, t_ns: int) -> bool:
        """A resent input of the last step: republish its estimate; older: drop."""
        if self._last_t is None or t_ns > self._last_t:
            return False
        if t_ns == self._last_t and self._last_msg is not None:
            self.pub.publish(self._last_msg)
        return True

    def process(self, force: bool = False) -> None:
        while True:
            ready = sorted(set(self._joints) & set(self._imu))
            if not ready:
                return
            t = ready[0]
            self.plans.start(t)
            if self.lockstep and not self.plans.ready(t):
                if not force:
                    if self._blocked_since is None:
                        self._blocked_since = time.monotonic()
                    return
                self.count('timeouts')
                self.plans.skip(t)
            force = False
            self._blocked_since = None
            self._estimate(t, self._joints.pop(t), self._imu.pop(t))
            self._joints = {s: v for s, v in self._joints.items() if s > t}
            self._imu = {s: v for s, v in self._imu.items() if s > t}

    def _estimate(self, t_ns: int, joints, imu) -> None:
        plan = self.plans.at(t_ns)
        contact = np.ones(4, dtype=bool)
        if plan is not None and plan.t_ns <= t_ns < plan.t_ns + plan.horizon_ns:
            contact = plan.at(t_ns).contact
        else:
            self.count('no_plan')
        est = self.estimator.update(t_ns / cv.NS_PER_S, imu, joints.q_rad, joints.qd_radps,
                                    contact)
        self._last_msg = cv.odometry_msg(t_ns, est.p_world, est.quat_xyzw, est.v_world,
                                         est.w_body, est.position_std_m, est.velocity_std_mps)
        self._last_t = t_ns
        self.count('estimates')
        self.pub.publish(self._last_msg)

    def watchdog(self) -> None:
        if self._blocked_since is not None and \
                time.monotonic() - self._blocked_since > self.params['input_wait_s']:
            self.warn_throttled('wait', 'lock-step: the contact plan did not arrive; '
                                'estimating with the last one')
            self.process(force=True)


def main(args=None) -> int:
    return run(StateEstimatorNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
