"""The cycle thread's death is noticed: an exception at once, a stall by the watchdog after
two missed cycles; a dead runner never steps again. No threshold here is a wall time: waits
are budgets for threads to get their turn, and the timing checks are lower bounds (which a
slow machine cannot break) or counts of watchdog wake-ups."""
import threading

import pytest

from srbmpc_ros.hardware.cycle import CycleRunner, StallCounter

from hw_rig import WAIT_S, InjectedClock, wait_until

pytestmark = pytest.mark.hardware

RATE_HZ = 200.0


class Step:
    """A cycle step that counts its calls and, at call `fail_at`, raises or blocks."""

    def __init__(self, fail_at: int, mode: str):
        self.calls, self.fail_at, self.mode = 0, fail_at, mode
        self.release = threading.Event()

    def __call__(self, t_s: float) -> None:
        self.calls += 1
        if self.calls == self.fail_at:
            if self.mode == 'raise':
                raise ZeroDivisionError('injected')
            assert self.release.wait(WAIT_S)


def runner_with(step, deaths):
    runner = CycleRunner(step, RATE_HZ, on_dead=deaths.append)
    runner.start()
    return runner


def test_stall_counter_needs_two_wakeups_without_progress():
    counter = StallCounter(2)
    assert not counter.check(5)          # first look
    assert not counter.check(5)          # one wake-up without a completed cycle
    assert not counter.check(6)          # the cycle ran: start over
    # a stall of the whole process: the watchdog's next look comes late but the cycle,
    # overdue, runs before the one after it: never two wake-ups in a row without progress
    assert not counter.check(6) and not counter.check(7)
    assert not counter.check(7) and counter.check(7)       # two in a row: dead


def test_an_exception_in_the_cycle_is_a_death_reported_at_once():
    deaths = []
    step = Step(5, 'raise')
    runner = runner_with(step, deaths)
    try:
        assert wait_until(lambda: deaths)
        assert len(deaths) == 1 and 'raised ZeroDivisionError: injected' in deaths[0]
        assert runner.dead and runner.completed == 4      # reported in the failing cycle
        wait_until(lambda: False, 20 / RATE_HZ)           # (a budget, not a measurement)
        assert step.calls == 5 and len(deaths) == 1       # never stepped again
    finally:
        runner.stop(raise_error=False)
    with pytest.raises(ZeroDivisionError):
        runner.stop()                                     # a bug still crashes loudly


def test_a_stalled_cycle_is_dead_after_two_missed_cycles_and_never_steps_again():
    deaths = []
    step = Step(5, 'block')
    runner = runner_with(step, deaths)
    try:
        assert wait_until(lambda: deaths)
        assert 'stalled: no cycle completed in 2 watchdog periods' in deaths[0]
        assert runner._stall.missed == 2                  # the second wake-up without one
        # the first wake-up after the last completed cycle sees progress, the next two do
        # not: more than one period after the stalled cycle began (within two on a quiet
        # machine; a lower bound, which no slowness can break)
        assert runner.dead_at_s - runner.last_step_s > 1 / RATE_HZ
        assert step.calls == 5 and runner.completed == 4
        step.release.set()                                # the stalled step returns...
        assert wait_until(lambda: runner.completed == 5)
        wait_until(lambda: False, 20 / RATE_HZ)
        assert step.calls == 5 and len(deaths) == 1       # ...and nothing runs after it
    finally:
        step.release.set()
        runner.stop()


def test_a_stall_the_owner_holds_on_purpose_is_no_death():
    deaths = []
    step = Step(5, 'block')
    runner = runner_with(step, deaths)
    try:
        with runner.held():
            assert wait_until(lambda: step.calls == 5)
            wait_until(lambda: False, 10 / RATE_HZ)       # many watchdog periods, held
            step.release.set()
            assert wait_until(lambda: step.calls >= 7)
        wait_until(lambda: False, 10 / RATE_HZ)
        assert not deaths and not runner.dead
    finally:
        step.release.set()
        runner.stop()


def test_on_a_stepped_clock_a_late_cycle_never_steps_twice_at_one_reading():
    """The hardware-in-the-loop plant's clock moves one physics step at a time. When it
    moves two periods at once (the plant catching up) the cycle, late for its deadline,
    steps once at the new reading and then waits for the clock to move on: two cycles at
    one reading would sample the same joint state twice (a zero, then a doubled velocity
    on the host). The clock here moves only when the test moves it."""
    rate_hz = 256.0                      # a period exact in binary: sums of it are exact
    period = 1.0 / rate_hz
    clock = InjectedClock(100.0)
    times = []
    runner = CycleRunner(times.append, rate_hz, clock=clock)
    runner.start()
    try:
        for k in range(30):
            assert wait_until(lambda: times and times[-1] == clock.t), \
                f'no cycle at reading {clock.t}'
            clock.t += (2 if k in (5, 12, 20) else 1) * period
        wait_until(lambda: False, 5 * period)    # (a budget for a double to show, not a time)
    finally:
        runner.stop()
    assert len(times) >= 30
    assert all(b > a for a, b in zip(times, times[1:])), times
