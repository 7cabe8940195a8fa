"""The sparse MPC quadratic program with a fixed sparsity pattern, solved by OSQP.

Variables z = [dx_1 .. dx_N, du_0 .. du_{N-1}]: states relative to the operating point
(dx = x - x_op; relative coordinates keep the cost gradient small, which OSQP's relative
tolerance needs) and forces relative to u_op. Rows:
  dynamics (N n):   dx_{k+1} - A dx_k - B du_k = c          (dx_0 = 0), eq. (19)
  contact (N 24):   per step and foot, in the foot's contact frame (t1, t2, n):
                    +-t1.u - mu n.u <= 0, +-t2.u - mu n.u <= 0  (pyramid, eq. 23)
                    n.u <= f_max,  -n.u <= -f_min                (bounds, eq. 24)
                    with u = u_op + du; swing feet get f_min = f_max = 0, hence u = 0.
At horizon 7 with n = 18 that is 210 variables, 126 equality and 168 inequality rows, as the
paper counts them. `setup` runs once; each tick only the values change (vectorized, no
Python loop over the horizon) and the solver is warm-started from the shifted solution.
"""
from dataclasses import dataclass

import numpy as np
import osqp
import scipy.sparse as sp

from . import so3
from ..errors import SolverError

ROWS_PER_FOOT = 6
NUM_FEET = 4
M = 12
INF = np.inf
_PINNED_ROWS = np.array([True, False, True, False, True, False])  # swing: rows as equalities


@dataclass(frozen=True)
class OsqpSettings:
    """OSQP settings, chosen by measurement (docs/benchmark.md). eps 1e-5 with polishing:
    eps 1e-4 doubles the first-GRF error (0.05 N), eps 1e-6 costs 20 % more time and fails
    (status 2 after 20000 iterations) on a tick of the stand_push scenario; rho, adaptive rho,
    check_termination and scaling changed the time by less than the machine's noise."""

    eps_abs: float = 1e-5
    eps_rel: float = 1e-5
    max_iter: int = 4000
    polish: bool = True
    adaptive_rho: bool = True
    rho: float = 0.1
    check_termination: int = 10
    scaling: int = 10


_ROWS_CACHE = {}
_ROWS_CACHE_SIZE = 64


def contact_rows(normals_world: np.ndarray, mu: float) -> np.ndarray:
    """(4, 6, 3): per foot the 6 constraint rows acting on its world-frame force.

    The ground normals rarely change between ticks: results are cached by (normals, mu)
    and a fresh copy is returned."""
    normals = np.asarray(normals_world, dtype=float).reshape(4, 3)
    key = (normals.tobytes(), float(mu))
    cached = _ROWS_CACHE.get(key)
    if cached is not None:
        return cached.copy()
    rows = np.empty((NUM_FEET, ROWS_PER_FOOT, 3))
    for i, n in enumerate(normals):
        n = n / np.linalg.norm(n)
        helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        t1 = so3.cross(n, so3.cross(helper, n))
        t1 /= np.linalg.norm(t1)
        t2 = so3.cross(n, t1)
        rows[i] = [t1 - mu * n, -t1 - mu * n, t2 - mu * n, -t2 - mu * n, n, -n]
    if len(_ROWS_CACHE) >= _ROWS_CACHE_SIZE:
        _ROWS_CACHE.clear()
    _ROWS_CACHE[key] = rows
    return rows.copy()


class SparseMpcQp:
    """OSQP workspace of the MPC QP for state dimension n and horizon N.

    A_mask, B_mask: boolean structural masks of the dynamics matrices; P_state_mask: the
    upper-triangular structural mask of one step's state cost block (n x n).
    """

    def __init__(self, n: int, horizon: int, A_mask: np.ndarray, B_mask: np.ndarray,
                 P_state_mask: np.ndarray, settings: OsqpSettings = OsqpSettings()):
        self.n, self.N = n, horizon
        self.num_vars = horizon * (n + M)
        self.num_eq = horizon * n
        self.num_ineq = horizon * NUM_FEET * ROWS_PER_FOOT
        self.settings = settings
        N = horizon
        x_col = lambda k: k * n                      # noqa: E731  column of dx_{k+1}
        u_col = lambda k: N * n + k * M              # noqa: E731  column of du_k
        rows, cols = [], []
        # +I on dx_{k+1}
        rows.append(np.arange(N * n))
        cols.append(np.arange(N * n))
        # -A on dx_k for k = 1..N-1 (row block k)
        ar, ac = np.nonzero(A_mask)
        self._A_idx = (ar, ac)
        ks = np.arange(1, N)
        rows.append((ks[:, None] * n + ar[None, :]).ravel())
        cols.append((x_col(ks - 1)[:, None] + ac[None, :]).ravel())
        # -B on du_k
        br, bc = np.nonzero(B_mask)
        self._B_idx = (br, bc)
        ks = np.arange(N)
        rows.append((ks[:, None] * n + br[None, :]).ravel())
        cols.append((u_col(ks)[:, None] + bc[None, :]).ravel())
        # contact rows: step k, foot i, row r, component c
        k, i, r, c = np.meshgrid(np.arange(N), np.arange(NUM_FEET), np.arange(ROWS_PER_FOOT),
                                 np.arange(3), indexing='ij')
        rows.append((self.num_eq + (k * NUM_FEET + i) * ROWS_PER_FOOT + r).ravel())
        cols.append((u_col(k) + 3 * i + c).ravel())
        self._counts = [len(x) for x in rows]
        rows, cols = np.concatenate(rows), np.concatenate(cols)
        marker = np.arange(1, len(rows) + 1, dtype=float)
        A_all = sp.csc_matrix((marker, (rows, cols)),
                              shape=(self.num_eq + self.num_ineq, self.num_vars))
        A_all.sort_indices()
        self._A_perm = (A_all.data - 1).astype(np.int64)
        self._A_csc = A_all
        # cost: per-step state blocks (triu mask) and diagonal input weights
        pr, pc = np.nonzero(np.triu(P_state_mask | np.eye(n, dtype=bool)))
        self._P_idx = (pr, pc)
        ks = np.arange(N)
        prow = np.concatenate([(ks[:, None] * n + pr[None, :]).ravel(),
                               N * n + np.arange(N * M)])
        pcol = np.concatenate([(ks[:, None] * n + pc[None, :]).ravel(),
                               N * n + np.arange(N * M)])
        marker = np.arange(1, len(prow) + 1, dtype=float)
        P_all = sp.csc_matrix((marker, (prow, pcol)), shape=(self.num_vars, self.num_vars))
        P_all.sort_indices()
        self._P_perm = (P_all.data - 1).astype(np.int64)
        self._P_csc = P_all
        self._solver = None
        self._last_z = None
        self._last_y = None
        self.lower = np.full(self.num_eq + self.num_ineq, -INF)
        self.upper = np.zeros(self.num_eq + self.num_ineq)

    # -- values -------------------------------------------------------------------------------
    def constraint_values(self, A, B, rows_per_foot) -> np.ndarray:
        """Values of the constraint matrix in CSC data order."""
        N = self.N
        values = np.concatenate([
            np.ones(N * self.n),
            -np.tile(A[self._A_idx], N - 1),
            -np.tile(B[self._B_idx], N),
            np.broadcast_to(rows_per_foot, (N,) + rows_per_foot.shape).ravel(),
        ])
        return values[self._A_perm]

    def cost_values(self, P_state_blocks: np.ndarray, input_diag: np.ndarray) -> np.ndarray:
        """P_state_blocks: (N, n, n) symmetric; input_diag: (N*12,). CSC data order."""
        pr, pc = self._P_idx
        values = np.concatenate([P_state_blocks[:, pr, pc].ravel(), input_diag])
        return values[self._P_perm]

    def set_bounds(self, c: np.ndarray, rows_per_foot: np.ndarray, u_op: np.ndarray,
                   f_min: np.ndarray, f_max: np.ndarray) -> None:
        """c: (n,) affine term; f_min, f_max: (N, 4) normal-force bounds per step and foot.

        A swing foot step (f_min = f_max = 0) pins u = 0; its six rows written as such are
        degenerate (six active rows on three variables) and make OSQP's polishing fail on
        every tick. The same set u = 0 is written as three equalities, rows 0, 2 and 4
        ((t1 - mu n).u = (t2 - mu n).u = n.u = 0), with rows 1, 3 and 5 left free."""
        N, n = self.N, self.n
        self.lower[:N * n] = np.tile(c, N)
        self.upper[:N * n] = self.lower[:N * n]
        base = np.einsum('irc,ic->ir', rows_per_foot, u_op.reshape(4, 3))   # (4, 6)
        upper = np.empty((N, NUM_FEET, ROWS_PER_FOOT))
        upper[:, :, :4] = -base[None, :, :4]
        upper[:, :, 4] = f_max - base[None, :, 4]
        upper[:, :, 5] = -f_min - base[None, :, 5]
        lower = np.full((N, NUM_FEET, ROWS_PER_FOOT), -INF)
        swing = (f_max == 0.0) & (f_min == 0.0)
        if swing.any():
            pinned = upper[swing]
            lower[swing] = np.where(_PINNED_ROWS, pinned, -INF)
            upper[swing] = np.where(_PINNED_ROWS, pinned, INF)
        self.lower[N * n:] = lower.ravel()
        self.upper[N * n:] = upper.ravel()

    # -- solve --------------------------------------------------------------------------------
    def solve_tick(self, A, B, c, P_blocks, q, input_diag, rows_per_foot, u_op, f_min, f_max):
        """One tick's QP from its parts (the interface every QP backend implements).

        A (n, n), B (n, 12), c (n,): dynamics dx_{k+1} = A dx_k + B du_k + c;
        P_blocks (N, n, n) and input_diag (N*12,): the Hessian; q: the linear cost;
        rows_per_foot (4, 6, 3), u_op (12,), f_min / f_max (N, 4): the contact constraints.
        Returns (z or None, solver status (1 = solved), iterations).
        """
        self.set_bounds(c, rows_per_foot, u_op, f_min, f_max)
        return self.solve(self.cost_values(P_blocks, input_diag), q,
                          self.constraint_values(A, B, rows_per_foot))

    def solve(self, P_values, q, A_values):
        """Solve with the current bounds. Returns (z or None, status_val, iterations)."""
        if self._solver is None:
            self._solver = osqp.OSQP()
            P = self._P_csc.copy()
            P.data = P_values
            A = self._A_csc.copy()
            A.data = A_values
            s = self.settings
            try:
                self._solver.setup(P, q, A, self.lower, self.upper, verbose=False,
                                   eps_abs=s.eps_abs, eps_rel=s.eps_rel, max_iter=s.max_iter,
                                   polishing=s.polish, adaptive_rho=s.adaptive_rho, rho=s.rho,
                                   check_termination=s.check_termination, scaling=s.scaling,
                                   warm_starting=True)
            except Exception as err:  # noqa: BLE001  (osqp raises ValueError or its own)
                self._solver = None
                raise SolverError(f'OSQP setup failed: {err}') from err
        else:
            self._solver.update(Px=P_values, q=q, Ax=A_values, l=self.lower, u=self.upper)
            if self._last_z is not None and self._last_y is not None:
                self._solver.warm_start(x=self._last_z, y=self._last_y)
            elif self._last_z is not None:
                self._solver.warm_start(x=self._last_z)
        result = self._solver.solve(raise_error=False)
        status = int(result.info.status_val)
        iterations = int(result.info.iter)
        z = result.x
        if status != 1 or z is None or not np.all(np.isfinite(z)):
            self._last_z = None
            return None, status, iterations
        self._last_z, self._last_y = z.copy(), result.y.copy()
        return z, status, iterations

    def shift_warm_start(self, dx_shift: np.ndarray) -> None:
        """Shift the stored solution one step (for the next tick's warm start).

        dx_shift: (n,) the new operating point minus the old, in the old coordinates.
        """
        if self._last_z is None:
            return
        N, n = self.N, self.n
        z = self._last_z
        states = z[:N * n].reshape(N, n)
        inputs = z[N * n:].reshape(N, M)
        states = np.vstack([states[1:], states[-1:]]) - dx_shift
        inputs = np.vstack([inputs[1:], inputs[-1:]])
        self._last_z = np.concatenate([states.ravel(), inputs.ravel()])
        self._last_y = None
