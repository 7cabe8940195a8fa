"""How much the state estimator trusts each planned stance foot (pure Python).

A planned stance is trusted gradually: 0 at its touch-down, 1 once ramp_s has passed, and
back to 0 at its lift-off over the last ramp_s (as on MIT Cheetah 3, Bledt et al. 2018, in
time rather than in phase). A foot that touches down later than planned or lifts off early
still moves; in a gait with flight phases the velocity covariance has grown by the time of
the touch-down, so the estimator's gate lets that foot's velocity in and the error is held
through the next flight (a bound at 1 m/s in PyBullet: 0.4 m/s). With the ramp it barely
enters. The touch-down side runs on the time since the leg's planned touch-down as this
component saw it (a stance held since reset() is trusted fully); the lift-off side on the
plan's time to the lift-off (ContactState.stance_left_s; a stance with no end in the plan,
e.g. a stand, is trusted fully).
"""
import math

import numpy as np

from ..errors import ConfigError
from .contact_plan import ContactState
from .legs import NUM_LEGS


class ContactTrust:
    """reset(), update(t_s, contact state) -> (4,) trust in [0, 1]. ramp_s > 0 (s)."""

    def __init__(self, ramp_s: float) -> None:
        if not (math.isfinite(ramp_s) and ramp_s > 0.0):
            raise ConfigError(f'contact trust ramp_s must be finite and > 0 s, got {ramp_s!r}')
        self.ramp_s = float(ramp_s)
        self.reset()

    def reset(self) -> None:
        """Every leg as if in a stance held since long ago."""
        self._touchdown_s = [-math.inf] * NUM_LEGS
        self._stance = [True] * NUM_LEGS

    def update(self, t_s: float, state: ContactState) -> np.ndarray:
        """The trust of each leg at t_s (s, non-decreasing) from the plan's contact there."""
        contact = np.asarray(state.contact, dtype=bool).tolist()      # plain bools, floats:
        left = [math.inf] * NUM_LEGS if state.stance_left_s is None else \
            np.asarray(state.stance_left_s, dtype=float).tolist()     # not numpy scalars
        trust = []
        for i in range(NUM_LEGS):
            if contact[i] and not self._stance[i]:
                self._touchdown_s[i] = float(t_s)
            self._stance[i] = contact[i]
            if not contact[i]:
                trust.append(0.0)
                continue
            since = float(t_s) - self._touchdown_s[i]
            trust.append(min(1.0, max(0.0, min(since, left[i]) / self.ramp_s)))
        return np.array(trust)
