"""The contact plan as it travels on the `contact_plan` topic, and reading it at a time.

A plan stamped t_ns samples a gait at t_ns + k step_ns (k = 0..K-1): per point and leg the
stance flag, the progress through the current stance or swing in [0, 1] and that stance's
or swing's duration (s). Pure numpy (no rclpy): the scheduler builds it, the estimator,
MPC and leg controller read it.
"""
from dataclasses import dataclass

import numpy as np

from ..core.gait import Gait
from ..errors import MessageError

NS_PER_S = 1_000_000_000


@dataclass(frozen=True)
class ContactState:
    """Contact at one time: contact (4,) bool; swing_progress (4,) in [0, 1] (0 in stance);
    swing_duration_s (4,) (the current or next swing's duration, s)."""

    contact: np.ndarray
    swing_progress: np.ndarray
    swing_duration_s: np.ndarray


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

    def at(self, t_ns: int) -> ContactState:
        """Contact at t_ns in [t_ns of the plan, end of the plan): the point before t, with
        its progress advanced; a phase that ends before the next point hands over to it.
        (Per leg in plain floats: this runs for every sensor sample in two nodes.)"""
        offset = int(t_ns) - self.t_ns
        if offset < 0 or offset >= self.horizon_ns:
            raise MessageError(f'time {t_ns} ns is outside the plan [{self.t_ns}, '
                               f'{self.t_ns + self.horizon_ns}) ns')
        k = offset // self.step_ns
        into_s = (offset - k * self.step_ns) / NS_PER_S
        left_s = self.step_ns / NS_PER_S - into_s
        lists = self._lists()
        stance_k, progress_k, duration_k = lists[0][k], lists[1][k], lists[2][k]
        has_next = k + 1 < len(lists[0])
        stance, swing_progress, swing_duration = [], [], []
        for i in range(len(stance_k)):
            down, duration = stance_k[i], duration_k[i]
            progress = progress_k[i] + into_s / duration
            if progress >= 1.0 - 1e-9 and has_next:       # the phase ended: hand over
                down, duration = lists[0][k + 1][i], lists[2][k + 1][i]
                progress = lists[1][k + 1][i] - left_s / duration
            progress = min(max(progress, 0.0), 1.0)
            stance.append(down)
            swing_progress.append(0.0 if down else progress)
            swing_duration.append(self.__dict__['_next_swing'][i] if down else duration)
        return ContactState(np.array(stance, dtype=bool), np.array(swing_progress),
                            np.array(swing_duration))

    def _lists(self):
        """stance, progress, duration as nested lists, and the first swing of each leg
        (computed once per plan)."""
        cached = self.__dict__.get('_cached_lists')
        if cached is None:
            cached = (self.stance.tolist(), self.progress.tolist(), self.duration_s.tolist())
            object.__setattr__(self, '_cached_lists', cached)
            object.__setattr__(self, '_next_swing', self.next_swing_s().tolist())
        return cached

    def next_swing_s(self) -> np.ndarray:
        """(4,) the first swing duration in the plan per leg (a stand: 1 s, never used)."""
        out = np.ones(self.stance.shape[1])
        for i in range(self.stance.shape[1]):
            swings = np.flatnonzero(~self.stance[:, i])
            if swings.size:
                out[i] = self.duration_s[swings[0], i]
        return out

    def contact_sequence(self, t_ns: int, dt_s: float, steps: int) -> np.ndarray:
        """(steps, 4) bool contact over [t + j dt, t + (j+1) dt), sampled at the midpoints
        (the MPC's contact plan); beyond the plan the last point holds."""
        out = np.empty((steps, self.stance.shape[1]), dtype=bool)
        last = self.t_ns + self.horizon_ns - 1
        for j in range(steps):
            t = min(int(t_ns) + int(round((j + 0.5) * dt_s * NS_PER_S)), last)
            out[j] = self.at(t).contact
        return out


def sample_gait(gait: Gait, t_ns: int, step_ns: int, points: int) -> ContactPlan:
    """The plan of `gait` from t_ns: `points` samples step_ns apart."""
    times = (int(t_ns) + np.arange(points) * int(step_ns)) / NS_PER_S
    stance = np.array([gait.contact(t) for t in times]).reshape(points, -1)
    if gait.swing_s <= 0.0:
        progress = np.array([np.mod(t / gait.stance_s, 1.0) * np.ones(4) for t in times])
        duration = np.full((points, 4), gait.stance_s)
    else:
        progress = np.array([np.where(gait.contact(t), gait.stance_progress(t),
                                      gait.swing_progress(t)) for t in times])
        duration = np.where(stance, gait.stance_s, gait.swing_s)
    return ContactPlan(int(t_ns), gait.name, int(step_ns), stance,
                       np.clip(progress, 0.0, 1.0), duration.astype(float))
