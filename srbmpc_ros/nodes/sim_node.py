"""sim_node: the PyBullet world as a ROS 2 node (thin adapter over sim.pybullet_world).

Publishes joint_states, imu/data, ground_truth/odom (evaluation only), /clock (always);
subscribes joint_commands (applied with the joint command law), grf (lock-step gating only)
and sim/push. Lock-step (default): after publishing the sensors stamped t_k the physics
waits for the joint command stamped t_k and, on MPC ticks, for the GRFs of that tick; then
it steps `publish_period_steps` times. Realtime: paced by the wall clock.
"""
import time

import numpy as np
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from trajectory_msgs.msg import JointTrajectory

from ..core.joint_command import JointCommand
from ..core.leg_kinematics import NUM_JOINTS
from ..sim.pybullet_world import ImuNoise, PyBulletWorld
from . import conversions as cv
from . import parameters
from .lockstep import RESEND, TIMEOUT, paused_at, wait_verdict
from .node_base import CLOCK_QOS, RELIABLE, StackNode, run

_DAMP = JointCommand(effort_nm=np.zeros(NUM_JOINTS), qd_des_radps=np.zeros(NUM_JOINTS))


class SimNode(StackNode):
    TABLE = parameters.SIM

    def __init__(self, **kwargs) -> None:
        super().__init__('sim_node', **kwargs)
        p = self.params
        noise = ImuNoise(float(np.deg2rad(p['imu_orientation_noise_deg'])),
                         p['imu_gyro_noise_radps'], p['imu_accel_noise_mps2'],
                         tuple(np.deg2rad(p['imu_orientation_bias_deg'])),
                         tuple(p['imu_gyro_bias_radps']), tuple(p['imu_accel_bias_mps2']))
        self.world = PyBulletWorld(p['robot'], gui=p['gui'], dt_s=p['physics_dt_s'],
                                   slope_rad=p['slope_rad'], friction=p['friction'],
                                   seed=p['seed'], imu_noise=noise)
        if p['start'] == 'crouch':
            self.world.reset_crouched(p['crouch_height_fraction'])
        self.names = list(self.world.joints.names)
        self.dt_ns = cv.seconds_to_ns(p['physics_dt_s'])
        self.lockstep = p['mode'] == 'lockstep'
        self.step_index = 0
        self.counters.update(steps=0, resends=0, commands=0)
        self._commands = {}           # stamp ns -> JointCommand
        self._grf_stamps = {}         # stamp ns -> MPC step ns
        self._grf_due = 0             # the first MPC tick answers the first sensors
        self._pushes = []             # (stamp ns, force)
        self._last_command = (-1, _DAMP)
        self._published_ns = None
        self._wait_start = time.monotonic()
        self._last_send = time.monotonic()
        self._first_answer = False
        self._wall_start = None

        self.pub_js = self.create_publisher(JointState, 'joint_states', RELIABLE)
        self.pub_imu = self.create_publisher(Imu, 'imu/data', RELIABLE)
        self.pub_truth = self.create_publisher(Odometry, 'ground_truth/odom', RELIABLE)
        self.pub_clock = self.create_publisher(Clock, '/clock', CLOCK_QOS)
        self.create_subscription(JointState, 'joint_commands',
                                 self.guarded('joint_commands', self.on_command), RELIABLE)
        self.create_subscription(JointTrajectory, 'grf', self.guarded('grf', self.on_grf),
                                 RELIABLE)
        self.create_subscription(WrenchStamped, 'sim/push', self.guarded('sim/push', self.on_push),
                                 RELIABLE)
        if self.lockstep:
            self.create_timer(0.02, self.watchdog, clock=self.wall_clock)
            self.create_timer(0.05, self._start, clock=self.wall_clock)
        else:
            self.create_timer(p['physics_dt_s'] * p['publish_period_steps'], self.realtime_tick,
                              clock=self.wall_clock)
        self._started = False

    # ---- time ----------------------------------------------------------------------------
    @property
    def t_ns(self) -> int:
        return self.step_index * self.dt_ns

    def close(self) -> None:
        self.world.close()

    # ---- inputs --------------------------------------------------------------------------
    def on_command(self, msg: JointState) -> None:
        t_ns, command = cv.joint_command_from_msg(msg, self.names)
        self.count('commands')
        if self.lockstep:
            if self._published_ns is not None and t_ns >= self._published_ns:
                self._commands[t_ns] = command
            self.advance()
        else:
            self._last_command = (t_ns, command)

    def on_grf(self, msg: JointTrajectory) -> None:
        plan = cv.grf_from_msg(msg)
        self._grf_stamps[plan.t_ns] = plan.step_ns
        if self.lockstep:
            self.advance()

    def on_push(self, msg: WrenchStamped) -> None:
        force = cv.push_from_msg(msg)
        self._pushes.append((cv.stamp_ns(msg.header.stamp), force))

    # ---- lock-step -----------------------------------------------------------------------
    def _start(self) -> None:
        if not self._started:
            self._started = True
            self.publish_sensors()

    def _grf_ready(self, t_ns: int) -> bool:
        while self._grf_due <= t_ns:
            answers = [s for s in self._grf_stamps if self._grf_due <= s <= t_ns]
            if not answers:
                return False
            stamp = min(answers)
            self._grf_due = stamp + self._grf_stamps[stamp]
        return True

    def advance(self) -> None:
        """Step while the answers for the published sensors are in."""
        while self._published_ns is not None and not self._paused():
            t = self._published_ns
            if t not in self._commands or not self._grf_ready(t):
                return
            self._step_and_publish(self._commands.pop(t))
            self._first_answer = True

    def watchdog(self) -> None:
        if self._published_ns is None or self._paused():
            return
        now = time.monotonic()
        waited = now - self._wait_start
        verdict = wait_verdict(self.params, waited, now - self._last_send, self._first_answer)
        if verdict == TIMEOUT:
            self.count('timeouts')
            self.warn_throttled('timeout', f'lock-step: no command/GRF for t = '
                                f'{self._published_ns / 1e9:.3f} s after {waited:.2f} s; '
                                f'stepping with damping')
            self._grf_due = self._published_ns + 1
            self._step_and_publish(self._commands.pop(self._published_ns, _DAMP))
        elif verdict == RESEND:
            self.count('resends')
            self.publish_sensors(resend=True)

    def _paused(self) -> bool:
        return paused_at(self.params, self.t_ns, self.dt_ns)

    # ---- realtime ------------------------------------------------------------------------
    def realtime_tick(self) -> None:
        now = time.monotonic()
        if self._wall_start is None:
            self._wall_start = now
            self.publish_sensors()
        due = int((now - self._wall_start) * 1e9 / self.dt_ns)
        period = self.params['publish_period_steps']
        behind = due - self.step_index - period
        if behind > 0:   # the stack is slower than real time: let the wall clock slip
            self.count('overruns')
            self._wall_start += behind * self.dt_ns / 1e9
        # One sensor period per tick, so the controller's answer can arrive in between.
        if self.step_index <= due and not self._paused():
            t_cmd, command = self._last_command
            age_s = (self.t_ns - t_cmd) / 1e9
            if t_cmd < 0 or age_s > self.params['command_timeout_s']:
                self.count('command_timeouts')
                command = _DAMP
            self._step_and_publish(command)

    # ---- physics and sensors -------------------------------------------------------------
    def _step_and_publish(self, command: JointCommand) -> None:
        for _ in range(self.params['publish_period_steps']):
            self._apply_pushes()
            self.world.step(command)
            self.step_index += 1
            self.counters['steps'] = self.step_index
            if self.step_index % self.params['ground_truth_period_steps'] == 0:
                self.publish_truth()
        self._commands = {s: c for s, c in self._commands.items() if s > self.t_ns}
        self.publish_sensors()

    def _apply_pushes(self) -> None:
        ready = [(s, f) for s, f in self._pushes if s <= self.t_ns]
        if ready:
            self._pushes = [(s, f) for s, f in self._pushes if s > self.t_ns]
            for _, force in ready:
                self.world.apply_push(force, self.params['push_duration_s'])
                self.count('pushes')

    def publish_sensors(self, resend: bool = False) -> None:
        t = self.t_ns
        self.pub_clock.publish(cv.clock_msg(t))
        js = self.world.joint_state()
        self.pub_js.publish(cv.joint_state_msg(t, self.names, js.q_rad, js.qd_radps, js.tau_nm))
        self.pub_imu.publish(cv.imu_msg(t, self.world.imu()))
        if t == 0 and not resend:
            self.publish_truth()
        self._published_ns = t
        self._last_send = time.monotonic()
        if not resend:
            self._wait_start = self._last_send

    def publish_truth(self) -> None:
        truth = self.world.ground_truth()
        self.pub_truth.publish(cv.odometry_msg(self.t_ns, truth.p_world, truth.quat_xyzw,
                                               truth.v_world, truth.w_body))

    def diagnostic_values(self) -> dict:
        return {'t_s': f'{self.t_ns / 1e9:.3f}', 'mode': self.params['mode']}


def main(args=None) -> int:
    return run(SimNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
