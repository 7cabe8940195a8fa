"""The MPC of the paper: linearize at the current state, solve the QP, return the first GRF.

`MpcController.update(t, inputs)` runs one tick. The QP workspace is built once (fixed
sparsity); each tick updates values and warm-starts. A failed solve returns a nonzero status
and a safe fallback force (the previous solution shifted by one step, else the reference
forces), projected onto the current contact constraints: never NaN.
"""
import time
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from ..errors import ConfigError, SolverError
from . import so3
from .linearization import FORMULATIONS, STATE_DIMS, VECR_VARIANTS, linearize
from .qp_problem import OsqpSettings, SparseMpcQp, contact_rows
from .robot import RobotModel
from .srb_dynamics import RigidBodyState
from .weights import MpcWeights

STATUS_SOLVED = 0
STATUS_FALLBACK_SHIFTED = 1
STATUS_FALLBACK_REFERENCE = 2
#: No stance foot anywhere in the horizon (a flight phase): there is nothing to solve, no QP
#: is called, the forces are zero. Counted apart from solved QPs and from failures.
STATUS_NO_QP = -1


@dataclass(frozen=True)
class MpcSettings:
    """Structure and constraints of the MPC. Changing horizon or formulation rebuilds the QP."""

    horizon: int = 7
    dt_s: float = 0.02
    formulation: str = 'vecR'
    vecr_variant: str = 'exact'
    mu: float = 0.6
    fz_max_factor: float = 3.0     # f_n <= factor * m g / (number of stance feet) ...
    fz_max_n: Optional[float] = None   # ... or, when set, this fixed bound per foot (N)
    fz_min_n: float = 0.0
    solver: str = 'daqp'           # 'daqp' (condensed, dense active set; the default by
    #                                measurement, docs/benchmark.md) or 'osqp' (sparse)
    osqp: OsqpSettings = field(default_factory=OsqpSettings)

    def __post_init__(self):
        if not (isinstance(self.horizon, int) and 1 <= self.horizon <= 100):
            raise ConfigError(f'horizon must be an integer in [1, 100], got {self.horizon!r}')
        if not 1e-4 <= self.dt_s <= 1.0:
            raise ConfigError(f'MPC step dt_s must be in [1e-4, 1] s, got {self.dt_s!r}')
        if self.formulation not in FORMULATIONS:
            raise ConfigError(f'formulation must be one of {FORMULATIONS}, got '
                              f'{self.formulation!r}')
        if self.vecr_variant not in VECR_VARIANTS:
            raise ConfigError(f'vecr_variant must be one of {VECR_VARIANTS}, got '
                              f'{self.vecr_variant!r}')
        if not 0.0 < self.mu <= 3.0:
            raise ConfigError(f'friction coefficient mu must be in (0, 3], got {self.mu!r}')
        if not self.fz_max_factor > 0.0 or self.fz_min_n < 0.0:
            raise ConfigError('need fz_max_factor > 0 and fz_min_n >= 0')
        if self.fz_max_n is not None and not self.fz_max_n > self.fz_min_n:
            raise ConfigError(f'fz_max_n must exceed fz_min_n, got {self.fz_max_n!r}')


@dataclass(frozen=True)
class MpcReference:
    """Reference over the horizon. States at steps 1..N, forces for steps 0..N-1.

    p_world, v_world: (N, 3); R_world_body: (N, 3, 3); w_body: (N, 3); u_world: (N, 12).
    """

    p_world: np.ndarray
    v_world: np.ndarray
    R_world_body: np.ndarray
    w_body: np.ndarray
    u_world: np.ndarray


@dataclass(frozen=True)
class MpcInputs:
    """One tick's inputs. contact: (N, 4) bool per input step; feet/normals: (4, 3) world."""

    state: RigidBodyState
    feet_world: np.ndarray
    contact: np.ndarray
    reference: MpcReference
    normals_world: Optional[np.ndarray] = None
    mu: Optional[float] = None


@dataclass(frozen=True)
class MpcOutput:
    """forces_world: (4, 3) GRFs to apply now; status 0 = solved to tolerance, 1/2 = a
    fallback after a failed solve, -1 = no QP this tick (no stance foot in the horizon)."""

    forces_world: np.ndarray
    status: int
    solver_status: int
    iterations: int
    solve_ms: float
    linearize_ms: float
    predicted_forces: Optional[np.ndarray] = None   # (N, 12) absolute forces
    predicted_states: Optional[np.ndarray] = None   # (N, n) absolute (eta form: eta coords)

    @property
    def solved(self) -> bool:
        return self.status == STATUS_SOLVED

    @property
    def failed(self) -> bool:
        """A QP was called and did not solve (the forces are a fallback)."""
        return self.status > 0

    def force_horizon(self, horizon: int) -> np.ndarray:
        """(horizon, 4, 3) GRFs N (world axes) over the horizon, as the grf topic carries
        them: the prediction with step 0 the forces applied now, or the forces of now held
        over the horizon when there is no finite prediction (a fallback, no QP)."""
        predicted = self.predicted_forces
        if predicted is not None and np.all(np.isfinite(predicted)):
            forces = np.asarray(predicted, float).reshape(-1, 4, 3).copy()
            forces[0] = self.forces_world
            return forces
        return np.repeat(np.asarray(self.forces_world, float)[None], horizon, axis=0)


def make_qp_backend(solver, n, horizon, A_mask, B_mask, P_mask, osqp_settings):
    """The QP workspace for a solver name. Every backend implements `solve_tick`."""
    if solver == 'osqp':
        return SparseMpcQp(n, horizon, A_mask, B_mask, P_mask, osqp_settings)
    if solver == 'daqp':
        from .condensed_qp import CondensedMpcQp     # daqp is optional (extras 'fast', 'dev')
        return CondensedMpcQp(n, horizon)
    raise ConfigError(f"unknown QP solver {solver!r}; available: ['osqp', 'daqp']")


def _structural_masks(formulation, robot, dt_s):
    """Nonzero patterns of A and B at a generic operating point (all entries that can be)."""
    rng = np.random.default_rng(0)
    x = np.concatenate([rng.normal(size=6), so3.vec(so3.exp(rng.normal(size=3))),
                        rng.normal(size=3)])
    model = linearize(formulation, x, rng.normal(size=12), rng.normal(size=(4, 3)), robot,
                      dt_s, 'paper')
    return model.A != 0.0, model.B != 0.0


class MpcController:
    """Convex MPC on the linearized single-rigid-body model (Ding et al. 2019)."""

    def __init__(self, robot: RobotModel, settings: MpcSettings, weights: MpcWeights):
        self.robot = robot
        self.settings = settings
        self.n = STATE_DIMS[settings.formulation]
        A_mask, B_mask = _structural_masks(settings.formulation, robot, settings.dt_s)
        P_mask = np.eye(self.n, dtype=bool)
        if settings.formulation == 'eta':
            P_mask[6:9, 6:9] = True
        self.qp = make_qp_backend(settings.solver, self.n, settings.horizon, A_mask, B_mask,
                                  P_mask, settings.osqp)
        self.set_weights(weights)
        self.reset(0.0)

    # -- configuration ------------------------------------------------------------------------
    def set_weights(self, weights: MpcWeights) -> None:
        """Live-tunable: takes effect at the next tick. Warns when K_p (eq. 22) is indefinite."""
        self.weights = weights
        if self.settings.formulation == 'vecR':
            self._G = [so3.g_p_from_kp(so3.kp_from_qr(np.diag(w['R'])))
                       for w in (weights.stage, weights.terminal)]
        N = self.settings.horizon
        diag = np.zeros((N, self.n))
        for k in range(N):
            w = weights.terminal if k == N - 1 else weights.stage
            diag[k, 0:3], diag[k, 3:6], diag[k, -3:] = w['p'], w['v'], w['w']
        self._state_diag = diag
        self._Q_eta = np.array([np.diag(weights.stage['R'])] * (N - 1)
                               + [np.diag(weights.terminal['R'])])
        self._input_diag = 2.0 * np.tile(weights.input, 4 * N)

    def reset(self, t: float) -> None:
        """Forget the previous solution (next tick solves cold and has no shifted fallback)."""
        self._t_last = t
        self._previous = None          # (u_op, du (N, 12)) of the last good solve
        self._u_last = None
        self.failures = 0
        self.qp._last_z = None

    # -- one tick -----------------------------------------------------------------------------
    def update(self, t: float, inputs: MpcInputs) -> MpcOutput:
        """One MPC tick at time t (s). See MpcInputs / MpcOutput."""
        s = self.settings
        N, n = s.horizon, self.n
        contact = np.asarray(inputs.contact, dtype=bool)
        if contact.shape != (N, 4):
            raise ConfigError(f'contact plan must have shape ({N}, 4), got {contact.shape}')
        ref = inputs.reference
        normals = (np.tile([0.0, 0.0, 1.0], (4, 1)) if inputs.normals_world is None
                   else np.asarray(inputs.normals_world, dtype=float))
        mu = s.mu if inputs.mu is None else float(inputs.mu)
        if not contact.any():
            # flight: every force is pinned to zero, nothing to optimize; the next QP starts
            # cold from zero forces (the operating point after a flight)
            self._u_last = np.zeros(12)
            self._previous = None
            self.qp._last_z = None
            return MpcOutput(np.zeros((4, 3)), STATUS_NO_QP, 0, 0, 0.0, 0.0,
                             np.zeros((N, 12)), None)
        start = time.perf_counter()
        x_now = inputs.state.to_vector()
        u_op = self._u_last if self._u_last is not None else ref.u_world[0]
        model = linearize(s.formulation, x_now, u_op, inputs.feet_world, self.robot, s.dt_s,
                          s.vecr_variant)
        c = model.A @ model.x_op + model.d - model.x_op      # one free step from x_op
        rows = contact_rows(normals, mu)
        stance_count = np.maximum(contact.sum(axis=1, keepdims=True), 1)
        bound = (s.fz_max_factor * self.robot.weight_n / stance_count if s.fz_max_n is None
                 else s.fz_max_n)
        f_max = np.where(contact, bound, 0.0)
        f_min = np.where(contact, s.fz_min_n, 0.0)
        P_blocks, q = self._cost(model, ref, u_op, inputs.state.R_world_body)
        linearize_ms = 1e3 * (time.perf_counter() - start)
        try:
            z, solver_status, iterations = self.qp.solve_tick(
                model.A, model.B, c, P_blocks, q, self._input_diag, rows, u_op, f_min, f_max)
        except SolverError:
            z, solver_status, iterations = None, -99, 0
        solve_ms = 1e3 * (time.perf_counter() - start) - linearize_ms
        if z is not None:
            du = z[N * n:].reshape(N, 12)
            forces = u_op + du[0]
            states = z[:N * n].reshape(N, n) + model.x_op
            self._previous = (u_op.copy(), du.copy())
            self._u_last = forces.copy()
            x_next_guess = states[0]
            if s.formulation == 'vecR':
                self.qp.shift_warm_start(x_next_guess - model.x_op)
            return MpcOutput(forces.reshape(4, 3), STATUS_SOLVED, solver_status, iterations,
                             solve_ms, linearize_ms, u_op + du, states)
        self.failures += 1
        forces, status = self._fallback(ref, contact[0], rows, f_min[0], f_max[0])
        self._u_last = forces.copy()
        return MpcOutput(forces.reshape(4, 3), status, solver_status, iterations, solve_ms,
                         linearize_ms)

    # -- pieces -------------------------------------------------------------------------------
    def _cost(self, model, ref: MpcReference, u_op, R_op):
        """P blocks (N, n, n) and q of the cost (eq. 5, with Psi of eq. 20 or the eta form)."""
        N, n = self.settings.horizon, self.n
        x_op = model.x_op
        w_target = np.einsum('ji,kjl,kl->ki', R_op, ref.R_world_body, ref.w_body)
        error = np.zeros((N, n))
        error[:, 0:3] = ref.p_world - x_op[0:3]
        error[:, 3:6] = ref.v_world - x_op[3:6]
        error[:, -3:] = w_target - x_op[-3:]
        P_blocks = np.zeros((N, n, n))
        idx = np.arange(n)
        P_blocks[:, idx, idx] = 2.0 * self._state_diag
        q_states = -2.0 * self._state_diag * error
        if n == 18:
            # Psi = const - 1/2 vec(R_d G)^T vec(R): linear in vec(R) (eq. 20-22)
            G = np.array([self._G[0]] * (N - 1) + [self._G[1]])
            q_states[:, 6:15] = -0.5 * np.einsum('kij,kjl->kil', ref.R_world_body, G) \
                .transpose(0, 2, 1).reshape(N, 9)
        else:
            # e_R,k = log(R_d^T R_op) + J_r^-1 eta_k (first order), cost e^T Q_eta e
            for k in range(N):
                e0 = so3.log(ref.R_world_body[k].T @ R_op)
                J = so3.right_jacobian_inverse(e0)
                JQ = J.T @ self._Q_eta[k]
                P_blocks[k, 6:9, 6:9] = 2.0 * JQ @ J
                q_states[k, 6:9] = 2.0 * JQ @ e0
        q_inputs = 2.0 * np.tile(self.weights.input, 4 * N) * \
            (np.tile(u_op, N) - ref.u_world.ravel())
        return P_blocks, np.concatenate([q_states.ravel(), q_inputs])

    def _fallback(self, ref, contact_now, rows, f_min, f_max):
        """Previous solution shifted one step if there is one, else the reference; projected."""
        if self._previous is not None and self.settings.horizon > 1:
            u_op, du = self._previous
            forces, status = u_op + du[1], STATUS_FALLBACK_SHIFTED
            self._previous = (u_op, np.vstack([du[1:], du[-1:]]))
        else:
            forces, status = np.array(ref.u_world[0], dtype=float), STATUS_FALLBACK_REFERENCE
        return project_forces(forces, contact_now, rows, f_min, f_max), status


def project_forces(forces, contact, rows, f_min, f_max) -> np.ndarray:
    """Make forces satisfy the contact constraints: swing feet 0, normal force clipped to
    [f_min, f_max], tangential force scaled into the pyramid. forces: (12,). Never NaN."""
    out = np.nan_to_num(np.asarray(forces, dtype=float).reshape(4, 3), nan=0.0,
                        posinf=0.0, neginf=0.0)
    for i in range(4):
        if not contact[i]:
            out[i] = 0.0
            continue
        n = rows[i, 4]
        t1 = 0.5 * (rows[i, 0] - rows[i, 1])
        t2 = 0.5 * (rows[i, 2] - rows[i, 3])
        mu = -0.5 * (rows[i, 0] + rows[i, 1]) @ n
        fn = float(np.clip(out[i] @ n, f_min[i], f_max[i]))
        ft1 = float(np.clip(out[i] @ t1, -mu * fn, mu * fn))
        ft2 = float(np.clip(out[i] @ t2, -mu * fn, mu * fn))
        out[i] = fn * n + ft1 * t1 + ft2 * t2
    return out.ravel()
