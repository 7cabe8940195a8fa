"""hil_plant: the PyBullet robot as the *motors* of the emulated CAN drives (hardware-in-the-loop
rehearsal, issue 5 item 4).

In `bringup` with `backend:=hardware -p hil:=true` this node replaces sim_node. It owns the
PyBulletWorld and publishes imu/data, /clock and ground_truth/odom as sim_node does, but the
joints go through the CAN path: each emulated drive's motor is an ExternalMotor reading the
PyBullet joint (through the hardware config's sign, gear ratio and offset) and reporting the
torque the drive applies, and joint_states come from hardware_interface_node (lockstep mode),
decoded from the drives' CAN frames.

mode lockstep (default): on sim time, one CAN cycle per control period T = 1 / rate_hz of the
hardware node (`physics_dt_s` steps each), at t_k = k T:
    1. hardware node: one cycle at t_k (RPDO/MIT command + SYNC), wait for every drive's
       answer, publish joint_states stamped t_k (the feedback read in this cycle);
    2. publish imu/data and /clock stamped t_k;
    3. step the physics to t_{k+1} with the torques the drives applied at this cycle;
    4. wait until the hardware node has received joint_commands stamped t_k, then k + 1.
As on the drives, feedback is one CAN cycle old when read (sampled at the previous SYNC) and a
command is applied from the cycle after its arrival. A missing drive answer or a command that
does not come within `lockstep_timeout_s` (wall) is counted (`cycle_timeouts`, `timeouts`) and
the cycle goes on; the hardware node's own safety logic handles the command gap.

Before t = 0 the plant runs `preroll_cycles` CAN cycles with the physics frozen (the robot held
at its start pose, at rest) and enables the drives there; the interface clock is sim time +
the preroll duration. Raises HardwareError if the drives are not enabled by then.

mode realtime: the plant is paced by the wall clock at `real_time_factor` and never waits;
the hardware node runs its own realtime cycle thread and the drives their own threads, all
on the plant's time (nodes/hil_realtime.py: time, start-up, sensors). The hardware node gets
`clock=plant.hw_time_s`, `time_scale=plant.time_scale` and `ros_time_ns=plant.ros_time_ns`
(bringup does this); joint_states then come from its publication timer (sim time, so /clock
runs at clock_rate_hz >= its publish_rate_hz), stamped with their sample times.
"""
import dataclasses
import time
from typing import Dict, List, Optional

import numpy as np
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu

from ..core.joint_command import JointCommand
from ..errors import ConfigError, HardwareError
from ..hardware.cycle import DurationRecorder, PeriodRecorder
from ..hardware.emulators import external_motor_for_joint
from ..hardware.motor_models import ExternalMotor
from ..hardware.safety import RobotState
from ..sim.pybullet_world import ImuNoise, PyBulletWorld
from . import conversions as cv
from . import parameters
from .hil_realtime import PlantPacer
from .lockstep import RESEND, TIMEOUT, paused_at, wait_verdict
from .node_base import CLOCK_QOS, StackNode

P = parameters.Param
#: sim_node's rows that mean the same here, plus the plant's own.
_SIM_ROWS = ('robot', 'mode', 'physics_dt_s', 'ground_truth_rate_hz', 'slope_rad', 'friction',
             'start', 'crouch_height_fraction', 'start_roll_rad', 'seed',
             'imu_orientation_noise_deg', 'imu_gyro_noise_radps', 'imu_accel_noise_mps2',
             'imu_orientation_bias_deg',
             'imu_gyro_bias_radps', 'imu_accel_bias_mps2', 'lockstep_timeout_s',
             'startup_timeout_s', 'resend_period_s', 'stop_after_s', 'diagnostics_period_s',
             'real_time_factor', 'imu_rate_hz', 'imu_phase_offset', 'imu_latency_s',
             'sensor_jitter_s', 'sensor_drop_rate')
#: joint_states rate of the hardware node in the realtime rehearsal: sim_node's encoder rate
JOINT_STATE_RATE_HZ = next(r.default for r in parameters.SIM if r.name == 'joint_state_rate_hz')
_CLOCK = dataclasses.replace(
    next(r for r in parameters.SIM if r.name == 'clock_rate_hz'), default=JOINT_STATE_RATE_HZ,
    description="realtime: /clock rate (sim time; the hardware node's joint_states timer "
                'runs on it, so at least its publish_rate_hz)')
TABLE = (*[row for row in parameters.SIM if row.name in _SIM_ROWS], _CLOCK,
         P('preroll_cycles', parameters.INTEGER, 40, 'CAN cycles before t = 0 (physics frozen) '
           'in which the drives are brought to operation enabled', (10, 10000)),
         P('enable_at_cycle', parameters.INTEGER, 5, 'preroll cycle at which ~/enable is '
           'requested (the drives need fresh feedback first)', (2, 1000)),
         P('feedback_timeout_s', parameters.DOUBLE, 1.0, 'wall seconds a CAN cycle waits for '
           "every drive's answer before going on (counted in cycle_timeouts)", (0.001, 60.0)))


def hil_hardware_parameters(rate_hz: float = 1000.0, mode: str = 'lockstep') -> list:
    """The hardware node's parameters in the rehearsal: emulated drives on the in-process
    virtual bus; lockstep: the cycle driven by the plant; realtime: its own cycle thread on
    the plant's time, joint_states at sim_node's encoder rate."""
    from rclpy.parameter import Parameter
    extra = [] if mode == 'lockstep' else [
        Parameter('publish_rate_hz', Parameter.Type.DOUBLE, float(JOINT_STATE_RATE_HZ))]
    return [Parameter('emulate_drives', Parameter.Type.BOOL, True),
            Parameter('interface', Parameter.Type.STRING, 'virtual'),
            Parameter('mode', Parameter.Type.STRING, mode),
            Parameter('rate_hz', Parameter.Type.DOUBLE, float(rate_hz)), *extra]


class HilPlantNode(StackNode):
    """See the module docstring. Build it, build the hardware node with
    `motor_factory=plant.motor_for_joint, clock=plant.hw_time_s` (realtime also
    `time_scale=plant.time_scale, ros_time_ns=plant.ros_time_ns`), then `attach(node)`."""

    TABLE = TABLE

    def __init__(self, **kwargs) -> None:
        super().__init__('hil_plant', **kwargs)
        p = self.params
        noise = ImuNoise(float(np.deg2rad(p['imu_orientation_noise_deg'])),
                         p['imu_gyro_noise_radps'], p['imu_accel_noise_mps2'],
                         tuple(np.deg2rad(p['imu_orientation_bias_deg'])),
                         tuple(p['imu_gyro_bias_radps']), tuple(p['imu_accel_bias_mps2']))
        self.world = PyBulletWorld(p['robot'], dt_s=p['physics_dt_s'], slope_rad=p['slope_rad'],
                                   friction=p['friction'], seed=p['seed'], imu_noise=noise)
        self.world.reset_start(p['start'], p['crouch_height_fraction'], p['start_roll_rad'])
        self.names = list(self.world.joints.names)
        self.dt_ns = cv.seconds_to_ns(p['physics_dt_s'])
        self.truth_steps = max(1, int(round(1.0 / (p['ground_truth_rate_hz']
                                                   * p['physics_dt_s']))))
        self.step_index = 0
        # The drives' view of the joints: written by this thread between cycles only, read
        # and written by the emulator threads while a cycle is in flight.
        self._q = np.zeros(len(self.names))
        self._qd = np.zeros(len(self.names))
        self._tau = np.zeros(len(self.names))
        self.max_speed_radps = np.zeros(len(self.names))   # per joint over the run (truth)
        self._cache_joints()
        self.hw_node = None
        self.steps_per_cycle = 1
        self.preroll_s = 0.0
        self._hw_t_s = 0.0
        self._ready = False
        self._published_ns: Optional[int] = None
        self._answered: set = set()
        self._first_answer = False
        self._last_msgs: List = []
        self._wait_start = self._last_send = time.monotonic()
        self.cycle_wall_s: List[float] = []
        self.pacer: Optional[PlantPacer] = None      # realtime: the plant's thread
        self.counters.update(steps=0, cycles=0, cycle_timeouts=0, resends=0,
                             commands_rejected=0, dropped_samples=0)
        self.pub_imu = self.advertise(Imu, 'imu/data', 'sensor')
        self.pub_truth = self.advertise(Odometry, 'ground_truth/odom')
        self.pub_clock = self.create_publisher(Clock, '/clock', CLOCK_QOS)
        self.add_on_set_parameters_callback(self._on_parameters)
        self.create_timer(0.02, self.watchdog, clock=self.wall_clock)
        self._start_timer = self.create_timer(0.05, self._start, clock=self.wall_clock)

    def _on_parameters(self, changes) -> SetParametersResult:
        """Live rows (stop_after_s, lockstep_timeout_s): take the new value (ROS has already
        enforced the ranges and read-only flags)."""
        for change in changes:
            if change.name in self.params:
                self.params[change.name] = change.value
        return SetParametersResult(successful=True)

    # ---- wiring --------------------------------------------------------------------------
    @property
    def t_ns(self) -> int:
        """Physics time (ns)."""
        return self.step_index * self.dt_ns

    def hw_time_s(self) -> float:
        """The hardware interface's clock: sim time + the preroll (s)."""
        return self.pacer.clock_s if self.pacer is not None else self._hw_t_s

    @property
    def time_scale(self) -> float:
        """Plant seconds per wall second: real_time_factor in realtime (1 in lock-step,
        where the plant's time does not follow the wall clock at all)."""
        return 1.0 if self.lockstep else float(self.params['real_time_factor'])

    def ros_time_ns(self, hw_t_s: float) -> int:
        """Sim time (ns, the stack's ROS time) of an instant of the interface clock;
        negative before physics time 0."""
        if not self._ready:
            return -1
        return cv.seconds_to_ns(hw_t_s - self.preroll_s)

    def motor_for_joint(self, joint) -> ExternalMotor:
        """Motor model of the emulated drive of `joint` (a JointConfig): the PyBullet joint."""
        if joint.name not in self.names:
            raise ConfigError(f'hardware joint {joint.name!r} is not a joint of robot '
                              f'{self.params["robot"]!r} ({self.names})')
        j = self.names.index(joint.name)

        def state():
            return float(self._q[j]), float(self._qd[j])

        def apply(tau_joint_nm: float) -> None:
            self._tau[j] = tau_joint_nm
        return external_motor_for_joint(joint, state, apply)

    def attach(self, hw_node) -> None:
        """Drive `hw_node` (a HardwareInterfaceNode in this plant's mode, on emulated drives)
        from this plant."""
        if getattr(hw_node, 'lockstep', False) != self.lockstep or hw_node.emulated is None:
            raise ConfigError(f'hil_plant ({self.mode}) needs the hardware node in mode '
                              f'{self.mode} on emulated drives')
        rate_hz = float(hw_node.get_parameter('rate_hz').value)
        steps = (1.0 / rate_hz) / self.params['physics_dt_s']
        if abs(steps - round(steps)) > 1e-6 or round(steps) < 1:
            raise ConfigError(f'the CAN period 1/{rate_hz:g} Hz must be a whole number of '
                              f'physics steps of {self.params["physics_dt_s"]:g} s')
        self.steps_per_cycle = int(round(steps))
        self.preroll_s = self.params['preroll_cycles'] * self.steps_per_cycle * \
            self.params['physics_dt_s']
        self.hw_node = hw_node
        if self.lockstep:
            hw_node.command_listener = self.on_command
        else:
            self.pacer = PlantPacer(self)
            # the cycle's periods over the whole run, for can_stats (at 1 kHz, 100 s)
            hw_node.runner.recorder = PeriodRecorder(window=100_000)
            hw_node.runner.step_wall = DurationRecorder(window=100_000)
            hw_node.runner.clock_wait = self.pacer.wait_clock     # wake at the plant's steps

    def close(self) -> None:
        if self.pacer is not None:
            self.pacer.stop()
        self.world.close()

    # ---- start: preroll and enable -------------------------------------------------------
    def _start(self) -> None:
        self._start_timer.cancel()
        if self.hw_node is None:
            raise HardwareError('hil_plant started without a hardware node (attach() it)')
        if self.pacer is not None:
            self.pacer.start()
            return
        hw, p = self.hw_node.hardware, self.params
        period_s = self.steps_per_cycle * p['physics_dt_s']
        for i in range(p['preroll_cycles']):
            self._hw_t_s = i * period_s
            if not self.hw_node.lockstep_cycle(self._hw_t_s, None, p['feedback_timeout_s']):
                self.count('cycle_timeouts')
            if i == p['enable_at_cycle']:
                # the orientation the drives need to enable (imu/data flows from t = 0)
                self.hw_node.on_imu(cv.imu_msg(0, self.world.imu()))
                ok, message = hw.enable(self._hw_t_s)
                if not ok:
                    raise HardwareError(f'hil_plant: the drives refused to enable: {message}')
        if hw.state is not RobotState.ENABLED:
            raise HardwareError(f'hil_plant: drives not enabled after {p["preroll_cycles"]} '
                                f'preroll cycles: {hw.state.value} ({hw.safety.reason})')
        self._tau[:] = 0.0
        self._ready = True
        self.get_logger().info(f'drives enabled ({hw.config.protocol}, '
                               f'{1.0 / period_s:g} Hz); lock-step from t = 0')
        self.advance()

    # ---- lock-step -----------------------------------------------------------------------
    def on_command(self, stamp_ns: int, accepted: bool) -> None:
        """The hardware node received joint_commands stamped stamp_ns."""
        if not accepted:
            self.count('commands_rejected')
        if self._published_ns is not None and stamp_ns >= self._published_ns:
            self._answered.add(stamp_ns)
        self.advance()

    def advance(self) -> None:
        """Run cycles while the command answering the last published step is in."""
        while self._ready and not self._paused():
            if self._published_ns is not None:
                if self._published_ns not in self._answered:
                    return
                self._first_answer = True
            self._exchange()

    def watchdog(self) -> None:
        if not self._ready or self._published_ns is None or self._paused():
            return
        now = time.monotonic()
        waited = now - self._wait_start
        verdict = wait_verdict(self.params, waited, now - self._last_send, self._first_answer)
        if verdict == TIMEOUT:
            self.count('timeouts')
            self.warn_throttled('timeout', f'lock-step: no joint command for t = '
                                f'{self._published_ns / 1e9:.3f} s after {waited:.2f} s; '
                                f'cycling on (the hardware node keeps its last command)')
            self._exchange()
        elif verdict == RESEND:
            self.count('resends')
            self.hw_node.republish_state()
            for publisher, msg in self._last_msgs:
                publisher.publish(msg)
            self._last_send = time.monotonic()

    def _paused(self) -> bool:
        return paused_at(self.params, self.t_ns, self.dt_ns)

    def _exchange(self) -> None:
        """One CAN cycle at the current physics time, the sensors, then the physics."""
        t = self.t_ns
        self._answered = {s for s in self._answered if s > t}
        self._hw_t_s = self.preroll_s + t / cv.NS_PER_S
        wall = time.monotonic()
        if not self.hw_node.lockstep_cycle(self._hw_t_s, cv.to_stamp(t),
                                           self.params['feedback_timeout_s']):
            self.count('cycle_timeouts')
        self.cycle_wall_s.append(time.monotonic() - wall)
        self.count('cycles')
        self._last_msgs = [(self.pub_clock, cv.clock_msg(t)),
                           (self.pub_imu, cv.imu_msg(t, self.world.imu()))]
        for publisher, msg in self._last_msgs:
            publisher.publish(msg)
        if t == 0:
            self.publish_truth()
        self._published_ns = t
        self._wait_start = self._last_send = time.monotonic()
        command = JointCommand(effort_nm=self._tau.copy())
        for _ in range(self.steps_per_cycle):
            self.physics_step(command)

    def physics_step(self, command: JointCommand) -> None:
        """One physics step with `command` (the drives' torques), the ground truth when due,
        and the drives' view of the joints."""
        self.world.step(command)
        self.step_index += 1
        self.counters['steps'] = self.step_index
        if self.step_index % self.truth_steps == 0:
            self.publish_truth()
        self._cache_joints()

    def start_physics(self, hw_t_s: float) -> None:
        """Realtime: physics time 0 is interface time hw_t_s (the drives are enabled)."""
        self.preroll_s = hw_t_s
        self._ready = True
        self.publish_truth()
        self.get_logger().info(f'drives enabled ({self.hw_node.hardware.config.protocol}); '
                               f'realtime at {self.time_scale:g} of the wall clock from t = 0')

    def _cache_joints(self) -> None:
        """The drives' view of the joints, swapped in whole (the emulator threads read it)."""
        js = self.world.joint_state()
        self._q, self._qd = np.array(js.q_rad, dtype=float), np.array(js.qd_radps, dtype=float)
        np.maximum(self.max_speed_radps, np.abs(self._qd), out=self.max_speed_radps)

    def publish_truth(self) -> None:
        truth = self.world.ground_truth()
        self.pub_truth.publish(cv.odometry_msg(self.t_ns, truth.p_world, truth.quat_xyzw,
                                               truth.v_world, truth.w_body))

    # ---- figures -------------------------------------------------------------------------
    def can_stats(self) -> Dict[str, object]:
        """CAN cycle figures of the run: cycles, timeouts, wall time per cycle (ms), missed
        drive answers, frames, the hardware node's state and command counts, how often it
        went DAMPING (command timeouts), the fastest
        joint speed (rad/s, PyBullet's, over the run) and its joint, and the fastest the host
        read from the drives (what its velocity limit judged) and its joint. Realtime
        adds the cycle's periods on the plant's time (ms), its steps' wall durations (ms),
        its overruns, why it died ('' while alive) and the plant's pace
        (PlantPacer.figures)."""
        hw = self.hw_node.hardware
        diag = hw.diagnostics()
        wall_ms = np.asarray(self.cycle_wall_s) * 1e3
        pct = (lambda q: float(np.percentile(wall_ms, q))) if wall_ms.size else \
            (lambda q: float('nan'))
        extra = {}
        if self.pacer is not None:
            stats = self.hw_node.runner.stats()
            extra = {'cycle_rate_hz': stats.rate_hz, 'period_p50_ms': 1e3 * stats.period_p50_s,
                     'period_p99_ms': 1e3 * stats.period_p99_s,
                     'period_max_ms': 1e3 * stats.period_max_s,
                     'cycle_overruns': stats.overruns, 'cycle_fault': hw.cycle_fault or '',
                     **dict(zip(('step_wall_p50_ms', 'step_wall_p99_ms', 'step_wall_max_ms'),
                                (1e3 * v for v in
                                 self.hw_node.runner.step_wall.percentiles(50, 99, 100)))),
                     **self.pacer.figures()}
        return {'protocol': hw.config.protocol, 'rate_hz': 1.0 / hw.backend.period_s,
                'mode': self.mode,
                'cycles': self.counters['cycles'] if self.lockstep else hw.cycles,
                'cycle_timeouts': self.counters['cycle_timeouts'],
                'command_timeouts': self.counters['timeouts'],
                'cycle_wall_p50_ms': pct(50), 'cycle_wall_p99_ms': pct(99),
                'cycle_wall_max_ms': float(wall_ms.max()) if wall_ms.size else float('nan'),
                'missed_feedback_total': int(hw.backend.missed_total.sum()), **extra,
                'rx_frames': sum(b['rx_frames'] for b in diag['buses'].values()),
                'tx_frames': sum(b['tx_frames'] for b in diag['buses'].values()),
                'damping_entries': hw.safety.entries.get(RobotState.DAMPING, 0),
                'max_joint_speed_radps': float(self.max_speed_radps.max()),
                'fastest_joint': self.names[int(np.argmax(self.max_speed_radps))],
                'max_host_speed_radps': float(hw.max_speed_radps.max()),
                'host_fastest_joint': hw.names[int(np.argmax(hw.max_speed_radps))],
                'commands_accepted': diag['commands_accepted'],
                'commands_rejected': diag['commands_rejected'],
                'state': diag['state'], 'reason': diag['reason']}

    def diagnostic_values(self) -> dict:
        values = {'t_s': f'{self.t_ns / 1e9:.3f}'}
        if self.hw_node is not None and self.hw_node.hardware is not None:
            values['hardware_state'] = self.hw_node.hardware.state.value
        return values
