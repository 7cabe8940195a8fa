"""Lock-step bookkeeping for periodic inputs whose messages say when the next one is due.

A periodic input (contact plan, GRFs) is first due at the consumer's first step t_0; a
message stamped s is followed by one stamped at the first producer step >= s + its period.
At a step t the consumer may compute once every input due at or before t (or, for inputs
that must be strictly older, before t) has arrived. Pure Python (no rclpy).
"""
from typing import Dict, Optional


class PeriodicInput:
    """Messages of one periodic input by stamp (ns), with their periods (ns)."""

    def __init__(self, strict: bool = False, keep: int = 50) -> None:
        self.strict = strict          # the step needs inputs stamped < t (not <= t)
        self.keep = keep
        self.messages: Dict[int, object] = {}
        self.periods: Dict[int, int] = {}
        self.due: Optional[int] = None
        self.latest: Optional[int] = None
        self.lost = 0                 # due messages given up because a later one came

    def start(self, t0_ns: int) -> None:
        if self.due is None:
            self.due = int(t0_ns)

    def add(self, t_ns: int, period_ns: int, message) -> None:
        self.messages[t_ns] = message
        self.periods[t_ns] = period_ns
        if self.latest is None or t_ns > self.latest:
            self.latest = t_ns
        if len(self.messages) > self.keep:
            for stamp in sorted(self.messages)[:-self.keep]:
                del self.messages[stamp]
                del self.periods[stamp]
        if self.latest not in self.messages:
            self.latest = max(self.messages) if self.messages else None

    def ready(self, t_ns: int) -> bool:
        """Whether every message due for step t has arrived (advances `due`). A message
        stamped after step t means the one due was lost (a producer publishes in stamp
        order): the step goes on without it (counted in `lost`)."""
        if self.due is None:
            return True
        while self.due < t_ns or (self.due == t_ns and not self.strict):
            limit = t_ns - 1 if self.strict else t_ns
            answers = [s for s in self.messages if self.due <= s <= limit]
            if not answers:
                if self.latest is not None and self.latest > limit:
                    self.lost += 1
                    self.due = limit + 1
                    return True
                return False
            stamp = min(answers)
            self.due = stamp + self.periods[stamp]
        return True

    def skip(self, t_ns: int) -> None:
        """Give up waiting at step t (a timeout): the next message is due after t."""
        self.due = t_ns + 1

    def newest(self):
        """The newest message (realtime: whatever arrived last by stamp), or None."""
        return self.messages[self.latest] if self.latest is not None else None

    def at(self, t_ns: int):
        """The newest message usable at step t (stamp <= t, or < t if strict), or None."""
        limit = t_ns - 1 if self.strict else t_ns
        stamps = [s for s in self.messages if s <= limit]
        return self.messages[max(stamps)] if stamps else None


TIMEOUT = 'timeout'
RESEND = 'resend'


def wait_verdict(params: dict, waited_s: float, since_send_s: float,
                 first_answer: bool) -> Optional[str]:
    """What a lock-step simulator (sim_node, hil_plant) waiting for the answer to its last
    step should do: TIMEOUT once it has waited longer than `lockstep_timeout_s`
    (`startup_timeout_s` before the first answer), RESEND when nothing was sent for
    `resend_period_s` (late subscribers), else None (keep waiting). Wall seconds."""
    limit = params['lockstep_timeout_s'] if first_answer else params['startup_timeout_s']
    if waited_s > limit:
        return TIMEOUT
    if since_send_s > params['resend_period_s']:
        return RESEND
    return None


def paused_at(params: dict, t_ns: int, dt_ns: int) -> bool:
    """Whether the physics stands at the `stop_after_s` pause point (0: never pauses)."""
    stop_ns = int(round(params['stop_after_s'] * 1e9))
    return params['stop_after_s'] > 0.0 and t_ns >= stop_ns - dt_ns // 2
