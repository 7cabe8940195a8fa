"""Footholds from a capture-point / Raibert heuristic, and the ground they land on."""
from dataclasses import dataclass

import numpy as np

from . import so3


@dataclass(frozen=True)
class Ground:
    """A ground made of a plane z = tan(slope) x for x >= 0 (a ramp, slope 0 = flat) and the
    flat plane z = 0 for x < 0. Contact normals follow the surface under the foot."""

    slope_rad: float = 0.0
    mu: float = 0.6

    def height(self, x: float) -> float:
        return float(np.tan(self.slope_rad) * x) if x >= 0.0 else 0.0

    def normal(self, x: float) -> np.ndarray:
        if x >= 0.0:
            return np.array([-np.sin(self.slope_rad), 0.0, np.cos(self.slope_rad)])
        return np.array([0.0, 0.0, 1.0])

    def project(self, point: np.ndarray) -> np.ndarray:
        """The ground point below `point` (same x, y)."""
        return np.array([point[0], point[1], self.height(point[0])])


def raibert_foothold(hip_world: np.ndarray, v_world: np.ndarray, v_des_world: np.ndarray,
                     stance_s: float, height_m: float, gravity: float, gain: float = 0.5,
                     limit_m: float = 0.15) -> np.ndarray:
    """p_hip + gain T_stance v_d + sqrt(z0 / g) (v - v_d), horizontal offset clipped to
    +-limit_m per axis (NOTES.md, the authors' code; gain 0.5 is half a stance ahead)."""
    offset = gain * stance_s * v_des_world[:2] + np.sqrt(height_m / gravity) * \
        (v_world[:2] - v_des_world[:2])
    offset = np.clip(offset, -limit_m, limit_m)
    return np.array([hip_world[0] + offset[0], hip_world[1] + offset[1], hip_world[2]])


def hips_world(p_world: np.ndarray, R_world_body: np.ndarray,
               hip_positions_body: np.ndarray) -> np.ndarray:
    """(4, 3) hip positions in the world frame."""
    return p_world + hip_positions_body @ R_world_body.T


def heading_rotation(R_world_body: np.ndarray) -> np.ndarray:
    """Rz(yaw) of the body's heading."""
    return so3.rot_z(so3.yaw_of(R_world_body))
