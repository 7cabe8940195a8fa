"""The contact plan: which legs are in stance over the coming horizon (pure numpy).

A plan stamped t_ns samples the schedule at t_ns + k step_ns (k = 0..K-1): per point and leg
the stance flag, the progress through the current stance or swing in [0, 1] and that
stance's or swing's duration (s). The gait scheduler (core.gait_scheduler) builds it; the
MPC, the state estimator and the leg controller read it. On the ROS side it travels as the
`contact_plan` message (nodes.conversions).

Reading a plan between its points (`sample`, `at`): the point before t with its progress
advanced; a stance or swing that ends before the next point hands over to that point's.
This is exact as long as at most one stance/swing boundary lies between two points.
"""
import math
from dataclasses import dataclass

import numpy as np

from ..errors import MessageError

NS_PER_S = 1_000_000_000


@dataclass(frozen=True)
class ContactState:
    """Contact at one time: contact (4,) bool; swing_progress (4,) in [0, 1] (0 in stance);
    swing_duration_s (4,) (the current or next swing's duration, s); stance_left_s (4,): a
    stance leg's time to its lift-off when the plan shows it (inf: not within the plan, or
    a stance with no end), 0 for a swing leg."""

    contact: np.ndarray
    swing_progress: np.ndarray
    swing_duration_s: np.ndarray
    stance_left_s: np.ndarray | None = None


@dataclass(frozen=True)
class PlanSamples:
    """The plan read at M times: stance (M, 4) bool, progress (M, 4) in [0, 1] through the
    current stance or swing, duration_s (M, 4) of that stance or swing (s)."""

    stance: np.ndarray
    progress: np.ndarray
    duration_s: np.ndarray


@dataclass(frozen=True)
class ContactPlan:
    """t_ns stamp; gait preset name; step_ns between points; stance (K, 4) bool; progress
    (K, 4) in [0, 1]; duration_s (K, 4) > 0."""

    t_ns: int
    gait: str
    step_ns: int
    stance: np.ndarray
    progress: np.ndarray
    duration_s: np.ndarray

    @property
    def next_plan_ns(self) -> int:
        """When the scheduler publishes the next plan."""
        return self.t_ns + self.step_ns

    @property
    def horizon_ns(self) -> int:
        return self.step_ns * self.stance.shape[0]

    def sample(self, times_ns, clamp: bool = False) -> PlanSamples:
        """The plan at the given times (ns, any shape (M,)). Times outside [t_ns, end) raise
        MessageError unless clamp, which holds the plan's first / last instant."""
        times = np.atleast_1d(np.asarray(times_ns, dtype=np.int64))
        offset = times - self.t_ns
        if clamp:
            offset = np.clip(offset, 0, self.horizon_ns - 1)
        elif np.any(offset < 0) or np.any(offset >= self.horizon_ns):
            raise MessageError(f'time {times.min()}..{times.max()} ns is outside the plan '
                               f'[{self.t_ns}, {self.t_ns + self.horizon_ns}) ns')
        k = offset // self.step_ns
        into_s = ((offset - k * self.step_ns) / NS_PER_S)[:, None]
        stance = self.stance[k].copy()
        duration = self.duration_s[k].copy()
        progress = self.progress[k] + into_s / duration
        ended = (progress >= 1.0 - 1e-9) & (k + 1 < self.stance.shape[0])[:, None]
        if np.any(ended):
            nxt = np.minimum(k + 1, self.stance.shape[0] - 1)
            left_s = np.broadcast_to(self.step_ns / NS_PER_S - into_s, ended.shape)
            stance[ended] = self.stance[nxt][ended]
            duration[ended] = self.duration_s[nxt][ended]
            progress[ended] = self.progress[nxt][ended] - left_s[ended] / duration[ended]
        return PlanSamples(stance, np.clip(progress, 0.0, 1.0), duration)

    def at(self, t_ns: int) -> ContactState:
        """Contact at t_ns in [t_ns of the plan, end of the plan); raises MessageError
        outside it. The same as sample([t_ns]) (a test checks it), in plain floats: it runs
        for every sensor sample in two nodes, where numpy's per-call cost dominates."""
        offset = int(t_ns) - self.t_ns
        if offset < 0 or offset >= self.horizon_ns:
            raise MessageError(f'time {t_ns} ns is outside the plan [{self.t_ns}, '
                               f'{self.t_ns + self.horizon_ns}) ns')
        last = self.__dict__.get('_last_at')
        if last is not None and last[0] == offset:
            return last[1]          # asked again for the same time (estimator, leg layer)
        state = self._at(offset)
        for array in (state.contact, state.swing_progress, state.swing_duration_s,
                      state.stance_left_s):
            array.flags.writeable = False           # shared with the next caller
        object.__setattr__(self, '_last_at', (offset, state))
        return state

    def _at(self, offset: int) -> ContactState:
        stance_rows, progress_rows, duration_rows, next_swing, lift_rows = self._lists()
        k = offset // self.step_ns
        into_s = (offset - k * self.step_ns) / NS_PER_S
        left_s = self.step_ns / NS_PER_S - into_s
        has_next = k + 1 < len(stance_rows)
        stance, swing_progress, swing_duration, stance_left = [], [], [], []
        for i, (down, progress, duration) in enumerate(zip(stance_rows[k], progress_rows[k],
                                                           duration_rows[k])):
            row = k
            progress += into_s / duration
            if progress >= 1.0 - 1e-9 and has_next:        # the phase ended: hand over
                row = k + 1
                down, duration = stance_rows[k + 1][i], duration_rows[k + 1][i]
                progress = progress_rows[k + 1][i] - left_s / duration
            progress = min(max(progress, 0.0), 1.0)
            stance.append(down)
            swing_progress.append(0.0 if down else progress)
            swing_duration.append(next_swing[i] if down else duration)
            # a stance ends in the plan when a later point has the leg in swing
            stance_left.append(((1.0 - progress) * duration if lift_rows[row][i] else math.inf)
                               if down else 0.0)
        return ContactState(np.array(stance, dtype=bool), np.array(swing_progress),
                            np.array(swing_duration), np.array(stance_left))

    def _lists(self):
        """stance, progress, duration as nested lists, next_swing_s and, per point and leg,
        whether a later point has the leg in swing (once per plan)."""
        cached = self.__dict__.get('_cached_lists')
        if cached is None:
            swing = ~np.asarray(self.stance, dtype=bool)
            later = np.zeros_like(swing)
            later[:-1] = np.flip(np.logical_or.accumulate(np.flip(swing[1:], 0), 0), 0)
            cached = (self.stance.tolist(), self.progress.tolist(), self.duration_s.tolist(),
                      self.next_swing_s().tolist(), later.tolist())
            object.__setattr__(self, '_cached_lists', cached)
        return cached

    def next_swing_s(self) -> np.ndarray:
        """(4,) the first swing duration in the plan per leg (a stand: 1 s, never used)."""
        swing = ~self.stance
        first = np.argmax(swing, axis=0)
        found = swing.any(axis=0)
        return np.where(found, self.duration_s[first, np.arange(self.stance.shape[1])], 1.0)

    def step_times_ns(self, t_ns: int, dt_s: float, steps: int) -> np.ndarray:
        """(steps,) midpoints t + (j + 1/2) dt of an MPC's steps (ns)."""
        return int(t_ns) + np.round((np.arange(steps) + 0.5) * dt_s * NS_PER_S).astype(np.int64)

    def contact_sequence(self, t_ns: int, dt_s: float, steps: int) -> np.ndarray:
        """(steps, 4) bool contact over [t + j dt, t + (j+1) dt), sampled at the midpoints
        (the MPC's contact plan); beyond the plan the last point holds."""
        return self.sample(self.step_times_ns(t_ns, dt_s, steps), clamp=True).stance
