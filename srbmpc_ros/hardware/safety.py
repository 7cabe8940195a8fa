"""The safety supervisor: robot-level state as an explicit state machine (pure, time passed in).

States (RobotState) and what each joint does (JointMode):
    DISABLED  every drive off. `request_enable` -> ENABLING (checks first).
    ENABLING  drives powering up, joints damp; all enabled -> ENABLED; timeout -> FAULT.
    ENABLED   joints follow the command law once a command arrived after the enable;
              command older than command_timeout_s (judged on arrival time) -> DAMPING.
    DAMPING   every joint damps (tau = -kd qd); a fresh command -> ENABLED; after
              damping_hold_s -> DISABLED (needs an explicit enable).
    ESTOP     latched by the e-stop input; joints damp or drives off (estop_action); only
              `request_reset` with the input released leaves it (-> DISABLED).
    FAULT     any drive fault, lost feedback, bus error, limit or tilt violation (a missing
              orientation counts as a tilt violation: the caller passes None when it has no
              valid, fresh IMU orientation), or an external fault (a dead control cycle):
              faulted drives off, every healthy joint damps (if the robot was powered), the
              reason is kept; only `request_reset` leaves it, once the caller reports the
              causes gone. Nothing resets by itself.
"""
import enum
from dataclasses import dataclass
from typing import Optional, Sequence, Tuple

import numpy as np


class RobotState(enum.Enum):
    DISABLED = 'disabled'
    ENABLING = 'enabling'
    ENABLED = 'enabled'
    DAMPING = 'damping'
    ESTOP = 'estop'
    FAULT = 'fault'


class JointMode(enum.Enum):
    OFF = 'off'              # drive disabled (no torque)
    COMMAND = 'command'      # the joint command law
    DAMP = 'damp'            # tau = -kd qd


@dataclass(frozen=True)
class SafetyLimits:
    """Limits per joint (arrays shape (n,), joint side) and timing (s). Tilt in rad."""

    position_min_rad: np.ndarray
    position_max_rad: np.ndarray
    velocity_limit_radps: np.ndarray
    command_timeout_s: float = 0.1
    damping_hold_s: float = 2.0
    enable_timeout_s: float = 1.0
    max_tilt_rad: float = 0.8
    estop_action: str = 'damp'        # 'damp' or 'disable'


#: why roll_pitch_rad is None when the caller gives no reason
NO_ORIENTATION = 'no IMU orientation'


@dataclass(frozen=True)
class SafetyInputs:
    """One cycle's measurements. joint_faults[j]: reason string or None. roll_pitch_rad:
    body roll and pitch (rad) from a valid, fresh IMU orientation, or None (no such
    orientation: a tilt fault when powered; imu_status says why). last_command_s: arrival
    time of the newest valid command (or None)."""

    t_s: float
    q_rad: np.ndarray
    qd_radps: np.ndarray
    joint_faults: Sequence[Optional[str]]
    drives_enabled: np.ndarray
    last_command_s: Optional[float] = None
    roll_pitch_rad: Optional[Tuple[float, float]] = None
    imu_status: str = NO_ORIENTATION


@dataclass(frozen=True)
class SafetyOutput:
    state: RobotState
    modes: Tuple[JointMode, ...]
    reason: str


class SafetySupervisor:
    """See the module docstring. `names` label joints in reasons."""

    def __init__(self, names: Sequence[str], limits: SafetyLimits):
        self.names = tuple(names)
        self.limits = limits
        self.state = RobotState.DISABLED
        self.reason = 'not enabled yet'
        self.estop_input = False
        self.estop_latched = False
        self.joint_faults: list = [None] * len(self.names)
        self._since_s = 0.0
        self._enabled_at_s: Optional[float] = None
        self._powered = False           # drives were powered when the fault/e-stop came
        #: how often each state was entered (e.g. DAMPING: command timeouts)
        self.entries: dict = {}

    # --- requests --------------------------------------------------------------------------
    def request_enable(self, t_s: float, q_rad: np.ndarray,
                       roll_pitch_rad: Optional[Tuple[float, float]],
                       imu_status: str = NO_ORIENTATION) -> Tuple[bool, str]:
        """Start enabling from DISABLED (or DAMPING). Refuses outside the position limits,
        beyond the tilt limit and without an orientation (roll_pitch_rad None, imu_status
        saying why)."""
        if self.state in (RobotState.ENABLED, RobotState.ENABLING):
            return True, f'already {self.state.value}'
        if self.state not in (RobotState.DISABLED, RobotState.DAMPING):
            return False, f'cannot enable in state {self.state.value} ({self.reason}); reset first'
        problem = self._position_problem(q_rad) or self._tilt_problem(roll_pitch_rad,
                                                                      imu_status)
        if problem:
            return False, f'refusing to enable: {problem}'
        self._enter(RobotState.ENABLING, t_s, 'enabling drives')
        self._enabled_at_s = t_s
        return True, 'enabling'

    def request_disable(self, t_s: float) -> None:
        if self.state in (RobotState.ENABLING, RobotState.ENABLED, RobotState.DAMPING):
            self._enter(RobotState.DISABLED, t_s, 'disabled on request')

    def set_estop(self, active: bool, t_s: float) -> None:
        """The e-stop input; a rising input latches (released input does not unlatch)."""
        self.estop_input = bool(active)
        if active and not self.estop_latched:
            self.estop_latched = True
            if self.state is not RobotState.FAULT:
                self._powered = self.state in (RobotState.ENABLING, RobotState.ENABLED,
                                               RobotState.DAMPING)
                self._enter(RobotState.ESTOP, t_s, 'e-stop pressed')

    def request_reset(self, t_s: float, healthy: Sequence[bool]) -> Tuple[bool, str]:
        """Clear latched faults of joints the caller reports healthy and the e-stop latch.

        Succeeds (-> DISABLED) only with the e-stop released and no fault remaining.
        """
        if self.estop_input:
            return False, 'e-stop is still pressed: release it before reset'
        for j, ok in enumerate(healthy):
            if ok:
                self.joint_faults[j] = None
        remaining = [f'{self.names[j]}: {r}' for j, r in enumerate(self.joint_faults) if r]
        if remaining:
            self.reason = 'reset failed, still faulted: ' + '; '.join(remaining)
            return False, self.reason
        self.estop_latched = False
        if self.state in (RobotState.FAULT, RobotState.ESTOP):
            self._enter(RobotState.DISABLED, t_s, 'reset: enable to continue')
        return True, 'reset done; robot disabled until enabled'

    # --- the cycle -------------------------------------------------------------------------
    def update(self, inputs: SafetyInputs) -> SafetyOutput:
        t = inputs.t_s
        new_faults = [(j, r) for j, r in enumerate(inputs.joint_faults)
                      if r and not self.joint_faults[j]]
        for j, reason in new_faults:
            self.joint_faults[j] = reason
        if new_faults:
            self._fault(t, '; '.join(f'{self.names[j]}: {r}' for j, r in new_faults))
        active = self.state in (RobotState.ENABLING, RobotState.ENABLED, RobotState.DAMPING)
        if active:
            problem = (self._position_problem(inputs.q_rad) or
                       self._velocity_problem(inputs.qd_radps) or
                       self._tilt_problem(inputs.roll_pitch_rad, inputs.imu_status))
            if problem:
                self._fault(t, problem)
        if self.state is RobotState.ENABLING:
            if np.all(inputs.drives_enabled):
                self._enter(RobotState.ENABLED, t, 'enabled, waiting for commands')
            elif t - self._since_s > self.limits.enable_timeout_s:
                late = [n for n, ok in zip(self.names, inputs.drives_enabled, strict=True)
                        if not ok]
                self._fault(t, f'drives {late} not enabled within '
                               f'{self.limits.enable_timeout_s:g} s')
        last = inputs.last_command_s
        if last is None or self._enabled_at_s is None or last < self._enabled_at_s:
            last = None                     # commands from before the enable do not count
        fresh = last is not None and t - last <= self.limits.command_timeout_s
        if self.state is RobotState.ENABLED and not fresh:
            reference = self._since_s if last is None else max(last, self._since_s)
            if t - reference > self.limits.command_timeout_s:
                self._enter(RobotState.DAMPING, t, f'no command for more than '
                                                   f'{self.limits.command_timeout_s:g} s: damping')
        elif self.state is RobotState.DAMPING:
            if fresh:
                self._enter(RobotState.ENABLED, t, 'commands resumed')
            elif t - self._since_s >= self.limits.damping_hold_s:
                self._enter(RobotState.DISABLED, t, f'no command: disabled after damping for '
                                                    f'{self.limits.damping_hold_s:g} s')
        if self.state is RobotState.ENABLED:
            self.reason = 'enabled' if fresh else 'enabled, waiting for commands'
        return SafetyOutput(self.state, self._modes(fresh), self.reason)

    # --- helpers ---------------------------------------------------------------------------
    def _modes(self, fresh: bool) -> Tuple[JointMode, ...]:
        n = len(self.names)
        state = self.state
        if state is RobotState.ENABLED:
            return (JointMode.COMMAND if fresh else JointMode.DAMP,) * n
        if state in (RobotState.ENABLING, RobotState.DAMPING):
            return (JointMode.DAMP,) * n
        if state is RobotState.ESTOP:
            damp = self._powered and self.limits.estop_action == 'damp'
            return (JointMode.DAMP if damp else JointMode.OFF,) * n
        if state is RobotState.FAULT:
            healthy = JointMode.DAMP if self._powered and not (
                self.estop_latched and self.limits.estop_action == 'disable') else JointMode.OFF
            return tuple(JointMode.OFF if f else healthy for f in self.joint_faults)
        return (JointMode.OFF,) * n

    def external_fault(self, t_s: float, reason: str) -> None:
        """A fault found outside the cycle's inputs (e.g. the control cycle died): FAULT,
        healthy joints damp if the robot was powered, until `request_reset`."""
        self._fault(t_s, reason)

    def _fault(self, t_s: float, reason: str) -> None:
        if self.state is not RobotState.FAULT:
            self._powered = self.state in (RobotState.ENABLING, RobotState.ENABLED,
                                           RobotState.DAMPING) or \
                (self.state is RobotState.ESTOP and self._powered)
            self._enter(RobotState.FAULT, t_s, reason)
        elif reason not in self.reason:
            self.reason += '; ' + reason

    def _enter(self, state: RobotState, t_s: float, reason: str) -> None:
        self.state, self._since_s, self.reason = state, t_s, reason
        self.entries[state] = self.entries.get(state, 0) + 1
        if state is RobotState.DISABLED:
            self._enabled_at_s = None

    def _position_problem(self, q_rad: np.ndarray) -> str:
        low, high = self.limits.position_min_rad, self.limits.position_max_rad
        for j in np.flatnonzero((q_rad < low) | (q_rad > high) | ~np.isfinite(q_rad)):
            return (f'{self.names[j]} position {q_rad[j]:.3f} rad outside its limits '
                    f'[{low[j]:.3f}, {high[j]:.3f}] rad')
        return ''

    def _velocity_problem(self, qd_radps: np.ndarray) -> str:
        limit = self.limits.velocity_limit_radps
        for j in np.flatnonzero((np.abs(qd_radps) > limit) | ~np.isfinite(qd_radps)):
            return (f'{self.names[j]} velocity {qd_radps[j]:.2f} rad/s beyond its limit '
                    f'{limit[j]:.2f} rad/s')
        return ''

    def _tilt_problem(self, roll_pitch_rad: Optional[Tuple[float, float]],
                      imu_status: str) -> str:
        if roll_pitch_rad is None:
            return f'tilt unknown: {imu_status}'
        roll, pitch = roll_pitch_rad
        if max(abs(roll), abs(pitch)) > self.limits.max_tilt_rad:
            return (f'body tilt roll {roll:.2f} rad, pitch {pitch:.2f} rad beyond '
                    f'{self.limits.max_tilt_rad:.2f} rad')
        return ''


def roll_pitch_from_quaternion(x: float, y: float, z: float, w: float) -> Tuple[float, float]:
    """Roll and pitch (rad, ZYX Euler) of the body in the world from a unit quaternion
    (x, y, z, w order, as in geometry_msgs). Raises ValueError for a quaternion that is not
    finite or not of unit norm (within 1e-3): a NaN or all-zero quaternion is no orientation,
    and must never read as level (validate messages first, e.g. conversions.imu_from_msg)."""
    norm = float(np.sqrt(x * x + y * y + z * z + w * w))
    if not np.isfinite(norm) or abs(norm - 1.0) > 1e-3:
        raise ValueError(f'quaternion {[x, y, z, w]} is not a finite unit quaternion')
    roll = float(np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y)))
    pitch = float(np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0)))
    return roll, pitch
