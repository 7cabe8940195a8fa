"""The MPC QP condensed onto the stance-foot forces, solved by DAQP (dense active set).

Same interface as `qp_problem.SparseMpcQp.solve_tick`. The states are eliminated with the
dynamics dx_{k+1} = A dx_k + B du_k + c (dx_0 = 0):

    X = S du + x_aff,   S[k, j] = A^(k-j) B (j <= k),   x_aff_k = sum_{i<k} A^i c + S du_fix

A foot step with f_min = f_max = 0 (a swing foot) forces u = 0 through the pyramid, so its
three force variables are fixed at du = -u_op and removed. What is left is a dense QP in the
stance-foot forces only (at horizon 7, trot: about 42 variables instead of 210), with 5 rows
per stance foot step (4 pyramid faces, one two-sided normal-force row):

    min 1/2 du' H du + f' du,   H = S' P_x S + diag(input),   f = S' (q_x + P_x x_aff) + q_u

The powers A^k [B c] come from ceil(log2 N) batched products (doubling), S from one gather
with a precomputed index: no Python loop over the horizon. The returned z has the sparse
layout [dx_1..dx_N, du_0..du_{N-1}] that MpcController reads. Warm start: the active set of
the previous solution (upper or lower bound), shifted one step, seeds DAQP's working set;
none after a failure or MpcController.reset (which clears _last_z).
"""
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError

NUM_FEET = 4
M = 12
ROWS = 5                  # per stance foot step: 4 pyramid faces + the normal-force row
DAQP_INF = 1e30
STATUS_SOLVED = 1
STATUS_INFEASIBLE_BOUNDS = -1   # f_min > f_max or f_max < 0: no force satisfies the bounds
STATUS_NONFINITE = -10          # DAQP returned a non-finite solution
SENSE_ACTIVE = 1                # DAQP: inequality in the initial working set (warm start)
SENSE_ACTIVE_LOWER = 3          # ... active at its lower bound (DAQP's ACTIVE | LOWER bits)


@dataclass(frozen=True)
class DaqpSettings:
    """DAQP settings (its defaults; primal_tol is in newtons for these rows)."""

    primal_tol: float = 1e-6
    dual_tol: float = 1e-12
    iter_limit: int = 1000
    warm_start: bool = True


def _daqp():
    try:
        import daqp
    except ImportError as err:  # pragma: no cover  (daqp is in the 'fast' and 'dev' extras)
        raise ConfigError("solver 'daqp' needs the daqp package: pip install daqp") from err
    return daqp


class CondensedMpcQp:
    """Condensed MPC QP of state dimension n and horizon N, solved by DAQP each tick."""

    def __init__(self, n: int, horizon: int, settings: DaqpSettings = DaqpSettings()):
        self._daqp = _daqp()
        self.n, self.N = n, horizon
        self.num_vars = horizon * (n + M)           # of the sparse QP this one condenses
        self.num_eq = horizon * n
        self.num_ineq = horizon * NUM_FEET * 6
        self.settings = settings
        N = horizon
        # S (N n, N M) = Phi_pad[gather]: Phi_pad (N + 1, n, M + 1) holds A^d [B c], the last
        # entry 0 (the blocks above the diagonal)
        k = np.arange(N)
        lag = k[:, None] - k[None, :]
        lag = np.where(lag >= 0, lag, N)                                   # (N, N)
        a, c = np.arange(n), np.arange(M)
        self._gather = (lag[:, None, :, None] * (n * (M + 1))
                        + a[None, :, None, None] * (M + 1)
                        + c[None, None, None, :]).reshape(N * n, N * M)
        self._phi_pad = np.zeros((N + 1, n, M + 1))     # A^k [B c]; the last entry stays 0
        self._settings_kw = dict(primal_tol=settings.primal_tol, dual_tol=settings.dual_tol,
                                 iter_limit=settings.iter_limit)
        self._last_z = None
        self._last_active = None       # (N, 4, ROWS) DAQP sense of the last solution's rows
        self.last_size = (0, 0)        # (variables, rows) of the last condensed QP

    # -- pieces -------------------------------------------------------------------------------
    def powers(self, A, B, c):
        """(N, n, M + 1): A^k [B c] for k = 0..N-1, by doubling (ceil(log2 N) products)."""
        N = self.N
        G = self._phi_pad[:N]
        G[0, :, :M] = B
        G[0, :, M] = c
        power, filled = A, 1
        while filled < N:
            take = min(filled, N - filled)
            G[filled:filled + take] = power @ G[:take]
            filled += take
            if filled < N:
                power = power @ power
        return G

    def prediction_matrix(self, G):
        """S (N n, N M) and the free response T c (N n,) from the powers."""
        S = self._phi_pad.ravel()[self._gather]
        free = np.cumsum(G[:, :, M], axis=0).ravel()            # x_k = sum_{i<k} A^i c
        return S, free

    # -- solve --------------------------------------------------------------------------------
    def solve_tick(self, A, B, c, P_blocks, q, input_diag, rows_per_foot, u_op, f_min, f_max):
        """See SparseMpcQp.solve_tick. Returns (z or None, status (1 = solved), iterations)."""
        N, n = self.N, self.n
        f_min = np.asarray(f_min, dtype=float)
        f_max = np.asarray(f_max, dtype=float)
        if np.any(f_min > f_max) or np.any(f_max < 0.0):
            self._last_z = self._last_active = None
            return None, STATUS_INFEASIBLE_BOUNDS, 0
        stance = f_max > 0.0                                     # (N, 4)
        cols = np.repeat(stance.ravel(), 3)                      # (N M,)
        du = -np.tile(u_op, N)                                   # swing feet: u = 0
        du[cols] = 0.0
        S, x_aff = self.prediction_matrix(self.powers(A, B, c))
        if not cols.all():
            x_aff = x_aff + S @ du
        if not cols.any():                  # flight: every force is pinned to zero
            return self._finish(x_aff, du, None, 0)
        nx = N * n
        q_x, q_u = q[:nx], q[nx:]
        # P_x S, block by block; the rows of states without a quadratic weight drop out
        weighted = np.flatnonzero(np.any(P_blocks != 0.0, axis=(0, 2)))
        Sa = S[:, cols]
        Sw = Sa.reshape(N, n, -1)[:, weighted]                   # (N, nw, na)
        Pw = P_blocks[:, weighted[:, None], weighted[None, :]]   # (N, nw, nw)
        PS = Pw @ Sw
        H = Sw.reshape(-1, Sw.shape[2]).T @ PS.reshape(-1, Sw.shape[2])
        H[np.diag_indices_from(H)] += input_diag[cols]
        Px_aff = (Pw @ x_aff.reshape(N, n)[:, weighted, None])[:, :, 0]
        g = q_x.reshape(N, n).copy()
        g[:, weighted] += Px_aff
        f = Sa.T @ g.ravel() + q_u[cols]        # the input cost is separable: fixed du drop
        # constraints: 5 rows per stance foot step acting on its 3 force variables
        steps, feet = np.nonzero(stance)
        count = len(steps)
        if count == 0:
            return self._finish(x_aff, du, None, 0)
        blocks = rows_per_foot[feet][:, :ROWS]                   # (count, 5, 3)
        C = np.zeros((count, ROWS, count, 3))
        C[np.arange(count), :, np.arange(count), :] = blocks
        C = C.reshape(count * ROWS, count * 3)
        base = np.einsum('irc,ic->ir', rows_per_foot[:, :ROWS], u_op.reshape(4, 3))[feet]
        upper = -base
        upper[:, 4] += f_max[steps, feet]
        lower = np.full((count, ROWS), -DAQP_INF)
        lower[:, 4] = f_min[steps, feet] - base[:, 4]
        sense = np.zeros(count * ROWS, dtype=np.int32)
        if self.settings.warm_start and self._last_z is not None \
                and self._last_active is not None:
            shifted = np.concatenate([self._last_active[1:], self._last_active[-1:]])
            sense[:] = shifted[steps, feet].ravel()
        self.last_size = (H.shape[0], C.shape[0])
        x, _fval, exitflag, info = self._daqp.solve(
            H, f, C, upper.ravel(), lower.ravel(), sense, **self._settings_kw)
        iterations = int(info['iterations'])
        if exitflag != 1:
            self._last_z = self._last_active = None
            return None, int(exitflag), iterations
        if not np.all(np.isfinite(x)):
            self._last_z = self._last_active = None
            return None, STATUS_NONFINITE, iterations
        lam = np.asarray(info['lam']).reshape(count, ROWS)
        active = np.zeros((N, NUM_FEET, ROWS), dtype=np.int32)
        active[steps, feet] = np.where(lam > 0.0, SENSE_ACTIVE,
                                       np.where(lam < 0.0, SENSE_ACTIVE_LOWER, 0))
        du[cols] = x
        return self._finish(Sa @ x + x_aff, du, active, iterations)

    def _finish(self, states, du, active, iterations):
        z = np.concatenate([states, du])
        self._last_z = z
        self._last_active = active
        return z, STATUS_SOLVED, iterations

    def shift_warm_start(self, dx_shift: np.ndarray) -> None:
        """Nothing to shift in the states: the warm start is the active set (shifted at the
        next solve)."""
