"""A fixed-rate cycle thread sleeping to absolute deadlines, with period statistics and a
watchdog that reports the cycle dead.

Never spin-waits (a spin starves every other Python thread through the GIL): it sleeps to
deadline k * period from the start, and re-phases after an overrun of more than one period
instead of bursting to catch up.

Time: deadlines, periods and the watchdog's wake-ups are on `clock` (default the wall
clock, time.monotonic). A clock that runs at `time_scale` of the wall clock (the
hardware-in-the-loop plant's time at its real_time_factor, nodes/hil_plant.py) works the
same: a sleep to a deadline waits (deadline - clock()) / time_scale wall seconds and looks
again until the clock has reached it, so a plant that falls behind its pace holds the cycle
and the watchdog with it (they judge the plant's time, never the wall's). Such a clock moves
in steps (one physics step at a time) and lags its pace by up to a step: a sleep computed
from its reading overshoots, so a stepped clock that can signal its steps gives the runner
`clock_wait` (the runner and the watchdog then wake at the step); without it, after the
first sleep the runner looks again every 1/SLEEP_SLICES of a period (wall: period /
time_scale / SLEEP_SLICES) rather than sleeping a whole period again. The runner never
steps twice at one reading of the clock (a late cycle whose successor's deadline has already
come waits for the clock to move on).

Death (with `on_dead`): an exception in the step is reported at once from the cycle thread;
a stall is found by a watchdog thread that wakes every period and counts its wake-ups at
which no step has completed since the previous one: at `stall_cycles` such wake-ups in a row
(default 2: two missed cycles) the cycle is dead, i.e. between one and two periods after
the stalled step began (later only if the watchdog itself is held up). Counting wake-ups
rather than comparing clock times means a stall of the whole process (both threads
descheduled) is not mistaken for a dead cycle: after it the cycle thread, overdue, runs
before the watchdog's next wake-up. Once dead, the runner never steps again (a stalled
step that returns is the last); `on_dead(reason)` is called exactly once.
"""
import contextlib
import threading
import time
from dataclasses import dataclass
from typing import Callable, Optional, Tuple

import numpy as np

#: looks at the clock per period once a first sleep to a deadline fell short (see above)
SLEEP_SLICES = 10
#: a deadline this close (in periods) to the clock's reading has come (rounding)
EPS_PERIODS = 1e-6
#: with a clock_wait, the longest single wait (wall s) before the stop flag is looked at
CLOCK_WAIT_MAX_S = 0.05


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


class DurationRecorder:
    """Ring buffer of step durations (wall s) -> percentiles (s)."""

    def __init__(self, window: int = 4000):
        self._values = np.zeros(window)
        self._count = 0

    def record(self, duration_s: float) -> None:
        self._values[self._count % self._values.size] = duration_s
        self._count += 1

    def percentiles(self, *q: float) -> Tuple[float, ...]:
        """The q-th percentiles of the last `window` durations (s); NaN before any."""
        n = min(self._count, self._values.size)
        if n == 0:
            return tuple(float('nan') for _ in q)
        return tuple(float(v) for v in np.percentile(self._values[:n], q))


class StallCounter:
    """The watchdog's rule, pure: `check(completed)` at each wake-up with the number of steps
    completed so far; True once `stall_cycles` wake-ups in a row saw no new completion."""

    def __init__(self, stall_cycles: int = 2):
        if stall_cycles < 1:
            raise ValueError(f'stall_cycles must be >= 1, got {stall_cycles}')
        self.stall_cycles = stall_cycles
        self._seen = -1
        self.missed = 0

    def check(self, completed: int) -> bool:
        self.missed = self.missed + 1 if completed == self._seen else 0
        self._seen = completed
        return self.missed >= self.stall_cycles

    def reset(self) -> None:
        self._seen, self.missed = -1, 0


class CycleRunner:
    """Calls `step(t_s)` at `rate_hz` from its own thread (clock: time.monotonic, s).

    on_dead(reason): see the module docstring (None: no watchdog, an exception just ends
    the thread and stop() re-raises it). `held()`: a context in which the watchdog does not
    count (the owner blocks the step on purpose, e.g. while reconfiguring a bus).
    """

    def __init__(self, step: Callable[[float], None], rate_hz: float,
                 clock: Callable[[], float] = time.monotonic, name: str = 'hardware-cycle',
                 on_dead: Optional[Callable[[str], None]] = None, stall_cycles: int = 2,
                 time_scale: float = 1.0):
        """time_scale: clock seconds per wall second (1 for the wall clock; see the module
        docstring). Raises ValueError for a time_scale outside (0, 1]."""
        if not 0.0 < time_scale <= 1.0:
            raise ValueError(f'time_scale must be in (0, 1], got {time_scale!r}')
        self._step, self.period_s, self._clock = step, 1.0 / rate_hz, clock
        self.time_scale = float(time_scale)
        self.recorder = PeriodRecorder()
        #: how long each step took on the wall clock (its cost, waits for the GIL included)
        self.step_wall = DurationRecorder()
        self._stop = threading.Event()
        self._thread: Optional[threading.Thread] = None
        self._watchdog: Optional[threading.Thread] = None
        self._name = name
        self._on_dead = on_dead
        self._stall = StallCounter(stall_cycles)
        self._death_lock = threading.Lock()
        self._holds = 0
        self.completed = 0
        self.error: Optional[BaseException] = None
        self.dead_reason: Optional[str] = None
        self.dead_at_s: Optional[float] = None       # runner clock
        self.last_step_s: Optional[float] = None     # start of the last step begun
        #: clock_wait(deadline_s, timeout_wall_s): block until `clock` reaches deadline_s
        #: or the timeout passes. A stepped clock that can tell when it moves (the HIL
        #: plant's) sets it: the runner and its watchdog then wake at the step itself
        #: rather than polling (None: sleep, see the module docstring)
        self.clock_wait: Optional[Callable[[float, float], None]] = None

    @property
    def dead(self) -> bool:
        return self.dead_reason is not None

    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, name=self._name, daemon=True)
        self._thread.start()
        if self._on_dead is not None:
            self._watchdog = threading.Thread(target=self._watch, name=f'{self._name}-watchdog',
                                              daemon=True)
            self._watchdog.start()

    def _run(self) -> None:
        deadline = self._clock()
        while not self._stop.is_set() and not self.dead:
            now = self._clock()
            self.recorder.record(now)
            self.last_step_s = now
            wall = time.monotonic()
            try:
                self._step(now)
            except BaseException as err:   # noqa: BLE001  (kept and re-raised by stop())
                self.error = err
                self._die(f'the control cycle raised {type(err).__name__}: {err}')
                return
            self.step_wall.record(time.monotonic() - wall)
            self.completed += 1
            deadline += self.period_s
            delay = deadline - self._clock()
            if delay < -self.period_s:
                self.recorder.overruns += 1
                deadline = self._clock()
            if not self._sleep_until(deadline) or not self._sleep_until_moved(now):
                return

    def _sleep_until(self, deadline_s: float) -> bool:
        """Sleep until `clock` reaches deadline_s (wall slices converted by time_scale, or
        clock_wait); False when stopped meanwhile."""
        slice_s = None                     # the first sleep: the whole remaining time
        while True:
            # (a deadline summed from periods may exceed a stepped clock's reading of the
            # same instant by a rounding error: within EPS_PERIODS it has come)
            remaining = deadline_s - self._clock()
            if remaining <= EPS_PERIODS * self.period_s or self._stop.is_set():
                return not self._stop.is_set()
            wall_s = remaining / self.time_scale
            if self.clock_wait is not None:
                self.clock_wait(deadline_s - EPS_PERIODS * self.period_s,
                                min(wall_s, CLOCK_WAIT_MAX_S))
                continue
            time.sleep(wall_s if slice_s is None else min(wall_s, slice_s))
            slice_s = self.period_s / self.time_scale / SLEEP_SLICES

    def _sleep_until_moved(self, reading_s: float) -> bool:
        """A stepped clock still at the reading of this step: wait until it moves on (the
        wall clock always has); False when stopped meanwhile."""
        return self._clock() > reading_s or \
            self._sleep_until(reading_s + 2 * EPS_PERIODS * self.period_s)

    def _watch(self) -> None:
        while True:
            if not self._sleep_until(self._clock() + self.period_s) or self.dead:
                return
            if self._holds:
                self._stall.reset()
                continue
            if self._stall.check(self.completed):
                since = '' if self.last_step_s is None else \
                    f' (the last began {self._clock() - self.last_step_s:.3f} s ago)'
                self._die(f'the control cycle stalled: no cycle completed in '
                          f'{self._stall.stall_cycles} watchdog periods of '
                          f'{self.period_s * 1e3:g} ms{since}')
                return

    def _die(self, reason: str) -> None:
        with self._death_lock:
            if self.dead or self._stop.is_set():
                return
            self.dead_reason, self.dead_at_s = reason, self._clock()
        if self._on_dead is not None:
            self._on_dead(reason)

    @contextlib.contextmanager
    def held(self):
        """Suspend stall detection while the owner blocks the step on purpose."""
        with self._death_lock:
            self._holds += 1
        try:
            yield
        finally:
            with self._death_lock:
                self._holds -= 1

    def stats(self) -> LoopStats:
        return self.recorder.stats()

    def stop(self, raise_error: bool = True) -> None:
        """Stop and join; re-raises an exception the step raised (bugs crash loudly) unless
        raise_error is False (the owner reported it through on_dead already)."""
        self._stop.set()
        for thread in (self._thread, self._watchdog):
            if thread is not None and thread is not threading.current_thread():
                thread.join(timeout=2.0)
        if raise_error and self.error is not None:
            raise self.error
