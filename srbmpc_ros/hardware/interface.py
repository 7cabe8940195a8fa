"""The hardware backend object the node uses: read joint state, write commands, enable,
disable, reset, e-stop, diagnostics. No rclpy.

One control cycle (`cycle(t_s)`, called by a CycleRunner at rate_hz, time on the
interface's clock, s):
    1. the backend drains the buses (latest feedback, EMCY/heartbeat/error-frame events);
    2. the SafetySupervisor decides the robot state and each joint's mode;
    3. the joint command law (core.joint_command) or damping gives the targets:
       CiA 402: tau = clamp(effort + kp (q_des - q) + kd (qd_des - qd), +-tau_max) on the host;
       MIT:     the motor runs kp/kd itself (40 kHz), t_ff = clamp(effort, +-tau_max);
       damping: tau = -kd_damp qd;
    4. the backend sends the cycle's frames.
All joint quantities are joint side in the config's joint order (JOINT_NAMES).
Lock-step (a simulator owning time and the emulated motors): pass the simulator's clock as
`clock`, call `cycle(t)` then `wait_feedback()` each step; frame arrival stamps and cycle
times then share one time base.
"""
import threading
import time
from dataclasses import dataclass
from typing import Callable, Dict, Optional, Sequence, Tuple

import can
import numpy as np

from ..core.joint_command import JointCommand, command_torque, validate_joint_command
from ..errors import ConfigError, HardwareError, MessageError
from . import cia402_backend, mit_backend
from .bus import BusWorker, open_bus
from .bus_load import DEFAULT_MAX_BUS_LOAD, check_bus_load
from .cycle import PeriodRecorder
from .drive_backend import DriveBackend, Feedback, JointTargets
from .joint_config import HardwareConfig
from .safety import JointMode, RobotState, SafetyInputs, SafetyLimits, SafetySupervisor


@dataclass(frozen=True)
class InterfaceSettings:
    """Rates in Hz, times in s, tilt in rad, bus load as a share of the bitrate."""

    rate_hz: float = 500.0
    command_timeout_s: float = 0.1
    damping_hold_s: float = 2.0
    enable_timeout_s: float = 1.0
    max_bus_load: float = DEFAULT_MAX_BUS_LOAD
    max_tilt_rad: float = 0.8
    imu_timeout_s: float = 0.5
    estop_action: str = 'damp'
    reset_timeout_s: float = 0.5

    def __post_init__(self):
        if not 1.0 <= self.rate_hz <= 4000.0:
            raise ConfigError(f'rate_hz must be in [1, 4000] Hz, got {self.rate_hz}')
        if self.estop_action not in ('damp', 'disable'):
            raise ConfigError(f"estop_action must be 'damp' or 'disable', got "
                              f"{self.estop_action!r}")
        for name in ('command_timeout_s', 'damping_hold_s', 'enable_timeout_s', 'max_bus_load',
                     'max_tilt_rad', 'imu_timeout_s', 'reset_timeout_s'):
            if not getattr(self, name) > 0:
                raise ConfigError(f'{name} must be > 0, got {getattr(self, name)}')


@dataclass(frozen=True)
class JointStateSample:
    """Measured joint state at t_s (interface clock, s): rad, rad/s, N m, shape (n,)."""

    t_s: float
    names: Tuple[str, ...]
    q_rad: np.ndarray
    qd_radps: np.ndarray
    tau_nm: np.ndarray


def command_gains(config: HardwareConfig, robot_joints: Optional[dict] = None
                  ) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(kp, kd, tau_max) of the command law, shape (n,), in the config's joint order.

    The robot description's `joints.<name>.command_kp / command_kd / torque_limit_nm` (the
    law's source for every backend, see core.joint_command) win where given; otherwise the
    hardware YAML's values. tau_max never exceeds the hardware's torque_limit_nm.
    """
    robot_joints = robot_joints or {}
    kp, kd, limit = [], [], []
    for joint in config.joints:
        entry = robot_joints.get(joint.name) or {}
        if not isinstance(entry, dict):
            raise ConfigError(f'robot description joints.{joint.name} must be a mapping')
        try:
            kp.append(float(entry.get('command_kp', joint.command_kp)))
            kd.append(float(entry.get('command_kd', joint.command_kd)))
            limit.append(min(float(entry.get('torque_limit_nm', joint.torque_limit_nm)),
                             joint.torque_limit_nm))
        except (TypeError, ValueError) as err:
            raise ConfigError(f'robot description joints.{joint.name}: {err}') from err
    gains = tuple(np.array(v) for v in (kp, kd, limit))
    if not all(np.all(np.isfinite(g)) and np.all(g >= 0) for g in gains):
        raise ConfigError(f'command gains must be finite and >= 0, got {gains}')
    return gains


class HardwareInterface:
    """CAN drives behind one object. `bus_factory(channel) -> can.BusABC` opens a bus.
    `robot_joints`: the robot description's `joints` section (see command_gains).

    Raises ConfigError at construction when the configured layout exceeds max_bus_load at
    rate_hz (message gives the load), HardwareError when a bus cannot be opened. `start()`
    brings the drives up (HardwareError / HardwareTimeout). Thread-safe: the cycle thread
    and the node's callbacks share one lock.
    """

    def __init__(self, config: HardwareConfig, bus_factory: Callable[[str], can.BusABC],
                 settings: InterfaceSettings = InterfaceSettings(),
                 clock: Callable[[], float] = time.monotonic,
                 robot_joints: Optional[dict] = None):
        self.config, self.settings, self._clock = config, settings, clock
        self.bus_loads = check_bus_load(config, settings.rate_hz, settings.max_bus_load)
        self.names = config.joint_names
        self.n = len(self.names)
        joints = config.joints
        self.kp, self.kd, self.torque_limit = command_gains(config, robot_joints)
        self.damping_kd = np.array([j.damping_kd_nms for j in joints])
        self.position_min = np.array([j.position_min_rad for j in joints])
        self.position_max = np.array([j.position_max_rad for j in joints])
        period_s = 1.0 / settings.rate_hz
        if config.protocol == 'cia402':
            backend_class = cia402_backend.Cia402Backend
        else:
            backend_class = mit_backend.MitBackend

        def open_worker(channel: str) -> BusWorker:
            ids = [j.node_id for j in config.joints_on(channel)]
            classify = cia402_backend.classifier(ids) if config.protocol == 'cia402' else \
                mit_backend.classifier(config.master_id, ids)
            return BusWorker(bus_factory(channel), channel, classify, clock)

        self.backend: DriveBackend = backend_class(config, open_worker, period_s)
        self.safety = SafetySupervisor(self.names, SafetyLimits(
            self.position_min, self.position_max,
            np.array([j.velocity_limit_radps for j in joints]), settings.command_timeout_s,
            settings.damping_hold_s, settings.enable_timeout_s, settings.max_tilt_rad,
            settings.estop_action))
        self._lock = threading.RLock()
        self._command: Optional[JointCommand] = None
        self._command_s: Optional[float] = None
        self.commands_accepted = self.commands_rejected = 0
        self.last_rejection = ''
        self._roll_pitch: Optional[Tuple[float, float]] = None
        self._roll_pitch_s = -np.inf
        self._feedback: Optional[Feedback] = None
        self._feedback_s = 0.0
        self._modes: Tuple[JointMode, ...] = (JointMode.OFF,) * self.n
        self._tau_out = np.zeros(self.n)
        self._reset_deadline: Optional[float] = None
        self._reset_settle = 0
        self.reset_result: Optional[Tuple[bool, str]] = None
        self.recorder = PeriodRecorder()
        self.cycles = 0
        self.started = False

    @classmethod
    def open(cls, config: HardwareConfig, interface: str = 'socketcan',
             settings: InterfaceSettings = InterfaceSettings(),
             clock: Callable[[], float] = time.monotonic,
             robot_joints: Optional[dict] = None) -> 'HardwareInterface':
        """Open the config's buses on a python-can interface ('socketcan', 'virtual', ...)."""
        return cls(config, lambda ch: open_bus(interface, ch, config.bitrate), settings, clock,
                   robot_joints)

    # --- lifecycle -------------------------------------------------------------------------
    def start(self) -> 'HardwareInterface':
        """Bring every drive up (blocking; before the cycle thread starts)."""
        with self._lock:
            self.backend.bring_up()
            self.started = True
        return self

    def close(self) -> None:
        """Disable every drive and close the buses."""
        with self._lock:
            self.backend.shutdown()

    def now(self) -> float:
        return self._clock()

    # --- the cycle -------------------------------------------------------------------------
    def cycle(self, t_s: Optional[float] = None) -> None:
        """One control cycle (see the module docstring)."""
        t = self._clock() if t_s is None else t_s
        with self._lock:
            self.recorder.record(t)
            self.cycles += 1
            feedback = self.backend.read(t)
            self._feedback, self._feedback_s = feedback, t
            tilt = self._roll_pitch if t - self._roll_pitch_s <= self.settings.imu_timeout_s \
                else None
            out = self.safety.update(SafetyInputs(t, feedback.q_rad, feedback.qd_radps,
                                                  feedback.faults, feedback.enabled,
                                                  self._command_s, tilt))
            self._modes = out.modes
            self._finish_reset(t)
            targets = self._targets(out.modes, feedback)
            self._tau_out = targets.effort_nm
            self.backend.write(t, out.modes, targets)

    def _targets(self, modes: Sequence[JointMode], fb: Feedback) -> JointTargets:
        command = np.array([m is JointMode.COMMAND for m in modes])
        damp = np.array([m is JointMode.DAMP for m in modes])
        zeros = np.zeros(self.n)
        tau_damp = np.clip(-self.damping_kd * fb.qd_radps, -self.torque_limit, self.torque_limit)
        cmd = self._command
        if cmd is None or not command.any():
            return JointTargets(np.where(damp, 0.0 if self.backend.pd_on_drive else tau_damp,
                                         0.0), zeros, zeros, zeros,
                                np.where(damp, self.damping_kd, 0.0))
        if not self.backend.pd_on_drive:
            tau = command_torque(cmd, fb.q_rad, fb.qd_radps, self.kp, self.kd, self.torque_limit)
            return JointTargets(np.where(command, tau, np.where(damp, tau_damp, 0.0)),
                                zeros, zeros, zeros, zeros)
        effort = np.clip(cmd.effort_nm, -self.torque_limit, self.torque_limit)
        has_q, has_qd = cmd.q_des_rad is not None, cmd.qd_des_radps is not None
        q_des = np.clip(cmd.q_des_rad, self.position_min, self.position_max) if has_q else zeros
        qd_des = cmd.qd_des_radps if has_qd else zeros
        return JointTargets(np.where(command, effort, 0.0), np.where(command, q_des, 0.0),
                            np.where(command, qd_des, 0.0),
                            np.where(command, self.kp if has_q else 0.0, 0.0),
                            np.where(command, self.kd if has_qd else 0.0,
                                     np.where(damp, self.damping_kd, 0.0)))

    # --- inputs ----------------------------------------------------------------------------
    def submit_command(self, names: Sequence[str], position: Sequence[float],
                       velocity: Sequence[float], effort: Sequence[float],
                       t_s: Optional[float] = None) -> Tuple[bool, str]:
        """Validate a joint command (JointState fields) and make it the one in force.

        A rejected command (NaN/inf, unknown or missing joint, wrong length) is counted and
        leaves the last valid command in force (its arrival time too, so the watchdog
        still runs on it). Returns (accepted, reason).
        """
        t = self._clock() if t_s is None else t_s
        try:
            command = validate_joint_command(self.names, names, position, velocity, effort)
        except MessageError as err:
            with self._lock:
                self.commands_rejected += 1
                self.last_rejection = str(err)
            return False, str(err)
        with self._lock:
            self._command, self._command_s = command, t
            self.commands_accepted += 1
        return True, 'accepted'

    def write(self, command: JointCommand, t_s: Optional[float] = None) -> None:
        """Make an already validated command (core.joint_command, joint order) the one in
        force, arriving at t_s (interface clock; default now)."""
        if command.effort_nm.shape != (self.n,):
            raise MessageError(f'command has {command.effort_nm.size} efforts, expected {self.n}')
        with self._lock:
            self._command = command
            self._command_s = self._clock() if t_s is None else t_s
            self.commands_accepted += 1

    def set_orientation(self, roll_rad: float, pitch_rad: float,
                        t_s: Optional[float] = None) -> None:
        """Body roll and pitch (rad) from the IMU, for the tilt limit."""
        with self._lock:
            self._roll_pitch = (float(roll_rad), float(pitch_rad))
            self._roll_pitch_s = self._clock() if t_s is None else t_s

    def set_estop(self, active: bool, t_s: Optional[float] = None) -> None:
        with self._lock:
            self.safety.set_estop(active, self._clock() if t_s is None else t_s)

    # --- requests --------------------------------------------------------------------------
    def enable(self, t_s: Optional[float] = None) -> Tuple[bool, str]:
        """Request operation; drives come up over the next cycles (state ENABLING)."""
        t = self._clock() if t_s is None else t_s
        with self._lock:
            fb = self._feedback
            # fresh within the last few cycles: a cycle right after a stall sees nothing new
            recent = self.backend.missed < max(3, self.config.feedback_loss_cycles // 2)
            if fb is None or not recent.all():
                stale = list(self.names) if fb is None else \
                    [n for n, ok in zip(self.names, recent, strict=True) if not ok]
                return False, f'refusing to enable: no recent feedback from {stale}'
            tilt = self._roll_pitch if t - self._roll_pitch_s <= self.settings.imu_timeout_s \
                else None
            return self.safety.request_enable(t, fb.q_rad, tilt)

    def disable(self, t_s: Optional[float] = None) -> None:
        with self._lock:
            self.safety.request_disable(self._clock() if t_s is None else t_s)

    def reset(self, t_s: Optional[float] = None) -> Tuple[bool, str]:
        """Request a reset of faults and the e-stop latch. Faulted buses are reopened and
        reconfigured now; drive fault resets go out over the next cycles and the outcome
        lands in `reset_result` (the robot is then DISABLED or still FAULT)."""
        t = self._clock() if t_s is None else t_s
        with self._lock:
            if self.safety.estop_input:
                self.reset_result = (False, 'e-stop is still pressed: release it before reset')
                return self.reset_result
            try:
                done = self.backend.recover_buses()
            except HardwareError as err:
                self.reset_result = (False, f'bus recovery failed: {err}')
                return self.reset_result
            self.backend.request_fault_reset()
            self._reset_deadline = t + self.settings.reset_timeout_s
            self._reset_settle = 0
            self.reset_result = None
            return True, 'reset requested' + (f' ({", ".join(done)})' if done else '')

    def _finish_reset(self, t: float) -> None:
        """Succeed as soon as every drive reports healthy after the reset frames went out
        (the drives answer a cycle later); fail, naming what is left, at the deadline."""
        if self._reset_deadline is None:
            return
        self._reset_settle = self._reset_settle + 1 if self.backend.reset_settled() else 0
        healthy = self.backend.healthy()
        if (self._reset_settle >= 2 and all(healthy)) or t >= self._reset_deadline:
            self._reset_deadline = None
            self.reset_result = self.safety.request_reset(t, healthy)

    def wait_feedback(self, timeout_s: float = 0.1) -> bool:
        """Lock-step (e.g. a simulator driving the emulators on sim time): after `cycle(t)`,
        block until every drive's answer to it has arrived, so the next cycle misses
        nothing and the emulated motors have applied this cycle's torques."""
        return self.backend.wait_feedback(timeout_s)

    def wait_reset(self, timeout_s: float = 1.0) -> Tuple[bool, str]:
        """Block (wall clock) until the requested reset has an outcome (cycle thread running)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self._lock:
                if self.reset_result is not None:
                    return self.reset_result
            time.sleep(0.005)
        return False, f'reset did not complete within {timeout_s:g} s'

    def wait_state(self, states: Sequence[RobotState], timeout_s: float = 1.0) -> bool:
        """Block (wall clock) until the robot state is one of `states`."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.state in states:
                return True
            time.sleep(0.005)
        return self.state in states

    # --- outputs ---------------------------------------------------------------------------
    @property
    def state(self) -> RobotState:
        return self.safety.state

    @property
    def modes(self) -> Tuple[JointMode, ...]:
        return self._modes

    def read(self) -> JointStateSample:
        """The latest measured joint state (zeros before the first cycle)."""
        with self._lock:
            fb = self._feedback
            if fb is None:
                zeros = np.zeros(self.n)
                return JointStateSample(0.0, self.names, zeros, zeros.copy(), zeros.copy())
            return JointStateSample(self._feedback_s, self.names, fb.q_rad, fb.qd_radps,
                                    fb.tau_nm)

    def diagnostics(self) -> Dict[str, object]:
        """Robot state, loop statistics, commands, per-bus and per-joint status (a dict)."""
        with self._lock:
            stats = self.recorder.stats()
            buses = {}
            for channel, worker in self.backend.workers.items():
                buses[channel] = {
                    'load': round(self.bus_loads[channel], 4),
                    'fault': self.backend.bus_fault[channel] or '',
                    'rx_frames': worker.rx_frames, 'tx_frames': worker.tx_frames,
                    'tx_queue_full': worker.tx_queue_full, 'tx_errors': worker.tx_errors,
                    'error_frames': worker.error_frames, **self.backend.bus_warnings[channel]}
            joints = {}
            for j, name in enumerate(self.names):
                joints[name] = {'mode': self._modes[j].value,
                                'fault': self.safety.joint_faults[j] or '',
                                'bus': self.config.joints[j].bus,
                                'node_id': self.config.joints[j].node_id,
                                'torque_command_nm': round(float(self._tau_out[j]), 4),
                                **self.backend.joint_diagnostics(j)}
            return {'state': self.state.value, 'reason': self.safety.reason,
                    'estop_latched': self.safety.estop_latched, 'protocol': self.config.protocol,
                    'cycles': self.cycles, 'rate_hz': round(stats.rate_hz, 2),
                    'period_p99_s': round(stats.period_p99_s, 6),
                    'commands_accepted': self.commands_accepted,
                    'commands_rejected': self.commands_rejected,
                    'last_rejection': self.last_rejection,
                    'imu': 'in use' if self._roll_pitch is not None else 'no IMU data',
                    'buses': buses, 'joints': joints}
