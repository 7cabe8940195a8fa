"""The contact schedule: per-leg stance and swing on a gait clock, gait switches leg by leg.

A gait (core.gait) is a table of phases; the schedule runs its clock c(t) (cycles) and keeps
for every leg its current stance or swing. The rules, the same in a steady gait and during
a switch:
- a swing is committed when it starts: it lasts until the touchdown of the gait's clock
  that follows the lift-off, and nothing changes that afterwards (a swinging leg is never
  put into stance mid-swing, nor its swing stretched);
- a stance ends at the first lift-off of the active gait's clock at or after its floor,
  floor = touchdown + min_stance_fraction x the gait's stance (a stand has no lift-off);
- a switch never shortens a stance: each stance leg's floor becomes the lift-off the old
  gait had announced (from a stand: the switch time + start_lead_s), so stance can only be
  extended, and swinging legs finish their swing; after that every leg follows the new
  gait's clock. The new clock's phase is one of the candidates (a leg's next lift-off or
  touchdown taken as the new gait's), the switch time the request or one of the next
  events within a cycle: the pair after which the legs join the new gait soonest without
  standing long on a contact pattern that does not hold the body (transition_cost).
Rate: the clock runs at 1 / (T scale), scale in (0, 1] given at each update (the scheduler
shortens the cycle when the stride would outgrow the legs' reach at the commanded speed).
Times are integer nanoseconds.
"""
import copy
import math
from dataclasses import dataclass, replace

import numpy as np

from ..errors import ConfigError
from .contact_plan import NS_PER_S, ContactPlan
from .gait import Gait
from .legs import NUM_LEGS


#: The end of a stance that has none (a stand).
OPEN_END = np.iinfo(np.int64).max
#: Weight of the time spent on a contact pattern that does not hold the body, against the
#: time the legs take to join the new gait (transition_cost).
UNSUPPORTED_WEIGHT = 10.0
_DIAGONALS = (np.array([True, False, False, True]), np.array([False, True, True, False]))


def _holds(pattern: np.ndarray) -> np.ndarray:
    """(M,) whether each (M, 4) stance pattern holds the body: 3 or 4 legs, or a diagonal."""
    count = pattern.sum(axis=1)
    diagonal = np.zeros(len(pattern), dtype=bool)
    for pair in _DIAGONALS:
        diagonal |= np.all(pattern == pair, axis=1)
    return (count >= 3) | diagonal


def _in_table(pattern: np.ndarray, gait: Gait) -> np.ndarray:
    """(M,) whether each (M, 4) stance pattern occurs in the gait's own table."""
    table = np.unique(gait.contact(np.linspace(0.0, gait.period_s, 200, endpoint=False)),
                      axis=0)
    return np.any(np.all(pattern[:, None, :] == table[None, :, :], axis=2), axis=1)


@dataclass(frozen=True)
class _Clock:
    """c(t) = cycles + (t - t_ns) / period_ns."""

    t_ns: int
    cycles: float
    period_ns: float

    def at(self, t_ns: int) -> float:
        return self.cycles + (t_ns - self.t_ns) / self.period_ns

    def next_time(self, phase: float, not_before_ns: int) -> int:
        """The first time >= not_before_ns at which c(t) = phase (mod 1)."""
        n = math.ceil(self.at(not_before_ns) - phase - 1e-9)
        t = self.t_ns + (phase + n - self.cycles) * self.period_ns
        return max(int(round(t)), int(not_before_ns))


@dataclass(frozen=True)
class _Leg:
    """One leg's current stance or swing: start; a swing's committed end; a stance's floor
    (earliest lift-off)."""

    stance: bool
    start_ns: int
    end_ns: int | None = None
    floor_ns: int = 0


class ContactSchedule:
    """Per-leg stance/swing of a gait and its switches. reset(t_ns), advance(t_ns, scale),
    switch(t_ns, gait), plan(t_ns, step_ns, points) -> ContactPlan."""

    def __init__(self, gait: Gait, min_stance_fraction: float = 0.5,
                 start_lead_s: float = 0.1) -> None:
        if not 0.0 < min_stance_fraction < 1.0:
            raise ConfigError(f'min_stance_fraction must be in (0, 1), got '
                              f'{min_stance_fraction!r}')
        if not 0.0 <= start_lead_s <= 5.0:
            raise ConfigError(f'start_lead_s must be in [0, 5] s, got {start_lead_s!r}')
        self.min_stance_fraction = float(min_stance_fraction)
        self.start_lead_ns = int(round(start_lead_s * NS_PER_S))
        self.reset(0, gait)

    # -- state ------------------------------------------------------------------------------
    def reset(self, t_ns: int, gait: Gait | None = None, origin_ns: int = 0) -> None:
        """Every leg where the gait's table puts it at t_ns for the clock c = (t - origin) / T
        (origin 0: the table of absolute time, as core.gait defines it)."""
        self.gait = gait or self.gait
        self.scale = 1.0
        t_ns = int(t_ns)
        period = self.gait.period_s * NS_PER_S
        self.clock = _Clock(t_ns, (t_ns - origin_ns) / period, period)
        self.legs = []
        for i in range(NUM_LEGS):
            if not self.gait.has_swing:
                self.legs.append(_Leg(True, int(origin_ns)))
                continue
            phase = (self.clock.cycles - self.gait.offsets[i]) % 1.0
            if phase < self.gait.duty - 1e-9:
                start = int(round(t_ns - phase * period))
                self.legs.append(_Leg(True, start, None, start + self._min_stance_ns()))
            else:
                start = int(round(t_ns - (phase - self.gait.duty) * period))
                self.legs.append(_Leg(False, start, int(round(t_ns + (1.0 - phase) * period))))
        self.t_ns = t_ns

    def _min_stance_ns(self) -> int:
        return int(round(self.min_stance_fraction * self.gait.stance_s * self.scale * NS_PER_S))

    def _stance_end(self, leg: int, state: _Leg) -> int | None:
        if not self.gait.has_swing:
            return None
        return self.clock.next_time(self.gait.duty + self.gait.offsets[leg], state.floor_ns)

    def _end(self, leg: int, state: _Leg) -> int | None:
        return self._stance_end(leg, state) if state.stance else state.end_ns

    def _successor(self, leg: int, state: _Leg, at_ns: int) -> _Leg:
        """The swing or stance that starts when `state` ends at at_ns."""
        if state.stance:
            touchdown = self.clock.next_time(self.gait.offsets[leg], at_ns + 1)
            return _Leg(False, at_ns, touchdown)
        return _Leg(True, at_ns, None, at_ns + self._min_stance_ns())

    def advance(self, t_ns: int, scale: float = 1.0) -> None:
        """Move to t_ns (>= the last time): legs whose stance or swing ended move on; then
        the clock runs at 1 / (T scale) from t_ns."""
        t_ns = int(t_ns)
        if t_ns < self.t_ns:
            raise ConfigError(f'schedule time went back: {t_ns} < {self.t_ns} ns')
        if not 0.0 < scale <= 1.0:
            raise ConfigError(f'cycle scale must be in (0, 1], got {scale!r}')
        for i, state in enumerate(self.legs):
            end = self._end(i, state)
            while end is not None and end <= t_ns:
                state = self._successor(i, state, end)
                end = self._end(i, state)
            self.legs[i] = state
        self.t_ns = t_ns
        if scale != self.scale:
            self.clock = _Clock(t_ns, self.clock.at(t_ns), self.gait.period_s * scale * NS_PER_S)
            self.scale = scale
            # a faster clock may put a lift-off before now: it happens now at the earliest
            self.legs = [replace(s, floor_ns=max(s.floor_ns, t_ns)) if s.stance else s
                         for s in self.legs]

    def switch(self, t_ns: int, gait: Gait, scale: float | None = None,
               clock: _Clock | None = None) -> None:
        """Hand the legs over to `gait` from t_ns (call advance(t_ns) first), its cycle
        scaled by `scale` (default: the current one), on `clock` (default: the candidate
        with the least transition_cost). No stance is shortened and no swing changed; see
        the module docstring."""
        t_ns = int(t_ns)
        if t_ns != self.t_ns:
            raise ConfigError(f'switch at {t_ns} ns but the schedule is at {self.t_ns} ns')
        floors = []
        for i, state in enumerate(self.legs):
            if state.stance:
                planned = self._stance_end(i, state)
                floors.append(max(state.floor_ns, t_ns + self.start_lead_ns
                                  if planned is None else planned))
            else:
                floors.append(None)
        self.legs = [replace(s, floor_ns=f) if s.stance else s for s, f in zip(self.legs, floors)]
        self.gait = gait
        if scale is not None:
            if not 0.0 < scale <= 1.0:
                raise ConfigError(f'cycle scale must be in (0, 1], got {scale!r}')
            self.scale = float(scale)
        period = gait.period_s * self.scale * NS_PER_S
        if not gait.has_swing:
            self.clock = _Clock(t_ns, 0.0, period)
            return
        if clock is not None:
            self.clock = clock
            return
        candidates = []
        for i, state in enumerate(self.legs):
            anchor = state.floor_ns if state.stance else state.end_ns
            phase = gait.duty + gait.offsets[i] if state.stance else gait.offsets[i]
            candidates.append(_Clock(t_ns, phase - (anchor - t_ns) / period, period))
        self.clock = min(candidates, key=lambda c: self.transition_cost(t_ns, c))

    def transition_cost(self, since_ns: int, clock: _Clock | None = None) -> float:
        """Cost (s) of the handover in progress on `clock` (default: the current one): the
        time from since_ns until each leg's first lift-off on the clock, summed over the
        legs, plus UNSUPPORTED_WEIGHT x the time with a contact pattern that neither holds
        the body (3 or 4 legs, or a diagonal pair) nor belongs to the gait's own table."""
        saved, self.clock = self.clock, clock or self.clock
        try:
            joins = []
            for i, state in enumerate(self.legs):
                floor = state.floor_ns if state.stance else \
                    state.end_ns + self._min_stance_ns()
                joins.append(self.clock.next_time(self.gait.duty + self.gait.offsets[i], floor))
            end = max(joins)
            times = np.arange(self.t_ns, end, int(5e6), dtype=np.int64)
            pattern = np.zeros((len(times), NUM_LEGS), dtype=bool)
            for i in range(NUM_LEGS):
                flags, _, ends = self.segments(i, end)
                pattern[:, i] = np.array(flags)[np.searchsorted(ends, times, side='right')]
        finally:
            self.clock = saved
        bad = ~_holds(pattern) & ~_in_table(pattern, self.gait)
        return (sum(joins) - NUM_LEGS * since_ns) / NS_PER_S + \
            UNSUPPORTED_WEIGHT * bad.sum() * 5e-3

    def best_switch_ns(self, t_ns: int, gait: Gait, scale: float | None = None) -> int:
        """When to switch to `gait` (t_ns or one of the next events of the legs within one
        cycle of the current gait): the time whose handover costs least (transition_cost,
        from t_ns). A stand switches at once."""
        if not self.gait.has_swing:
            return int(t_ns)
        horizon = t_ns + int(self.gait.period_s * self.scale * NS_PER_S)
        times = {int(t_ns)}
        for i in range(NUM_LEGS):
            times.update(e for e in self.segments(i, horizon)[2] if t_ns < e <= horizon)
        best = None
        for t_sw in sorted(times):
            trial = copy.deepcopy(self)
            trial.advance(t_sw, trial.scale)
            trial.switch(t_sw, gait, scale)
            cost = trial.transition_cost(t_ns)
            if best is None or cost < best[0] - 1e-9:
                best = (cost, t_sw)
        return best[1]

    # -- outputs ----------------------------------------------------------------------------
    def segments(self, leg: int, until_ns: int):
        """(stance flags, starts, ends) of `leg`'s stances and swings from the current one
        until one reaches until_ns; lists (ns); OPEN_END for a stance with no end."""
        gait, clock = self.gait, self.clock
        off, lift = gait.offsets[leg], gait.duty + gait.offsets[leg]
        min_stance = self._min_stance_ns()
        state = self.legs[leg]
        stance, start, end, floor = state.stance, state.start_ns, state.end_ns, state.floor_ns
        flags, starts, ends = [], [], []
        while True:
            if stance:
                end = clock.next_time(lift, floor) if gait.has_swing else OPEN_END
            flags.append(stance)
            starts.append(start)
            ends.append(end)
            if end >= until_ns:
                return flags, starts, ends
            if stance:
                stance, start, end = False, end, clock.next_time(off, end + 1)
            else:
                stance, start, floor = True, end, end + min_stance

    def next_touchdown_ns(self) -> np.ndarray:
        """(4,) each leg's next touchdown (a stance leg: after its coming swing); -1 if it
        has none (a stand)."""
        out = np.full(NUM_LEGS, -1, dtype=np.int64)
        for i, state in enumerate(self.legs):
            end = self._end(i, state)
            if end is None:
                continue
            out[i] = end if not state.stance else self._successor(i, state, end).end_ns
        return out

    def plan(self, t_ns: int, step_ns: int, points: int) -> ContactPlan:
        """The contact plan from t_ns (the schedule's time): `points` samples step_ns apart."""
        if int(t_ns) != self.t_ns:
            raise ConfigError(f'plan at {t_ns} ns but the schedule is at {self.t_ns} ns')
        times = self.t_ns + np.arange(points, dtype=np.int64) * int(step_ns)
        stance = np.empty((points, NUM_LEGS), dtype=bool)
        starts = np.empty((points, NUM_LEGS), dtype=np.int64)
        ends = np.empty((points, NUM_LEGS), dtype=np.int64)
        for i in range(NUM_LEGS):
            flags, begin, end = self.segments(i, int(times[-1]) + 1)
            end = np.array(end, dtype=np.int64)
            k = np.searchsorted(end, times, side='right')
            stance[:, i] = np.array(flags)[k]
            starts[:, i] = np.array(begin, dtype=np.int64)[k]
            ends[:, i] = end[k]
        closed = ends != OPEN_END
        open_ns = self.gait.stance_s * NS_PER_S     # progress period of a stance with no end
        length = np.where(closed, ends - starts, open_ns).astype(float)
        elapsed = (times[:, None] - starts).astype(float)
        progress = np.where(closed, elapsed / length, np.mod(elapsed / open_ns, 1.0))
        return ContactPlan(self.t_ns, self.gait.name, int(step_ns), stance,
                           np.clip(progress, 0.0, 1.0), length / NS_PER_S)


def sample_gait(gait: Gait, t_ns: int, step_ns: int, points: int) -> ContactPlan:
    """The steady plan of `gait` on the clock of absolute time (c = t / T): `points`
    samples step_ns apart from t_ns."""
    schedule = ContactSchedule(gait)
    schedule.reset(int(t_ns))
    return schedule.plan(int(t_ns), step_ns, points)
