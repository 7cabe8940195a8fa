"""gait_scheduler_node: the commanded gait + cmd_vel -> contact_plan and footholds
(core.gait_scheduler: the one contact and foothold model the MPC and the legs share).

Ticks on state estimates: at the first estimate stamped at or after the due time it
publishes the contact plan (the gait sampled every plan_step_s over plan_horizon_s, naming
the gait) and the footholds (each leg's next touchdown about its shoulder, on the ground),
both stamped with the estimate's stamp. Nothing tells it the ground: like mpc_node it fits
the plane through the feet's last contact points (core.ground_plane; the feet from the
estimate and the joint states at or before the estimate's stamp, the contact from its own
last plan), so the footholds' heights follow a slope.
The `gait` parameter switches the gait at run time (the scheduler hands the legs over at
lift-off / touchdown, never dropping a stance leg mid-stance); the switch reaches the other
nodes through the plan. `stance_s` and `swing_s` (0: the preset's, config/gaits.yaml) retime
the gait the same way (core.gait.timed_gait; the stand keeps its own), from the next stride;
a value outside core.gait's STANCE_RANGE_S / SWING_RANGE_S is refused with the reason.
While the body is far below the commanded height above that ground (a fall, a crouched
start, a collapse while a node was gone) the plan is a stand until it is up again.
The `maneuver` parameter `flip` starts the back flip (core.flip_maneuver) at the next plan:
plans named `flip` (the reference's contacts from that stamp, t0) and its footholds (the
ramp feet in stance, the landing feet from the reference's body-relative landing offsets);
at the reference's end a stand (gait and maneuver parameters set to stand and empty). No
recovery stand interrupts a flip.
"""
import time

import numpy as np
from geometry_msgs.msg import PoseArray, Twist
from rclpy.parameter import Parameter
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from ..core.flip_maneuver import FlipManeuver
from ..core.flip_reference import FlipReference
from ..core.gait import load_gait, timed_gait, timing_error
from ..core.gait_scheduler import GaitScheduler, SchedulerInputs
from ..core.ground_plane import GroundPlaneEstimator, contact_points_world
from ..core.leg_kinematics import LegKinematics, joint_names
from ..core.reference import Command
from ..core.robot import load_robot
from ..errors import ConfigError
from ..resources import config_path
from . import conversions as cv
from . import parameters
from .node_base import StackNode, run

#: a recovery stand ends when the body is back at this fraction of the commanded height
RECOVERED = 0.9


class GaitSchedulerNode(StackNode):
    TABLE = parameters.SCHEDULER

    def __init__(self, **kwargs) -> None:
        super().__init__('gait_scheduler_node', **kwargs)
        p = self.params
        self.robot = load_robot(p['robot'])
        self.kinematics = LegKinematics.from_robot(self.robot)
        self.foot_radius_m = float(self.robot.description.get('foot_radius_m', 0.0))
        self.codec = cv.JointCodec(joint_names())
        self.ground = None            # GroundPlaneEstimator, from the first feet
        self._joints = {}             # stamp ns -> joint_states bytes (decoded at a tick)
        self.gait_name = p['gait']
        self.scheduler = GaitScheduler(self.robot, self._commanded_gait(), p['plan_step_s'],
                                       p['plan_horizon_s'])
        self.step_ns = self.scheduler.step_ns
        self.command = Command(height_m=self.robot.nominal_height_m)
        self._command_wall = None
        self._due = None
        self._last = None             # (stamp, plan bytes, footholds bytes)
        self._recovering = False
        self._plan = None             # the last plan (which feet are down now)
        self._flip = None              # FlipManeuver, loaded on the first request
        self._flip_t0 = None           # stamp (ns) of the running flip's first plan
        self._flip_requested = p['maneuver'] == 'flip'
        self.counters.update(plans=0, gait_switches=0, gait_retimings=0, recovery_stands=0,
                             flips=0)
        self.rates.expect('published.contact_plan', 1.0 / p['plan_step_s'])
        self.pub_plan = self.advertise(JointTrajectory, 'contact_plan')
        self.pub_footholds = self.advertise(PoseArray, 'footholds')
        self.subscribe(JointState, 'joint_states', self.on_joints, 'sensor')
        self.subscribe(Odometry, 'state_estimate', self.on_estimate)
        self.subscribe(Twist, 'cmd_vel', self.on_cmd_vel, raw=False)
        self.add_on_set_parameters_callback(self.on_parameters)

    def _commanded_gait(self, gait: str | None = None, stance_s: float | None = None,
                        swing_s: float | None = None):
        """The commanded gait preset with the timing parameters (the given values instead of
        the parameters'). Raises ConfigError (unknown gait, timing out of range)."""
        p = self.params
        return timed_gait(p['gait'] if gait is None else gait,
                          p['stance_s'] if stance_s is None else stance_s,
                          p['swing_s'] if swing_s is None else swing_s)

    def on_parameters(self, changes) -> SetParametersResult:
        timing = {c.name: float(c.value) for c in changes if c.name in ('stance_s', 'swing_s')}
        if timing:
            reason = timing_error(timing.get('stance_s', self.params['stance_s']),
                                  timing.get('swing_s', self.params['swing_s']))
            if reason:
                return SetParametersResult(successful=False, reason=reason)
            if not any(c.name == 'gait' for c in changes):
                gait = self._commanded_gait(self.gait_name, **timing)
                if not self._recovering:            # else taken up once the body is up
                    self.scheduler.request_gait(gait)
                self.count('gait_retimings')
        for change in changes:
            if change.name == 'maneuver':
                reason = parameters.check_choice(self.TABLE, 'maneuver', change.value)
                if reason:
                    return SetParametersResult(successful=False, reason=reason)
                if change.value == 'flip' and self._flip_t0 is None:
                    self._flip_requested = True
                elif change.value == '' and self._flip_t0 is not None:
                    self._flip_requested = False     # an abort: stand at the next plan
                    self._flip_t0 = -1
            if change.name == 'gait':
                reason = parameters.check_choice(self.TABLE, 'gait', change.value)
                if reason:
                    return SetParametersResult(successful=False, reason=reason)
                try:
                    gait = self._commanded_gait(change.value, **timing)
                    if not self._recovering:        # else taken up once the body is up
                        self.scheduler.request_gait(gait)
                except ConfigError as err:
                    return SetParametersResult(successful=False, reason=str(err))
                self.gait_name = change.value
                self.count('gait_switches')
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

    def _recover(self, state, command: Command) -> None:
        """Stand while the body is far below the commanded height; back to the commanded
        gait once it is nearly up (RECOVERED)."""
        fraction = self.params['recovery_height_fraction']
        height = state.p_world[2] - self.ground.plane.height_at(*state.p_world[:2])
        if fraction > 0.0 and not self._recovering and height < fraction * command.height_m:
            self._recovering = True
            self.count('recovery_stands')
            self.warn_throttled('recover', f'body {height:.3f} m high: standing up first')
            self.scheduler.request_gait('stand')
        elif self._recovering and height > RECOVERED * command.height_m:
            self._recovering = False
            self.scheduler.request_gait(self._commanded_gait(self.gait_name))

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
        if self._last is None:
            self.scheduler.reset(t / cv.NS_PER_S)
        self._update_ground(t, state)
        command = self._current_command()
        flip = self._flip_step(t, state)
        if flip is not None:
            plan, footholds = flip
        else:
            self._recover(state, command)
            out = self.scheduler.update(t / cv.NS_PER_S, SchedulerInputs(
                state.p_world, state.v_world, state.R_world_body, command, self.ground.plane))
            plan, footholds = out.plan, out.footholds_world
        self._plan = plan
        plan_bytes = cv.contact_plan_bytes(plan)
        footholds_bytes = cv.footholds_bytes(t, footholds)
        self._last = (t, plan_bytes, footholds_bytes)
        self._due = t + self.step_ns
        self.count('plans')
        # footholds first: a consumer holding the plan of t has its footholds too
        self.pub_footholds.publish(footholds_bytes)
        self.pub_plan.publish(plan_bytes)

    def _flip_step(self, t: int, state):
        """The flip's (plan, footholds) at t while it runs, else None (then at its end or
        abort: a stand from t)."""
        if self._flip_requested:
            self._flip_requested = False
            if self._flip is None:
                self._flip = FlipManeuver(
                    FlipReference.load(config_path(self.params['flip_reference'])),
                    self.robot, LegKinematics.from_robot(self.robot),
                    float(self.robot.description.get('foot_radius_m', 0.0)))
            self._flip_t0 = t
            self._recovering = False
            self.count('flips')
        if self._flip_t0 is None:
            return None
        tau = (t - self._flip_t0) / cv.NS_PER_S
        if self._flip_t0 < 0 or self._flip.finished(tau):
            self._flip_t0 = None
            self.scheduler.reset(t / cv.NS_PER_S, load_gait('stand'))
            self.gait_name = 'stand'
            self.set_parameters([Parameter('gait', value='stand'),
                                 Parameter('maneuver', value='')])
            return None
        return (self._flip.plan(self._flip_t0, t, self.step_ns, self.scheduler.points),
                self._flip.footholds(tau, state.p_world, state.R_world_body))

    def on_joints(self, data: bytes) -> None:
        stamp = cv.stamp_of(data)
        if self.joint_states_resent(stamp) and self._last is not None:
            self.pub_footholds.publish(self._last[2])     # the step waits: send them again
            self.pub_plan.publish(self._last[1])
        self._joints[stamp] = data
        if len(self._joints) > 20:
            del self._joints[min(self._joints)]

    def _update_ground(self, t: int, state) -> None:
        """The ground plane through the feet's last contact points (the joint states at or
        before t; none yet: the plane so far, flat through the estimate's feet at first)."""
        stamps = [s for s in self._joints if s <= t]
        if not stamps:
            self.count('no_joint_states')
            if self.ground is None:
                self.ground = GroundPlaneEstimator(np.column_stack(
                    [np.zeros((4, 2)), np.full(4, state.p_world[2]
                                               - self.robot.nominal_height_m)]))
            return
        joints = self.codec.state_from_bytes(self._joints[max(stamps)])
        self._joints = {s: v for s, v in self._joints.items() if s >= max(stamps)}
        feet = contact_points_world(state.p_world, state.R_world_body,
                                    self.kinematics.foot_positions(joints.q_rad),
                                    self.foot_radius_m)
        if self.ground is None:
            self.ground = GroundPlaneEstimator(feet)
            return
        plan = self._plan
        contact = plan.at(t).contact if plan is not None and t < plan.t_ns + plan.horizon_ns \
            else np.ones(4, dtype=bool)
        self.ground.update(t / cv.NS_PER_S, feet, contact)

    def diagnostic_values(self) -> dict:
        gait = self.scheduler.gait
        return {'gait': gait.name, 'commanded_gait': self.gait_name,
                'stance_s': gait.stance_s, 'swing_s': gait.swing_s,
                'recovering': self._recovering}


def main(args=None) -> int:
    return run(GaitSchedulerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
