"""mpc_node: the core MPC (core.locomotion.GaitMpc) at its own step and horizon.

Subscribes state_estimate, joint_states (the stance feet from leg kinematics),
contact_plan (the gait it names, read at the MPC's step midpoints) and footholds (the swing
legs' lever arms; core.gait_scheduler: what the legs will do), cmd_vel; the ground plane
through the stance feet (core.ground_plane) gives the friction cones and the height and
attitude references. A plan naming another gait loads that gait's preset: MPC step and
horizon (the QP is rebuilt), weights, reference profile. Publishes grf (the
forces over the horizon, world frame, stamped with the estimate's stamp; the next tick is
one MPC step later), mpc/status (per tick: qp_status, solve time, iterations, safe stance),
mpc/reference (the reference state at the tick) and diagnostics.
It ticks on the first estimate stamped at or after its next tick time (lock-step: that
estimate and the joint states and plan for it; realtime: the newest joint states and plan).
A missing or stale plan or estimate gives a safe stance: m g / 4 upwards on every foot.
In one process with realtime mode, bringup spins this node in its own thread, so a tick
never blocks the leg loop.
A plan named `flip` (core.flip_maneuver) runs core.trajectory_mpc.TrajectoryMpc on the
flip reference instead (its step 5 ms and horizon 3, weights `flip`, the ramp's contact
normals, reference time from the first flip plan's stamp; flight ticks call no QP: -1);
the next plan of a gait restarts the gait MPC's reference from the estimate.
"""
import time
from dataclasses import replace

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseArray, Twist
from nav_msgs.msg import Odometry, Path
from rcl_interfaces.msg import SetParametersResult
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from ..core import so3
from ..core.flip_maneuver import FLIP_MPC_DT_S, FlipClock, flip_mpc_settings
from ..core.flip_reference import FlipReference
from ..core.footholds import Ground
from ..core.gait import load_gait
from ..core.ground_plane import GroundPlaneEstimator, contact_points_world
from ..core.leg_kinematics import LegKinematics, joint_names
from ..core.locomotion import GaitMpc, GaitMpcConfig, LocomotionInputs
from ..core.mpc import MpcSettings
from ..core.reference import Command
from ..core.robot import load_robot
from ..core.srb_dynamics import RigidBodyState
from ..core.trajectory_mpc import TrajectoryMpc
from ..core.weights import load_weights, weights_with_overrides
from .markers import predicted_path, tick_markers
from ..errors import ConfigError
from ..resources import config_path
from . import conversions as cv
from . import parameters
from .lockstep import PeriodicInput, arrived
from .node_base import StackNode, run


#: realtime: an estimate stamped up to this much before the tick time is the tick's (the
#: estimator publishes at the joint-state rate, 2 ms at 500 Hz, and its stamps jitter; the
#: first one at or after the tick time would make every tick up to a sample period late and
#: stretch the MPC's step: 446 of 500 bound ticks at 10 ms came). Lock-step: 0.
REALTIME_TICK_SLACK_NS = 1_000_000

WEIGHT_KEYS = tuple([f'weights.{stage}.{term}' for stage in ('stage', 'terminal')
                     for term in parameters.WEIGHT_TERMS] + ['weights.input'])


class MpcNode(StackNode):
    TABLE = parameters.MPC
    PROCESS_ON_PLAN = True          # a tick may be waiting for its plan in realtime too

    def __init__(self, **kwargs) -> None:
        super().__init__('mpc_node', **kwargs)
        p = self.params
        self.robot = load_robot(p['robot'])
        self.kinematics = LegKinematics.from_robot(self.robot)
        self.foot_radius_m = float(self.robot.description.get('foot_radius_m', 0.0))
        self.names = joint_names()
        settings = MpcSettings(formulation=p['formulation'], solver=p['solver'], mu=p['mu'],
                               fz_max_factor=p['fz_max_factor'])
        # user-set weight terms ('stage.R': [...]): they persist across gait switches until
        # set back to [] (then the preset's value is back)
        self._user_weights = {key[len('weights.'):]: list(value) for key, value in p.items()
                              if key in WEIGHT_KEYS and value}
        try:
            config = self._config(settings, p['weights'], self._user_weights)
            self.core = GaitMpc(self.robot, load_gait('trot'), config)
        except (TypeError, ValueError) as err:
            raise ConfigError(f'mpc_node: {err}') from err
        self.ground = None                # GroundPlaneEstimator, from the first feet
        self.flip_clock = FlipClock()
        self._flip_mpc = None             # TrajectoryMpc of the flip, built on its first plan
        self._footholds = {}
        self.codec = cv.JointCodec(self.names)
        self.command = Command(height_m=self._height())
        self._estimates, self._joints = {}, {}
        self.plans = PeriodicInput()
        self._next_tick = None
        self._slack_ns = 0 if self.lockstep else REALTIME_TICK_SLACK_NS
        self._last = None                # (stamp, grf bytes)
        self._reset = False
        self._solved_ns = None           # stamp of the last tick the MPC solved
        self.last_output = None
        self.counters.update(ticks=0, qp_solved=0, qp_failures=0, no_qp_ticks=0,
                             safe_stance=0, overtime_ticks=0)
        self._showing, self._show_timer = False, None
        self._visual = None               # the last tick, for the markers and the path
        self.pub = self.advertise(JointTrajectory, 'grf')
        self.rates.expect('published.grf', 1.0 / self.core.dt_s)
        self.pub_status = self.advertise(DiagnosticArray, 'mpc/status')
        self.pub_reference = self.advertise(Odometry, 'mpc/reference')
        self.pub_markers = self.create_publisher(MarkerArray, 'mpc/markers', 1)
        self.pub_path = self.create_publisher(Path, 'mpc/predicted_path', 1)
        self.create_timer(1.0 / p['visualization_rate_hz'], self.publish_visualization,
                          clock=self.wall_clock)
        self._show_weights()
        self.subscribe(Odometry, 'state_estimate', self.on_estimate)
        self.subscribe(JointState, 'joint_states', self.on_joints)
        self.subscribe(JointTrajectory, 'contact_plan', self.on_plan)
        self.subscribe(PoseArray, 'footholds', self.on_footholds)
        self.subscribe(Twist, 'cmd_vel', self.on_cmd_vel, raw=False)
        self.add_on_set_parameters_callback(self.on_parameters)
        self.create_timer(0.05, self.watchdog, clock=self.wall_clock)

    # ---- parameters ----------------------------------------------------------------------
    def _height(self) -> float:
        return self.params['height_m'] or self.robot.nominal_height_m

    def _config(self, settings: MpcSettings, preset: str, user: dict) -> GaitMpcConfig:
        """horizon / dt_s 0: each gait's preset; weights '': each gait's preset; the user's
        terms on top (validated now: ConfigError names a bad one)."""
        p = self.params
        weights = load_weights(preset) if preset else None
        weights_with_overrides(weights or load_weights('trot'), user)       # validate
        return GaitMpcConfig(settings, p['horizon'] or None, p['dt_s'] or None, weights, user)

    @property
    def weights(self):
        return self.core.weights

    @property
    def settings(self) -> MpcSettings:
        return self.core.settings

    @property
    def step_ns(self) -> int:
        """The MPC step = the tick period (the current gait's unless fixed; the flip's)."""
        if self.flip_clock.t0_ns is not None:
            return cv.seconds_to_ns(FLIP_MPC_DT_S)
        return cv.seconds_to_ns(self.core.dt_s)

    def _show_weights(self) -> None:
        """Set the weights.* parameters to the weights in force (one-shot, after the
        parameter callback: a parameter cannot be set from within its own callback)."""
        if self._show_timer is not None:
            self.destroy_timer(self._show_timer)
            self._show_timer = None
        w = self.weights
        values = {f'weights.{stage}.{term}': getattr(w, stage)[term]
                  for stage in ('stage', 'terminal') for term in parameters.WEIGHT_TERMS}
        values['weights.input'] = w.input
        self._showing = True
        try:
            self.set_parameters([Parameter(k, Parameter.Type.DOUBLE_ARRAY,
                                           [float(x) for x in v]) for k, v in values.items()])
        finally:
            self._showing = False

    def _schedule_show(self) -> None:
        if self._show_timer is None:
            self._show_timer = self.create_timer(0.0, self._show_weights, clock=self.wall_clock)

    def on_parameters(self, changes) -> SetParametersResult:
        """Validate and apply live changes: weights.* (a user override, [] back to the
        preset), weights (a preset name, '' the gait's), mu, fz_max_factor, height_m."""
        if self._showing:
            return SetParametersResult(successful=True)
        user, preset = dict(self._user_weights), self.params['weights']
        settings = {}
        for change in changes:
            if change.name in WEIGHT_KEYS:
                key = change.name[len('weights.'):]
                if len(change.value) == 0:
                    user.pop(key, None)
                else:
                    user[key] = list(change.value)
            elif change.name == 'weights':
                preset = change.value
            elif change.name in ('mu', 'fz_max_factor'):
                settings[change.name] = change.value
        try:
            config = self._config(replace(self.core.config.settings, **settings), preset, user)
        except (ConfigError, TypeError, ValueError) as err:
            return SetParametersResult(successful=False, reason=str(err))
        self._user_weights = user
        self.core.configure(config)        # from the next tick (a new mu rebuilds the QP)
        self._schedule_show()
        for change in changes:
            if change.name in self.params:
                self.params[change.name] = change.value
        self.command = Command(self.command.vx, self.command.vy, self.command.yaw_rate,
                               self._height())
        return SetParametersResult(successful=True)

    # ---- inputs --------------------------------------------------------------------------
    def on_cmd_vel(self, msg: Twist) -> None:
        self.command = cv.command_from_twist(msg, self._height())

    def on_footholds(self, data: bytes) -> None:
        t_ns, points = cv.footholds_from_bytes(data)
        self._footholds[t_ns] = points
        if len(self._footholds) > 50:
            del self._footholds[min(self._footholds)]
        if self.lockstep:
            self.process()

    def on_joints(self, data: bytes) -> None:
        t_ns = cv.stamp_of(data)
        if self.joint_states_resent(t_ns) and self._last is not None:
            self.pub.publish(self._last[1])          # the step waits: send the GRFs again
        if self.lockstep and self._next_tick is not None and t_ns < self._next_tick:
            return                     # not a tick's: not decoded
        state = self.codec.state_from_bytes(data)
        if self.lockstep:
            if self._last is None or state.t_ns > self._last[0]:
                self._joints[state.t_ns] = state
                self.process()
        else:
            self._joints = {state.t_ns: state}

    def on_estimate(self, data: bytes) -> None:
        t_ns = cv.stamp_of(data)
        if self._last is not None and t_ns <= self._last[0]:
            if self.lockstep and t_ns == self._last[0]:
                self.pub.publish(self._last[1])     # a lock-step resend: answer again
            return
        if self._next_tick is not None and t_ns < self._next_tick - self._slack_ns:
            return                     # between ticks: not decoded
        state = cv.odometry_from_bytes(data)
        if self._next_tick is None:
            self._next_tick = state.t_ns
        self._estimates[state.t_ns] = state
        self.process()

    # ---- ticks ---------------------------------------------------------------------------
    def process(self, force: bool = False) -> None:
        while self._estimates:
            t = min(self._estimates)
            self.plans.start(t)
            # the joint states of tick t (or a later sample: t's was lost), the plan due and
            # the footholds that came with it (another topic: they may arrive after it)
            waiting = self.lockstep and not (arrived(self._joints, t) and self.plans.ready(t)
                                             and self._footholds_in(t))
            if waiting and not force:
                return
            if waiting:
                self.count('timeouts')
                self.plans.skip(t)
            force = False
            estimate = self._estimates.pop(t)
            joints = self._joints.get(t) or (self._joints[max(self._joints)]
                                             if self._joints else None)
            self._tick(t, estimate, joints)
            self._estimates = {s: v for s, v in self._estimates.items()
                               if s >= self._next_tick - self._slack_ns}
            if self.lockstep:
                self._joints = {s: v for s, v in self._joints.items() if s > t}

    def _footholds_in(self, t: int) -> bool:
        """Lock-step: the footholds of tick t's plan are in (or later ones came), or nothing
        publishes footholds (then the tick uses the feet, counted in no_footholds)."""
        plan = self.plans.at(t)
        return (plan is None or arrived(self._footholds, plan.t_ns)
                or not self.producer_present('footholds'))

    def _safe_forces(self) -> np.ndarray:
        forces = np.zeros((self.settings.horizon, 4, 3))
        forces[:, :, 2] = self.robot.weight_n / 4.0
        return forces

    def _estimate_is_stale(self, t_ns: int) -> bool:
        """Realtime only: the estimate's age on the node clock (sim time from /clock). In
        lock-step the estimate is the tick's own input, never stale."""
        if self.lockstep:
            return False
        now = self.get_clock().now().nanoseconds
        return now > 0 and now - t_ns > cv.seconds_to_ns(self.params['estimate_timeout_s'])

    def _tick(self, t_ns: int, estimate, joints) -> None:
        plan = self.plans.at(t_ns) if self.lockstep else self.plans.newest()
        stale_plan = plan is None or abs(t_ns - plan.t_ns) > cv.seconds_to_ns(
            self.params['plan_timeout_s'])
        out = None
        if not (stale_plan or joints is None or self._estimate_is_stale(t_ns)):
            out = self._solve(t_ns, estimate, joints, plan)
        if out is None:
            self.count('safe_stance')
            self.warn_throttled('safe', 'stale or missing estimate, contact plan or joint '
                                'states (or a plan naming an unknown gait): safe stance')
            forces = self._safe_forces()
            # the estimate may come back in another frame (a restarted estimator starts its
            # odom frame again): the next good tick restarts the reference from it
            self._reset = False
        else:
            forces = out.mpc.force_horizon(self.settings.horizon)
        # the tick's own step (a gait switch may have changed it)
        step_ns = self.step_ns
        data = cv.grf_bytes(cv.GrfPlan(t_ns, step_ns, forces))
        self._last = (t_ns, data)
        self._next_tick = self._following_tick(t_ns, step_ns)
        self.pub.publish(data)
        # status and reference are for people and recorders: built only when subscribed
        if self.pub_status.get_subscription_count():
            self._publish_status(t_ns, plan, out)
        if out is not None and self.pub_reference.get_subscription_count():
            self._publish_reference(t_ns, out.reference)

    def _following_tick(self, t_ns: int, step_ns: int) -> int:
        """The next tick time. Lock-step: one step after this tick's stamp. Realtime: on the
        tick grid (this tick's due time plus a step), so the stamps' jitter and the sensor
        period do not stretch the MPC's step; a tick a whole step late restarts the grid
        from its own stamp (no burst of catch-up ticks)."""
        due = self._next_tick
        if self.lockstep or due is None or t_ns - due >= step_ns:
            return t_ns + step_ns
        return due + step_ns

    def _solve(self, t_ns: int, estimate, joints, plan):
        """One MPC tick on fresh inputs; None when the plan names an unknown gait."""
        state = RigidBodyState(estimate.p_world, estimate.v_world, estimate.R_world_body,
                               estimate.w_body)
        if self._solved_ns is not None and t_ns - self._solved_ns > 3 * self.step_ns:
            # a gap in the solved ticks (the estimator died and came back, perhaps in a new
            # odom frame; the safe stance the watchdog sent meanwhile is no tick of the
            # reference): the reference restarts from the estimate, never chases the old
            # frame's
            self._reset = False
            self.count('reference_resets')
        if not self._reset:
            self.core.reset(t_ns / cv.NS_PER_S, state)
            self._reset = True
        feet = contact_points_world(estimate.p_world, estimate.R_world_body,
                                    self.kinematics.foot_positions(joints.q_rad),
                                    self.foot_radius_m)
        flip = self._flip_tick(t_ns, state, feet, plan)
        if flip is not None:
            return flip
        contact = plan.at(t_ns).contact if t_ns < plan.t_ns + plan.horizon_ns \
            else plan.stance[-1]
        if self.ground is None:
            self.ground = GroundPlaneEstimator(feet)
        ground = self.ground.update(t_ns / cv.NS_PER_S, feet, contact)
        footholds = self._footholds.get(plan.t_ns)
        if footholds is None:              # the scheduler's footholds did not come
            self.count('no_footholds')
            footholds = feet
        gait = self.core.gait.name
        if self.yield_to is not None:      # realtime, one process: a joint_states sample
            self.yield_to.wait_turn()      # that came meanwhile is answered first
        started = time.perf_counter()
        try:
            out = self.core.update(t_ns / cv.NS_PER_S, LocomotionInputs(
                state, feet, self.command, plan, footholds, ground))
        except ConfigError as err:         # a plan naming an unknown gait
            self.reject('contact_plan', err)
            return None
        if time.perf_counter() - started > self.settings.dt_s:
            self.count('overtime_ticks')   # longer than its own period (wall)
        if self.core.gait.name != gait:    # the plan switched the gait: its preset is in
            self.count('gait_switches')
            self.rates.expect('published.grf', 1.0 / self.core.dt_s)
            self._schedule_show()
        self.last_output = out
        self._solved_ns = t_ns
        self._visual = (t_ns, out, estimate.R_world_body)
        self._count_outcome(out)
        return out

    def _count_outcome(self, out) -> None:
        """ticks, and each tick's outcome: qp_failures, qp_solved or no_qp_ticks."""
        self.count('ticks')
        if out.mpc.failed:
            self.count('qp_failures')
        elif out.mpc.solved:
            self.count('qp_solved')
        else:
            self.count('no_qp_ticks')

    def _flip_tick(self, t_ns: int, state: RigidBodyState, feet: np.ndarray, plan):
        """The flip's MPC tick while the plan names the flip (its output), else None; the
        first gait plan after a flip restarts the gait MPC and the ground plane."""
        running = self.flip_clock.t0_ns is not None
        self.flip_clock.observe(plan)
        if self.flip_clock.t0_ns is None:
            if running:
                self.core.reset(t_ns / cv.NS_PER_S, state)
                self.ground = None
                self.rates.expect('published.grf', 1.0 / self.core.dt_s)
            return None
        if self._flip_mpc is None:
            p = self.params
            reference = FlipReference.load(config_path(p['flip_reference']))
            self._flip_mpc = TrajectoryMpc(
                self.robot, reference, load_weights('flip'),
                flip_mpc_settings(reference, self.robot, p['formulation'], p['solver']),
                Ground(reference.alpha_rad, reference.mu))
        if not running:
            self._flip_mpc.reset(0.0, state)
            self.rates.expect('published.grf', 1.0 / FLIP_MPC_DT_S)
        # contact points: the sphere centre less the radius along the ground's normal
        ground = self._flip_mpc.ground
        centres = feet + [0.0, 0.0, self.foot_radius_m]
        contacts = np.array([c - self.foot_radius_m * ground.normal(c[0]) for c in centres])
        started = time.perf_counter()
        out = self._flip_mpc.update(self.flip_clock.tau(t_ns), state, contacts)
        if time.perf_counter() - started > FLIP_MPC_DT_S:
            self.count('overtime_ticks')
        self.last_output = out
        self.count('flip_ticks')
        self._count_outcome(out)
        return out

    def _publish_status(self, t_ns: int, plan, out) -> None:
        """Per tick, stamped with the tick, about THIS tick: qp_status 0 solved, 1/2 a
        fallback after a failed solve, -1 no QP (no stance foot in the horizon), 'none' on a
        safe stance (no MPC ran: solve_ms 0, iterations 0)."""
        values = {'safe_stance': out is None,
                  'plan_stamp_ns': -1 if plan is None else plan.t_ns,
                  'gait': 'flip' if self.flip_clock.t0_ns is not None else self.core.gait.name,
                  'tick_period_ms': self.step_ns / 1e6}
        if out is None:
            values.update(qp_status='none', solve_ms='0.000', iterations=0)
            level, message = DiagnosticStatus.WARN, 'safe stance'
        else:
            mpc = out.mpc
            values.update(qp_status=mpc.status, solve_ms=f'{mpc.solve_ms:.3f}',
                          iterations=mpc.iterations)
            level = DiagnosticStatus.OK if not mpc.failed else DiagnosticStatus.WARN
            message = 'solved' if mpc.solved else ('no QP: no stance foot in the horizon'
                                                   if not mpc.failed else 'QP fallback')
        status = DiagnosticStatus(level=level, name='mpc_node/tick', message=message)
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        array = DiagnosticArray(status=[status])
        array.header.stamp = cv.to_stamp(t_ns)
        self.pub_status.publish(array)

    def _publish_reference(self, t_ns: int, reference) -> None:
        """The reference state the MPC tracks, at the tick's first horizon step."""
        R = reference.R_world_body[0]
        self.pub_reference.publish(cv.odometry_bytes(
            t_ns, reference.p_world[0], so3.quat_from_matrix(R), reference.v_world[0],
            reference.w_body[0], R_world_body=R))

    def watchdog(self) -> None:
        if not self.lockstep and self._last is not None:
            # A silent estimator: keep publishing the safe stance, stamped on the node clock.
            now = self.get_clock().now().nanoseconds
            if self._estimate_is_stale(self._last[0]) and now >= self._next_tick:
                self.count('safe_stance')
                self.warn_throttled('silent', 'no state estimate: safe stance')
                data = cv.grf_bytes(cv.GrfPlan(now, self.step_ns, self._safe_forces()))
                self._last = (now, data)
                self._next_tick = now + self.step_ns
                self.pub.publish(data)
                self._publish_status(now, None, None)
        if self.lockstep and self._estimates and not all(
                self.producer_present(topic) for topic in ('joint_states', 'contact_plan')):
            self.warn_throttled('wait', 'lock-step: no joint states or plan producer; ticking')
            self.process(force=True)

    def publish_visualization(self) -> None:
        """The last tick's markers and predicted path, only while someone subscribes."""
        if self._visual is None:
            return
        t_ns, out, R_op = self._visual
        if self.pub_markers.get_subscription_count():
            # feet_world: the MPC's lever arms (stance: the contact point, swing: foothold)
            footholds = self._footholds.get(max(self._footholds)) if self._footholds \
                else out.feet_world
            self.pub_markers.publish(tick_markers(
                t_ns, out.feet_world, out.mpc.forces_world, out.contact_plan[0], footholds,
                self.settings.mu))
        if self.pub_path.get_subscription_count() and out.mpc.predicted_states is not None:
            states = out.mpc.predicted_states
            if self.settings.formulation == 'vecR':
                rotations = [so3.project(so3.unvec(x[6:15])) for x in states]
            else:
                rotations = [R_op @ so3.exp(x[6:9]) for x in states]
            self.pub_path.publish(predicted_path(t_ns, self.step_ns, states[:, 0:3],
                                                 np.array(rotations)))

    def diagnostic_values(self) -> dict:
        return {'gait': self.core.gait.name, 'weights': self.weights.name}

    def diagnostic_problems(self) -> list:
        problems = super().diagnostic_problems()
        for key in ('qp_failures', 'safe_stance', 'overtime_ticks'):
            if self.counters.get(key, 0):
                problems.append(f'{self.counters[key]} {key}')
        return problems


def main(args=None) -> int:
    return run(MpcNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
