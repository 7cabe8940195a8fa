"""The ground plane under the robot, estimated from where its feet stand (pure numpy).

As MIT's stack does: the last contact point of every foot (a stance foot where it stands, a
swinging foot where it last stood) and a least-squares plane z = a + b x + c y through the
four. The references follow it (height above it, attitude along it) and the MPC's friction
cones use its normal. The plane only changes when a foot touches down.
"""
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from .legs import NUM_LEGS


@dataclass(frozen=True)
class GroundPlane:
    """z = height_m + slope_x (x - x_m) + slope_y (y - y_m): a plane through the world point
    (x_m, y_m, height_m) with gradient (slope_x, slope_y) (dz/dx, dz/dy)."""

    x_m: float = 0.0
    y_m: float = 0.0
    height_m: float = 0.0
    slope_x: float = 0.0
    slope_y: float = 0.0

    def height_at(self, x: float, y: float) -> float:
        return float(self.height_m + self.slope_x * (x - self.x_m)
                     + self.slope_y * (y - self.y_m))

    def heights_at(self, xy: np.ndarray) -> np.ndarray:
        """Heights (m) at the rows of xy (..., 2)."""
        xy = np.asarray(xy, dtype=float)
        return self.height_m + self.slope_x * (xy[..., 0] - self.x_m) + \
            self.slope_y * (xy[..., 1] - self.y_m)

    @property
    def normal_world(self) -> np.ndarray:
        n = np.array([-self.slope_x, -self.slope_y, 1.0])
        return n / np.linalg.norm(n)

    def normal_at(self, x: float, y: float) -> np.ndarray:
        return self.normal_world

    def project(self, point: np.ndarray) -> np.ndarray:
        """The plane point below `point` (same x, y)."""
        return np.array([point[0], point[1], self.height_at(point[0], point[1])])


def contact_points_world(p_world: np.ndarray, R_world_body: np.ndarray,
                         feet_body: np.ndarray, foot_radius_m: float) -> np.ndarray:
    """(4, 3) world points where the feet touch the ground: the foot-sphere centres
    feet_body (4, 3) (body frame, from the leg kinematics, m) placed with the body pose
    (p_world m, R_world_body world <- body), lowered by the foot radius (m)."""
    return np.asarray(p_world, float) + np.asarray(feet_body, float) @ \
        np.asarray(R_world_body, float).T - np.array([0.0, 0.0, float(foot_radius_m)])


def fit_plane(points_world: np.ndarray) -> GroundPlane:
    """Least-squares plane z = a + b x + c y through (K, 3) points (K >= 1), about their
    centroid. With the points nearly on a line the gradient across it is set to zero."""
    points = np.asarray(points_world, dtype=float).reshape(-1, 3)
    centre = points.mean(axis=0)
    d = points - centre
    M = d[:, :2].T @ d[:, :2]
    rhs = d[:, :2].T @ d[:, 2]
    w, V = np.linalg.eigh(M)
    keep = w > 1e-4 * max(w.max(), 1e-12)
    gradient = V[:, keep] @ ((V[:, keep].T @ rhs) / w[keep]) if keep.any() else np.zeros(2)
    return GroundPlane(float(centre[0]), float(centre[1]), float(centre[2]),
                       float(gradient[0]), float(gradient[1]))


class GroundPlaneEstimator:
    """The plane through the four feet's last contact points. reset(t, feet), update(t,
    feet_world (4, 3), contact (4,) bool) -> GroundPlane."""

    def __init__(self, feet_world: np.ndarray | None = None) -> None:
        self.reset(0.0, np.zeros((NUM_LEGS, 3)) if feet_world is None else feet_world)

    def reset(self, t_s: float, feet_world: np.ndarray) -> None:
        feet = np.asarray(feet_world, dtype=float)
        if feet.shape != (NUM_LEGS, 3) or not np.all(np.isfinite(feet)):
            raise ConfigError(f'ground plane: feet must be finite with shape ({NUM_LEGS}, 3)')
        self._points = feet.copy()
        self.plane = fit_plane(self._points)

    def update(self, t_s: float, feet_world: np.ndarray, contact: np.ndarray) -> GroundPlane:
        feet = np.asarray(feet_world, dtype=float)
        down = np.asarray(contact, dtype=bool) & np.all(np.isfinite(feet), axis=1)
        if down.any() and not np.array_equal(self._points[down], feet[down]):
            self._points[down] = feet[down]
            self.plane = fit_plane(self._points)
        return self.plane
