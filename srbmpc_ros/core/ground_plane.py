"""The ground plane under the robot, estimated from where its feet stand (pure numpy).

As MIT's stack does: the last contact point of every foot (a stance foot where it stands, a
swinging foot where it last stood) and a least-squares plane z = a + b x + c y through the
four, low-passed (GroundPlaneEstimator). The references follow it (height above it,
attitude along it) and the MPC's friction cones use its normal.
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


def fit_plane(points_world: np.ndarray, weights: np.ndarray | None = None) -> GroundPlane:
    """Least-squares plane z = a + b x + c y through (K, 3) points (K >= 1), about their
    centroid, each point's squared residual weighted by weights (K,) >= 0 (default 1; at
    least one > 0). With the points nearly on a line the gradient across it is set to zero."""
    points = np.asarray(points_world, dtype=float).reshape(-1, 3)
    w = np.ones(len(points)) if weights is None else np.asarray(weights, dtype=float)
    centre = w @ points / w.sum()
    d = points - centre
    M = (d[:, :2] * w[:, None]).T @ d[:, :2]
    rhs = (d[:, :2] * w[:, None]).T @ d[:, 2]
    ev, V = np.linalg.eigh(M)
    keep = ev > 1e-4 * max(ev.max(), 1e-12)
    gradient = V[:, keep] @ ((V[:, keep].T @ rhs) / ev[keep]) if keep.any() else np.zeros(2)
    return GroundPlane(float(centre[0]), float(centre[1]), float(centre[2]),
                       float(gradient[0]), float(gradient[1]))


#: Low-pass time constant (s) of the estimated plane (its gradient and its height).
GROUND_TIME_CONSTANT_S = 0.2
#: A foot's contact point averages its last this many stance samples (exponentially once its
#: stance has this many); the fit weighs it by its count and its previous stance's point by
#: the rest of this many.
CONTACT_AVERAGE_SAMPLES = 8


class GroundPlaneEstimator:
    """The plane through the four feet's latest contact points, low-passed.

    reset(t_s, feet), update(t_s, feet_world (4, 3) m, contact (4,) bool) -> GroundPlane.
    A foot's contact point is the mean of its positions over its current stance (from its
    touchdown, an exponential average over N = CONTACT_AVERAGE_SAMPLES samples once it has
    that many); a swinging foot keeps its last stance's. Every update fits the weighted
    least-squares plane (fit_plane) through each foot's current-stance point (weight: its
    sample count) and its previous stance's point (weight: N minus that, at most that
    stance's count): a foot just down (one noisy sample) does not tilt the plane alone, and
    a trot's diagonal pair does not decide the plane across it (refitting each tick through
    the stance feet alone made the attitude reference wobble by +-1.5 deg in the PyBullet
    trot).
    The feet's frame may drift: on a slope the state estimator (its flat-ground foot height
    measurement) lets feet that stand still sink in its odom frame. The mean vertical motion
    of the feet in stance on two successive updates is taken as the frame's and moves every
    stored point with it (a common shift: it never tilts the plane).
    The estimate then moves towards the fit with the first-order low pass of time constant
    time_constant_s (0: none), alpha = 1 - exp(-dt / tau), dt the time since the last update
    (nothing is refitted when t_s did not advance): its gradient by alpha of the gap, its
    height at the fit's centroid by alpha of the gap there (so walking along a slope it does
    not lag once its gradient is right). Raises ConfigError for a negative or non-finite
    time constant and, at reset, for feet not finite with shape (4, 3)."""

    def __init__(self, feet_world: np.ndarray | None = None,
                 time_constant_s: float = GROUND_TIME_CONSTANT_S) -> None:
        tau = float(time_constant_s)
        if not (np.isfinite(tau) and tau >= 0.0):
            raise ConfigError(f'ground plane: time_constant_s must be finite and >= 0 s, '
                              f'got {time_constant_s!r}')
        self.time_constant_s = tau
        self.reset(0.0, np.zeros((NUM_LEGS, 3)) if feet_world is None else feet_world)

    def reset(self, t_s: float, feet_world: np.ndarray) -> None:
        """Restart at t_s with every foot in stance at feet_world (one sample each); the
        plane is the fit through them, unfiltered."""
        feet = np.asarray(feet_world, dtype=float)
        if feet.shape != (NUM_LEGS, 3) or not np.all(np.isfinite(feet)):
            raise ConfigError(f'ground plane: feet must be finite with shape ({NUM_LEGS}, 3)')
        self._points = feet.copy()                 # current (last) stance's mean
        self._samples = np.ones(NUM_LEGS)
        self._previous = feet.copy()               # the stance before
        self._previous_samples = np.zeros(NUM_LEGS)
        self._down = np.ones(NUM_LEGS, dtype=bool)
        self._last_feet = feet.copy()
        self._t_s = float(t_s)
        self.plane = fit_plane(self._points)

    def contact_points(self) -> tuple:
        """(8, 3) points (each foot's current, then previous stance mean, world m) and their
        (8,) weights in the fit."""
        previous = np.minimum(self._previous_samples,
                              np.maximum(CONTACT_AVERAGE_SAMPLES - self._samples, 0.0))
        return (np.vstack([self._points, self._previous]),
                np.concatenate([self._samples, previous]))

    def update(self, t_s: float, feet_world: np.ndarray, contact: np.ndarray) -> GroundPlane:
        feet = np.asarray(feet_world, dtype=float)
        contact = np.asarray(contact, dtype=bool)
        finite = np.all(np.isfinite(feet), axis=1)
        down = contact & finite
        still = down & self._down & np.all(np.isfinite(self._last_feet), axis=1)
        if still.any():                            # the frame's drift since the last update
            drift = float(np.mean(feet[still, 2] - self._last_feet[still, 2]))
            self._points[:, 2] += drift
            self._previous[:, 2] += drift
        touchdown = down & ~self._down
        self._previous[touchdown] = self._points[touchdown]
        self._previous_samples[touchdown] = self._samples[touchdown]
        self._samples[touchdown] = 0.0
        self._samples[down] = np.minimum(self._samples[down] + 1.0, CONTACT_AVERAGE_SAMPLES)
        self._points[down] += (feet[down] - self._points[down]) / self._samples[down, None]
        self._down = contact & (finite | self._down)   # a missing sample ends no stance
        self._last_feet = np.where(finite[:, None], feet, np.nan)
        dt = float(t_s) - self._t_s
        if dt <= 0.0:
            return self.plane
        self._t_s = float(t_s)
        fit = fit_plane(*self.contact_points())
        alpha = 1.0 if self.time_constant_s == 0.0 else \
            float(-np.expm1(-dt / self.time_constant_s))
        old = self.plane
        height = old.height_at(fit.x_m, fit.y_m)
        self.plane = GroundPlane(fit.x_m, fit.y_m, height + alpha * (fit.height_m - height),
                                 old.slope_x + alpha * (fit.slope_x - old.slope_x),
                                 old.slope_y + alpha * (fit.slope_y - old.slope_y))
        return self.plane
