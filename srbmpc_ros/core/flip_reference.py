"""Feed-forward reference of the back flip with twist off a slope (paper Sec. III-A-3).

Pure numpy (no casadi): the simulator and the MPC read the reference made offline by
srbmpc_ros/tools/flip_trajopt.py from config/flip/<name>.csv and its metadata <name>.yaml.

Geometry (fixed; the trajectory optimization, the simulator and the MPC share it):
world x forward / uphill, y left, z up. Ramp of slope alpha: the plane z = x tan(alpha) for
x >= 0, flat ground z = 0 for x < 0. Ramp contact frame: tangent t = (cos a, 0, sin a),
lateral e_y, normal n = (-sin a, 0, cos a). The robot starts at rest on the ramp facing up it,
R0 = Ry(-alpha) (nose up), so its body z axis is n.

CSV rows are the multiple-shooting nodes t_k = k dt. The force of row k acts, constant, on
[t_k, t_k+1) with the feet of row k (the last row repeats the previous force); contact flags
and feet follow the same convention. Feet of swing legs are the body's nominal foot
(hip x/y offsets, nominal height below the hip, body frame) and carry no force.
"""
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from ..errors import ConfigError
from . import so3
from .legs import LEGS, NUM_LEGS
from .robot import RobotModel
from .srb_dynamics import RigidBodyState

_AXES = ('x', 'y', 'z')
_R_COLUMNS = [f'R{i}{j}' for i in range(1, 4) for j in range(1, 4)]  # row-major R11..R33


def csv_columns() -> list:
    """The CSV header: t, p, v, R (row-major), w_body, u per leg, contact per leg, feet per leg."""
    cols = ['t', 'px', 'py', 'pz', 'vx', 'vy', 'vz', *_R_COLUMNS, 'wx', 'wy', 'wz']
    cols += [f'u_{leg}_{a}' for leg in LEGS for a in _AXES]
    cols += [f'c_{leg}' for leg in LEGS]
    cols += [f'f_{leg}_{a}' for leg in LEGS for a in _AXES]
    return cols


# --- ramp geometry ---------------------------------------------------------------------------

def ramp_normal(alpha_rad: float) -> np.ndarray:
    """Unit normal of the ramp plane z = x tan(alpha): (-sin a, 0, cos a)."""
    return np.array([-np.sin(alpha_rad), 0.0, np.cos(alpha_rad)])


def ramp_tangent(alpha_rad: float) -> np.ndarray:
    """Unit uphill tangent of the ramp: (cos a, 0, sin a)."""
    return np.array([np.cos(alpha_rad), 0.0, np.sin(alpha_rad)])


def ground_height(x_m: float, alpha_rad: float) -> float:
    """Ground height at world x: x tan(alpha) on the ramp (x >= 0), 0 on the flat (x < 0)."""
    return float(x_m * np.tan(alpha_rad)) if x_m >= 0.0 else 0.0


def ground_normal(x_m: float, alpha_rad: float) -> np.ndarray:
    """Contact normal at world x: the ramp normal for x >= 0, (0, 0, 1) for x < 0."""
    return ramp_normal(alpha_rad) if x_m >= 0.0 else np.array([0.0, 0.0, 1.0])


def ground_frame(x_m: float, alpha_rad: float) -> np.ndarray:
    """Contact frame at world x, columns (tangent 1, tangent 2, normal), world coordinates.

    Forces in this frame: f_local = ground_frame(x, a).T @ u_world; friction pyramid
    |f_local[0]|, |f_local[1]| <= mu f_local[2].
    """
    if x_m >= 0.0:
        return np.column_stack([ramp_tangent(alpha_rad), [0.0, 1.0, 0.0], ramp_normal(alpha_rad)])
    return np.eye(3)


def signed_height_above_ground(point_world: np.ndarray, alpha_rad: float) -> float:
    """Height of a point above the ground: along n over the ramp plane, along z over the flat."""
    point = np.asarray(point_world, dtype=float)
    if point[0] >= 0.0:
        return float(ramp_normal(alpha_rad) @ point)  # the ramp plane passes through the origin
    return float(point[2])


# --- initial state ---------------------------------------------------------------------------

def initial_state(alpha_rad: float, robot: RobotModel, x_contact_m: float):
    """Start of the flip: at rest on the ramp, facing up it, R0 = Ry(-alpha).

    The ramp point under the CoM is c = (x_c, 0, x_c tan a); the CoM is nominal height along
    the ramp normal above c; each foot is its hip's x/y offset (body frame) projected along
    the normal onto the ramp: foot_i = c + hx_i t + hy_i e_y. Returns (RigidBodyState,
    feet (4, 3) world). Raises ConfigError unless 0 < alpha < 90 degrees and every foot lies
    on the ramp (x >= 0).
    """
    alpha = float(alpha_rad)
    if not 0.0 < alpha < 0.5 * np.pi:
        raise ConfigError(f'ramp slope must be in (0, 90) degrees, got {np.degrees(alpha)}')
    x_c = float(x_contact_m)
    normal, tangent = ramp_normal(alpha), ramp_tangent(alpha)
    contact = np.array([x_c, 0.0, x_c * np.tan(alpha)])
    hips = robot.hip_positions_body
    feet = contact + np.outer(hips[:, 0], tangent) + np.outer(hips[:, 1], [0.0, 1.0, 0.0])
    if feet[:, 0].min() < 0.0:
        raise ConfigError(f'x_contact {x_c} m puts a foot off the ramp (foot x '
                          f'{feet[:, 0].min():.4f} m < 0); use x_contact >= '
                          f'{-hips[:, 0].min() * np.cos(alpha):.4f} m')
    state = RigidBodyState(p_world=contact + robot.nominal_height_m * normal,
                           v_world=np.zeros(3), R_world_body=so3.rot_y(-alpha),
                           w_body=np.zeros(3))
    return state, feet


def nominal_feet_world(p_world: np.ndarray, R_world_body: np.ndarray,
                       robot: RobotModel) -> np.ndarray:
    """Nominal feet of a body pose: hip x/y offsets, nominal height below the hip (body frame)."""
    body = robot.hip_positions_body.copy()
    body[:, 2] -= robot.nominal_height_m
    return p_world + body @ np.asarray(R_world_body).T


# --- the reference ---------------------------------------------------------------------------

@dataclass(frozen=True)
class FlipSample:
    """The reference at one time: body state, feed-forward forces, contacts, feet, normals."""

    t: float
    p: np.ndarray          # CoM position, world (3,)
    v: np.ndarray          # CoM velocity, world (3,)
    R: np.ndarray          # R_world_body (3, 3)
    w_body: np.ndarray     # body angular velocity, body frame (3,)
    u: np.ndarray          # (4, 3) ground reaction forces, world frame, LEGS order
    contact: np.ndarray    # (4,) bool, True = stance
    feet: np.ndarray       # (4, 3) foot positions, world frame
    normals: np.ndarray    # (4, 3) contact normal of each foot's ground (world frame)


class FlipReference:
    """The flip reference of a CSV (+ metadata YAML of the same stem).

    at(t): states interpolated linearly between nodes (R along the geodesic), forces, contact
    flags, feet and normals held over [t_k, t_k+1) as the optimization applied them; t is
    clipped to [0, duration].
    """

    def __init__(self, table: np.ndarray, metadata: dict, source: str = '<array>'):
        table = np.asarray(table, dtype=float)
        if table.ndim != 2 or table.shape[1] != len(csv_columns()) or table.shape[0] < 2:
            raise ConfigError(f'{source}: expected >= 2 rows of {len(csv_columns())} columns, '
                              f'got shape {table.shape}')
        if not np.all(np.isfinite(table)):
            raise ConfigError(f'{source}: non-finite values in the reference')
        self.t = table[:, 0]
        dt = np.diff(self.t)
        if not np.allclose(dt, dt[0], rtol=0.0, atol=1e-9) or dt[0] <= 0.0:
            raise ConfigError(f'{source}: times must be uniformly spaced and increasing')
        self.dt = float(dt[0])
        self.p, self.v = table[:, 1:4], table[:, 4:7]
        self.R = table[:, 7:16].reshape(-1, 3, 3)  # row-major columns R11..R33
        self.w_body = table[:, 16:19]
        self.u = table[:, 19:31].reshape(-1, NUM_LEGS, 3)
        self.contact = table[:, 31:35] > 0.5
        self.feet = table[:, 35:47].reshape(-1, NUM_LEGS, 3)
        self.metadata = dict(metadata)
        if 'alpha_rad' not in self.metadata:
            raise ConfigError(f'{source}: metadata lacks alpha_rad')
        self.alpha_rad = float(self.metadata['alpha_rad'])
        self.mu = float(self.metadata.get('mu', 0.8))

    @staticmethod
    def load(csv_path) -> 'FlipReference':
        """Read <name>.csv and <name>.yaml (metadata) from the same folder."""
        csv_path = Path(csv_path)
        meta_path = csv_path.with_suffix('.yaml')
        for path in (csv_path, meta_path):
            if not path.is_file():
                raise ConfigError(f'flip reference file {path} does not exist')
        with open(csv_path, encoding='utf-8') as stream:
            header = stream.readline().strip().split(',')
        if header != csv_columns():
            raise ConfigError(f'{csv_path}: unexpected header {header[:6]}...')
        table = np.loadtxt(csv_path, delimiter=',', skiprows=1, ndmin=2)
        with open(meta_path, encoding='utf-8') as stream:
            try:
                metadata = yaml.safe_load(stream)
            except yaml.YAMLError as err:
                raise ConfigError(f'{meta_path}: invalid YAML: {err}') from err
        if not isinstance(metadata, dict):
            raise ConfigError(f'{meta_path}: metadata must be a mapping')
        return FlipReference(table, metadata, str(csv_path))

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def normals_at_row(self, k: int) -> np.ndarray:
        """Contact normal of each foot's ground at row k (ramp for x >= 0, flat otherwise)."""
        return np.array([ground_normal(x, self.alpha_rad) for x in self.feet[k, :, 0]])

    def _index(self, t: float):
        """Node index k with t_k <= t < t_k+1 and the fraction s in [0, 1]."""
        t = min(max(float(t), 0.0), self.duration)
        k = min(int(np.floor(t / self.dt + 1e-9)), len(self.t) - 1)
        s = 0.0 if k == len(self.t) - 1 else (t - self.t[k]) / self.dt
        return t, k, min(max(s, 0.0), 1.0)

    def at(self, t: float) -> FlipSample:
        """The reference at time t (s)."""
        t, k, s = self._index(t)
        j = min(k + 1, len(self.t) - 1)
        R = self.R[k] @ so3.exp(s * so3.log(self.R[k].T @ self.R[j]))
        return FlipSample(t=t, p=(1 - s) * self.p[k] + s * self.p[j],
                          v=(1 - s) * self.v[k] + s * self.v[j], R=R,
                          w_body=(1 - s) * self.w_body[k] + s * self.w_body[j],
                          u=self.u[k].copy(), contact=self.contact[k].copy(),
                          feet=self.feet[k].copy(), normals=self.normals_at_row(k))
