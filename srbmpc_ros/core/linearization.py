"""Linearized single-rigid-body dynamics about the current operating point (x_op, u_op).

Two formulations behind one interface (`linearize(formulation, ...)` -> LinearModel):

* 'vecR' (the paper, Sec. II-C/D, eq. 9-19): state [p, v, vec(R), w_body], n = 18.
  The default variant 'exact' is the Jacobian of the forward-Euler step of eq. (3) with R
  entering through its 9 entries; along the 12 tangent directions (p, v, w and
  R = R_op exp(hat(s))) it equals the Jacobian of the nonlinear model. The 6 directions of
  vec(R) off SO(3) are a modelling choice (NOTES.md (c)); this one extends eq. (3) to any 3x3
  matrix. Variant 'paper' uses the paper's angular-velocity variation (eq. 11,
  dw = w - R^T R_op w_op) in the w row, which adds -dt D_w (I (x) (R_op w_op)^T) to the
  w-from-R block (eq. 18's D_R); along the tangent directions that term is
  -dt D_w hat(w_op) s, of order |w_op|^2, absent from the true Jacobian.
* 'eta' (the authors' later code): error state [p, v, eta, w_body], n = 12, with
  R = R_op exp(hat(eta)), eta_{k+1} = (I - dt/2 hat(w_op)) eta_k + dt w_k.

In both, x_{k+1} = A x_k + B du_k + d with du = u - u_op, and the affine term d makes the
prediction exact at the operating point: A x_op + d = the discrete model's step at
(x_op, u_op) (forward Euler for vecR; for eta, x_op has eta = 0).
"""
from dataclasses import dataclass

import numpy as np

from . import so3
from .robot import RobotModel
from .srb_dynamics import continuous_dynamics

FORMULATIONS = ('vecR', 'eta')
VECR_VARIANTS = ('exact', 'paper')
STATE_DIMS = {'vecR': 18, 'eta': 12}


@dataclass(frozen=True)
class LinearModel:
    """x_{k+1} = A x_k + B du_k + d. A: (n, n), B: (n, 12), d: (n,), x_op: (n,)."""

    formulation: str
    A: np.ndarray
    B: np.ndarray
    d: np.ndarray
    x_op: np.ndarray
    u_op: np.ndarray
    dt_s: float


def _common_blocks(x_op, u_op, feet_world, robot):
    """Blocks shared by both formulations (world-frame torque, input maps, w-row Jacobians)."""
    p, w = x_op[0:3], x_op[15:18]
    R = so3.unvec(x_op[6:15])
    forces = np.asarray(u_op, dtype=float).reshape(4, 3)
    levers = np.asarray(feet_world, dtype=float).reshape(4, 3) - p
    torque = np.cross(levers, forces).sum(axis=0)
    inertia = robot.inertia_body
    inertia_inv = robot.inertia_inv
    Iw = inertia @ w
    D_w = inertia_inv @ (so3.hat(Iw) - so3.hat(w) @ inertia)          # d w_dot / d w
    sum_u_hat = so3.hat(forces.sum(axis=0))
    D_p = inertia_inv @ R.T @ sum_u_hat                                 # d w_dot / d p (eq. 14)
    D_u = inertia_inv @ R.T @ np.hstack([so3.hat(r) for r in levers])  # eq. 18, a block row
    B_v = np.hstack([np.eye(3)] * 4) / robot.mass_kg
    return R, w, torque, D_w, D_p, D_u, B_v


def linearize_vecr(x_op, u_op, feet_world, robot: RobotModel, dt_s: float,
                   variant: str = 'exact') -> LinearModel:
    """The paper's 18-state linearization (eq. 16-19), see the module docstring."""
    if variant not in VECR_VARIANTS:
        raise ValueError(f'vecR variant must be one of {VECR_VARIANTS}, got {variant!r}')
    x_op = np.asarray(x_op, dtype=float)
    R, w, torque, D_w, D_p, D_u, B_v = _common_blocks(x_op, u_op, feet_world, robot)
    J = np.zeros((18, 18))
    J[0:3, 3:6] = np.eye(3)
    # vec(R hat(w)): d/dvec(R) = hat(w)^T (x) I; d/dw: column j is -R hat(e_j).
    J[6:15, 6:15] = np.kron(so3.hat(w).T, np.eye(3))
    J[6:15, 15:18] = -np.vstack([R @ so3.hat(e) for e in np.eye(3)])
    # w_dot = I^-1 (R^T tau - w x I w): d(R^T tau)/dvec(R) = I (x) tau^T.
    D_R = robot.inertia_inv @ np.kron(np.eye(3), torque)
    if variant == 'paper':
        D_R = D_R - D_w @ np.kron(np.eye(3), R @ w)
    J[15:18, 0:3] = D_p
    J[15:18, 6:15] = D_R
    J[15:18, 15:18] = D_w
    Bc = np.zeros((18, 12))
    Bc[3:6] = B_v
    Bc[15:18] = D_u
    A = np.eye(18) + dt_s * J
    B = dt_s * Bc
    x_next = x_op + dt_s * continuous_dynamics(x_op, u_op, feet_world, robot)
    return LinearModel('vecR', A, B, x_next - A @ x_op, x_op, np.asarray(u_op, float), dt_s)


def linearize_eta(x_op, u_op, feet_world, robot: RobotModel, dt_s: float) -> LinearModel:
    """The 12-state error-state linearization; its x_op is [p, v, 0, w]."""
    x_op = np.asarray(x_op, dtype=float)
    R, w, torque, D_w, D_p, D_u, B_v = _common_blocks(x_op, u_op, feet_world, robot)
    J = np.zeros((12, 12))
    J[0:3, 3:6] = np.eye(3)
    J[6:9, 6:9] = -0.5 * so3.hat(w)
    J[6:9, 9:12] = np.eye(3)
    J[9:12, 0:3] = D_p
    J[9:12, 6:9] = robot.inertia_inv @ so3.hat(R.T @ torque)  # R^T = exp(-eta) R_op^T
    J[9:12, 9:12] = D_w
    Bc = np.zeros((12, 12))
    Bc[3:6] = B_v
    Bc[9:12] = D_u
    A = np.eye(12) + dt_s * J
    B = dt_s * Bc
    xdot = continuous_dynamics(x_op, u_op, feet_world, robot)
    x_op_eta = np.concatenate([x_op[0:6], np.zeros(3), w])
    x_next = np.concatenate([x_op[0:6] + dt_s * xdot[0:6], dt_s * w, w + dt_s * xdot[15:18]])
    return LinearModel('eta', A, B, x_next - A @ x_op_eta, x_op_eta, np.asarray(u_op, float),
                       dt_s)


def linearize(formulation: str, x_op, u_op, feet_world, robot: RobotModel, dt_s: float,
              variant: str = 'exact') -> LinearModel:
    """Dispatch on the formulation ('vecR' or 'eta'); x_op is always the 18-vector state."""
    if formulation == 'vecR':
        return linearize_vecr(x_op, u_op, feet_world, robot, dt_s, variant)
    if formulation == 'eta':
        return linearize_eta(x_op, u_op, feet_world, robot, dt_s)
    raise ValueError(f'formulation must be one of {FORMULATIONS}, got {formulation!r}')
