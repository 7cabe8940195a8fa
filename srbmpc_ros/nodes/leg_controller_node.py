"""leg_controller_node: GRFs + contact plan + footholds -> joint commands (core.leg_controller).

Answers every joint_states sample with a joint_commands message of the same stamp: stance
legs -J^T R^T f with joint damping, swing legs the swing curve to the foothold as a
Cartesian PD plus joint position/velocity targets and per-leg gains that the executing node
applies at its own rate (core/joint_command.py). Lock-step: the command for step t uses the
joint states and estimate stamped t, the plan (and its footholds) and the GRFs due by t.
Realtime: the newest inputs, judged on their stamps against the joint state's. Missing or
stale upstream (GRFs, estimate or plan older than their timeouts) -> the safe behaviour:
joint damping (default; on a robot the drives then need an explicit enable) or, in the
simulation's wiring, a joint-space hold of the standing angles, so that the stack resumes
when the inputs come back; it resumes blending from the safe output over resume_ramp_s.
A plan named `flip` (core.flip_maneuver): stance legs as above (their clamped feed-forward
counted: flip_saturated_joint_samples of flip_stance_joint_samples), legs in flight joint PD
targets (tucked, then extended to the landing angles before touchdown), the landing stance
with a joint PD towards the landing angles on top (the landing impedance).
"""
import numpy as np
from geometry_msgs.msg import PoseArray
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from ..core.flip_maneuver import FLIP_GAIT, FlipClock, FlipManeuver
from ..core.flip_reference import FlipReference
from ..core.gait import load_gait
from ..core.joint_command import blend
from ..core.leg_controller import LegController, LegControllerGains, LegInputs
from ..core.leg_kinematics import (LegKinematics, joint_names, joint_table,
                                   nominal_joint_angles)
from ..core.robot import load_robot
from ..errors import ConfigError
from ..resources import config_path
from . import conversions as cv
from . import parameters
from .lockstep import PeriodicInput, arrived
from .node_base import StackNode, run

#: live-tunable gains: parameter name -> LegControllerGains field
GAIN_PARAMETERS = ('swing_kp_cartesian_npm', 'swing_kd_cartesian_nspm', 'swing_joint_kp',
                   'swing_joint_kd', 'stance_joint_kd', 'stance_damping_no_slip')


def _parameter_value(value):
    return [float(v) for v in value] if isinstance(value, (tuple, list)) else float(value)


class LegControllerNode(StackNode):
    TABLE = parameters.LEG_CONTROLLER

    def __init__(self, **kwargs) -> None:
        super().__init__('leg_controller_node', **kwargs)
        self.robot = load_robot(self.params['robot'])
        table = joint_table(self.robot)
        self.names = joint_names()
        self.codec = cv.JointCodec(self.names)
        gains = LegControllerGains.from_robot(self.robot)
        try:
            gains = gains.with_values(**{name: self.params[name] for name in GAIN_PARAMETERS
                                         if self.params[name] is not None})
        except (TypeError, ValueError) as err:
            raise ConfigError(f'leg_controller_node: {err}') from err
        self.kinematics = LegKinematics.from_robot(self.robot)
        self.foot_radius_m = float(self.robot.description.get('foot_radius_m', 0.0))
        self.controller = LegController(self.kinematics, gains, self.foot_radius_m,
                                        table.torque_limit_nm)
        self.flip_clock = FlipClock()
        self._flip = None               # FlipManeuver, built on the first flip plan
        # show the gains in force (the description's where none was given)
        self.set_parameters([Parameter(name, value=_parameter_value(getattr(gains, name)))
                             for name in GAIN_PARAMETERS if self.params[name] is None])
        self._joints, self._estimates, self._footholds = {}, {}, {}
        self.plans = PeriodicInput()
        self.grfs = PeriodicInput()
        self._gaits = {}
        self._last = None               # (stamp, command bytes)
        self._was_ok = False            # commanded from fresh inputs at least once
        self._resuming = False          # a safe period after that: blend back in
        self._resume_t0 = None          # stamp of the first fresh command after it
        self.counters.update(commands=0, damping=0, holding=0, nonfinite_legs=0)
        self.q_stand = nominal_joint_angles(self.robot)
        self.pub = self.advertise(JointState, 'joint_commands')
        self.subscribe(JointState, 'joint_states', self.on_joints)
        self.subscribe(Odometry, 'state_estimate', self.on_estimate)
        self.subscribe(JointTrajectory, 'contact_plan', self.on_plan)
        self.subscribe(PoseArray, 'footholds', self.on_footholds)
        self.subscribe(JointTrajectory, 'grf', self.on_grf)
        self.add_on_set_parameters_callback(self.on_parameters)
        if self.lockstep:
            self.create_timer(0.05, self.watchdog, clock=self.wall_clock)

    # ---- parameters ----------------------------------------------------------------------
    def on_parameters(self, changes) -> SetParametersResult:
        values = {c.name: c.value for c in changes if c.name in GAIN_PARAMETERS}
        if values:
            try:
                self.controller.set_gains(self.controller.gains.with_values(**values))
            except (ConfigError, TypeError, ValueError) as err:
                return SetParametersResult(successful=False, reason=str(err))
        return SetParametersResult(successful=True)

    def _swing_height(self, gait_name: str) -> float:
        if self.params['swing_height_m'] > 0.0:
            return self.params['swing_height_m']
        if gait_name == FLIP_GAIT:       # the flip's legs do not follow a swing curve
            return 0.06
        if gait_name not in self._gaits:
            try:
                self._gaits[gait_name] = load_gait(gait_name).swing_height_m
            except ConfigError:
                self._gaits[gait_name] = 0.06
                self.warn_throttled('gait', f'unknown gait {gait_name!r} in the plan')
        return self._gaits[gait_name]

    # ---- inputs --------------------------------------------------------------------------
    def on_joints(self, data: bytes) -> None:
        state = self.codec.state_from_bytes(data)
        if self._last is not None and state.t_ns <= self._last[0]:
            if self.lockstep and state.t_ns == self._last[0]:
                self.pub.publish(self._last[1])        # a lock-step resend: answer again
            return
        if not self.lockstep:
            self._command(state.t_ns, state)
            return
        self._joints[state.t_ns] = state
        self.process()

    def on_estimate(self, data: bytes) -> None:
        state = cv.odometry_from_bytes(data)
        self.keep_recent(self._estimates, state.t_ns, state)
        if self.lockstep:
            self.process()

    def on_footholds(self, data: bytes) -> None:
        t_ns, points = cv.footholds_from_bytes(data)
        self._footholds[t_ns] = points
        if len(self._footholds) > 50:
            del self._footholds[min(self._footholds)]
        if self.lockstep:
            self.process()

    def on_grf(self, data: bytes) -> None:
        plan = cv.grf_from_bytes(data)
        self.grfs.add(plan.t_ns, plan.step_ns, plan)
        if self.lockstep:
            self.process()

    # ---- lock-step -----------------------------------------------------------------------
    def _ready(self, t: int) -> bool:
        """The inputs of step t are in, or a later one of each came (then t's was lost:
        producers publish in stamp order; the command uses the newest one up to t)."""
        if not arrived(self._estimates, t) or not self.plans.ready(t) or \
                not self.grfs.ready(t):
            return False
        plan = self.plans.at(t)
        return plan is None or arrived(self._footholds, plan.t_ns)

    def process(self, force: bool = False) -> None:
        while self._joints:
            t = min(self._joints)
            self.plans.start(t)
            self.grfs.start(t)
            if not self._ready(t):
                if not force:
                    return
                self.count('timeouts')
                self.plans.skip(t)
                self.grfs.skip(t)
            force = False
            self._command(t, self._joints.pop(t))
            self._joints = {s: v for s, v in self._joints.items() if s > t}
            self._estimates = {s: v for s, v in self._estimates.items() if s >= t}

    def watchdog(self) -> None:
        """An input whose producer is gone from the graph does not block the loop."""
        if self._joints and not all(self.producer_present(topic) for topic in
                                    ('state_estimate', 'contact_plan', 'grf')):
            self.warn_throttled('wait', 'an upstream node is missing: commanding without it')
            self.process(force=True)

    # ---- the command ---------------------------------------------------------------------
    def _inputs_at(self, t: int):
        if self.lockstep:
            stamps = [s for s in self._estimates if s <= t]
            estimate = self._estimates[max(stamps)] if stamps else None
            return estimate, self.plans.at(t), self.grfs.at(t)
        estimate = self._estimates[max(self._estimates)] if self._estimates else None
        return estimate, self.plans.newest(), self.grfs.newest()

    def _command(self, t: int, joints) -> None:
        p = self.params
        estimate, plan, grf = self._inputs_at(t)
        footholds = self._footholds.get(plan.t_ns) if plan is not None else None

        def fresh(stamp, timeout_s):
            return stamp is not None and t - stamp <= cv.seconds_to_ns(timeout_s)

        ok = (fresh(None if estimate is None else estimate.t_ns, p['estimate_timeout_s'])
              and fresh(None if plan is None else plan.t_ns, p['plan_timeout_s'])
              and fresh(None if grf is None else grf.t_ns, p['grf_timeout_s'])
              and footholds is not None and plan.t_ns <= t < plan.t_ns + plan.horizon_ns
              and grf.t_ns <= t)
        if not ok:
            self.count('damping' if p['safe_behavior'] == 'damp' else 'holding')
            self.warn_throttled('safe', f'estimate, plan or GRFs missing or stale: '
                                f'{p["safe_behavior"]}')
            command = self._safe_output(joints.q_rad)
            self.controller.reset(t / cv.NS_PER_S)
            self._resume_t0 = None
            self._resuming = self._resuming or self._was_ok
        else:
            contact = plan.at(t)
            k = min((t - grf.t_ns) // grf.step_ns, grf.forces_world.shape[0] - 1)
            out = self.controller.update(t / cv.NS_PER_S, LegInputs(
                joints.q_rad, joints.qd_radps, estimate.p_world, estimate.v_world,
                estimate.R_world_body, estimate.w_body, contact.contact,
                contact.swing_progress, contact.swing_duration_s, footholds,
                np.where(contact.contact[:, None], grf.forces_world[k], 0.0),
                self._swing_height(plan.gait)))
            command = out.command
            self.flip_clock.observe(plan)
            if self.flip_clock.t0_ns is not None:
                command = self._flip_command(t, contact.contact, out, joints.q_rad, estimate)
            if out.nonfinite.any():
                self.count('nonfinite_legs', int(out.nonfinite.sum()))
                self.warn_throttled('nonfinite', f'non-finite leg command on legs '
                                    f'{np.flatnonzero(out.nonfinite).tolist()}: damped')
            if self._resuming:
                command = self._resume(t, joints.q_rad, command)
            self._was_ok = True
        data = self.codec.command_bytes(t, command)
        self._last = (t, data)
        self.count('commands')
        self.pub.publish(data)


    def _safe_output(self, q_rad):
        p = self.params
        if p['safe_behavior'] == 'damp':
            return self.controller.damping(q_rad, p['damping_kd'])
        return self.controller.hold(self.q_stand, p['hold_kp'], p['damping_kd'])

    def _resume(self, t: int, q_rad, command):
        """The first resume_ramp_s after a safe period that followed normal operation: the
        torque blends from the safe output's to the controller's (core.joint_command.blend),
        so the stance forces do not come back as a step (in the realtime HIL a loaded run's
        resume drove a knee past the drives' 25 rad/s limit)."""
        if self._resume_t0 is None:
            self._resume_t0 = t
        ramp_ns = cv.seconds_to_ns(self.params['resume_ramp_s'])
        if ramp_ns <= 0 or t - self._resume_t0 >= ramp_ns:
            self._resuming = False
            return command
        self.count('resume_ramp_samples')
        return blend(self._safe_output(q_rad), command, (t - self._resume_t0) / ramp_ns)

    def _flip_command(self, t: int, stance, out, q_rad, estimate):
        """The flip's legs on top of the leg controller's command (core.flip_maneuver)."""
        if self._flip is None:
            self._flip = FlipManeuver(
                FlipReference.load(config_path(self.params['flip_reference'])), self.robot,
                self.kinematics, self.foot_radius_m)
        stance_joints = np.repeat(np.asarray(stance, dtype=bool), 3)
        self.count('flip_commands')
        self.count('flip_stance_joint_samples', int(stance_joints.sum()))
        self.count('flip_saturated_joint_samples', int((out.saturated & stance_joints).sum()))
        return self._flip.leg_command(self.flip_clock.tau(t), stance, out.command, q_rad,
                                      estimate.p_world, estimate.R_world_body)


def main(args=None) -> int:
    return run(LegControllerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
