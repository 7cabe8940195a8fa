"""state_estimator_node: IMU + joint encoders -> nav_msgs/Odometry (core.sensor_fusion in
front of core.state_estimator).

Subscribes joint_states, imu/data (best effort in realtime: IMU drivers publish sensor-data
QoS; a best-effort subscription accepts reliable publishers too), contact_plan (which feet
are down; each planned stance is trusted with a ramp at touch-down and lift-off,
core.contact_trust, over the description's estimator contact_trust_ramp_s); publishes
state_estimate (REP 105: pose in odom, twist in the body frame), one per joint_states sample,
stamped with it. The IMU and the encoders may have their own stamps, rates and latencies: the
filter propagates on the IMU samples and corrects with the leg kinematics at each joint-state
stamp (late, out-of-order and missing samples are counted).
Lock-step: the estimate for t waits for an IMU sample at or after t and the newest plan
stamped before t; realtime: it waits for an IMU sample at or after t at most until the next
joint state arrives (core.sensor_fusion's realtime intake), with the newest plan.
source ground_truth (evaluation only, e.g. the flip in PyBullet): no filter; the estimate of
each joint_states stamp is the simulator's ground_truth/odom of that stamp (lock-step waits
for it; realtime takes the newest one up to the stamp), re-stamped.
"""
from dataclasses import replace

import numpy as np
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from sensor_msgs.msg import Imu, JointState
from trajectory_msgs.msg import JointTrajectory

from ..core.contact_trust import ContactTrust
from ..core.leg_kinematics import joint_names
from ..core.robot import load_robot
from ..core.sensor_fusion import FusionSettings, SensorFusion
from ..core.state_estimator import EstimatorSettings, StateEstimator
from . import conversions as cv
from . import parameters
from .lockstep import PeriodicInput
from .node_base import StackNode, run

NOISE = tuple(param.name for param in parameters.ESTIMATOR_NOISE)


class StateEstimatorNode(StackNode):
    TABLE = parameters.ESTIMATOR

    def __init__(self, **kwargs) -> None:
        super().__init__('state_estimator_node', **kwargs)
        p = self.params
        self.robot = load_robot(p['robot'])
        estimator = StateEstimator.from_robot(self.robot)
        self._robot_noise = estimator.settings          # the description's: for 0 values
        estimator.set_settings(self._noise(p))
        self.fusion = SensorFusion(estimator, self._fusion_settings())
        self.trust = ContactTrust(self._robot_noise.contact_trust_ramp_s)
        self.codec = cv.JointCodec(joint_names())
        self.plans = PeriodicInput(strict=True)
        self._joints = []                  # lock-step: joint states waiting for their inputs
        self._last = None                  # (stamp, estimate bytes)
        self.counters.update(estimates=0)
        self.pub = self.advertise(Odometry, 'state_estimate')
        self._truth = None                 # source ground_truth: stamp ns -> BodyState
        if p['source'] == 'ground_truth':
            self._truth = {}
            self.subscribe(Odometry, 'ground_truth/odom', self.on_truth)
        self.subscribe(JointState, 'joint_states', self.on_joints, 'sensor')
        self.subscribe(Imu, 'imu/data', self.on_imu, 'sensor')
        self.subscribe(JointTrajectory, 'contact_plan', self.on_plan)
        self.add_on_set_parameters_callback(self.on_parameters)
        if self.lockstep:
            self.create_timer(0.05, self.watchdog, clock=self.wall_clock)

    def _fusion_settings(self) -> FusionSettings:
        p = self.params
        return FusionSettings(imu_period_s=1.0 / p['imu_rate_hz'],
                              imu_timeout_s=p['imu_timeout_s'])

    def _noise(self, values: dict) -> EstimatorSettings:
        """The filter noise: each parameter's value, or the description's where it is 0."""
        return replace(self._robot_noise, **{
            name: values[name] or getattr(self._robot_noise, name) for name in NOISE})

    def on_parameters(self, changes) -> SetParametersResult:
        for change in changes:
            if change.name == 'imu_timeout_s':
                self.fusion.settings = FusionSettings(self.fusion.settings.imu_period_s,
                                                      change.value, self.fusion.settings.buffer)
        noise = {c.name: c.value for c in changes if c.name in NOISE}
        if noise:       # the ranges are checked by ROS; applied at the next sample
            self.fusion.estimator.set_settings(self._noise({**self.params, **noise}))
        return SetParametersResult(successful=True)

    # ---- inputs --------------------------------------------------------------------------
    def on_imu(self, data: bytes) -> None:
        reading = cv.imu_from_bytes(data)
        if not self.lockstep and self._truth is None:
            self._publish_all(self.fusion.offer_imu(reading))
            return
        self.fusion.add_imu(reading)
        if self.lockstep:
            self.process()

    def on_truth(self, data: bytes) -> None:
        truth = cv.odometry_from_bytes(data)
        self.keep_recent(self._truth, truth.t_ns, truth)
        if self.lockstep:
            self.process()

    def on_joints(self, data: bytes) -> None:
        state = self.codec.state_from_bytes(data)
        if self._last is not None and state.t_ns <= self._last[0]:
            if self.lockstep and state.t_ns == self._last[0]:
                self.pub.publish(self._last[1])      # a lock-step resend: answer again
            else:
                self.count('late_joint_states')
            return
        if not self.lockstep:
            if self._truth is not None:
                self._publish_truth(state.t_ns)
            else:
                self._publish_all(self.fusion.offer_joints(
                    state.t_ns, state.t_ns / cv.NS_PER_S, state.q_rad, state.qd_radps,
                    self._contact(state.t_ns)))
            return
        if all(s.t_ns != state.t_ns for s in self._joints):
            self._joints.append(state)
            self._joints.sort(key=lambda s: s.t_ns)
        self.process()

    # ---- lock-step -----------------------------------------------------------------------
    def process(self, force: bool = False) -> None:
        """Estimate every buffered joint state whose IMU sample and plan are in (force:
        without the plan, when its producer is gone)."""
        while self._joints:
            state = self._joints[0]
            self.plans.start(state.t_ns)
            if self._truth is not None:
                if state.t_ns not in self._truth:
                    return
            elif not self.fusion.has_imu_at_or_after(state.t_ns / cv.NS_PER_S):
                return
            if not self.plans.ready(state.t_ns):
                if not force:
                    return
                self.count('timeouts')
                self.plans.skip(state.t_ns)
            force = False
            self._joints.pop(0)
            self._estimate(state)

    def watchdog(self) -> None:
        """A plan that cannot come (no scheduler on the graph) does not block the loop."""
        if self._joints and not self.producer_present('contact_plan'):
            self.warn_throttled('wait', 'no gait scheduler: estimating with all feet down')
            self.process(force=True)

    # ---- the estimate --------------------------------------------------------------------
    def _contact(self, t_ns: int) -> np.ndarray:
        """(4,) stance trust from the plan (core.contact_trust); all feet down without one."""
        plan = self.plans.at(t_ns) if self.lockstep else self.plans.newest()
        if plan is not None and plan.t_ns <= t_ns < plan.t_ns + plan.horizon_ns:
            return self.trust.update(t_ns / cv.NS_PER_S, plan.at(t_ns))
        self.count('no_plan')
        return np.ones(4)

    def _estimate(self, state) -> None:
        t_ns = state.t_ns
        if self._truth is not None:
            self._publish_truth(t_ns)
            return
        self._publish(t_ns, self.fusion.add_joints(t_ns / cv.NS_PER_S, state.q_rad,
                                                   state.qd_radps, self._contact(t_ns)))

    def _publish_all(self, estimates) -> None:
        for t_ns, estimate in estimates:
            self._publish(t_ns, estimate)

    def _publish(self, t_ns: int, estimate) -> None:
        if estimate is None:
            return
        data = cv.odometry_bytes(t_ns, estimate.p_world, estimate.quat_xyzw, estimate.v_world,
                                 estimate.w_body, estimate.position_std_m,
                                 estimate.velocity_std_mps, R_world_body=estimate.R_world_body)
        self._last = (t_ns, data)
        self.count('estimates')
        self.pub.publish(data)

    def _publish_truth(self, t_ns: int) -> None:
        stamps = [s for s in self._truth if s <= t_ns]
        if not stamps:
            self.count('no_ground_truth')
            return
        truth = self._truth[max(stamps)]
        data = cv.odometry_bytes(t_ns, truth.p_world, truth.quat_xyzw, truth.v_world,
                                 truth.w_body, R_world_body=truth.R_world_body)
        self._last = (t_ns, data)
        self.count('estimates')
        self.pub.publish(data)

    def diagnostic_values(self) -> dict:
        return {f'fusion.{k}': v for k, v in self.fusion.counters.items()}


def main(args=None) -> int:
    return run(StateEstimatorNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
