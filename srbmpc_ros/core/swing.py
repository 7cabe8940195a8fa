"""Swing-foot trajectory from the lift-off point to the foothold (pure numpy).

Horizontal (x, y): p = p_lift + (p_foothold - p_lift) s(phase), with s the quintic
s(u) = 10 u^3 - 15 u^4 + 6 u^5, i.e. the degree-5 Bezier with control values (0, 0, 0, 1, 1,
1): zero velocity and acceleration at both ends.
Vertical (z): two such quintic pieces, lift-off -> apex over phase [0, 1/2] and apex ->
foothold over [1/2, 1], apex at max(z_lift, z_foothold) + apex_height_m. Velocity is zero at
both ends and at the apex, acceleration is zero at the ends and the apex, so the curve is C2.
Points are in one fixed frame (the world frame for the leg controller), metres; phase in
[0, 1] runs over duration_s seconds; values outside [0, 1] are clamped (the foot rests).
"""
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError


def _quintic(u: float):
    """s(u), ds/du, d2s/du2 of the quintic blend, u clamped to [0, 1]."""
    u = min(max(u, 0.0), 1.0)
    return (u ** 3 * (10.0 - 15.0 * u + 6.0 * u ** 2),
            30.0 * u ** 2 * (1.0 - u) ** 2,
            60.0 * u * (1.0 - u) * (1.0 - 2.0 * u))


def swing_samples(lift_off: np.ndarray, foothold: np.ndarray, apex_height_m,
                  duration_s: np.ndarray, phase: np.ndarray):
    """The curve of the module docstring for k swings at once: lift_off, foothold (k, 3) m,
    apex_height_m scalar or (k,), duration_s (k,) > 0, phase (k,). Returns positions,
    velocities and accelerations, (k, 3) each; outside [0, 1] the foot rests at the end.
    (Plain floats per swing: k is at most 4, where numpy's per-call cost dominates.)"""
    lift = np.asarray(lift_off, dtype=float).reshape(-1, 3).tolist()
    land = np.asarray(foothold, dtype=float).reshape(-1, 3).tolist()
    k = len(lift)

    def per_swing(values):
        values = np.asarray(values, dtype=float)
        return [float(values)] * k if values.ndim == 0 else values.reshape(k).tolist()

    apex, durations, phases = per_swing(apex_height_m), per_swing(duration_s), per_swing(phase)
    p, v, a = [], [], []
    for (x0, y0, z0), (x1, y1, z1), h, T, u in zip(lift, land, apex, durations, phases):
        s, ds, dds = _quintic(u)
        top = max(z0, z1) + h
        if u < 0.5:
            z_from, z_to, uz = z0, top, 2.0 * u
        else:
            z_from, z_to, uz = top, z1, 2.0 * u - 1.0
        s_z, ds_z, dds_z = _quintic(uz)
        dz = z_to - z_from
        p += (x0 + (x1 - x0) * s, y0 + (y1 - y0) * s, z_from + dz * s_z)
        if 0.0 <= u <= 1.0:
            v += ((x1 - x0) * ds / T, (y1 - y0) * ds / T, dz * ds_z * 2.0 / T)
            a += ((x1 - x0) * dds / T ** 2, (y1 - y0) * dds / T ** 2, dz * dds_z * 4.0 / T ** 2)
        else:             # clamped: the foot rests at the end point
            v += (0.0, 0.0, 0.0)
            a += (0.0, 0.0, 0.0)
    return (np.array(p).reshape(k, 3), np.array(v).reshape(k, 3), np.array(a).reshape(k, 3))


@dataclass(frozen=True)
class SwingSample:
    """Desired foot position (m), velocity (m/s) and acceleration (m/s^2), shape (3,) each,
    in the frame of the trajectory's end points."""

    p_world: np.ndarray
    v_world_mps: np.ndarray
    a_world_mps2: np.ndarray


@dataclass(frozen=True)
class SwingTrajectory:
    """One swing: lift-off and foothold points (3,) m, apex height above the higher end (m,
    >= 0) and swing duration (s, > 0). Raises ConfigError on invalid values."""

    lift_off_world: np.ndarray
    foothold_world: np.ndarray
    apex_height_m: float
    duration_s: float

    def __post_init__(self) -> None:
        for name in ('lift_off_world', 'foothold_world'):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (3,) or not np.all(np.isfinite(value)):
                raise ConfigError(f'swing {name} must be finite with shape (3,), got '
                                  f'{getattr(self, name)!r}')
            object.__setattr__(self, name, value)
        if not (np.isfinite(self.apex_height_m) and self.apex_height_m >= 0.0):
            raise ConfigError(f'swing apex_height_m must be finite and >= 0, got '
                              f'{self.apex_height_m!r}')
        if not (np.isfinite(self.duration_s) and self.duration_s > 0.0):
            raise ConfigError(f'swing duration_s must be finite and > 0, got '
                              f'{self.duration_s!r}')

    @property
    def apex_z(self) -> float:
        """Height of the apex (m) in the trajectory's frame."""
        return max(self.lift_off_world[2], self.foothold_world[2]) + self.apex_height_m

    def sample(self, phase: float) -> SwingSample:
        """Position, velocity and acceleration at `phase` (0 lift-off, 1 touch-down)."""
        phase = float(phase)
        if not np.isfinite(phase):
            raise ConfigError(f'swing phase must be finite, got {phase!r}')
        p, v, a = swing_samples(self.lift_off_world[None], self.foothold_world[None],
                                self.apex_height_m, np.array([self.duration_s]),
                                np.array([phase]))
        return SwingSample(p[0], v[0], a[0])
