"""MPC cost weights (eq. 5): presets from config/weights/*.yaml, Table II among them."""
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import yaml

from ..errors import ConfigError
from ..resources import config_path

_TERMS = ('p', 'v', 'R', 'w')


@dataclass(frozen=True)
class MpcWeights:
    """Diagonal weights (3 per term, x/y/z) for stage and terminal cost and for the inputs.

    p: CoM position, v: CoM velocity, R: orientation (Q_R of eq. 5/22; for the eta
    formulation Q_eta = Q_R), w: body angular velocity, input: R_u on the GRFs.
    """

    stage: dict
    terminal: dict
    input: np.ndarray
    name: str = 'custom'

    def with_term(self, term: str, values, terminal: bool = False) -> 'MpcWeights':
        """A copy with one term changed (live tuning)."""
        table = dict(self.terminal if terminal else self.stage)
        table[term] = _three(values, term)
        return replace(self, **{'terminal' if terminal else 'stage': table})


def _three(value, what) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if array.shape == ():
        array = np.full(3, float(array))
    if array.shape != (3,) or not np.all(np.isfinite(array)) or np.any(array < 0):
        raise ConfigError(f'weight {what} must be 3 finite values >= 0, got {value!r}')
    return array


def weights_from_dict(data: dict, name: str = 'custom') -> MpcWeights:
    """Build weights from {'stage': {p, v, R, w}, 'terminal': {...} (optional), 'input'}."""
    if not isinstance(data, dict) or 'stage' not in data or 'input' not in data:
        raise ConfigError(f'weights {name!r}: need keys stage and input, got {data!r}')
    stage = {}
    for term in _TERMS:
        if term not in data['stage']:
            raise ConfigError(f'weights {name!r}: stage.{term} missing')
        stage[term] = _three(data['stage'][term], f'{name}.stage.{term}')
    terminal = dict(stage)
    for term, value in (data.get('terminal') or {}).items():
        if term not in _TERMS:
            raise ConfigError(f'weights {name!r}: unknown terminal term {term!r}')
        terminal[term] = _three(value, f'{name}.terminal.{term}')
    inputs = _three(data['input'], f'{name}.input')
    if np.any(inputs <= 0):
        raise ConfigError(f'weights {name!r}: input weights must be > 0 (strictly convex QP)')
    return MpcWeights(stage=stage, terminal=terminal, input=inputs,
                      name=str(data.get('name', name)))


def load_weights(name_or_path: str) -> MpcWeights:
    """Load a preset by name (config/weights/<name>.yaml) or by YAML path."""
    path = Path(name_or_path)
    if path.suffix not in ('.yaml', '.yml'):
        path = config_path('weights', f'{name_or_path}.yaml')
    if not path.is_file():
        known = sorted(p.stem for p in config_path('weights').glob('*.yaml'))
        raise ConfigError(f'unknown weights preset {name_or_path!r}; known: {known}')
    with open(path, encoding='utf-8') as stream:
        return weights_from_dict(yaml.safe_load(stream), path.stem)


def weights_with_overrides(weights: MpcWeights, overrides: dict) -> MpcWeights:
    """`weights` with terms replaced: keys 'stage.<term>', 'terminal.<term>' (term p, v, R,
    w) or 'input', values 3 numbers (or one). Empty values are skipped (the preset's value
    stays). Raises ConfigError naming a bad key or value."""
    out = weights
    for key, value in (overrides or {}).items():
        if value is None or (np.ndim(value) > 0 and len(value) == 0):
            continue
        parts = str(key).split('.')
        if parts == ['input']:
            inputs = _three(value, 'input')
            if np.any(inputs <= 0):
                raise ConfigError(f'input weights must be > 0 (strictly convex QP), got '
                                  f'{value!r}')
            out = replace(out, input=inputs)
        elif len(parts) == 2 and parts[0] in ('stage', 'terminal') and parts[1] in _TERMS:
            out = out.with_term(parts[1], value, terminal=parts[0] == 'terminal')
        else:
            raise ConfigError(f'unknown weight {key!r}; expected stage.<term>, '
                              f'terminal.<term> (term one of {_TERMS}) or input')
    return out
