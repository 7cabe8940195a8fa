"""When a simulated sensor samples and when its message goes out (no ROS, no PyBullet).

A robot's encoders and IMU run on their own clocks: each stream samples at its own rate with
a phase offset, its stamps jitter, its messages leave after a latency (with jitter), and
some never arrive. `SensorStream` turns that into a deterministic (seeded) schedule on sim
time; sim_node's realtime mode reads the physics at each sample time and publishes at the
publication time. Lock-step uses ideal streams (no offset, jitter, latency or drops).
"""
from dataclasses import dataclass
from typing import Optional

import numpy as np

from ..errors import ConfigError

NS_PER_S = 1_000_000_000


@dataclass(frozen=True)
class StreamSettings:
    """rate_hz; offset_s of the first sample; jitter_s: 1-sigma of the stamps and of the
    extra publication delay (clipped to 3 sigma and to a quarter period, so stamps stay in
    order); latency_s: sample -> publication; drop_rate: probability a sample is lost."""

    rate_hz: float
    offset_s: float = 0.0
    jitter_s: float = 0.0
    latency_s: float = 0.0
    drop_rate: float = 0.0

    def __post_init__(self) -> None:
        if not self.rate_hz > 0.0:
            raise ConfigError(f'sensor rate must be > 0 Hz, got {self.rate_hz}')
        if not 0.0 <= self.offset_s < 1.0 / self.rate_hz:
            raise ConfigError(f'sensor offset must be in [0, one period), got {self.offset_s}')
        if self.jitter_s < 0.0 or self.latency_s < 0.0 or not 0.0 <= self.drop_rate < 1.0:
            raise ConfigError(f'sensor jitter and latency must be >= 0 and the drop rate in '
                              f'[0, 1): {self}')

    @property
    def period_s(self) -> float:
        return 1.0 / self.rate_hz


@dataclass(frozen=True)
class Sample:
    """One sample: its stamp and publication time (ns, sim time); dropped: never sent."""

    index: int
    stamp_ns: int
    publish_ns: int
    dropped: bool


class SensorStream:
    """The schedule of one stream: next() gives its samples in order."""

    def __init__(self, settings: StreamSettings, seed: int) -> None:
        self.settings = settings
        self._rng = np.random.default_rng(seed)
        self._index = 0
        self._pending: Optional[Sample] = None

    def _jitter(self) -> float:
        s = self.settings
        if s.jitter_s == 0.0:
            return 0.0
        limit = min(3.0 * s.jitter_s, 0.25 * s.period_s)
        return float(np.clip(self._rng.normal(0.0, s.jitter_s), -limit, limit))

    def peek(self) -> Sample:
        """The next sample (not consumed)."""
        if self._pending is None:
            s = self.settings
            k = self._index
            stamp_s = s.offset_s + k * s.period_s + (self._jitter() if k else 0.0)
            delay_s = s.latency_s + abs(self._jitter())
            dropped = bool(s.drop_rate > 0.0 and self._rng.uniform() < s.drop_rate)
            stamp_ns = max(int(round(stamp_s * NS_PER_S)), 0)
            self._pending = Sample(k, stamp_ns, stamp_ns + int(round(delay_s * NS_PER_S)),
                                   dropped)
        return self._pending

    def next(self) -> Sample:
        sample = self.peek()
        self._pending = None
        self._index += 1
        return sample
