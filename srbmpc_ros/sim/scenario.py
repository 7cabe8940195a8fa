"""Scenario files (config/scenarios/*.yaml) for the single-rigid-body simulator.

Schema (every key but `name`, `controller` and `duration_s` has a default):
  name: str
  controller: mpc | open_loop          (open_loop: the reference's feed-forward forces only)
  robot: panther                       (config/robots/<robot>.yaml)
  reference: gait | flip               (gait: velocity command + periodic gait; flip: the
                                        committed trajectory optimization)
  gait: trot                           (config/gaits.yaml), gait_overrides: {stance_s: ...}
  gait_switches: [{t, gait}, ...]      run-time gait switches (presets; the scheduler hands
                                        the legs over at lift-off / touchdown)
  weights: <the gait's preset>         (config/weights/<name>.yaml, or an inline mapping);
                                        given, it overrides every gait's preset
  formulation: vecR | eta, vecr_variant: exact | paper
  horizon, mpc_dt_s                    (default: the gait's)
  duration_s: float
  metrics_after_s: 1.0                 (summary errors are taken after this time)
  ground: {slope_deg: 0.0, mu: 0.6}    (a ramp z = x tan(slope) for x >= 0, flat for x < 0)
  initial_state: {p: [x, y, z], v: [...], rpy_deg: [roll, pitch, yaw], w_body: [...],
                  feet: nominal | under_shoulders}
                                       (p default: [0, 0, the robot's nominal height]; feet:
                                        nominal = the body's nominal stance, turned with it,
                                        on the ground; under_shoulders = on the ground below
                                        the shoulders of the body as it starts, e.g. rolled)
  command: [{t, vx, vy, yaw_rate, height}, ...]   keyframes, linearly interpolated; height
                                        above the ground under the robot (default: the
                                        robot's nominal height)
  disturbances: [{t, duration_s, force_n: [x, y, z], torque_nm: [x, y, z]}]  world frame,
                                        at the CoM
  flip: {file: flip/flip_twist_45.csv, slope_deg: 45.0}   (reference: flip)
  fz_max_factor: 3.0                   normal-force bound: factor m g / (stance feet), or
  fz_max_n: null                       a fixed bound per foot (N) when given
"""
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..core import so3
from ..core.footholds import shoulders_body
from ..core.gait import load_gait
from ..core.reference import Command
from ..core.robot import RobotModel, load_robot
from ..core.srb_dynamics import RigidBodyState
from ..core.weights import MpcWeights, load_weights, weights_from_dict
from ..errors import ConfigError
from ..resources import config_path, load_yaml

_KNOWN = {'name', 'controller', 'robot', 'reference', 'gait', 'gait_overrides', 'weights',
          'formulation', 'vecr_variant', 'horizon', 'mpc_dt_s', 'duration_s',
          'metrics_after_s', 'ground', 'initial_state', 'command', 'disturbances', 'flip',
          'description', 'mu', 'fz_max_factor', 'fz_max_n', 'gait_switches'}
_FEET = ('nominal', 'under_shoulders')


@dataclass(frozen=True)
class Disturbance:
    t_s: float
    duration_s: float
    force_world_n: np.ndarray
    torque_world_nm: np.ndarray


@dataclass(frozen=True)
class Scenario:
    """A validated scenario (see the module docstring for the file schema)."""

    name: str
    controller: str
    robot: str
    reference: str
    gait: str
    gait_overrides: dict
    weights: MpcWeights | None
    formulation: str
    vecr_variant: str
    horizon: int | None
    mpc_dt_s: float | None
    duration_s: float
    metrics_after_s: float
    slope_rad: float
    mu: float
    fz_max_factor: float
    fz_max_n: float | None
    initial: dict
    keyframes: list
    disturbances: list = field(default_factory=list)
    flip: dict = field(default_factory=dict)
    gait_switches: tuple = ()          # ((t_s, gait name), ...) in time order

    def command(self, t: float) -> Command:
        """The command at time t (linear interpolation of the keyframes, held at the ends)."""
        frames = self.keyframes
        times = np.array([f['t'] for f in frames])
        values = {key: np.interp(t, times, [f[key] for f in frames])
                  for key in ('vx', 'vy', 'yaw_rate', 'height')}
        return Command(float(values['vx']), float(values['vy']), float(values['yaw_rate']),
                       float(values['height']))

    def initial_state(self, robot: RobotModel) -> RigidBodyState:
        init = self.initial
        rpy = np.radians(init.get('rpy_deg', [0.0, 0.0, 0.0]))
        R = so3.rot_z(rpy[2]) @ so3.rot_y(rpy[1]) @ so3.rot_x(rpy[0])
        p = np.asarray(init.get('p', [0.0, 0.0, robot.nominal_height_m]), dtype=float)
        return RigidBodyState(p, np.asarray(init.get('v', [0.0] * 3), dtype=float), R,
                              np.asarray(init.get('w_body', [0.0] * 3), dtype=float))

    def initial_feet(self, robot: RobotModel, state: RigidBodyState, ground) -> np.ndarray:
        """(4, 3) world feet at the start (initial_state.feet), on `ground`."""
        body = robot.nominal_feet_body if self.initial.get('feet', 'nominal') == 'nominal' \
            else shoulders_body(robot)
        points = state.p_world + body @ state.R_world_body.T
        return np.array([ground.project(point) for point in points])


def _require(condition, message, source):
    if not condition:
        raise ConfigError(f'{source}: {message}')


def scenario_from_dict(data: dict, source: str = '<dict>') -> Scenario:
    """Validate a scenario mapping; messages name the file and the offending key."""
    _require(isinstance(data, dict), 'a scenario must be a mapping', source)
    unknown = sorted(set(data) - _KNOWN)
    _require(not unknown, f'unknown keys {unknown}', source)
    for key in ('name', 'controller', 'duration_s'):
        _require(key in data, f'missing key {key!r}', source)
    controller = data['controller']
    _require(controller in ('mpc', 'open_loop'),
             f"controller must be 'mpc' or 'open_loop', got {controller!r}", source)
    reference = data.get('reference', 'gait')
    _require(reference in ('gait', 'flip'),
             f"reference must be 'gait' or 'flip', got {reference!r}", source)
    # no weights: each gait's preset (a flip reference keeps the former default, trot)
    weights = data.get('weights', 'trot' if reference == 'flip' else None)
    if isinstance(weights, dict):
        weights = weights_from_dict(weights, f'{source}:weights')
    elif weights is not None:
        weights = load_weights(str(weights))
    robot_name = str(data.get('robot', 'panther'))
    robot = load_robot(robot_name)
    init = dict(data.get('initial_state', {}) or {})
    _require(init.get('feet', 'nominal') in _FEET,
             f'initial_state.feet must be one of {list(_FEET)}, got {init.get("feet")!r}',
             source)
    duration = float(data['duration_s'])
    _require(0.0 < duration <= 600.0, f'duration_s must be in (0, 600], got {duration}', source)
    ground = data.get('ground', {}) or {}
    frames = data.get('command', [{'t': 0.0}])
    _require(isinstance(frames, list) and frames, 'command must be a list of keyframes',
             source)
    keyframes = []
    for frame in frames:
        _require(isinstance(frame, dict) and 't' in frame, f'bad command keyframe {frame!r}',
                 source)
        keyframes.append({'t': float(frame['t']), 'vx': float(frame.get('vx', 0.0)),
                          'vy': float(frame.get('vy', 0.0)),
                          'yaw_rate': float(frame.get('yaw_rate', 0.0)),
                          'height': float(frame.get('height', robot.nominal_height_m))})
    _require(all(a['t'] < b['t'] for a, b in zip(keyframes, keyframes[1:])),
             'command keyframe times must increase', source)
    disturbances = [Disturbance(float(d['t']), float(d['duration_s']),
                                np.asarray(d.get('force_n', [0, 0, 0]), dtype=float),
                                np.asarray(d.get('torque_nm', [0, 0, 0]), dtype=float))
                    for d in data.get('disturbances', []) or []]
    if reference == 'gait':
        try:
            load_gait(str(data.get('gait', 'trot')), dict(data.get('gait_overrides', {}) or {}))
        except ConfigError as err:
            raise ConfigError(f'{source}: {err}') from err
    switches = []
    for entry in data.get('gait_switches', []) or []:
        _require(isinstance(entry, dict) and 't' in entry and 'gait' in entry,
                 f'gait_switches entries need t and gait, got {entry!r}', source)
        try:
            load_gait(str(entry['gait']))
        except ConfigError as err:
            raise ConfigError(f'{source}: gait_switches: {err}') from err
        switches.append((float(entry['t']), str(entry['gait'])))
    _require(all(a[0] < b[0] for a, b in zip(switches, switches[1:])),
             'gait_switches times must increase', source)
    mu = float(ground.get('mu', data.get('mu', 0.6)))
    _require(0.0 < mu <= 3.0, f'ground.mu must be in (0, 3], got {mu}', source)
    return Scenario(
        name=str(data['name']), controller=controller, robot=robot_name,
        reference=reference, gait=str(data.get('gait', 'trot')),
        gait_overrides=dict(data.get('gait_overrides', {}) or {}), weights=weights,
        formulation=str(data.get('formulation', 'vecR')),
        vecr_variant=str(data.get('vecr_variant', 'exact')),
        horizon=int(data['horizon']) if 'horizon' in data else None,
        mpc_dt_s=float(data['mpc_dt_s']) if 'mpc_dt_s' in data else None,
        duration_s=duration, metrics_after_s=float(data.get('metrics_after_s', 1.0)),
        slope_rad=float(np.radians(ground.get('slope_deg', 0.0))), mu=mu,
        fz_max_factor=float(data.get('fz_max_factor', 3.0)),
        fz_max_n=float(data['fz_max_n']) if data.get('fz_max_n') is not None else None,
        initial=init, keyframes=keyframes,
        disturbances=disturbances, flip=dict(data.get('flip', {}) or {}),
        gait_switches=tuple(switches))


def load_scenario(path_or_name: str, **overrides) -> Scenario:
    """Load config/scenarios/<name>.yaml or a path; keyword overrides replace top-level keys."""
    path = Path(path_or_name)
    if not path.suffix:
        path = config_path('scenarios', f'{path_or_name}.yaml')
    data = load_yaml(path, 'scenario file')
    if not isinstance(data, dict):
        raise ConfigError(f'{path}: a scenario must be a mapping')
    data.update(overrides)
    return scenario_from_dict(data, str(path))
