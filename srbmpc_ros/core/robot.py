"""Robot descriptions: config/robots/<name>.yaml -> RobotModel. No robot constant lives in code."""
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError
from ..resources import config_path, load_yaml
from .legs import LEGS

DEFAULT_ROBOT = 'panther'
#: Default foothold limit as a fraction of the leg's horizontal reach at nominal height (the
#: rest is the margin to a straight knee): panther 0.75 x 0.196 m = 0.147 m.
FOOTHOLD_REACH_FRACTION = 0.75


@dataclass(frozen=True)
class RobotModel:
    """Single-rigid-body parameters of a robot (SI units, body frame x forward, y left, z up).

    hip_positions_body / nominal_feet_body: shape (4, 3), rows in LEGS order, relative to the
    CoM in the body frame. foothold_limit_m: the largest horizontal foothold offset from the
    shoulder (m; the description's `foothold_limit_m`, else FOOTHOLD_REACH_FRACTION of the
    leg's horizontal reach at nominal height, see `leg_reach_m`). `description` keeps the
    whole YAML for the sections later layers read (joints, limits, gains).
    """

    name: str
    mass_kg: float
    inertia_body: np.ndarray
    nominal_height_m: float
    hip_positions_body: np.ndarray
    nominal_feet_body: np.ndarray
    link_lengths_m: dict
    gravity_mps2: float = 9.81
    foothold_limit_m: float = 0.15
    description: dict = field(default_factory=dict, repr=False)

    @property
    def weight_n(self) -> float:
        """m g in N."""
        return self.mass_kg * self.gravity_mps2

    @property
    def inertia_inv(self) -> np.ndarray:
        return np.linalg.inv(self.inertia_body)


def _vector(value: Any, shape: tuple, what: str, source: str) -> np.ndarray:
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise ConfigError(f'{source}: {what} must be numbers, got {value!r}') from err
    if array.shape != shape or not np.all(np.isfinite(array)):
        raise ConfigError(f'{source}: {what} must be finite with shape {shape}, got {value!r}')
    return array


def _legs_table(table: Any, what: str, source: str) -> np.ndarray:
    if not isinstance(table, dict) or set(table) != set(LEGS):
        raise ConfigError(f'{source}: {what} must map each of {LEGS} to [x, y, z], got {table!r}')
    return np.array([_vector(table[leg], (3,), f'{what}.{leg}', source) for leg in LEGS])


def robot_from_dict(data: dict, source: str = '<dict>') -> RobotModel:
    """Validate a robot description dictionary (the YAML's content)."""
    if not isinstance(data, dict):
        raise ConfigError(f'{source}: a robot description must be a mapping')
    for key in ('name', 'mass_kg', 'inertia_kgm2', 'nominal_height_m', 'hip_positions_m',
                'nominal_feet_m', 'link_lengths_m'):
        if key not in data:
            raise ConfigError(f'{source}: missing key {key!r}')
    mass = float(data['mass_kg'])
    if not mass > 0.0:
        raise ConfigError(f'{source}: mass_kg must be > 0, got {mass}')
    inertia = np.asarray(data['inertia_kgm2'], dtype=float)
    if inertia.shape == (3,):
        inertia = np.diag(inertia)
    if inertia.shape != (3, 3) or not np.allclose(inertia, inertia.T) or \
            np.linalg.eigvalsh(inertia).min() <= 0.0:
        raise ConfigError(f'{source}: inertia_kgm2 must be 3 positive diagonal entries or a '
                          f'symmetric positive definite 3x3, got {data["inertia_kgm2"]!r}')
    height = float(data['nominal_height_m'])
    if not height > 0.0:
        raise ConfigError(f'{source}: nominal_height_m must be > 0, got {height}')
    links = data['link_lengths_m']
    if not isinstance(links, dict) or not all(float(v) >= 0.0 for v in links.values()):
        raise ConfigError(f'{source}: link_lengths_m must map link names to lengths >= 0')
    hips = _legs_table(data['hip_positions_m'], 'hip_positions_m', source)
    if 'foothold_limit_m' in data:
        limit = float(data['foothold_limit_m'])
    else:
        limit = FOOTHOLD_REACH_FRACTION * leg_reach_m(links, height + float(hips[:, 2].mean()))
    if not limit > 0.0:
        raise ConfigError(f'{source}: foothold_limit_m must be > 0 (or the legs must reach '
                          f'below the hips at nominal height), got {limit}')
    return RobotModel(
        name=str(data['name']), mass_kg=mass, inertia_body=inertia, nominal_height_m=height,
        hip_positions_body=hips,
        nominal_feet_body=_legs_table(data['nominal_feet_m'], 'nominal_feet_m', source),
        link_lengths_m={k: float(v) for k, v in links.items()},
        gravity_mps2=float(data.get('gravity_mps2', 9.81)), foothold_limit_m=limit,
        description=data)


def leg_reach_m(link_lengths_m: dict, hip_height_m: float) -> float:
    """Horizontal reach (m) of a straight thigh + shank from a hip hip_height_m above the
    ground: sqrt((thigh + shank)^2 - h^2), 0 if the leg cannot reach the ground."""
    length = float(link_lengths_m.get('thigh', 0.0)) + float(link_lengths_m.get('shank', 0.0))
    return float(np.sqrt(max(length ** 2 - hip_height_m ** 2, 0.0)))


def robot_file(name_or_path: str) -> Path:
    """The YAML file of a robot given by name (config/robots/<name>.yaml) or by path."""
    candidate = Path(name_or_path)
    if candidate.suffix in ('.yaml', '.yml'):
        if not candidate.is_file():
            raise ConfigError(f'robot description {name_or_path!r} does not exist')
        return candidate
    path = config_path('robots', f'{name_or_path}.yaml')
    if not path.is_file():
        known = sorted(p.stem for p in path.parent.glob('*.yaml'))
        raise ConfigError(f'unknown robot {name_or_path!r}; known robots: {known}')
    return path


def load_robot(name_or_path: str = DEFAULT_ROBOT) -> RobotModel:
    """Load and validate a robot description by name or YAML path. A description with
    `extends: <robot>` is that robot's description with its own keys on top (mappings
    merged key by key, e.g. one joint's torque limit; anything else replaced)."""
    path = robot_file(name_or_path)
    return robot_from_dict(_resolved(path, ()), str(path))


def _resolved(path: Path, seen: tuple) -> dict:
    if path in seen:
        raise ConfigError(f'robot description {path}: `extends` loops through {list(seen)}')
    data = load_yaml(path, 'robot description')
    base = data.pop('extends', None)
    if base is None:
        return data
    if not isinstance(base, str):
        raise ConfigError(f'{path}: extends must be a robot name or path, got {base!r}')
    return _merged(_resolved(robot_file(base), seen + (path,)), data)


def _merged(base: dict, top: dict) -> dict:
    out = dict(base)
    for key, value in top.items():
        out[key] = _merged(out[key], value) if isinstance(value, dict) and \
            isinstance(out.get(key), dict) else value
    return out
