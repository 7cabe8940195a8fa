"""The srbmpc_tune config file: a scenario, fixed parameter overrides and a grid, validated
against the nodes' parameter tables (nodes/parameters.py) before anything runs. The
schema is in tools/tune.py's docstring and docs/tools.md.
"""
import difflib
import itertools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List, Tuple

from ..core.gait import GAIT_NAMES
from ..errors import ConfigError
from ..nodes import parameters as P
from ..resources import config_path, load_yaml
from .reference_docs import NODE_TABLES

#: nodes of the lock-step stack whose parameters a trial may set
NODES = tuple(name for name in NODE_TABLES if name != 'bringup')
#: parameters that are not a trial's to set: (node or '*', name) -> where they come from
OWNED = {('*', 'robot'): 'scenario.robot sets it for every node',
         ('*', 'mode'): 'trials run lock-step (the wiring sets mode)',
         ('*', 'use_sim_time'): 'the wiring sets it',
         ('sim_node', 'stop_after_s'): 'the trial harness pauses the sim with it'}
TOP_KEYS = ('scenario', 'parameters', 'grid', 'topics', 'wall_limit_s')
SCENARIO_KEYS = ('robot', 'duration_s', 'commands', 'gaits', 'pushes')


@dataclass(frozen=True)
class TuneScenario:
    """What every trial runs: robot, duration_s (sim s), commands ((t_s, vx m/s, vy m/s,
    yaw_rate rad/s), ...) body frame, the first at t 0; gait switches ((t_s, gait), ...)
    after t 0 (the first gait is gait_scheduler_node's `gait`); pushes ((t_s, (fx, fy, fz)
    world N), ...)."""

    robot: str
    duration_s: float
    commands: Tuple[Tuple[float, float, float, float], ...]
    gaits: Tuple[Tuple[float, str], ...] = ()
    pushes: Tuple[Tuple[float, Tuple[float, float, float]], ...] = ()


@dataclass(frozen=True)
class Trial:
    """One grid point: number (1-based), values ((node, name, value), ...) of the grid,
    overrides {node: {name: value}} (the fixed parameters and the grid values)."""

    number: int
    values: Tuple[Tuple[str, str, object], ...]
    overrides: Dict[str, Dict[str, object]]


@dataclass(frozen=True)
class TuneConfig:
    path: Path
    text: str
    scenario: TuneScenario
    fixed: Dict[str, Dict[str, object]]
    grid: Tuple[Tuple[str, str, Tuple[object, ...]], ...]
    trials: Tuple[Trial, ...]
    topics: Tuple[str, ...] = ()
    wall_limit_s: float = 900.0

    def label(self, node: str, name: str) -> str:
        """A grid parameter's column name: its name, or node/name when two nodes share it."""
        shared = sum(1 for _n, other, _v in self.grid if other == name) > 1
        return f'{node}/{name}' if shared else name


def resolve(spec: str) -> Path:
    """A file path, or the name of a shipped config (config/tune/<name>.yaml)."""
    path = Path(spec)
    if path.is_file():
        return path
    shipped = config_path('tune', f'{spec}.yaml')
    if not path.suffix and shipped.is_file():
        return shipped
    raise ConfigError(f'--config {spec!r}: no such file (nor config/tune/{spec}.yaml)')


def load_config(spec: str) -> TuneConfig:
    """Read and validate a tune config. Raises ConfigError with the reason."""
    path = resolve(spec)
    raw = load_yaml(path, 'tune config')
    if not isinstance(raw, dict):
        raise ConfigError(f'{path}: expected a mapping with keys {list(TOP_KEYS)}')
    _known_keys(raw, TOP_KEYS, str(path))
    scenario = _scenario(raw.get('scenario'))
    fixed = {node: {name: check_value(node, name, value) for name, value in params.items()}
             for node, params in _by_node(raw.get('parameters') or {}, 'parameters').items()}
    grid = []
    for node, params in _by_node(raw.get('grid') or {}, 'grid').items():
        for name, values in params.items():
            where = f'grid.{node}.{name}'
            if not isinstance(values, list) or not values:
                raise ConfigError(f'{where}: expected a non-empty list of values, got '
                                  f'{values!r}')
            if name in fixed.get(node, {}):
                raise ConfigError(f'{where}: also set under parameters.{node}; give it in one')
            grid.append((node, name, tuple(check_value(node, name, v, where) for v in values)))
    if not grid:
        raise ConfigError(f'{path}: grid is empty; give at least one node parameter and '
                          f'its values')
    trials = []
    for number, combo in enumerate(itertools.product(*(values for *_k, values in grid)), 1):
        overrides = {node: dict(params) for node, params in fixed.items()}
        values = []
        for (node, name, _all), value in zip(grid, combo):
            overrides.setdefault(node, {})[name] = value
            values.append((node, name, value))
        trials.append(Trial(number, tuple(values), overrides))
    topics = raw.get('topics') or ()
    if not isinstance(topics, (list, tuple)) or not all(isinstance(t, str) for t in topics):
        raise ConfigError(f'topics: expected a list of topic names, got {topics!r}')
    from .recorder import parse_topic
    for topic in topics:
        if parse_topic(topic)[1] is None:
            raise ConfigError(f'topics: unknown topic {topic!r}: not in the stack contract '
                              f'(srbmpc_ros/nodes/topics.py); give it as NAME:pkg/msg/Type')
    wall = _number(raw.get('wall_limit_s', 900.0), 'wall_limit_s')
    if wall <= 0:
        raise ConfigError(f'wall_limit_s must be > 0, got {wall}')
    return TuneConfig(path, path.read_text(encoding='utf-8'), scenario, fixed, tuple(grid),
                      tuple(trials), tuple(topics), wall)


def _known_keys(mapping: dict, allowed, where: str) -> None:
    unknown = [k for k in mapping if k not in allowed]
    if unknown:
        raise ConfigError(f'{where}: unknown key(s) {unknown}; expected {list(allowed)}')


def _by_node(section, what: str) -> Dict[str, dict]:
    if not isinstance(section, dict):
        raise ConfigError(f'{what}: expected a mapping node -> {{parameter: value}}, got '
                          f'{section!r}')
    for node, params in section.items():
        if node not in NODES:
            raise ConfigError(f"{what}: unknown node {node!r}; the stack's nodes are "
                              f'{list(NODES)}')
        if not isinstance(params, dict):
            raise ConfigError(f'{what}.{node}: expected a mapping parameter -> value, got '
                              f'{params!r}')
    return section


def _number(value, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            not math.isfinite(value):
        raise ConfigError(f'{where}: expected a finite number, got {value!r}')
    return float(value)


def check_value(node: str, name: str, value, where: str = ''):
    """`value` as the type node's parameter `name` declares (nodes/parameters.py), within
    its range and choices. Raises ConfigError naming the node, parameter and value."""
    where = where or f'parameters.{node}.{name}'
    for (owner, owned), reason in OWNED.items():
        if owned == name and owner in ('*', node):
            raise ConfigError(f"{where}: {node} parameter {name!r} is not a trial's to set: "
                              f'{reason}')
    table = {p.name: p for p in NODE_TABLES[node][0]}
    param = table.get(name)
    if param is None:
        close = difflib.get_close_matches(name, table, n=3)
        hint = f'; did you mean {close}?' if close else ''
        raise ConfigError(f'{where}: {node} has no parameter {name!r} (docs/parameters.md)'
                          f'{hint}')
    if param.type == P.DOUBLE:
        value = _number(value, where)
    elif param.type == P.INTEGER:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f'{where}: expected an integer, got {value!r}')
    elif param.type == P.BOOL:
        if not isinstance(value, bool):
            raise ConfigError(f'{where}: expected true or false, got {value!r}')
    elif param.type == P.STRING:
        if not isinstance(value, str):
            raise ConfigError(f'{where}: expected a string, got {value!r}')
        if param.choices and value not in param.choices:
            raise ConfigError(f'{where}: {value!r} is not one of {list(param.choices)}')
    elif param.type == P.DOUBLES:
        if not isinstance(value, list) or not value:
            raise ConfigError(f'{where}: {name} is an array of numbers: expected a non-empty '
                              f'list (a grid of arrays is a list of lists), got {value!r}')
        value = [_number(v, where) for v in value]
    if param.range is not None and param.type in (P.DOUBLE, P.INTEGER):
        low, high = param.range
        if not low <= value <= high:
            raise ConfigError(f"{where}: {value!r} is outside {node} {name}'s range "
                              f'[{low:g}, {high:g}]')
    return value


def _scenario(raw) -> TuneScenario:
    if not isinstance(raw, dict):
        raise ConfigError(f'scenario: expected a mapping with keys {list(SCENARIO_KEYS)}, '
                          f'got {raw!r}')
    _known_keys(raw, SCENARIO_KEYS, 'scenario')
    robot = raw.get('robot', 'panther')
    if not isinstance(robot, str):
        raise ConfigError(f'scenario.robot: expected a robot name, got {robot!r}')
    duration = _number(raw.get('duration_s'), 'scenario.duration_s')
    if duration <= 0:
        raise ConfigError(f'scenario.duration_s must be > 0, got {duration}')
    commands = [_row(c, 4, f'scenario.commands[{i}] [t_s, vx, vy, yaw_rate]')
                for i, c in enumerate(raw.get('commands') or [])]
    if not commands or commands[0][0] != 0.0:
        raise ConfigError('scenario.commands: expected keyframes [t_s, vx, vy, yaw_rate], '
                          'the first at t_s 0')
    gaits: List[Tuple[float, str]] = []
    for i, g in enumerate(raw.get('gaits') or []):
        if not isinstance(g, list) or len(g) != 2 or g[1] not in GAIT_NAMES:
            raise ConfigError(f'scenario.gaits[{i}]: expected [t_s, gait] with a gait of '
                              f'{list(GAIT_NAMES)}, got {g!r}')
        gaits.append((_number(g[0], f'scenario.gaits[{i}] t_s'), g[1]))
    pushes = [_row(p, 4, f'scenario.pushes[{i}] [t_s, fx, fy, fz]')
              for i, p in enumerate(raw.get('pushes') or [])]
    for what, rows in (('commands', commands), ('gaits', gaits), ('pushes', pushes)):
        times = [r[0] for r in rows]
        if times != sorted(times) or any(not 0.0 <= t < duration for t in times):
            raise ConfigError(f'scenario.{what}: times must be sorted, in [0, duration_s = '
                              f'{duration:g}), got {times}')
    if any(t == 0.0 for t, _g in gaits):
        raise ConfigError('scenario.gaits: switches come after t 0; the first gait is '
                          'gait_scheduler_node `gait` (parameters or grid)')
    return TuneScenario(robot, duration, tuple(commands), tuple(gaits),
                        tuple((p[0], tuple(p[1:])) for p in pushes))


def _row(raw, size: int, where: str) -> Tuple[float, ...]:
    if not isinstance(raw, list) or len(raw) != size:
        raise ConfigError(f'{where}: expected {size} numbers, got {raw!r}')
    return tuple(_number(v, where) for v in raw)
