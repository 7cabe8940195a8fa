"""sim_node: the PyBullet world as a ROS 2 node (thin adapter over sim.pybullet_world).

Publishes joint_states and imu/data (each at its own rate), ground_truth/odom and
ground_truth/foot_forces (evaluation only), /clock; subscribes joint_commands (applied with
the joint command law at every physics step, e.g. 1 kHz), grf (lock-step gating only) and
sim/push.

mode lockstep (default): ideal synchronous sensors. After publishing the sensors stamped t_k
the physics waits for the joint command stamped t_k and, on MPC ticks, for the GRFs of that
tick; then it steps to the next sample. Deterministic whatever the machine's speed.
mode realtime: what a robot and its IMU driver look like. A thread paces the physics by the
wall clock (sim time = real_time_factor x wall time; it never waits for anyone); each sensor
samples on its own schedule (sim.sensor_model: rate, phase offset, jitter, latency, drops)
and publishes best effort (sensor-data QoS); the newest command in force is applied, and
joint damping when it is older than command_timeout_s.
"""
import sys
import threading
import time

import numpy as np
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from trajectory_msgs.msg import JointTrajectory

from ..core.flip_reference import FlipReference
from ..core.joint_command import JointCommand
from ..core.leg_kinematics import NUM_JOINTS
from ..errors import ConfigError
from ..resources import config_path
from ..sim.flip_world import reset_for_flip
from ..sim.pybullet_world import ImuNoise, PyBulletWorld
from ..sim.sensor_model import SensorStream, StreamSettings
from . import conversions as cv
from . import parameters
from .lockstep import RESEND, TIMEOUT, PeriodicInput, paused_at, wait_verdict
from .loop_stats import LoopStats
from .node_base import CLOCK_QOS, StackNode, run

_DAMP = JointCommand(np.zeros(NUM_JOINTS), None, np.zeros(NUM_JOINTS))


def steps_per_sample(physics_dt_s: float, rate_hz: float, label: str) -> int:
    """Physics steps per sample; the rate must divide the physics rate (ConfigError)."""
    steps = 1.0 / (rate_hz * physics_dt_s)
    if steps < 1.0 - 1e-9 or abs(steps - round(steps)) > 1e-6:
        raise ConfigError(f'sim_node: {label} {rate_hz:g} Hz must divide the physics rate '
                          f'{1.0 / physics_dt_s:g} Hz')
    return int(round(steps))


class SimNode(StackNode):
    TABLE = parameters.SIM

    def __init__(self, **kwargs) -> None:
        super().__init__('sim_node', **kwargs)
        p = self.params
        noise = ImuNoise(float(np.deg2rad(p['imu_orientation_noise_deg'])),
                         p['imu_gyro_noise_radps'], p['imu_accel_noise_mps2'],
                         tuple(np.deg2rad(p['imu_orientation_bias_deg'])),
                         tuple(p['imu_gyro_bias_radps']), tuple(p['imu_accel_bias_mps2']))
        dt = p['physics_dt_s']
        self.js_steps = steps_per_sample(dt, p['joint_state_rate_hz'], 'joint_state_rate_hz')
        self.imu_steps = steps_per_sample(dt, p['imu_rate_hz'], 'imu_rate_hz')
        self.truth_steps = max(1, int(round(1.0 / (p['ground_truth_rate_hz'] * dt))))
        if self.lockstep and self.js_steps % self.imu_steps:
            raise ConfigError('sim_node: in lock-step every joint_states sample needs an IMU '
                              'sample at its stamp: imu_rate_hz must be a multiple of '
                              'joint_state_rate_hz')
        self.world = PyBulletWorld(p['robot'], gui=p['gui'], dt_s=dt, slope_rad=p['slope_rad'],
                                   friction=p['friction'], seed=p['seed'], imu_noise=noise)
        if p['start'] == 'flip':
            reset_for_flip(self.world, FlipReference.load(config_path(p['flip_reference'])),
                           p['friction'])
        else:
            self.world.reset_start(p['start'], p['crouch_height_fraction'], p['start_roll_rad'])
        self.names = list(self.world.joints.names)
        self.codec = cv.JointCodec(self.names)
        self.dt_ns = cv.seconds_to_ns(dt)
        self.clock_period_ns = cv.seconds_to_ns(1.0 / p['clock_rate_hz'])
        self.step_index = 0
        self.loop = LoopStats()
        self.counters.update(steps=0, resends=0, commands=0, command_timeouts=0, overruns=0,
                             dropped_samples=0)
        self._commands = {}           # lock-step: stamp ns -> JointCommand
        #: lock-step: the GRF stamps (and MPC steps); the first MPC tick answers the first
        #: sensors
        self.grfs = PeriodicInput()
        self._pushes = []             # (stamp ns, force)
        self._latest = (-1, _DAMP)    # realtime: (stamp ns, command) in force
        self._published_ns = None
        self._next_clock_ns = 0
        self._wait_start = time.monotonic()
        self._last_send = time.monotonic()
        self._first_answer = False
        self._started = False

        self.pub_js = self.advertise(JointState, 'joint_states', 'sensor')
        self.pub_imu = self.advertise(Imu, 'imu/data', 'sensor')
        self.pub_truth = self.advertise(Odometry, 'ground_truth/odom')
        self.pub_forces = self.advertise(JointTrajectory, 'ground_truth/foot_forces')
        self.pub_clock = self.create_publisher(Clock, '/clock', CLOCK_QOS)
        self.subscribe(JointState, 'joint_commands', self.on_command)
        self.subscribe(JointTrajectory, 'grf', self.on_grf)
        self.subscribe(WrenchStamped, 'sim/push', self.on_push, raw=False)
        self._thread = None
        #: realtime, one process: the LoopPriority told of each joint_states sample and of
        #: the command that answers it (bringup)
        self.loop_priority = None
        self._stop = threading.Event()
        if self.lockstep:
            self.create_timer(0.02, self.watchdog, clock=self.wall_clock)
            self.create_timer(0.05, self._start, clock=self.wall_clock)
        else:
            # the GIL hands over every 5 ms by default: too coarse for a 2 ms loop
            sys.setswitchinterval(min(sys.getswitchinterval(), 2e-4))
            self._streams = self._make_streams()
            self._thread = threading.Thread(target=self._realtime_loop, name='sim_realtime',
                                            daemon=True)
            self._thread.start()

    # ---- time ----------------------------------------------------------------------------
    @property
    def t_ns(self) -> int:
        return self.step_index * self.dt_ns

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        self.world.close()

    # ---- inputs --------------------------------------------------------------------------
    def on_command(self, data: bytes) -> None:
        t_ns, command = self.codec.command_from_bytes(data)
        self.count('commands')
        self.loop.answered(t_ns, time.monotonic())
        if self.loop_priority is not None:     # the loop closed: the others may go on
            self.loop_priority.answered(t_ns)
        if self.lockstep:
            if self._published_ns is not None and t_ns >= self._published_ns:
                self._commands[t_ns] = command
            self.advance()
        elif t_ns >= self._latest[0]:
            self._latest = (t_ns, command)

    def on_grf(self, data: bytes) -> None:
        if not self.lockstep:
            return
        plan = cv.grf_from_bytes(data)
        self.grfs.add(plan.t_ns, plan.step_ns, None)
        self.advance()

    def on_push(self, msg: WrenchStamped) -> None:
        force = cv.push_from_msg(msg)
        self._pushes.append((cv.stamp_ns(msg.header.stamp), force))

    # ---- lock-step -----------------------------------------------------------------------
    def _start(self) -> None:
        if not self._started:
            self._started = True
            self._publish_clock(force=True)
            self.publish_truth()
            self.publish_sensors()

    def advance(self) -> None:
        """Step while the answers for the published sensors are in."""
        while self._published_ns is not None and not self._paused():
            t = self._published_ns
            self.grfs.start(t)              # (again, after a timeout gave up on one)
            if t not in self._commands or not self.grfs.ready(t):
                return
            self._step_lockstep(self._commands.pop(t))
            self._first_answer = True

    def watchdog(self) -> None:
        if self._published_ns is None:
            return
        if self._paused():      # a pause is no wait for an answer: it starts on release
            self._wait_start = time.monotonic()
            return
        self.advance()          # answers that came during a pause
        now = time.monotonic()
        waited = now - self._wait_start
        verdict = wait_verdict(self.params, waited, now - self._last_send, self._first_answer)
        if verdict == TIMEOUT:
            self.count('timeouts')
            self.warn_throttled('timeout', f'lock-step: no command/GRF for t = '
                                f'{self._published_ns / 1e9:.3f} s after {waited:.2f} s; '
                                f'stepping with damping')
            self.grfs.skip(self._published_ns)
            self._step_lockstep(self._commands.pop(self._published_ns, _DAMP))
        elif verdict == RESEND:
            self.count('resends')
            self.publish_sensors(resend=True)

    def _paused(self) -> bool:
        return paused_at(self.params, self.t_ns, self.dt_ns)

    def _step_lockstep(self, command: JointCommand) -> None:
        """The physics steps up to the next joint_states sample, with the IMU samples and
        ground truth that fall on the way; then the sensors at the new time."""
        for _ in range(self.js_steps):
            self._physics_step(command)
            if self.step_index % self.imu_steps == 0 and self.step_index % self.js_steps:
                self.pub_imu.publish(cv.imu_bytes(self.t_ns, self.world.imu()))
        self._commands = {s: c for s, c in self._commands.items() if s > self.t_ns}
        self.publish_sensors()

    def publish_sensors(self, resend: bool = False) -> None:
        """joint_states and imu/data at the current time (lock-step: the step's sensors)."""
        t = self.t_ns
        self._publish_clock()
        js = self.world.joint_state()
        self.pub_imu.publish(cv.imu_bytes(t, self.world.imu()))
        if not resend:      # before publishing: an answer may arrive before publish returns
            self.loop.published(t, time.monotonic())
        self.pub_js.publish(self.codec.state_bytes(t, js.q_rad, js.qd_radps, js.tau_nm))
        self._published_ns = t
        self._last_send = time.monotonic()
        if not resend:
            self._wait_start = self._last_send

    # ---- physics (both modes) ------------------------------------------------------------
    def _physics_step(self, command: JointCommand) -> None:
        self._apply_pushes()
        self.world.step(command)
        self.step_index += 1
        self.counters['steps'] = self.step_index
        if self.step_index % self.truth_steps == 0:
            self.publish_truth()

    def _apply_pushes(self) -> None:
        ready = [(s, f) for s, f in self._pushes if s <= self.t_ns]
        if ready:
            self._pushes = [(s, f) for s, f in self._pushes if s > self.t_ns]
            for _, force in ready:
                self.world.apply_push(force, self.params['push_duration_s'])
                self.count('pushes')

    def _publish_clock(self, force: bool = False) -> None:
        if force or self.t_ns >= self._next_clock_ns:
            self.pub_clock.publish(cv.clock_bytes(self.t_ns))
            self._next_clock_ns = (self.t_ns // self.clock_period_ns + 1) * self.clock_period_ns

    def publish_truth(self) -> None:
        truth = self.world.ground_truth()
        self.pub_truth.publish(cv.odometry_bytes(self.t_ns, truth.p_world, truth.quat_xyzw,
                                                 truth.v_world, truth.w_body,
                                                 R_world_body=truth.R_world_body))
        if self.pub_forces.get_subscription_count():     # evaluation only: when wanted
            self.pub_forces.publish(cv.foot_forces_bytes(
                self.t_ns, self.world.foot_contacts().force_world_n))

    # ---- realtime ------------------------------------------------------------------------
    def _make_streams(self):
        p = self.params
        seed = p['seed']
        jitter, drops = p['sensor_jitter_s'], p['sensor_drop_rate']
        joint = StreamSettings(p['joint_state_rate_hz'], 0.0, jitter, p['joint_state_latency_s'],
                               drops)
        imu_period = 1.0 / p['imu_rate_hz']
        imu = StreamSettings(p['imu_rate_hz'], p['imu_phase_offset'] * imu_period, jitter,
                             p['imu_latency_s'], drops)
        return {'joint_states': SensorStream(joint, seed + 1), 'imu': SensorStream(imu, seed + 2)}

    def _command_in_force(self) -> JointCommand:
        stamp, command = self._latest
        if stamp < 0 or (self.t_ns - stamp) / cv.NS_PER_S > self.params['command_timeout_s']:
            self.counters['command_timeouts'] += 1
            return _DAMP
        return command

    def _sample(self, name: str, stream: SensorStream, outbox: list) -> None:
        """Take every sample of `stream` due by now: read the sensor, queue the message."""
        while stream.peek().stamp_ns <= self.t_ns:
            sample = stream.next()
            if sample.dropped:
                self.counters['dropped_samples'] += 1
                continue
            if name == 'joint_states':
                js = self.world.joint_state()
                data = self.codec.state_bytes(sample.stamp_ns, js.q_rad, js.qd_radps,
                                              js.tau_nm)
            else:
                data = cv.imu_bytes(sample.stamp_ns, self.world.imu())
            outbox.append((sample.publish_ns, name, sample.stamp_ns, data))

    def _realtime_loop(self) -> None:
        """Physics paced by the wall clock; sensors on their schedules; never waits."""
        factor = self.params['real_time_factor']
        outbox = []
        wall0 = time.monotonic()
        sim0_ns = self.t_ns
        self._publish_clock(force=True)
        self.publish_truth()
        max_catch_up = max(1, int(0.02 / self.params['physics_dt_s']))

        def sim_now_ns() -> int:            # the sim time the wall clock says it is
            return sim0_ns + int((time.monotonic() - wall0) * factor * cv.NS_PER_S)

        while not self._stop.is_set():
            now = time.monotonic()
            if self._paused():
                wall0, sim0_ns = now, self.t_ns
                time.sleep(0.005)
                continue
            target_ns = sim_now_ns()
            steps = 0
            while self.t_ns + self.dt_ns <= target_ns and not self._paused():
                if steps >= max_catch_up:
                    # this machine cannot step this fast: let the clock slip, and say so
                    self.counters['overruns'] += 1
                    wall0, sim0_ns = now, self.t_ns
                    break
                self._physics_step(self._command_in_force())
                for name, stream in self._streams.items():
                    self._sample(name, stream, outbox)
                steps += 1
            # messages go out at their publication time (between physics steps too)
            self._flush(outbox, min(sim_now_ns(), self.t_ns + self.dt_ns))
            self._publish_clock()
            next_ns = min([self.t_ns + self.dt_ns] + [item[0] for item in outbox])
            wait_s = (next_ns - sim_now_ns()) / (factor * cv.NS_PER_S)
            if wait_s > 0.0:
                time.sleep(min(wait_s, 0.01))

    def _flush(self, outbox: list, now_ns: int) -> None:
        """Publish the queued sensor messages whose publication time (sim ns) has come."""
        if not outbox:
            return
        outbox.sort(key=lambda item: item[0])
        while outbox and outbox[0][0] <= now_ns:
            _, name, stamp_ns, data = outbox.pop(0)
            if name == 'joint_states':
                if self.loop_priority is not None:
                    self.loop_priority.sample_out(stamp_ns)
                # before publishing: the answer may come before publish() returns (in one
                # process the readers' callbacks run while this thread waits for the GIL)
                self.loop.published(stamp_ns, time.monotonic())
                self.pub_js.publish(data)
            else:
                self.pub_imu.publish(data)

    def diagnostic_values(self) -> dict:
        values = {'t_s': f'{self.t_ns / 1e9:.3f}', 'mode': self.mode}
        values.update({k: (f'{v:.3f}' if isinstance(v, float) else v)
                       for k, v in self.loop.summary().items()})
        return values


def main(args=None) -> int:
    return run(SimNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
