"""Single-rigid-body dynamics of the paper: eq. (2)-(3) continuous, eq. (8) discrete.

State vector x (n = 18): [p_world (3), v_world (3), vec(R_world_body) (9, column-stacked),
w_body (3)]. Input u (m = 12): the four feet's ground reaction forces in the world frame,
LEGS order. feet: (4, 3) foot positions in the world frame.
"""
from dataclasses import dataclass

import numpy as np

from . import so3
from .robot import RobotModel

STATE_DIM = 18
INPUT_DIM = 12
P, V, R_VEC, W = slice(0, 3), slice(3, 6), slice(6, 15), slice(15, 18)


@dataclass(frozen=True)
class RigidBodyState:
    """The body's state: CoM position and velocity (world), orientation, body-frame rate."""

    p_world: np.ndarray
    v_world: np.ndarray
    R_world_body: np.ndarray
    w_body: np.ndarray

    def to_vector(self) -> np.ndarray:
        return np.concatenate([self.p_world, self.v_world, so3.vec(self.R_world_body),
                               self.w_body])

    @staticmethod
    def from_vector(x: np.ndarray) -> 'RigidBodyState':
        x = np.asarray(x, dtype=float)
        return RigidBodyState(x[P].copy(), x[V].copy(), so3.unvec(x[R_VEC]).copy(), x[W].copy())


def net_wrench(p_world: np.ndarray, feet_world: np.ndarray, forces_world: np.ndarray):
    """Eq. (2): net force and torque about the CoM (world frame) of the feet's GRFs."""
    forces = np.asarray(forces_world, dtype=float).reshape(4, 3)
    levers = np.asarray(feet_world, dtype=float).reshape(4, 3) - p_world
    return forces.sum(axis=0), so3.cross_rows(levers, forces).sum(axis=0)


def continuous_dynamics(x: np.ndarray, u: np.ndarray, feet_world: np.ndarray,
                        robot: RobotModel) -> np.ndarray:
    """Eq. (3): x_dot = f(x, u). R enters through its 9 entries (valid for any 3x3 matrix)."""
    p, v, w = x[P], x[V], x[W]
    R = so3.unvec(x[R_VEC])
    force, torque = net_wrench(p, feet_world, u)
    inertia = robot.inertia_body
    w_dot = np.linalg.solve(inertia, R.T @ torque - so3.cross(w, inertia @ w))
    v_dot = force / robot.mass_kg - np.array([0.0, 0.0, robot.gravity_mps2])
    return np.concatenate([v, v_dot, so3.vec(R @ so3.hat(w)), w_dot])


def euler_step(x: np.ndarray, u: np.ndarray, feet_world: np.ndarray, robot: RobotModel,
               dt_s: float) -> np.ndarray:
    """Forward-Euler step of eq. (3): the model the linearization (19) is exact for."""
    return x + dt_s * continuous_dynamics(x, u, feet_world, robot)


def exp_step(x: np.ndarray, u: np.ndarray, feet_world: np.ndarray, robot: RobotModel,
             dt_s: float) -> np.ndarray:
    """Eq. (8): Euler in p, v, w and R_{k+1} = R_k exp(hat(w_k) dt), which stays on SO(3)."""
    x_next = euler_step(x, u, feet_world, robot, dt_s)
    R = so3.unvec(x[R_VEC])
    x_next[R_VEC] = so3.vec(R @ so3.exp(x[W] * dt_s))
    return x_next
