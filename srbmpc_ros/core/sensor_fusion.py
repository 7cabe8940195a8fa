"""Asynchronous IMU + joint-encoder fusion in front of the state estimator (pure numpy).

A robot's IMU and encoders have their own clocks, rates and delays: samples arrive with
their own stamps, late, out of order or not at all. `SensorFusion` keeps a bounded buffer of
IMU samples and, for every joint-state sample (stamp t), propagates the filter on the IMU
samples up to t (each sample's acceleration held over the interval that ends at its stamp,
the interval up to t with the next sample's if it is already in, else the last one's), takes
the orientation and body rate at t (interpolated between the IMU samples around t, or the
nearest one when t is past the newest), and corrects with the leg kinematics at t. With
identical stamps (lock-step simulation) this is exactly StateEstimator.update.

Realtime intake (`offer_joints` / `offer_imu`): a joint-state sample waits until an IMU
sample stamped at or after it is in (then its attitude and rate are interpolated, not a
sample held from up to a period before), at most until the next joint-state sample comes
(then it is estimated with what is there). Without the wait, an IMU that samples with the
encoders (the same stamps) and whose message arrives just after theirs had every sample
dropped as late: the filter ran on one stale sample until it timed out (the bound in
PyBullet at offset 0 fell). One sample waits at most: memory stays bounded.

Counted (`counters`): estimates, late joint states (stamp not after the last one: dropped),
late IMU samples (stamp not after the filter time: unusable for propagation, dropped),
duplicates, IMU gaps (spacing above 1.5 nominal periods: a dropped sample), IMU buffer
overflows, joint states without a usable IMU sample (none yet, or the newest older than
`imu_timeout_s`: no estimate, the consumers' staleness checks take over).
"""
from bisect import insort
from dataclasses import dataclass
from typing import Dict, List, Optional, Tuple

import numpy as np

from ..errors import ConfigError
from . import so3
from .state_estimator import ImuReading, StateEstimate, StateEstimator


@dataclass(frozen=True)
class FusionSettings:
    """imu_period_s: nominal IMU period (for gap counting); imu_timeout_s: the newest IMU
    sample may be this much older than a joint state (s); buffer: IMU samples kept."""

    imu_period_s: float = 0.002
    imu_timeout_s: float = 0.02
    buffer: int = 64

    def __post_init__(self) -> None:
        if not (self.imu_period_s > 0.0 and self.imu_timeout_s > 0.0 and self.buffer >= 2):
            raise ConfigError(f'fusion settings need imu_period_s > 0, imu_timeout_s > 0, '
                              f'buffer >= 2; got {self}')


class SensorFusion:
    """Feeds a StateEstimator from asynchronous IMU and joint-state samples."""

    COUNTERS = ('estimates', 'late_joint_states', 'late_imu', 'duplicate_imu', 'imu_gaps',
                'imu_overflow', 'no_imu', 'stale_imu')

    def __init__(self, estimator: StateEstimator,
                 settings: FusionSettings = FusionSettings()) -> None:
        self.estimator = estimator
        self.settings = settings
        self.reset(0.0)

    def reset(self, t_s: float) -> None:
        self.estimator.reset(t_s)
        self._imu: List[tuple] = []             # (t_s, reading, a_world) sorted by stamp
        self._last_joint_t: Optional[float] = None
        self._newest_imu_t: Optional[float] = None
        self._waiting: Optional[tuple] = None   # realtime: (tag, t_s, q, qd, contact)
        self.counters: Dict[str, int] = {key: 0 for key in self.COUNTERS}

    @property
    def buffered_imu(self) -> int:
        return len(self._imu)

    def add_imu(self, reading: ImuReading) -> None:
        """Buffer one IMU sample (its stamp reading.t_s, s)."""
        t = float(reading.t_s)
        s = self.settings
        if self.estimator.initialised and t <= self.estimator.t_s:
            self.counters['late_imu'] += 1
            return
        if any(t == item[0] for item in self._imu):
            self.counters['duplicate_imu'] += 1
            return
        if self._newest_imu_t is not None and t > self._newest_imu_t:
            if t - self._newest_imu_t > 1.5 * s.imu_period_s:
                self.counters['imu_gaps'] += 1
        self._newest_imu_t = t if self._newest_imu_t is None else max(t, self._newest_imu_t)
        insort(self._imu, (t, reading, _acceleration(reading, self.estimator)),
               key=lambda item: item[0])
        if len(self._imu) > s.buffer:
            del self._imu[0]
            self.counters['imu_overflow'] += 1

    def has_imu_at_or_after(self, t_s: float) -> bool:
        """Whether an IMU sample stamped >= t_s is buffered (lock-step waits for it)."""
        return bool(self._imu) and self._imu[-1][0] >= t_s

    def offer_joints(self, tag, t_s: float, q_rad: np.ndarray, qd_radps: np.ndarray,
                     contact: np.ndarray) -> List[Tuple[object, Optional[StateEstimate]]]:
        """Realtime intake of one joint-state sample (tag: the caller's key, e.g. its stamp
        in ns): [(tag, estimate or None)] of the samples estimated now, in stamp order: the
        one that was waiting (its IMU did not come before this sample), then this one if an
        IMU sample at or after t_s is in (else it waits). Raises MessageError for bad
        values."""
        out = []
        if self._waiting is not None:
            out.append(self._estimate_waiting())
        if self.has_imu_at_or_after(float(t_s)) or (
                self._last_joint_t is not None and float(t_s) <= self._last_joint_t):
            out.append((tag, self.add_joints(t_s, q_rad, qd_radps, contact)))
        else:
            self._waiting = (tag, float(t_s), q_rad, qd_radps, contact)
        return out

    def offer_imu(self, reading: ImuReading) -> List[Tuple[object, Optional[StateEstimate]]]:
        """Realtime intake of one IMU sample: [(tag, estimate or None)] of the waiting
        joint-state sample if this one completes it, else []."""
        self.add_imu(reading)
        if self._waiting is not None and self.has_imu_at_or_after(self._waiting[1]):
            return [self._estimate_waiting()]
        return []

    def _estimate_waiting(self):
        (tag, *sample), self._waiting = self._waiting, None
        return tag, self.add_joints(*sample)

    def add_joints(self, t_s: float, q_rad: np.ndarray, qd_radps: np.ndarray,
                   contact: np.ndarray) -> Optional[StateEstimate]:
        """The estimate at t_s from this joint-state sample, or None (counted) when the
        sample is late or no usable IMU sample exists. Raises MessageError for bad values."""
        t = float(t_s)
        if self._last_joint_t is not None and t <= self._last_joint_t:
            self.counters['late_joint_states'] += 1
            return None
        if not self._imu:
            self.counters['no_imu'] += 1
            return None
        before = [item for item in self._imu if item[0] <= t]
        after = [item for item in self._imu if item[0] > t]
        nearest_t = before[-1][0] if before else after[0][0]
        if abs(t - nearest_t) > self.settings.imu_timeout_s:
            self.counters['stale_imu'] += 1
            return None
        estimator = self.estimator
        # propagate on the IMU samples up to t, then to t with the next (or last) sample
        for stamp, _, a_world in before:
            if estimator.initialised and stamp > estimator.t_s:
                estimator.predict(stamp, a_world, contact)
        if estimator.initialised and t > estimator.t_s:
            estimator.predict(t, after[0][2] if after else before[-1][2], contact)
        R, w_body = _attitude_at(t, before[-1] if before else None, after[0] if after else None)
        estimate = estimator.correct(t, R, w_body, q_rad, qd_radps, contact)
        self._last_joint_t = t
        # keep the newest sample at or before t (the next interpolation needs it)
        self._imu = ([before[-1]] if before else []) + after
        self.counters['estimates'] += 1
        return estimate


def _acceleration(reading: ImuReading, estimator: StateEstimator) -> np.ndarray:
    """World-frame acceleration (gravity included) of one IMU sample."""
    return reading.R_world_body @ np.asarray(reading.specific_force_body_mps2) + \
        estimator.gravity_world


def _attitude_at(t: float, before, after):
    """(R_world_body, w_body) at t from the samples around it: interpolated (geodesic for
    R, linear for the rate) between them, the nearest when only one side exists."""
    if before is None or after is None or before[0] == t:
        reading = (before if before is not None else after)[1]
        return reading.R_world_body, np.asarray(reading.w_body_radps, dtype=float)
    (t0, r0, _), (t1, r1, _) = before, after
    u = (t - t0) / (t1 - t0)
    R = so3.geodesic(r0.quat_xyzw, r1.quat_xyzw, u)
    # (1 - u) w0 + u w1 in plain floats (three numpy calls cost more on 3 values)
    w = np.array([(1.0 - u) * a + u * b for a, b in zip(np.asarray(r0.w_body_radps).tolist(),
                                                         np.asarray(r1.w_body_radps).tolist())])
    return R, w
