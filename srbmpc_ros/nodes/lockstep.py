"""Lock-step bookkeeping for periodic inputs whose messages say when the next one is due.

A periodic input (contact plan, GRFs) is first due at the consumer's first step t_0; a
message stamped s is followed by one stamped at the first producer step >= s + its period.
At a step t the consumer may compute once every input due at or before t (or, for inputs
that must be strictly older, before t) has arrived. Pure Python (no rclpy).
"""
from typing import Dict, Optional


def arrived(messages: dict, stamp: int) -> bool:
    """Whether the message stamped `stamp` is in, or a later one came (then that one was
    lost: a producer publishes in stamp order)."""
    return stamp in messages or (bool(messages) and max(messages) > stamp)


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
        """The consumer's step t0 (ns): the first message is due then (once; again after
        a skip)."""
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
        order): the step goes on without it (counted in `lost`). So does a message up to t
        whose period puts its successor after t while none came since `due`: what was due
        was given up on (skip) or never comes (the producer started late, or anew), and
        no message up to t can follow it."""
        if self.due is None:
            return True
        limit = t_ns - 1 if self.strict else t_ns
        while self.due <= limit:
            answers = [s for s in self.messages if self.due <= s <= limit]
            if answers:
                stamp = min(answers)
                self.due = stamp + self.periods[stamp]
                continue
            older = [s for s in self.messages if s <= limit]
            if older and max(older) + self.periods[max(older)] > limit:
                self.due = max(older) + self.periods[max(older)]
                return True
            if self.latest is not None and self.latest > limit:
                self.lost += 1
                self.due = limit + 1
                return True
            return False
        return True

    def skip(self, t_ns: int) -> None:
        """Give up waiting at step t (a timeout, or the producer is gone): the input starts
        again at the consumer's next step (start), as at its first. A strict input (the
        estimator's plan) then needs nothing at that step: a producer that comes (back)
        makes its first message from that step's outputs, so it cannot answer before."""
        self.due = None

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
