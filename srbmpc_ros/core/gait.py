"""Time-based periodic gaits: per-leg stance/swing with phase offsets (config/gaits.yaml).

Leg i is in stance when its phase phi_i(t) = (t / T + offset_i) mod 1 is below the duty
factor stance_s / T, where T = stance_s + swing_s. The contact plan is a function of time;
the MPC samples it at its own step (`contact_plan`).
"""
from dataclasses import dataclass, field

import numpy as np
import yaml

from ..errors import ConfigError
from ..resources import config_path
from .legs import LEGS

GAIT_NAMES = ('stand', 'trot', 'bound', 'pace', 'gallop', 'pronk', 'crawl')


@dataclass(frozen=True)
class Gait:
    """A periodic gait. offsets: (4,) phase offsets in [0, 1), LEGS order."""

    name: str
    stance_s: float
    swing_s: float
    offsets: np.ndarray
    mpc_dt_s: float = 0.02
    horizon: int = 7
    weights: str = 'trot'
    swing_height_m: float = 0.08
    foothold_gain: float = 0.5
    options: dict = field(default_factory=dict)

    @property
    def period_s(self) -> float:
        return self.stance_s + self.swing_s

    @property
    def duty(self) -> float:
        return self.stance_s / self.period_s if self.swing_s > 0 else 1.0

    def phase(self, t: float) -> np.ndarray:
        """(4,) phase in [0, 1) of each leg's cycle at time t (s); stance is [0, duty)."""
        return np.mod(t / self.period_s - self.offsets, 1.0)

    def contact(self, t: float) -> np.ndarray:
        """(4,) bool: which legs are in stance at time t."""
        if self.swing_s <= 0.0:
            return np.ones(4, dtype=bool)
        return self.phase(t) < self.duty - 1e-9

    def contact_plan(self, t0: float, dt_s: float, steps: int) -> np.ndarray:
        """(steps, 4) bool: contact over [t0 + k dt, t0 + (k+1) dt), sampled at the midpoint."""
        times = t0 + (np.arange(steps) + 0.5) * dt_s
        return np.array([self.contact(t) for t in times]).reshape(steps, 4)

    def stance_progress(self, t: float) -> np.ndarray:
        """(4,) fraction of the current stance elapsed (1 in swing)."""
        phase = self.phase(t)
        return np.where(phase < self.duty, phase / max(self.duty, 1e-9), 1.0)

    def swing_progress(self, t: float) -> np.ndarray:
        """(4,) fraction of the current swing elapsed (0 in stance)."""
        phase = self.phase(t)
        swing = 1.0 - self.duty
        return np.where(phase >= self.duty, (phase - self.duty) / max(swing, 1e-9), 0.0)

    def time_to_touchdown(self, t: float) -> np.ndarray:
        """(4,) seconds until each leg's next touchdown (0 for legs in stance)."""
        phase = self.phase(t)
        return np.where(phase >= self.duty, (1.0 - phase) * self.period_s, 0.0)


def _gait_from_dict(name: str, data: dict) -> Gait:
    try:
        offsets = np.array([float(data['offsets'][leg]) for leg in LEGS])
        gait = Gait(name=name, stance_s=float(data['stance_s']), swing_s=float(data['swing_s']),
                    offsets=np.mod(offsets, 1.0), mpc_dt_s=float(data['mpc_dt_s']),
                    horizon=int(data['horizon']), weights=str(data['weights']),
                    swing_height_m=float(data.get('swing_height_m', 0.08)),
                    foothold_gain=float(data.get('foothold_gain', 0.5)),
                    options=dict(data.get('options', {})))
    except (KeyError, TypeError, ValueError) as err:
        raise ConfigError(f'gait {name!r}: invalid or missing field ({err})') from err
    if gait.stance_s <= 0.0 or gait.swing_s < 0.0:
        raise ConfigError(f'gait {name!r}: need stance_s > 0 and swing_s >= 0')
    return gait


def load_gaits(path=None) -> dict:
    """All gait presets: {name: Gait} from config/gaits.yaml (or `path`)."""
    path = path or config_path('gaits.yaml')
    with open(path, encoding='utf-8') as stream:
        data = yaml.safe_load(stream)
    return {name: _gait_from_dict(name, entry) for name, entry in data['gaits'].items()}


def load_gait(name: str, overrides: dict | None = None) -> Gait:
    """One gait preset by name, optionally with fields overridden (e.g. stance_s)."""
    gaits = load_gaits()
    if name not in gaits:
        raise ConfigError(f'unknown gait {name!r}; known gaits: {sorted(gaits)}')
    if not overrides:
        return gaits[name]
    data = yaml.safe_load(open(config_path('gaits.yaml'), encoding='utf-8'))['gaits'][name]
    data = {**data, **overrides}
    return _gait_from_dict(name, data)
