"""Closed-loop timing as the executing node sees it (pure Python): for each joint_states
sample, the wall time from its publication to the arrival of the joint_commands stamped with
it (latency), and whether that command came within one sample period (before the next
sample went out: a missed deadline otherwise). Thread-safe: the sim's realtime thread
publishes, the executor thread receives."""
import threading
from collections import deque
from typing import Dict, Optional

import numpy as np


class LoopStats:
    """Latency and deadline bookkeeping of one sensor -> command loop."""

    def __init__(self, keep: int = 20000) -> None:
        self._lock = threading.Lock()
        self._published: Dict[int, float] = {}      # stamp ns -> wall s of publication
        self._answered = set()
        self._order = deque()
        self.latencies_s = deque(maxlen=keep)
        self.samples = 0
        self.answered_in_time = 0
        self.missed = 0
        self.late_or_unknown = 0

    def published(self, stamp_ns: int, wall_s: float) -> None:
        """A sample went out: the previous one's deadline has passed."""
        with self._lock:
            if self._order:
                previous = self._order[-1]
                if previous not in self._answered:
                    self.missed += 1
            self._published[stamp_ns] = wall_s
            self._order.append(stamp_ns)
            self.samples += 1
            while len(self._order) > 64:
                old = self._order.popleft()
                self._published.pop(old, None)
                self._answered.discard(old)

    def answered(self, stamp_ns: int, wall_s: float) -> Optional[float]:
        """A command stamped stamp_ns arrived; returns its latency (s) or None."""
        with self._lock:
            sent = self._published.get(stamp_ns)
            if sent is None or stamp_ns in self._answered:
                self.late_or_unknown += 1
                return None
            self._answered.add(stamp_ns)
            if self._order and self._order[-1] == stamp_ns:
                self.answered_in_time += 1
            latency = wall_s - sent
            self.latencies_s.append(latency)
            return latency

    def summary(self) -> dict:
        """samples, missed deadlines (count, fraction), latency median / p99 (ms)."""
        with self._lock:
            latencies = np.array(self.latencies_s) * 1e3
            judged = max(self.samples - 1, 1)
            return {'samples': self.samples, 'deadline_misses': self.missed,
                    'deadline_miss_fraction': self.missed / judged,
                    'latency_median_ms': float(np.median(latencies)) if latencies.size
                    else float('nan'),
                    'latency_p99_ms': float(np.percentile(latencies, 99)) if latencies.size
                    else float('nan')}
