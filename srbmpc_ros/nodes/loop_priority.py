"""The leg loop first, in one realtime process (pure Python, threads).

CPython runs one thread's Python code at a time (the GIL). In bringup's realtime layout every
node spins in its own thread, so a joint_states sample reaches the leg controller and the
estimator (and the MPC's and the scheduler's joint-state subscriptions) at the same instant,
and all of them compute at once: the leg controller's answer then takes the sum of
everyone's work in wall time (measured at factor 0.05: median 2.2 ms wall for 1.1 ms of CPU,
p99 7.9 ms for 2.3 ms; the estimator's 1.5 ms on the same sample overlapped every slow
answer). A robot's loop wants the command first and the rest after.

LoopPriority lets the sample's source (the sim: its realtime thread publishes the sample,
its executor receives the joint_commands stamped with it) mark a joint_states sample as out
and as answered, and makes every other node's subscription callback wait while a sample is
out and unanswered (releasing the GIL), at most `budget_s` of wall time from the sample's
publication, so a lost sample or a missing leg controller delays the others by at most
that. Nothing here changes what is computed, only when: lock-step never uses it.
"""
import threading
import time

from ..errors import ConfigError


class LoopPriority:
    """A joint_states sample out and not yet answered: the other callbacks wait.
    budget_s: the longest (wall) wait after a sample's publication."""

    def __init__(self, budget_s: float = 0.001) -> None:
        if not budget_s > 0.0:
            raise ConfigError(f'loop priority budget must be > 0 s, got {budget_s}')
        self.budget_s = float(budget_s)
        self._idle = threading.Event()
        self._idle.set()
        self._stamp_ns = -1
        self._since = 0.0
        self.waits = 0              # callbacks that waited
        self.expired = 0            # waits that ran out of budget (no answer in time)

    def sample_out(self, stamp_ns: int) -> None:
        """The loop's source is about to publish the sample stamped stamp_ns."""
        self._stamp_ns = stamp_ns
        self._since = time.monotonic()
        self._idle.clear()

    def answered(self, stamp_ns: int) -> None:
        """The command stamped stamp_ns arrived (one for a later sample answers this one
        too: the leg controller acts on the newest sample)."""
        if stamp_ns >= self._stamp_ns:
            self._idle.set()

    def wait_turn(self) -> None:
        """Called by the other nodes' callbacks: wait while a sample is unanswered."""
        if self._idle.is_set():
            return
        remaining = self.budget_s - (time.monotonic() - self._since)
        if remaining <= 0.0:
            return
        self.waits += 1
        if not self._idle.wait(remaining):
            self.expired += 1
