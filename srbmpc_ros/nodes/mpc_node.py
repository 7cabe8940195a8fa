"""mpc_node: the core MPC (core.locomotion.GaitMpc) at its own step and horizon.

Subscribes state_estimate, joint_states (the stance feet from leg kinematics),
contact_plan (the gait it names, read at the MPC's step midpoints) and footholds (the swing
legs' lever arms; core.gait_scheduler), cmd_vel; the ground plane through the feet
(core.ground_plane) gives the friction cones and the height reference; publishes grf (the
forces over the horizon, world frame, stamped with the estimate's stamp; the next tick is
one MPC step later) and diagnostics (status, solve time, iterations, QP failures).
A missing or stale plan or estimate gives a safe stance: m g / 4 upwards on every foot.
"""
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseArray, Twist
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from dataclasses import replace

from ..core.gait import load_gait
from ..core.ground_plane import GroundPlaneEstimator
from ..core.leg_kinematics import LegKinematics, joint_names
from ..core.locomotion import GaitMpc, GaitMpcConfig, LocomotionInputs
from ..core.mpc import MpcSettings
from ..core.reference import Command
from ..core.robot import load_robot
from ..core.srb_dynamics import RigidBodyState
from ..core.weights import load_weights
from ..errors import ConfigError
from . import conversions as cv
from . import parameters
from .lockstep import PeriodicInput
from .node_base import RELIABLE, StackNode, run


class MpcNode(StackNode):
    TABLE = parameters.MPC

    def __init__(self, **kwargs) -> None:
        super().__init__('mpc_node', **kwargs)
        p = self.params
        self.robot = load_robot(p['robot'])
        self.kinematics = LegKinematics.from_robot(self.robot)
        self.foot_radius_m = float(self.robot.description.get('foot_radius_m', 0.0))
        self.names = joint_names()
        self.settings = MpcSettings(horizon=p['horizon'], dt_s=p['dt_s'],
                                    formulation=p['formulation'], solver=p['solver'],
                                    mu=p['mu'],
                                    fz_max_factor=p['fz_max_factor'])
        self.weights = load_weights(p['weights'])
        for key, value in p.items():
            if key.startswith('weights.') and value:
                self.weights = self._with_weight(self.weights, key, value)
        self.core = GaitMpc(self.robot, load_gait('trot'), GaitMpcConfig(
            self.settings, p['horizon'], p['dt_s'], self.weights))
        self.ground = None                # GroundPlaneEstimator, from the first feet
        self._footholds = {}
        self.step_ns = cv.seconds_to_ns(p['dt_s'])
        self.lockstep = p['lockstep']
        self.command = Command(height_m=self._height())
        self._estimates, self._joints = {}, {}
        self.plans = PeriodicInput()
        self._next_tick = None
        self._last = None                # (stamp, grf msg)
        self._blocked_since = None
        self._reset = False
        self.last_output = None
        self.counters.update(ticks=0, qp_failures=0, safe_stance=0)
        self.pub = self.create_publisher(JointTrajectory, 'grf', RELIABLE)
        self.pub_status = self.create_publisher(DiagnosticArray, 'mpc/status', RELIABLE)
        self.create_subscription(Odometry, 'state_estimate',
                                 self.guarded('state_estimate', self.on_estimate), RELIABLE)
        self.create_subscription(JointState, 'joint_states',
                                 self.guarded('joint_states', self.on_joints), RELIABLE)
        self.create_subscription(JointTrajectory, 'contact_plan',
                                 self.guarded('contact_plan', self.on_plan), RELIABLE)
        self.create_subscription(PoseArray, 'footholds',
                                 self.guarded('footholds', self.on_footholds), RELIABLE)
        self.create_subscription(Twist, 'cmd_vel', self.guarded('cmd_vel', self.on_cmd_vel),
                                 RELIABLE)
        self.add_on_set_parameters_callback(self.on_parameters)
        self.create_timer(0.02, self.watchdog, clock=self.wall_clock)

    # ---- parameters ----------------------------------------------------------------------
    def _height(self) -> float:
        return self.params['height_m'] or self.robot.nominal_height_m

    @staticmethod
    def _with_weight(weights, key, value):
        parts = key.split('.')
        if parts == ['weights', 'input']:
            array = np.asarray(value, dtype=float)
            if array.shape != (3,) or np.any(array < 0) or not np.all(np.isfinite(array)):
                raise ConfigError(f'{key} must be 3 finite values >= 0, got {list(value)}')
            return replace(weights, input=array)
        return weights.with_term(parts[2], list(value), terminal=parts[1] == 'terminal')

    def on_parameters(self, changes) -> SetParametersResult:
        weights = self.weights
        for change in changes:
            if change.name.startswith('weights.'):
                try:
                    weights = self._with_weight(weights, change.name, change.value)
                except (ConfigError, TypeError, ValueError) as err:
                    return SetParametersResult(successful=False, reason=str(err))
        for change in changes:
            if change.name in self.params:
                self.params[change.name] = change.value
        if weights is not self.weights:
            self.weights = weights
            self.core.configure(replace(self.core.config, weights=weights))
        self.command = Command(self.command.vx, self.command.vy, self.command.yaw_rate,
                               self._height())
        return SetParametersResult(successful=True)

    # ---- inputs --------------------------------------------------------------------------
    def on_cmd_vel(self, msg: Twist) -> None:
        self.command = cv.command_from_twist(msg, self._height())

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

    def on_joints(self, msg: JointState) -> None:
        state = cv.joint_state_from_msg(msg, self.names)
        if self._last is None or state.t_ns > self._last[0]:
            self._joints[state.t_ns] = state
            self.process()

    def on_estimate(self, msg: Odometry) -> None:
        state = cv.odometry_from_msg(msg)
        if self._last is not None and state.t_ns <= self._last[0]:
            if state.t_ns == self._last[0]:
                self.pub.publish(self._last[1])
            return
        if self._next_tick is None:
            self._next_tick = state.t_ns
        if state.t_ns >= self._next_tick:
            self._estimates[state.t_ns] = state
            self.process()

    # ---- ticks ---------------------------------------------------------------------------
    def process(self, force: bool = False) -> None:
        while self._estimates:
            t = min(self._estimates)
            self.plans.start(t)
            waiting = self.lockstep and (t not in self._joints or not self.plans.ready(t))
            if waiting and not force:
                if self._blocked_since is None:
                    self._blocked_since = time.monotonic()
                return
            if waiting:
                self.count('timeouts')
                self.plans.skip(t)
            force = False
            self._blocked_since = None
            estimate = self._estimates.pop(t)
            joints = self._joints.get(t) or (self._joints[max(self._joints)]
                                             if self._joints else None)
            self._tick(t, estimate, joints)
            self._estimates = {s: v for s, v in self._estimates.items() if s >= self._next_tick}
            self._joints = {s: v for s, v in self._joints.items() if s > t}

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
        plan = self.plans.at(t_ns)
        stale_plan = plan is None or t_ns - plan.t_ns > cv.seconds_to_ns(
            self.params['plan_timeout_s'])
        if not stale_plan and plan.gait != self.core.gait.name:
            try:
                self.core.set_gait(load_gait(plan.gait))
                self.count('gait_switches')
            except ConfigError as err:
                self.reject('contact_plan', err)
                stale_plan = True
        if stale_plan or joints is None or self._estimate_is_stale(t_ns):
            self.count('safe_stance')
            self.warn_throttled('safe', 'stale or missing estimate, contact plan or joint '
                                'states: safe stance')
            forces = self._safe_forces()
        else:
            state = RigidBodyState(estimate.p_world, estimate.v_world, estimate.R_world_body,
                                   estimate.w_body)
            if not self._reset:
                self.core.reset(t_ns / cv.NS_PER_S, state)
                self._reset = True
            feet = estimate.p_world + self.kinematics.foot_positions(joints.q_rad) @ \
                estimate.R_world_body.T - [0.0, 0.0, self.foot_radius_m]
            contact = plan.at(t_ns).contact if t_ns < plan.t_ns + plan.horizon_ns \
                else plan.stance[-1]
            if self.ground is None:
                self.ground = GroundPlaneEstimator(feet)
            ground = self.ground.update(t_ns / cv.NS_PER_S, feet, contact)
            footholds = self._footholds.get(plan.t_ns)
            if footholds is None:         # the scheduler's footholds did not come: the feet
                self.count('no_footholds')
                footholds = feet
            out = self.core.update(t_ns / cv.NS_PER_S, LocomotionInputs(
                state, feet, self.command, plan, footholds, ground))
            self.last_output = out
            self.count('ticks')
            if out.mpc.failed:
                self.count('qp_failures')
            elif not out.mpc.solved:
                self.count('no_qp_ticks')
            predicted = out.mpc.predicted_forces
            if predicted is not None and np.all(np.isfinite(predicted)):
                forces = np.asarray(predicted, float).reshape(-1, 4, 3).copy()
                forces[0] = out.mpc.forces_world
            else:
                forces = np.repeat(out.mpc.forces_world[None], self.settings.horizon, axis=0)
        msg = cv.grf_msg(cv.GrfPlan(t_ns, self.step_ns, forces))
        self._last = (t_ns, msg)
        self._next_tick = t_ns + self.step_ns
        self.pub.publish(msg)
        self._publish_status(t_ns, plan, safe=stale_plan or joints is None)

    def _publish_status(self, t_ns: int, plan, safe: bool) -> None:
        """Per tick, stamped with the tick: QP status, solve time, iterations, the plan used."""
        out = self.last_output
        values = {'safe_stance': safe, 'plan_stamp_ns': None if plan is None else plan.t_ns,
                  'gait': self.core.gait.name}
        if out is not None and not safe:
            values.update(status=out.mpc.status, solve_ms=f'{out.mpc.solve_ms:.3f}',
                          iterations=out.mpc.iterations)
        level = DiagnosticStatus.OK if not safe and values.get('status') == 0 else \
            DiagnosticStatus.WARN
        status = DiagnosticStatus(level=level, name='mpc_node/tick',
                                  message='safe stance' if safe else 'solved'
                                  if level == DiagnosticStatus.OK else 'QP fallback')
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        array = DiagnosticArray(status=[status])
        array.header.stamp = cv.to_stamp(t_ns)
        self.pub_status.publish(array)

    def watchdog(self) -> None:
        if not self.lockstep and self._last is not None:
            # A silent estimator: keep publishing the safe stance, stamped on the node clock.
            now = self.get_clock().now().nanoseconds
            if self._estimate_is_stale(self._last[0]) and now >= self._next_tick:
                self.count('safe_stance')
                self.warn_throttled('silent', 'no state estimate: safe stance')
                msg = cv.grf_msg(cv.GrfPlan(now, self.step_ns, self._safe_forces()))
                self._last = (now, msg)
                self._next_tick = now + self.step_ns
                self.pub.publish(msg)
        if self._blocked_since is not None and \
                time.monotonic() - self._blocked_since > self.params['input_wait_s']:
            self.warn_throttled('wait', 'lock-step: plan or joint states missing; ticking')
            self.process(force=True)

    def diagnostic_values(self) -> dict:
        out = self.last_output
        if out is None:
            return {}
        return {'status': out.mpc.status, 'solve_ms': f'{out.mpc.solve_ms:.3f}',
                'iterations': out.mpc.iterations, 'gait': self.core.gait.name}


def main(args=None) -> int:
    return run(MpcNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
