"""A fixed-rate cycle thread sleeping to absolute deadlines, with period statistics.

Never spin-waits (a spin starves every other Python thread through the GIL): it sleeps to
deadline k * period from the start, and re-phases after an overrun of more than one period
instead of bursting to catch up.
"""
import threading
import time
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np


@dataclass(frozen=True)
class LoopStats:
    """Achieved rate (Hz) and period percentiles (s) over the last `window` cycles."""

    cycles: int
    rate_hz: float
    period_p50_s: float
    period_p99_s: float
    period_max_s: float
    overruns: int


class PeriodRecorder:
    """Ring buffer of cycle start times -> LoopStats."""

    def __init__(self, window: int = 4000):
        self._starts = np.zeros(window)
        self._count = 0
        self.overruns = 0

    def record(self, t_s: float) -> None:
        self._starts[self._count % self._starts.size] = t_s
        self._count += 1

    def stats(self) -> LoopStats:
        n = min(self._count, self._starts.size)
        if n < 2:
            return LoopStats(self._count, 0.0, 0.0, 0.0, 0.0, self.overruns)
        start = self._count - n
        index = np.arange(start, self._count) % self._starts.size
        periods = np.diff(self._starts[index])
        span = self._starts[index[-1]] - self._starts[index[0]]
        return LoopStats(self._count, (n - 1) / span if span > 0 else 0.0,
                         float(np.percentile(periods, 50)), float(np.percentile(periods, 99)),
                         float(periods.max()), self.overruns)


class CycleRunner:
    """Calls `step(t_s)` at `rate_hz` from its own thread (clock: time.monotonic, s)."""

    def __init__(self, step: Callable[[float], None], rate_hz: float,
                 clock: Callable[[], float] = time.monotonic, name: str = 'hardware-cycle'):
        self._step, self.period_s, self._clock = step, 1.0 / rate_hz, clock
        self.recorder = PeriodRecorder()
        self._stop = threading.Event()
        self._thread: Optional[threading.Thread] = None
        self._name = name
        self.error: Optional[BaseException] = None

    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, name=self._name, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        deadline = self._clock()
        while not self._stop.is_set():
            now = self._clock()
            self.recorder.record(now)
            try:
                self._step(now)
            except BaseException as err:   # noqa: BLE001  (kept and re-raised by stop())
                self.error = err
                return
            deadline += self.period_s
            delay = deadline - self._clock()
            if delay < -self.period_s:
                self.recorder.overruns += 1
                deadline = self._clock()
            elif delay > 0:
                time.sleep(delay)

    def stats(self) -> LoopStats:
        return self.recorder.stats()

    def stop(self) -> None:
        """Stop and join; re-raises an exception the step raised (bugs crash loudly)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        if self.error is not None:
            raise self.error
