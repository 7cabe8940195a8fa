"""The IMU orientation input of the hardware interface's tilt limit, fail-closed.

The caller validates each IMU message (nodes.conversions.imu_from_msg: finite, unit
quaternion, orientation provided) and hands over roll and pitch (`accept`) or the reason it
refused the message (`reject`, counted). `status(t)` is what the safety supervisor gets each
cycle: (roll, pitch) only if a valid orientation arrived within timeout_s, else None with
the reason (a tilt fault while powered). `for_enable(t)` refuses also when the newest
message was invalid. Arrival times are the interface clock's (s). Thread-safe (own lock).
"""
import threading
from typing import Dict, Optional, Tuple

import numpy as np

from ..errors import ConfigError, MessageError

RollPitch = Tuple[float, float]


class OrientationInput:
    """See the module docstring. timeout_s: age (s) beyond which an orientation is stale."""

    def __init__(self, timeout_s: float):
        if not timeout_s > 0:
            raise ConfigError(f'imu_timeout_s must be > 0, got {timeout_s}')
        self.timeout_s = timeout_s
        self._lock = threading.Lock()
        self._roll_pitch: Optional[RollPitch] = None
        self._t_s = -np.inf
        self._rejection = ''           # why the newest message was refused ('' = valid)
        self.accepted = self.rejected = 0
        self.last_rejection = ''

    @property
    def last_valid_s(self) -> float:
        """Arrival time of the newest valid orientation (s; -inf: none yet)."""
        return self._t_s

    def accept(self, roll_rad: float, pitch_rad: float, t_s: float) -> None:
        """A valid orientation arrived at t_s. Raises MessageError (and counts the
        rejection) for a non-finite angle."""
        if not (np.isfinite(roll_rad) and np.isfinite(pitch_rad)):
            reason = f'roll {roll_rad}, pitch {pitch_rad} rad are not finite'
            self.reject(reason)
            raise MessageError(reason)
        with self._lock:
            self._roll_pitch, self._t_s = (float(roll_rad), float(pitch_rad)), float(t_s)
            self._rejection = ''
            self.accepted += 1

    def reject(self, reason: str) -> None:
        """The newest IMU message was invalid: counted, and it refreshes nothing."""
        with self._lock:
            self.rejected += 1
            self.last_rejection = self._rejection = str(reason)

    def status(self, t_s: float) -> Tuple[Optional[RollPitch], str]:
        """(roll, pitch), '' if fresh; else (None, why)."""
        with self._lock:
            if self._roll_pitch is None:
                return None, (f'last IMU message rejected: {self._rejection}' if
                              self._rejection else 'no IMU orientation received')
            age = t_s - self._t_s
            if age > self.timeout_s:
                since = f' (since then rejected: {self._rejection})' if self._rejection else ''
                return None, (f'no valid IMU orientation for {age:.3f} s (imu_timeout_s '
                              f'{self.timeout_s:g} s){since}')
            return self._roll_pitch, ''

    def for_enable(self, t_s: float) -> Tuple[Optional[RollPitch], str]:
        """As status(), and None when the newest message was invalid."""
        tilt, why = self.status(t_s)
        with self._lock:
            if tilt is not None and self._rejection:
                return None, f'last IMU message rejected: {self._rejection}'
        return tilt, why

    def counts(self, t_s: float) -> Dict[str, object]:
        """For diagnostics: in use or not, age (s), accepted / rejected counts, last reason."""
        with self._lock:
            age = None if self._roll_pitch is None else round(float(t_s - self._t_s), 4)
            return {'imu': 'no IMU data' if self._roll_pitch is None else 'in use',
                    'imu_age_s': age, 'imu_accepted': self.accepted,
                    'imu_rejected': self.rejected, 'last_imu_rejection': self.last_rejection}
