"""Drive emulators speaking CiA 402 (CANopen, emulator_cia402.py) and the MIT motor protocol
on a python-can bus.

They are the test bench here and let a user rehearse the hardware path with no hardware.
Each emulator is a pure frame handler (`handle(arbitration_id, data, t_s)` and
`tick(t_s)` return the frames to send); `EmulatedBus` runs the emulators of one bus in one
thread. Motor state is motor side (rad, rad/s, N m) in a motor model from motor_models.

Time: every emulator judges its timers (heartbeats, the dead-man timeouts) on the clock its
EmulatedBus is given: the wall clock on a robot rehearsal, the host's injected time when a
simulator or a test owns the time (then the host and the drives agree on every timeout).
"""
import threading
import time
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import can

from . import mit_motor as mit
from .emulator_cia402 import Cia402DriveEmulator, Frame
from .joint_config import MAX_DRIVE_TIMEOUT_S, HardwareConfig, JointConfig, MitRanges
from .motor_models import ExternalMotor, SimpleMotor


class MitMotorEmulator:
    """An MIT-protocol motor (bgkatz firmware): PD law tau = kp (p - q) + kd (v - qd) + t_ff
    evaluated in `substeps` sub-steps of each `dt_s` command period, torque clamped to the t
    range; replies to every frame with 6 or 7 bytes; goes limp (kp = kd = t_ff = 0, no
    torque) at the first `tick` more than `timeout_s` (the firmware's CAN_TIMEOUT) after the
    last command, recording when in `limp_at_s`. `silent = True` stops it answering."""

    def __init__(self, motor_id: int, motor=None, ranges: MitRanges = mit.DEFAULT_RANGES,
                 master_id: int = 0, reply_bytes: int = 6, dt_s: float = 0.001,
                 substeps: int = 10, timeout_s: float = MAX_DRIVE_TIMEOUT_S):
        self.motor_id, self.ranges, self.master_id = motor_id, ranges, master_id
        self.motor = motor if motor is not None else SimpleMotor()
        self.reply_bytes, self.dt_s, self.substeps = reply_bytes, dt_s, substeps
        self.timeout_s = timeout_s
        self.motor_mode = False
        self.silent = False
        self.command = mit.MitCommand()
        self.last_frame: bytes = b''
        self._last_command_s: Optional[float] = None
        self.limp = False
        self.limp_at_s: Optional[float] = None

    @property
    def commanded_torque_nm(self) -> float:
        return self.motor.commanded_torque_nm

    @property
    def last_command_s(self) -> Optional[float]:
        """When the last (non-special) command arrived (emulator clock, s), or None."""
        return self._last_command_s

    @property
    def safe(self) -> bool:
        """No torque: out of motor mode or limp, and the motor's torque is 0."""
        return (not self.motor_mode or self.limp) and self.motor.commanded_torque_nm == 0.0

    def handle(self, arbitration_id: int, data: bytes, t_s: float) -> List[Frame]:
        if self.silent or arbitration_id != self.motor_id or len(data) != 8:
            return []
        self.last_frame = bytes(data)
        special = mit.special_frame(data)
        if special == 'enter':
            self.motor_mode = True
        elif special == 'exit':
            self.motor_mode = False
            self.motor.step(0.0, 0.0)
        elif not special:
            self.command = mit.unpack_command(data, self.ranges)
            self._last_command_s, self.limp = t_s, False
            self._step()
        extra = 24 if self.reply_bytes == 7 else None      # bus voltage byte (fw 2.0)
        reply = mit.pack_reply(self.motor_id, self.motor.position_rad, self.motor.velocity_radps,
                               self.motor.commanded_torque_nm, self.ranges, extra)
        return [(self.master_id, reply)]

    def _step(self) -> None:
        cmd, (t_low, t_high) = self.command, self.ranges.t
        dt = self.dt_s / self.substeps
        for _ in range(self.substeps):
            tau = 0.0
            if self.motor_mode:
                tau = cmd.kp * (cmd.p_des_rad - self.motor.position_rad) + \
                    cmd.kd * (cmd.v_des_radps - self.motor.velocity_radps) + cmd.t_ff_nm
                tau = min(max(tau, t_low), t_high)
            self.motor.step(tau, dt)

    def tick(self, t_s: float) -> List[Frame]:
        if self._last_command_s is not None and not self.limp and \
                t_s - self._last_command_s > self.timeout_s:
            self.limp, self.limp_at_s = True, t_s              # firmware watchdog
            self.command = mit.MitCommand(self.command.p_des_rad, self.command.v_des_radps)
            self.motor.step(0.0, 0.0)
        return []


class EmulatedBus:
    """Runs the emulators of one bus (its own python-can Bus): in a daemon thread, or, once
    `stop_thread()` was called, in whichever thread calls `poll()` (a simulator stepping the
    drives with its physics: no threads competing for the GIL with the host's cycle).

    Every received frame is handled at `clock()`; after draining what has arrived, the
    emulators tick whenever tick_period_s has passed on the wall clock or on `clock`
    (an injected clock advancing faster than the wall still ticks every period of it).
    `last_tick_s` is the clock time of the latest tick.
    """

    def __init__(self, bus: can.BusABC, emulators: Sequence, tick_period_s: float = 0.002,
                 clock: Callable[[], float] = time.monotonic):
        self.bus, self.emulators = bus, list(emulators)
        self._tick_period_s = tick_period_s
        self._clock = clock
        self.last_tick_s = -float('inf')
        self._last_wall = -float('inf')
        self._stop = threading.Event()
        self._thread: Optional[threading.Thread] = threading.Thread(
            target=self._run, name='can-emulator', daemon=True)
        self._thread.start()

    def _send(self, frames: List[Frame]) -> None:
        for arbitration_id, data in frames:
            try:
                self.bus.send(can.Message(arbitration_id=arbitration_id, data=data,
                                          is_extended_id=False))
            except can.CanError:
                pass                      # a real drive drops frames it cannot send too

    def _handle(self, msg: Optional[can.Message]) -> None:
        while msg is not None:            # everything that has arrived, in order
            if not msg.is_error_frame:
                now = self._clock()
                for emulator in self.emulators:
                    self._send(emulator.handle(msg.arbitration_id, bytes(msg.data), now))
            msg = self.bus.recv(timeout=0.0)

    def _tick_if_due(self) -> None:
        wall, now = time.monotonic(), self._clock()
        if wall - self._last_wall >= self._tick_period_s or \
                now - self.last_tick_s >= self._tick_period_s:
            self._last_wall = wall
            for emulator in self.emulators:
                self._send(emulator.tick(now))
            self.last_tick_s = now

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                self._handle(self.bus.recv(timeout=self._tick_period_s))
            except can.CanError:
                break
            self._tick_if_due()

    def stop_thread(self) -> None:
        """From now on the emulators run only in `poll()` (the caller's thread)."""
        if self._thread is not None:
            self._stop.set()
            self._thread.join(timeout=1.0)
            self._thread = None

    def poll(self) -> None:
        """Handle every frame that has arrived, then tick when due (after stop_thread())."""
        if self._thread is not None:
            raise RuntimeError('EmulatedBus.poll() while its thread runs: stop_thread() first')
        self._handle(self.bus.recv(timeout=0.0))
        self._tick_if_due()

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
        self.bus.shutdown()


class EmulatedRobot:
    """Emulators for every joint of a HardwareConfig, one EmulatedBus per configured bus.

    `motor_factory(joint) -> motor model` (default SimpleMotor). Encoder offsets equal the
    configured zero offsets, so joint position 0 reads as 0. `drives[name]` is the emulator.
    MIT motors time out after the config's can_timeout_s (CiA 402 drives after the consumer
    time the host writes at bring-up). `clock`: the drives' time (s), see the module
    docstring.
    """

    def __init__(self, config: HardwareConfig, interface: str = 'virtual',
                 motor_factory: Optional[Callable[[JointConfig], object]] = None,
                 mit_reply_bytes: int = 6, rated_torque_mnm: Optional[Dict[str, int]] = None,
                 mit_dt_s: float = 0.001, clock: Callable[[], float] = time.monotonic):
        self.config = config
        self._clock = clock
        self.drives: Dict[str, object] = {}
        self.buses: List[EmulatedBus] = []
        factory = motor_factory or (lambda joint: SimpleMotor())
        for channel in config.buses:
            emulators = []
            for joint in config.joints_on(channel):
                motor = factory(joint)
                if config.protocol == 'cia402':
                    rated = (rated_torque_mnm or {}).get(joint.name, 0)
                    emulator = Cia402DriveEmulator(
                        joint.node_id, motor,
                        joint.counts_per_joint_rad / joint.gear_ratio,
                        joint.zero_offset_counts, rated)
                else:
                    emulator = MitMotorEmulator(joint.node_id, motor, joint.mit_ranges,
                                                config.master_id, mit_reply_bytes, mit_dt_s,
                                                timeout_s=config.mit_can_timeout_s)
                self.drives[joint.name] = emulator
                emulators.append(emulator)
            self.buses.append(EmulatedBus(can.Bus(interface=interface, channel=channel),
                                          emulators, clock=clock))

    def stop_threads(self) -> None:
        """Run the emulators only in `poll()` from now on (see EmulatedBus)."""
        for bus in self.buses:
            bus.stop_thread()

    def poll(self) -> None:
        """Handle what every bus has received and tick (after stop_threads())."""
        for bus in self.buses:
            bus.poll()

    def wait_ticked(self, t_s: float, timeout_s: float = 5.0) -> bool:
        """Block (wall clock, up to timeout_s) until every bus has ticked at clock >= t_s."""
        deadline = time.monotonic() + timeout_s
        while not all(bus.last_tick_s >= t_s for bus in self.buses):
            if time.monotonic() > deadline:
                return False
            time.sleep(0.001)
        return True

    def close(self) -> None:
        for bus in self.buses:
            bus.close()


def external_motor_for_joint(joint: JointConfig,
                             joint_state_fn: Callable[[], Tuple[float, float]],
                             on_joint_torque: Optional[Callable[[float], None]] = None
                             ) -> ExternalMotor:
    """An ExternalMotor whose state comes from a joint-side model (q rad, qd rad/s), e.g. a
    physics engine's joint, reporting the joint-side torque the drive applies (N m).
    Motor side: p = sign N q (+ the MIT zero offset), tau_joint = sign N tau_motor."""
    s, n = joint.sign, joint.gear_ratio

    def state() -> Tuple[float, float]:
        q, qd = joint_state_fn()
        return joint.zero_offset_rad + s * n * q, s * n * qd

    torque = None if on_joint_torque is None else (lambda tau: on_joint_torque(s * n * tau))
    return ExternalMotor(state, torque)


__all__ = ['Cia402DriveEmulator', 'MitMotorEmulator', 'EmulatedBus', 'EmulatedRobot',
           'external_motor_for_joint', 'SimpleMotor', 'ExternalMotor']
