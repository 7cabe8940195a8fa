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


# Closed-form block layouts (index arrays built once) instead of np.kron / np.vstack / hat().
_K = np.array([(6 + 3 * i + k, 6 + 3 * j + k, 3 * j + i)
               for i in range(3) for j in range(3) for k in range(3)]).T
_KRON_W_ROWS, _KRON_W_COLS, _KRON_W_SRC = _K           # kron(hat(w)^T, I3) into J[6:15, 6:15]
# J[6:15, 15:18] = -[R hat(e_0); R hat(e_1); R hat(e_2)]: entries sign * R[a, c]
_RW = np.array([(6 + 3 * j + a, 15 + b, a, c, -sign)
                for j, b, c, sign in ((0, 1, 2, 1), (0, 2, 1, -1), (1, 0, 2, -1),
                                      (1, 2, 0, 1), (2, 0, 1, 1), (2, 1, 0, -1))
                for a in range(3)]).T
_RW_ROWS, _RW_COLS, _RW_A, _RW_C, _RW_SIGN = _RW
# hat(r_i) of the four levers side by side (3, 12): entries sign * levers[i, c]
_LH = np.array([(row, 3 * i + col, i, c, sign)
                for i in range(4)
                for row, col, c, sign in ((0, 1, 2, -1), (0, 2, 1, 1), (1, 0, 2, 1),
                                          (1, 2, 0, -1), (2, 0, 1, -1), (2, 1, 0, 1))]).T
_LH_ROWS, _LH_COLS, _LH_LEG, _LH_C, _LH_SIGN = _LH
_ROBOT_CACHE = {}


def _robot_constants(robot: RobotModel):
    """(inertia, inverse inertia, B_v) of a robot, computed once per robot and inertia."""
    key = id(robot)
    inertia = robot.inertia_body
    hit = _ROBOT_CACHE.get(key)
    if hit is None or hit[0] is not robot or hit[1] != inertia.tobytes() \
            or hit[2] != robot.mass_kg:
        B_v = np.hstack([np.eye(3)] * 4) / robot.mass_kg
        hit = (robot, inertia.tobytes(), robot.mass_kg, robot.inertia_inv, B_v)
        if len(_ROBOT_CACHE) > 16:
            _ROBOT_CACHE.clear()
        _ROBOT_CACHE[key] = hit
    return inertia, hit[3], hit[4]


def _common_blocks(x_op, u_op, feet_world, robot):
    """Blocks shared by both formulations (world-frame torque, input maps, w-row Jacobians,
    and the continuous dynamics' v_dot and w_dot at the operating point)."""
    p, w = x_op[0:3], x_op[15:18]
    R = x_op[6:15].reshape(3, 3, order='F')
    forces = np.asarray(u_op, dtype=float).reshape(4, 3)
    levers = np.asarray(feet_world, dtype=float).reshape(4, 3) - p
    torque = so3.cross_rows(levers, forces).sum(axis=0)
    inertia, inertia_inv, B_v = _robot_constants(robot)
    Iw = inertia @ w
    hat_w = so3.hat(w)
    D_w = inertia_inv @ (so3.hat(Iw) - hat_w @ inertia)                # d w_dot / d w
    force = forces.sum(axis=0)
    inv_RT = inertia_inv @ R.T
    D_p = inv_RT @ so3.hat(force)                                       # d w_dot / d p (eq. 14)
    lever_hats = np.zeros((3, 12))
    lever_hats[_LH_ROWS, _LH_COLS] = _LH_SIGN * levers[_LH_LEG, _LH_C]
    D_u = inv_RT @ lever_hats                                          # eq. 18, a block row
    v_dot = force / robot.mass_kg
    v_dot[2] -= robot.gravity_mps2
    w_dot = np.linalg.solve(inertia, R.T @ torque - so3.cross_rows(w[None], Iw[None])[0])
    return R, w, hat_w, torque, inertia_inv, D_w, D_p, D_u, B_v, v_dot, w_dot


def _discrete(J, Bc, dt_s):
    """A = I + dt J (in place on J), B = dt Bc."""
    J *= dt_s
    J[np.diag_indices_from(J)] += 1.0
    Bc *= dt_s
    return J, Bc


def linearize_vecr(x_op, u_op, feet_world, robot: RobotModel, dt_s: float,
                   variant: str = 'exact') -> LinearModel:
    """The paper's 18-state linearization (eq. 16-19), see the module docstring."""
    if variant not in VECR_VARIANTS:
        raise ValueError(f'vecR variant must be one of {VECR_VARIANTS}, got {variant!r}')
    x_op = np.asarray(x_op, dtype=float)
    R, w, hat_w, torque, inertia_inv, D_w, D_p, D_u, B_v, v_dot, w_dot = \
        _common_blocks(x_op, u_op, feet_world, robot)
    J = np.zeros((18, 18))
    J[0:3, 3:6] = np.eye(3)
    # vec(R hat(w)): d/dvec(R) = hat(w)^T (x) I; d/dw: column j is -R hat(e_j).
    J[_KRON_W_ROWS, _KRON_W_COLS] = hat_w.ravel()[_KRON_W_SRC]
    J[_RW_ROWS, _RW_COLS] = _RW_SIGN * R[_RW_A, _RW_C]
    # w_dot = I^-1 (R^T tau - w x I w): d(R^T tau)/dvec(R) = I (x) tau^T.
    D_R = (inertia_inv[:, :, None] * torque).reshape(3, 9)
    if variant == 'paper':
        D_R = D_R - (D_w[:, :, None] * (R @ w)).reshape(3, 9)
    J[15:18, 0:3] = D_p
    J[15:18, 6:15] = D_R
    J[15:18, 15:18] = D_w
    Bc = np.zeros((18, 12))
    Bc[3:6] = B_v
    Bc[15:18] = D_u
    xdot = np.concatenate([x_op[3:6], v_dot, (R @ hat_w).ravel(order='F'), w_dot])
    x_next = x_op + dt_s * xdot
    A, B = _discrete(J, Bc, dt_s)
    return LinearModel('vecR', A, B, x_next - A @ x_op, x_op, np.asarray(u_op, float), dt_s)


def linearize_eta(x_op, u_op, feet_world, robot: RobotModel, dt_s: float) -> LinearModel:
    """The 12-state error-state linearization; its x_op is [p, v, 0, w]."""
    x_op = np.asarray(x_op, dtype=float)
    R, w, hat_w, torque, inertia_inv, D_w, D_p, D_u, B_v, v_dot, w_dot = \
        _common_blocks(x_op, u_op, feet_world, robot)
    J = np.zeros((12, 12))
    J[0:3, 3:6] = np.eye(3)
    J[6:9, 6:9] = -0.5 * hat_w
    J[6:9, 9:12] = np.eye(3)
    J[9:12, 0:3] = D_p
    J[9:12, 6:9] = inertia_inv @ so3.hat(R.T @ torque)  # R^T = exp(-eta) R_op^T
    J[9:12, 9:12] = D_w
    Bc = np.zeros((12, 12))
    Bc[3:6] = B_v
    Bc[9:12] = D_u
    x_op_eta = np.concatenate([x_op[0:6], np.zeros(3), w])
    x_next = np.concatenate([x_op[0:3] + dt_s * x_op[3:6], x_op[3:6] + dt_s * v_dot,
                             dt_s * w, w + dt_s * w_dot])
    A, B = _discrete(J, Bc, dt_s)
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
