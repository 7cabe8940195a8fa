"""leg_controller_node: GRFs + contact plan + footholds -> joint commands (core.leg_controller).

Answers every joint_states message with a joint_commands message of the same stamp: stance
legs -J^T R^T f, swing legs the swing curve to the foothold (effort only; no position or
velocity targets). Lock-step: the command for step t uses the joint states and estimate
stamped t, the plan (and its footholds) and the GRFs due by t. Silent or stale upstream
(GRFs, estimate or plan older than their timeouts) -> joint damping.
"""
import time
from dataclasses import replace

import numpy as np
from geometry_msgs.msg import PoseArray
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from ..core.gait import load_gait
from ..core.leg_controller import LegController, LegControllerGains, LegInputs
from ..core.leg_kinematics import LegKinematics, joint_names, joint_table
from ..core.robot import load_robot
from ..errors import ConfigError
from . import conversions as cv
from . import parameters
from .lockstep import PeriodicInput
from .node_base import RELIABLE, StackNode, run


class LegControllerNode(StackNode):
    TABLE = parameters.LEG_CONTROLLER

    def __init__(self, **kwargs) -> None:
        super().__init__('leg_controller_node', **kwargs)
        self.robot = load_robot(self.params['robot'])
        table = joint_table(self.robot)
        self.names = joint_names()
        self.controller = LegController(LegKinematics.from_robot(self.robot),
                                        LegControllerGains.from_robot(self.robot),
                                        float(self.robot.description.get('foot_radius_m', 0.0)),
                                        table.torque_limit_nm)
        self.lockstep = self.params['lockstep']
        self._joints, self._estimates, self._footholds = {}, {}, {}
        self.plans = PeriodicInput()
        self.grfs = PeriodicInput()
        self._last = None               # (stamp, command msg)
        self._gait = None               # the gait whose swing height the legs use
        self._blocked_since = None
        self.counters.update(commands=0, damping=0)
        self.pub = self.create_publisher(JointState, 'joint_commands', RELIABLE)
        self.create_subscription(JointState, 'joint_states',
                                 self.guarded('joint_states', self.on_joints), RELIABLE)
        self.create_subscription(Odometry, 'state_estimate',
                                 self.guarded('state_estimate', self.on_estimate), RELIABLE)
        self.create_subscription(JointTrajectory, 'contact_plan',
                                 self.guarded('contact_plan', self.on_plan), RELIABLE)
        self.create_subscription(PoseArray, 'footholds',
                                 self.guarded('footholds', self.on_footholds), RELIABLE)
        self.create_subscription(JointTrajectory, 'grf', self.guarded('grf', self.on_grf),
                                 RELIABLE)
        self.create_timer(0.02, self.watchdog, clock=self.wall_clock)

    # ---- inputs --------------------------------------------------------------------------
    def on_joints(self, msg: JointState) -> None:
        state = cv.joint_state_from_msg(msg, self.names)
        if self._last is not None and state.t_ns <= self._last[0]:
            if state.t_ns == self._last[0]:
                self.pub.publish(self._last[1])
            return
        self._joints[state.t_ns] = state
        self.process()

    def on_estimate(self, msg: Odometry) -> None:
        state = cv.odometry_from_msg(msg)
        self._estimates[state.t_ns] = state
        if len(self._estimates) > 200:
            del self._estimates[min(self._estimates)]
        self.process()

    def on_plan(self, msg: JointTrajectory) -> None:
        plan = cv.contact_plan_from_msg(msg)
        self.plans.add(plan.t_ns, plan.step_ns, plan)
        self.process()

    def on_footholds(self, msg: PoseArray) -> None:
        t_ns, points = cv.footholds_from_msg(msg)
        self._footholds[t_ns] = points
        if len(self._footholds) > 50:
            del self._footholds[min(self._footholds)]
        self.process()

    def on_grf(self, msg: JointTrajectory) -> None:
        plan = cv.grf_from_msg(msg)
        self.grfs.add(plan.t_ns, plan.step_ns, plan)
        self.process()

    # ---- steps ---------------------------------------------------------------------------
    def _ready(self, t: int) -> bool:
        if t not in self._estimates or not self.plans.ready(t) or not self.grfs.ready(t):
            return False
        plan = self.plans.at(t)
        return plan is None or plan.t_ns in self._footholds

    def process(self, force: bool = False) -> None:
        while self._joints:
            t = min(self._joints)
            self.plans.start(t)
            self.grfs.start(t)
            waiting = self.lockstep and not self._ready(t)
            if waiting and not force:
                if self._blocked_since is None:
                    self._blocked_since = time.monotonic()
                return
            if waiting:
                self.count('timeouts')
                self.plans.skip(t)
                self.grfs.skip(t)
            force = False
            self._blocked_since = None
            self._command(t, self._joints.pop(t))
            self._joints = {s: v for s, v in self._joints.items() if s > t}
            self._estimates = {s: v for s, v in self._estimates.items() if s >= t}

    def _latest_estimate(self, t: int):
        stamps = [s for s in self._estimates if s <= t]
        return self._estimates[max(stamps)] if stamps else None

    def _command(self, t: int, joints) -> None:
        p = self.params
        estimate = self._estimates.get(t) or self._latest_estimate(t)
        plan, grf = self.plans.at(t), self.grfs.at(t)
        footholds = self._footholds.get(plan.t_ns) if plan is not None else None

        def stale(stamp, timeout_s):
            return stamp is None or t - stamp > cv.seconds_to_ns(timeout_s)

        if (stale(None if estimate is None else estimate.t_ns, p['estimate_timeout_s'])
                or stale(None if plan is None else plan.t_ns, p['plan_timeout_s'])
                or stale(None if grf is None else grf.t_ns, p['grf_timeout_s'])
                or footholds is None or t >= plan.t_ns + plan.horizon_ns):
            self.count('damping')
            self.warn_throttled('damp', 'estimate, plan or GRFs missing or stale: damping')
            effort = self.controller.damping(joints.qd_radps, p['damping_kd'])
            self.controller.reset(t / cv.NS_PER_S)
        else:
            self._use_gait(plan.gait)
            contact = plan.at(t)
            k = min((t - grf.t_ns) // grf.step_ns, grf.forces_world.shape[0] - 1)
            effort = self.controller.update(t / cv.NS_PER_S, LegInputs(
                joints.q_rad, joints.qd_radps, estimate.p_world, estimate.v_world,
                estimate.R_world_body, estimate.w_body, contact.contact,
                contact.swing_progress, contact.swing_duration_s, footholds,
                np.where(contact.contact[:, None], grf.forces_world[k], 0.0)))
        msg = cv.joint_command_msg(t, self.names, effort)
        self._last = (t, msg)
        self.count('commands')
        self.pub.publish(msg)

    def _use_gait(self, name: str) -> None:
        """The swing apex height of the gait the plan names (config/gaits.yaml)."""
        if name == self._gait:
            return
        try:
            height = load_gait(name).swing_height_m
        except ConfigError as err:
            self.reject('contact_plan', err)
            return
        self.controller.gains = replace(self.controller.gains, swing_apex_height_m=height)
        self._gait = name

    def watchdog(self) -> None:
        if self._blocked_since is not None and \
                time.monotonic() - self._blocked_since > self.params['input_wait_s']:
            self.warn_throttled('wait', 'lock-step: inputs missing; commanding without them')
            self.process(force=True)


def main(args=None) -> int:
    return run(LegControllerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
