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

Fail-closed inputs: the IMU orientation (`set_orientation`, from a message validated by the
caller, e.g. nodes.conversions.imu_from_msg; invalid ones reported with `reject_orientation`
and counted) is needed to enable, and while powered an orientation older than imu_timeout_s
is a tilt fault. A dead control cycle (`cycle_died`, from the CycleRunner's watchdog) latches
FAULT at once without waiting for the cycle's lock; the drives, no longer hearing the host,
reach their safe state by their own timeout (HardwareConfig.drive_timeout_s <= 20 ms).
"""
import contextlib
import threading
import time
from dataclasses import dataclass
from typing import Callable, Dict, Optional, Sequence, Tuple

import can
import numpy as np

from ..core.joint_command import JointCommand, command_torque, validate_joint_command
from ..errors import HardwareError, MessageError
from . import cia402_backend, mit_backend
from .bus import BusWorker, open_bus
from .bus_load import check_bus_load
from .cycle import PeriodRecorder
from .drive_backend import DriveBackend, Feedback, JointTargets
from .joint_config import HardwareConfig
from .orientation import OrientationInput
from .safety import JointMode, RobotState, SafetyInputs, SafetyLimits, SafetySupervisor
from .settings import InterfaceSettings, check_drive_timeout, command_gains

__all__ = ['HardwareInterface', 'InterfaceSettings', 'JointStateSample', 'command_gains']

#: wall seconds a caller outside the cycle waits for the cycle's lock before answering
#: without it (the cycle may be stalled holding it)
LOCK_WAIT_S = 0.1


@dataclass(frozen=True)
class JointStateSample:
    """Measured joint state sampled at t_s (interface clock, s: when the drives sampled it,
    the time of the SYNC / command they answered): rad, rad/s, N m, shape (n,). `cycle`
    counts the control cycles up to the one that read it (0: none yet)."""

    t_s: float
    names: Tuple[str, ...]
    q_rad: np.ndarray
    qd_radps: np.ndarray
    tau_nm: np.ndarray
    cycle: int = 0


class HardwareInterface:
    """CAN drives behind one object. `bus_factory(channel) -> can.BusABC` opens a bus.
    `robot_joints`: the robot description's `joints` section (see command_gains).

    Raises ConfigError at construction when the configured layout exceeds max_bus_load at
    rate_hz (message gives the load) or when rate_hz cannot keep the drives alive within
    their own timeout, HardwareError when a bus cannot be opened. `start()` brings the
    drives up (HardwareError / HardwareTimeout). Thread-safe: the cycle holds one lock;
    inputs (commands, orientation) go through a second, short one, and `read()` takes
    none, so a cycle stalled holding its lock does not block them.
    """

    def __init__(self, config: HardwareConfig, bus_factory: Callable[[str], can.BusABC],
                 settings: InterfaceSettings = InterfaceSettings(),
                 clock: Callable[[], float] = time.monotonic,
                 robot_joints: Optional[dict] = None):
        self.config, self.settings, self._clock = config, settings, clock
        self.bus_loads = check_bus_load(config, settings.rate_hz, settings.max_bus_load)
        check_drive_timeout(config, settings.rate_hz)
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
        self._inputs = threading.Lock()
        self._command: Optional[JointCommand] = None
        self._command_s: Optional[float] = None
        self.commands_accepted = self.commands_rejected = 0
        self.last_rejection = ''
        self.orientation = OrientationInput(settings.imu_timeout_s)
        self._feedback: Optional[Feedback] = None
        self._sample = JointStateSample(0.0, self.names, np.zeros(self.n), np.zeros(self.n),
                                        np.zeros(self.n))
        #: why the control cycle is dead (set by cycle_died), None while it lives
        self.cycle_fault: Optional[str] = None
        self._modes: Tuple[JointMode, ...] = (JointMode.OFF,) * self.n
        self._tau_out = np.zeros(self.n)
        self._reset_deadline: Optional[float] = None
        self._reset_settle = 0
        self.reset_result: Optional[Tuple[bool, str]] = None
        self.recorder = PeriodRecorder()
        self.cycles = 0
        self.last_cycle_s: Optional[float] = None     # the time of the last cycle (clock)
        #: per joint, the largest |velocity| (rad/s) the cycles read (what the limit judges)
        self.max_speed_radps = np.zeros(self.n)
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
        """Disable every drive and close the buses (after waiting up to 1 s for the cycle's
        lock: a cycle stalled holding it does not keep the buses open)."""
        locked = self._lock.acquire(timeout=1.0)
        try:
            self.backend.shutdown()
        finally:
            if locked:
                self._lock.release()

    def now(self) -> float:
        return self._clock()

    # --- the cycle -------------------------------------------------------------------------
    def cycle(self, t_s: Optional[float] = None) -> None:
        """One control cycle (see the module docstring). Does nothing once the cycle was
        declared dead (a stalled cycle that resumes must not drive the robot again).
        t_s None: the clock is read once the cycle holds its lock, just before it reads and
        writes the drives (so the SYNC's time is the time it goes out, and a simulator
        advancing in `between_cycles` never moves on between the two)."""
        with self._lock:
            t = self._clock() if t_s is None else t_s
            if self.cycle_fault:
                return
            self.recorder.record(t)
            self.last_cycle_s = t
            self.cycles += 1
            feedback = self.backend.read(t)
            self._feedback = feedback
            np.maximum(self.max_speed_radps, np.abs(feedback.qd_radps),
                       out=self.max_speed_radps)
            self._sample = JointStateSample(feedback.sample_t_s, self.names, feedback.q_rad,
                                            feedback.qd_radps, feedback.tau_nm, self.cycles)
            with self._inputs:
                command, command_s = self._command, self._command_s
            tilt, imu_status = self.orientation.status(t)
            out = self.safety.update(SafetyInputs(t, feedback.q_rad, feedback.qd_radps,
                                                  feedback.faults, feedback.enabled,
                                                  command_s, tilt, imu_status))
            self._modes = out.modes
            self._finish_reset(t)
            targets = self._targets(out.modes, feedback, command)
            self._tau_out = targets.effort_nm
            if not self.cycle_fault:
                self.backend.write(t, out.modes, targets)

    @contextlib.contextmanager
    def between_cycles(self):
        """A context in which no control cycle runs (it holds the cycle's lock). A simulator
        that is the drives' motors (the realtime hardware-in-the-loop plant) advances its
        time and joint state there: a SYNC that went out at one reading of its clock is then
        answered with the joint state of that time, as a drive samples at the SYNC."""
        with self._lock:
            yield

    def cycle_died(self, reason: str) -> None:
        """The control cycle is dead (the CycleRunner's watchdog: an exception, or a stall).
        Latches FAULT now: `state` reads fault at once, and the supervisor enters FAULT too
        if the cycle's lock frees within LOCK_WAIT_S (a stalled cycle may hold it). Nothing
        is sent to the drives any more: their own timeouts take them to their safe state.
        Only a restart clears it."""
        self.cycle_fault = reason
        if self._lock.acquire(timeout=LOCK_WAIT_S):
            try:
                self.safety.external_fault(self._clock(), f'control cycle dead: {reason}')
            finally:
                self._lock.release()

    def _targets(self, modes: Sequence[JointMode], fb: Feedback,
                 cmd: Optional[JointCommand]) -> JointTargets:
        """CiA 402: the law on the host (command gains, else the description gains). MIT: the
        motor runs it with the command's gains when it has them, else the description's
        (the backend clamps them to the joint's mit_ranges)."""
        command = np.array([m is JointMode.COMMAND for m in modes])
        damp = np.array([m is JointMode.DAMP for m in modes])
        zeros = np.zeros(self.n)
        tau_damp = np.clip(-self.damping_kd * fb.qd_radps, -self.torque_limit, self.torque_limit)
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
        kp, kd = (self.kp, self.kd) if cmd.kp is None else (cmd.kp, cmd.kd)
        return JointTargets(np.where(command, effort, 0.0), np.where(command, q_des, 0.0),
                            np.where(command, qd_des, 0.0),
                            np.where(command, kp if has_q else 0.0, 0.0),
                            np.where(command, kd if has_qd else 0.0,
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
            with self._inputs:
                self.commands_rejected += 1
                self.last_rejection = str(err)
            return False, str(err)
        with self._inputs:
            self._command, self._command_s = command, t
            self.commands_accepted += 1
        return True, 'accepted'

    def set_orientation(self, roll_rad: float, pitch_rad: float,
                        t_s: Optional[float] = None) -> None:
        """Body roll and pitch (rad) from a validated IMU orientation, arriving at t_s
        (interface clock; default now), for the tilt limit (see orientation.py). Raises
        MessageError (and counts the rejection) for a non-finite angle."""
        self.orientation.accept(roll_rad, pitch_rad, self._clock() if t_s is None else t_s)

    def reject_orientation(self, reason: str) -> None:
        """An IMU message was invalid (e.g. a NaN or all-zero quaternion): counted; it does
        not refresh the orientation, and until a valid one arrives enabling is refused."""
        self.orientation.reject(reason)

    def set_estop(self, active: bool, t_s: Optional[float] = None) -> None:
        with self._lock:
            self.safety.set_estop(active, self._clock() if t_s is None else t_s)

    # --- requests --------------------------------------------------------------------------
    def enable(self, t_s: Optional[float] = None) -> Tuple[bool, str]:
        """Request operation; drives come up over the next cycles (state ENABLING). Refused
        (with the reason) without recent feedback from every drive, without a valid IMU
        orientation received within imu_timeout_s (or when the newest IMU message was
        invalid), outside the limits, or once the control cycle is dead."""
        t = self._clock() if t_s is None else t_s
        if self.cycle_fault:
            return False, f'refusing to enable: the control cycle is dead ({self.cycle_fault})'
        with self._lock:
            fb = self._feedback
            # fresh within the last few cycles: a cycle right after a stall sees nothing new
            recent = self.backend.missed < max(3, self.config.feedback_loss_cycles // 2)
            if fb is None or not recent.all():
                stale = list(self.names) if fb is None else \
                    [n for n, ok in zip(self.names, recent, strict=True) if not ok]
                return False, f'refusing to enable: no recent feedback from {stale}'
            tilt, imu_status = self.orientation.for_enable(t)
            return self.safety.request_enable(t, fb.q_rad, tilt, imu_status)

    def disable(self, t_s: Optional[float] = None) -> None:
        with self._lock:
            self.safety.request_disable(self._clock() if t_s is None else t_s)

    def reset(self, t_s: Optional[float] = None) -> Tuple[bool, str]:
        """Request a reset of faults and the e-stop latch. Faulted buses are reopened and
        reconfigured now; drive fault resets go out over the next cycles and the outcome
        lands in `reset_result` (the robot is then DISABLED or still FAULT)."""
        t = self._clock() if t_s is None else t_s
        if self.cycle_fault:
            self.reset_result = (False, f'the control cycle is dead ({self.cycle_fault}): '
                                        f'restart the node')
            return self.reset_result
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

    def wait_feedback(self, timeout_s: float = 0.1,
                      names: Optional[Sequence[str]] = None) -> bool:
        """Lock-step (e.g. a simulator driving the emulators on sim time): after `cycle(t)`,
        block (wall clock, up to timeout_s) until every drive's answer to it (or the answers
        of the joints `names`) has arrived, so the next cycle misses nothing and the
        emulated motors have applied this cycle's torques."""
        return self.backend.wait_feedback(timeout_s, names)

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
        return RobotState.FAULT if self.cycle_fault else self.safety.state

    @property
    def modes(self) -> Tuple[JointMode, ...]:
        return self._modes

    def read(self) -> JointStateSample:
        """The latest measured joint state (zeros and cycle 0 before the first cycle); takes
        no lock."""
        return self._sample

    def diagnostics(self) -> Dict[str, object]:
        """Robot state, loop statistics, commands, IMU inputs, per-bus and per-joint status
        (a dict). If the cycle holds its lock for more than LOCK_WAIT_S, a short dict with
        what is known without it."""
        if not self._lock.acquire(timeout=LOCK_WAIT_S):
            return self._diagnostics_without_lock()
        try:
            return self._diagnostics()
        finally:
            self._lock.release()

    def _input_counts(self) -> Dict[str, object]:
        with self._inputs:
            commands = {'commands_accepted': self.commands_accepted,
                        'commands_rejected': self.commands_rejected,
                        'last_rejection': self.last_rejection}
        return {**commands, **self.orientation.counts(self._clock())}

    def _diagnostics_without_lock(self) -> Dict[str, object]:
        reason = f'control cycle dead: {self.cycle_fault}' if self.cycle_fault else \
            'the control cycle holds its lock (stalled?)'
        return {'state': self.state.value, 'reason': reason, 'estop_latched': None,
                'protocol': self.config.protocol, 'cycles': self.cycles,
                'cycle_fault': self.cycle_fault or '', **self._input_counts(),
                'buses': {}, 'joints': {}}

    def _diagnostics(self) -> Dict[str, object]:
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
                'cycle_fault': self.cycle_fault or '', **self._input_counts(),
                'buses': buses, 'joints': joints}
