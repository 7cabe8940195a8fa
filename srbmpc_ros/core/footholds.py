"""Footholds from a capture-point / Raibert heuristic about the shoulders, and the ground.

The one foothold model of the stack (core.gait_scheduler uses it; the MPC and the legs both
take the scheduler's footholds). A leg's shoulder is the point above its nominal foothold at
hip height (`nominal_feet_m` x, y; `hip_positions_m` z): the hip itself would narrow the
stance by twice the ab/ad offset (12 cm on the Mini Cheetah). The four are moved together
so that their centre lies under the CoM: then the support line of each trot diagonal passes
below the CoM. The Mini Cheetah of pybullet_data has its CoM 1.3 cm left of its body's centre
line; with the feet about the uncentred shoulders it trots leaning 1 deg and 2 cm off its
line (0.2 cm and 0.2 deg centred).

Grounds answer height_at(x, y) (m), normal_at(x, y) (unit, world) and project(point): the
simulator's `Ground` (a ramp) and the estimated `core.ground_plane.GroundPlane`.
"""
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Ground:
    """A ground made of a plane z = tan(slope) x for x >= 0 (a ramp, slope 0 = flat,
    negative: down) and the flat plane z = 0 for x < 0. Contact normals follow the surface
    under the foot."""

    slope_rad: float = 0.0
    mu: float = 0.6

    def height(self, x: float) -> float:
        return float(np.tan(self.slope_rad) * x) if x >= 0.0 else 0.0

    def normal(self, x: float) -> np.ndarray:
        if x >= 0.0:
            return np.array([-np.sin(self.slope_rad), 0.0, np.cos(self.slope_rad)])
        return np.array([0.0, 0.0, 1.0])

    def height_at(self, x: float, y: float) -> float:
        return self.height(x)

    def heights_at(self, xy: np.ndarray) -> np.ndarray:
        """Heights (m) at the rows of xy (..., 2)."""
        x = np.asarray(xy, dtype=float)[..., 0]
        return np.where(x >= 0.0, np.tan(self.slope_rad) * x, 0.0)

    def normal_at(self, x: float, y: float) -> np.ndarray:
        return self.normal(x)

    def project(self, point: np.ndarray) -> np.ndarray:
        """The ground point below `point` (same x, y)."""
        return np.array([point[0], point[1], self.height(point[0])])


def shoulders_body(robot) -> np.ndarray:
    """(4, 3) shoulders in the body frame: nominal foothold x, y, moved together so that
    their centre is at the CoM's x, y, at hip height."""
    points = np.array(robot.nominal_feet_body, dtype=float)
    points[:, :2] -= points[:, :2].mean(axis=0)
    points[:, 2] = robot.hip_positions_body[:, 2]
    return points


def raibert_foothold(shoulder_world: np.ndarray, v_world: np.ndarray, v_des_world: np.ndarray,
                     stance_s: float, height_m: float, gravity: float, gain: float,
                     limit_m: float) -> np.ndarray:
    """p_shoulder + gain T_stance v_d + sqrt(z0 / g) (v - v_d), horizontal offset clipped to
    +-limit_m per axis (NOTES.md, the authors' code; gain 0.5 is half a stance ahead).
    shoulder_world: (3,) or (N, 3); the result has its shape (z kept)."""
    offset = gain * stance_s * v_des_world[:2] + np.sqrt(height_m / gravity) * \
        (np.asarray(v_world)[:2] - v_des_world[:2])
    points = np.array(shoulder_world, dtype=float)
    points[..., :2] += np.clip(offset, -limit_m, limit_m)
    return points


def commanded_velocity_world(yaw: float, vx: float, vy: float) -> np.ndarray:
    """(3,) world-frame horizontal velocity of a heading-frame command (vx, vy) at `yaw`."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([c * vx - s * vy, s * vx + c * vy, 0.0])
