"""Gait presets (config/gaits.yaml): per-leg stance/swing with phase offsets, and what else
belongs to a gait (MPC step and horizon, weights preset, swing height, foothold gain).

Leg i is in stance when its phase phi_i = (c - offset_i) mod 1 is below the duty factor
stance_s / T, where T = stance_s + swing_s and c is the gait clock in cycles. `phase`,
`contact`, `stance_progress` and `swing_progress` give that table for a clock running at
c = t / T; core.gait_schedule runs the clock (its rate follows the commanded speed, and it
hands legs over between gaits) and builds the contact plan from it.
"""
import functools
from dataclasses import dataclass, field
from typing import Optional

import numpy as np
import yaml

from ..errors import ConfigError
from ..resources import config_path
from .legs import LEGS

GAIT_NAMES = ('stand', 'trot', 'bound', 'pace', 'gallop', 'pronk', 'crawl')


@dataclass(frozen=True)
class Gait:
    """A periodic gait. offsets: (4,) phase offsets in [0, 1), LEGS order; mpc_dt_s, horizon:
    the MPC's step (s) and horizon (steps) for it; weights: the MPC weight preset
    (config/weights/<name>.yaml); swing_height_m: swing apex above the higher end point;
    foothold_gain: k of the foothold p_shoulder + k T_stance v_d + sqrt(z0 / g) (v - v_d);
    options: the reference profile (vertical_reference, alpha_theta, horizontal_reference)."""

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

    @property
    def has_swing(self) -> bool:
        """False for a stand (every leg in stance all the time)."""
        return self.swing_s > 0.0

    def same_as(self, other: 'Gait') -> bool:
        """The same preset with the same timing (name, stance_s, swing_s, offsets)."""
        return (self.name == other.name and self.stance_s == other.stance_s
                and self.swing_s == other.swing_s
                and np.array_equal(self.offsets, other.offsets))

    def phase(self, t):
        """Phase in [0, 1) of each leg's cycle at time t (s) for the clock c = t / T: shape
        (4,) for a scalar t, (M, 4) for M times; stance is [0, duty)."""
        t = np.asarray(t, dtype=float)
        return np.mod(t[..., None] / self.period_s - self.offsets, 1.0)

    def contact(self, t):
        """Which legs are in stance at time(s) t: bool, shape as `phase`."""
        phase = self.phase(t)
        if not self.has_swing:
            return np.ones(phase.shape, dtype=bool)
        return phase < self.duty - 1e-9

    def stance_progress(self, t):
        """Fraction of the current stance elapsed (1 in swing), shape as `phase`."""
        phase = self.phase(t)
        return np.where(phase < self.duty, phase / max(self.duty, 1e-9), 1.0)

    def swing_progress(self, t):
        """Fraction of the current swing elapsed (0 in stance), shape as `phase`."""
        phase = self.phase(t)
        swing = 1.0 - self.duty
        return np.where(phase >= self.duty, (phase - self.duty) / max(swing, 1e-9), 0.0)


_FIELDS = {'stance_s', 'swing_s', 'offsets', 'mpc_dt_s', 'horizon', 'weights',
           'swing_height_m', 'foothold_gain', 'options'}
_OPTIONS = {'vertical_reference', 'alpha_theta', 'horizontal_reference'}


def _gait_from_dict(name: str, data: dict) -> Gait:
    unknown = sorted(set(data) - _FIELDS)
    if unknown:
        raise ConfigError(f'gait {name!r}: unknown fields {unknown}; known: {sorted(_FIELDS)}')
    unknown = sorted(set(data.get('options', {}) or {}) - _OPTIONS)
    if unknown:
        raise ConfigError(f'gait {name!r}: unknown options {unknown}; known: {sorted(_OPTIONS)}')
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
        raise ConfigError(f'gait {name!r}: need stance_s > 0 and swing_s >= 0, got '
                          f'{gait.stance_s}, {gait.swing_s}')
    if not (0.0 <= gait.swing_height_m <= 0.5 and 0.0 <= gait.foothold_gain <= 2.0):
        raise ConfigError(f'gait {name!r}: need swing_height_m in [0, 0.5] m and '
                          f'foothold_gain in [0, 2], got {gait.swing_height_m}, '
                          f'{gait.foothold_gain}')
    if gait.horizon < 1 or not 1e-4 <= gait.mpc_dt_s <= 1.0:
        raise ConfigError(f'gait {name!r}: need horizon >= 1 and mpc_dt_s in [1e-4, 1] s, '
                          f'got {gait.horizon}, {gait.mpc_dt_s}')
    return gait


@functools.lru_cache(maxsize=8)
def _gait_table(path: str) -> dict:
    with open(path, encoding='utf-8') as stream:
        data = yaml.safe_load(stream)
    if not isinstance(data, dict) or not isinstance(data.get('gaits'), dict):
        raise ConfigError(f'{path}: expected a mapping with a `gaits` mapping')
    return data['gaits']


def load_gaits(path=None) -> dict:
    """All gait presets: {name: Gait} from config/gaits.yaml (or `path`; read once)."""
    table = _gait_table(str(path or config_path('gaits.yaml')))
    return {name: _gait_from_dict(name, entry) for name, entry in table.items()}


def load_gait(name: str, overrides: dict | None = None) -> Gait:
    """One gait preset by name, optionally with fields overridden (e.g. stance_s). An
    unknown name raises ConfigError naming the known gaits."""
    table = _gait_table(str(config_path('gaits.yaml')))
    if name not in table:
        raise ConfigError(f'unknown gait {name!r}; known gaits: {sorted(table)}')
    return _gait_from_dict(name, {**table[name], **(overrides or {})})


#: The stance and swing durations (s) a timing override (timed_gait) may set.
STANCE_RANGE_S = (0.05, 2.0)
SWING_RANGE_S = (0.05, 1.0)


def timing_error(stance_s: float, swing_s: float) -> Optional[str]:
    """Why a timing override is refused (None if it is fine): each of stance_s and swing_s
    (s) is 0 (the preset's) or within STANCE_RANGE_S / SWING_RANGE_S."""
    for name, value, (low, high) in (('stance_s', stance_s, STANCE_RANGE_S),
                                     ('swing_s', swing_s, SWING_RANGE_S)):
        if not (value == 0.0 or low <= value <= high):
            return (f"{name} must be 0 (the gait preset's) or within [{low:g}, {high:g}] s, "
                    f'got {value!r}')
    return None


def timed_gait(name: str, stance_s: float = 0.0, swing_s: float = 0.0) -> Gait:
    """The preset `name` (load_gait) with its stance and swing durations (s) overridden
    where non-zero; a gait without swing (the stand) is left as it is. Raises ConfigError
    for an unknown name or a duration outside timing_error's ranges."""
    reason = timing_error(float(stance_s), float(swing_s))
    if reason:
        raise ConfigError(f'gait {name!r}: {reason}')
    gait = load_gait(name)
    if not gait.has_swing:
        return gait
    overrides = {key: float(value) for key, value in (('stance_s', stance_s),
                                                       ('swing_s', swing_s)) if value}
    return load_gait(name, overrides) if overrides else gait
