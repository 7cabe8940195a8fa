"""gait_scheduler_node: the commanded gait + cmd_vel -> contact_plan and footholds.

Ticks on state estimates: at the first estimate stamped at or after the due time it
publishes the contact plan (the gait sampled every plan_step_s over plan_horizon_s, naming
the gait) and the footholds, both from core.gait_scheduler and stamped with the estimate's
stamp. The `gait` parameter switches the gait at run time (the scheduler hands the legs over
at lift-off / touchdown); the switch reaches the other nodes through the plan.
"""
import time

from geometry_msgs.msg import PoseArray, Twist
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from trajectory_msgs.msg import JointTrajectory

from ..core.footholds import Ground
from ..core.gait import load_gait
from ..core.gait_scheduler import GaitScheduler, SchedulerInputs
from ..core.reference import Command
from ..core.robot import load_robot
from ..errors import ConfigError
from . import conversions as cv
from . import parameters
from .node_base import RELIABLE, StackNode, run


class GaitSchedulerNode(StackNode):
    TABLE = parameters.SCHEDULER

    def __init__(self, **kwargs) -> None:
        super().__init__('gait_scheduler_node', **kwargs)
        p = self.params
        self.robot = load_robot(p['robot'])
        self.ground = Ground(p['slope_rad'])
        self.scheduler = GaitScheduler(self.robot, load_gait(p['gait']), p['plan_step_s'],
                                       p['plan_horizon_s'])
        self.step_ns = self.scheduler.step_ns
        self.command = Command(height_m=self.robot.nominal_height_m)
        self._command_wall = None
        self._due = None
        self._last = None             # (stamp, plan msg, footholds msg)
        self.counters.update(plans=0, gait_switches=0)
        self.pub_plan = self.create_publisher(JointTrajectory, 'contact_plan', RELIABLE)
        self.pub_footholds = self.create_publisher(PoseArray, 'footholds', RELIABLE)
        self.create_subscription(Odometry, 'state_estimate',
                                 self.guarded('state_estimate', self.on_estimate), RELIABLE)
        self.create_subscription(Twist, 'cmd_vel', self.guarded('cmd_vel', self.on_cmd_vel),
                                 RELIABLE)
        self.add_on_set_parameters_callback(self.on_parameters)

    def on_parameters(self, changes) -> SetParametersResult:
        for change in changes:
            if change.name == 'gait':
                reason = parameters.check_choice(self.TABLE, 'gait', change.value)
                if reason:
                    return SetParametersResult(successful=False, reason=reason)
                try:
                    self.scheduler.request_gait(change.value)
                except ConfigError as err:
                    return SetParametersResult(successful=False, reason=str(err))
                self.count('gait_switches')
            elif change.name in self.params:
                self.params[change.name] = change.value
        return SetParametersResult(successful=True)

    def on_cmd_vel(self, msg: Twist) -> None:
        self.command = cv.command_from_twist(msg, self.robot.nominal_height_m)
        self._command_wall = time.monotonic()

    def _current_command(self) -> Command:
        timeout = self.params['cmd_vel_timeout_s']
        if timeout > 0.0 and (self._command_wall is None
                              or time.monotonic() - self._command_wall > timeout):
            return Command(height_m=self.robot.nominal_height_m)
        return self.command

    def on_estimate(self, msg: Odometry) -> None:
        state = cv.odometry_from_msg(msg)
        t = state.t_ns
        if self._last is not None and t <= self._last[0]:
            if t == self._last[0]:      # a resend of this step: answer again
                self.pub_plan.publish(self._last[1])
                self.pub_footholds.publish(self._last[2])
            return
        if self._due is not None and t < self._due:
            return
        if self._last is None:
            self.scheduler.reset(t / cv.NS_PER_S)
        out = self.scheduler.update(t / cv.NS_PER_S, SchedulerInputs(
            state.p_world, state.v_world, state.R_world_body, self._current_command(),
            self.ground))
        plan, points = out.plan, out.footholds_world
        plan_msg, footholds_msg = cv.contact_plan_msg(plan), cv.footholds_msg(t, points)
        self._last = (t, plan_msg, footholds_msg)
        self._due = t + self.step_ns
        self.count('plans')
        # footholds first: a consumer holding the plan of t has its footholds too
        self.pub_footholds.publish(footholds_msg)
        self.pub_plan.publish(plan_msg)

    def diagnostic_values(self) -> dict:
        return {'gait': self.scheduler.gait.name}


def main(args=None) -> int:
    return run(GaitSchedulerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
