"""gait_scheduler_node: the commanded gait + cmd_vel -> contact_plan and footholds.

Ticks on state estimates: at the first estimate stamped at or after the due time it
publishes the contact plan (the gait sampled every plan_step_s over plan_horizon_s, naming
the gait) and the footholds (core.foothold_plan), both stamped with the estimate's stamp.
The `gait` parameter switches the gait at run time; the switch reaches the other nodes
through the plan.
"""
import time

from geometry_msgs.msg import PoseArray, Twist
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from trajectory_msgs.msg import JointTrajectory

from ..core.foothold_plan import plan_footholds
from ..core.footholds import Ground
from ..core.gait import load_gait
from ..core.reference import Command
from ..core.robot import load_robot
from ..errors import ConfigError
from . import conversions as cv
from . import parameters
from .contact_plan import sample_gait
from .node_base import StackNode, run


#: a recovery stand ends when the body is back at this fraction of the commanded height
RECOVERED = 0.9


class GaitSchedulerNode(StackNode):
    TABLE = parameters.SCHEDULER

    def __init__(self, **kwargs) -> None:
        super().__init__('gait_scheduler_node', **kwargs)
        p = self.params
        self.robot = load_robot(p['robot'])
        self.gait = load_gait(p['gait'])
        self.ground = Ground(p['slope_rad'])
        self.step_ns = cv.seconds_to_ns(p['plan_step_s'])
        self.points = max(2, int(round(p['plan_horizon_s'] / p['plan_step_s'])))
        self.command = Command(height_m=self.robot.nominal_height_m)
        self._command_wall = None
        self._due = None
        self._last = None             # (stamp, plan msg, footholds msg)
        self.counters.update(plans=0, gait_switches=0, recovery_stands=0)
        self._stand = load_gait('stand')
        self._recovering = False
        self.pub_plan = self.advertise(JointTrajectory, 'contact_plan')
        self.pub_footholds = self.advertise(PoseArray, 'footholds')
        self.subscribe(Odometry, 'state_estimate', self.on_estimate)
        self.subscribe(Twist, 'cmd_vel', self.on_cmd_vel, raw=False)
        self.add_on_set_parameters_callback(self.on_parameters)

    def on_parameters(self, changes) -> SetParametersResult:
        for change in changes:
            if change.name == 'gait':
                reason = parameters.check_choice(self.TABLE, 'gait', change.value)
                if reason:
                    return SetParametersResult(successful=False, reason=reason)
                try:
                    gait = load_gait(change.value)
                except ConfigError as err:
                    return SetParametersResult(successful=False, reason=str(err))
                self.gait = gait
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

    def on_estimate(self, data: bytes) -> None:
        t = cv.stamp_of(data)
        if self._last is not None and t <= self._last[0]:
            if self.lockstep and t == self._last[0]:      # a resend of this step: answer again
                self.pub_plan.publish(self._last[1])
                self.pub_footholds.publish(self._last[2])
            return
        if self._due is not None and t < self._due:
            return                                        # between plans: not decoded
        state = cv.odometry_from_bytes(data)
        gait = self._gait_for(state)
        plan = sample_gait(gait, t, self.step_ns, self.points)
        points = plan_footholds(self.robot, gait, self.ground, t / cv.NS_PER_S,
                                state.p_world, state.v_world, state.R_world_body,
                                self._current_command())
        plan_msg, footholds_msg = cv.contact_plan_bytes(plan), cv.footholds_bytes(t, points)
        self._last = (t, plan_msg, footholds_msg)
        self._due = t + self.step_ns
        self.count('plans')
        # footholds first: a consumer holding the plan of t has its footholds too
        self.pub_footholds.publish(footholds_msg)
        self.pub_plan.publish(plan_msg)

    def _gait_for(self, state):
        """The commanded gait, or all feet down while the body is far below the commanded
        height (after a fall, a damped collapse, a crouched start): stand up first."""
        fraction = self.params['recovery_height_fraction']
        height = state.p_world[2] - self.ground.height(state.p_world[0])
        low = fraction > 0.0 and height < fraction * self._current_command().height_m
        # hysteresis: back to the gait once nearly up (RECOVERED of the commanded height)
        if low and not self._recovering:
            self._recovering = True
            self.count('recovery_stands')
            self.warn_throttled('recover', f'body {height:.3f} m high: standing up first')
        elif self._recovering and height > RECOVERED * self._current_command().height_m:
            self._recovering = False
        return self._stand if self._recovering else self.gait

    def diagnostic_values(self) -> dict:
        return {'gait': self.gait.name, 'recovering': self._recovering}


def main(args=None) -> int:
    return run(GaitSchedulerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
