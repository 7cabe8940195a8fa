"""Both QP backends (sparse OSQP, condensed DAQP) on operating points of closed-loop runs.

The operating points are recorded from short, deterministic SRB-simulator runs (a trot
walking onto a 5 degree ramp, so some feet have a slope normal, and a bound with flight
phases), with seeded perturbations of the state added for variety.
"""
import dataclasses

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize

from srbmpc_ros.core.mpc import (STATUS_FALLBACK_REFERENCE, STATUS_FALLBACK_SHIFTED,
                                 STATUS_SOLVED, MpcController, MpcOutput)
from srbmpc_ros.core.qp_problem import M, SparseMpcQp
from srbmpc_ros.core.srb_dynamics import RigidBodyState
from srbmpc_ros.tools.bench import (RebuiltOsqp, capture_qps, make_controller, mpc_inputs,
                                    qp_masks, record_closed_loop, reference_solution)

pytest.importorskip('daqp')

BACKENDS = ('osqp', 'daqp')
FORMULATIONS = ('vecR', 'eta')
HORIZON = 7
GRF_TOL_N = 0.5
# Dynamics residual relative to the state scale. OSQP (first-order, eps 1e-5) meets the
# equalities to its tolerance only on the ticks where polishing fails (about 5 %, measured
# up to 4e-6); eps 1e-6 would meet 1e-6 but fails on a tick of the stand_push scenario.
DYNAMICS_TOL = {'daqp': 1e-6, 'osqp': 1e-5}


def _perturbed(segment, seed):
    """The segment with seeded noise on every tick's position and velocity."""
    rng = np.random.default_rng(seed)
    ticks = []
    for t, inputs in segment.ticks:
        s = inputs.state
        state = RigidBodyState(s.p_world + rng.normal(scale=0.002, size=3),
                               s.v_world + rng.normal(scale=0.02, size=3), s.R_world_body,
                               s.w_body + rng.normal(scale=0.05, size=3))
        ticks.append((t, dataclasses.replace(inputs, state=state)))
    return dataclasses.replace(segment, ticks=ticks)


@pytest.fixture(scope='module')
def recordings():
    trot = record_closed_loop('trot', duration_s=0.8,
                              ground={'slope_deg': 5.0, 'mu': 0.6})
    bound = record_closed_loop('bound', duration_s=0.6)
    return [trot, bound]


@pytest.fixture(scope='module')
def segments(recordings):
    return {form: [_perturbed(mpc_inputs(r, HORIZON, form), seed)
                   for seed, r in enumerate(recordings)] for form in FORMULATIONS}


@pytest.fixture(scope='module')
def solved(segments):
    """{(backend, formulation): [(args, z, controller)]} over all recorded ticks."""
    out = {}
    for backend in BACKENDS:
        for form in FORMULATIONS:
            rows = []
            for segment in segments[form]:
                controller = make_controller(segment, backend)
                rows += [(args, z, controller)
                         for args, z in capture_qps(controller, segment.ticks)]
            out[(backend, form)] = rows
    return out


def test_recorded_points_have_swing_feet_and_slope_normals(segments):
    ticks = [inputs for seg in segments['vecR'] for _t, inputs in seg.ticks]
    assert any((~inp.contact[0]).any() for inp in ticks)
    assert any((~inp.contact).all(axis=1).any() for inp in ticks), 'no flight step'
    assert any(abs(inp.normals_world[:, 0]).max() > 0.05 for inp in ticks), 'no slope normal'


@pytest.mark.parametrize('backend', BACKENDS)
@pytest.mark.parametrize('form', FORMULATIONS)
def test_solutions_are_feasible_and_match_the_high_accuracy_solve(solved, backend, form):
    rows = solved[(backend, form)]
    assert rows and all(z is not None for _a, z, _c in rows)
    worst_grf = 0.0
    for args, z, controller in rows:
        A, B, c, _P, _q, _d, contact_rows, u_op, f_min, f_max = args
        N, n = f_min.shape[0], A.shape[0]
        weight = controller.robot.weight_n
        dx = z[:N * n].reshape(N, n)
        u = u_op + z[N * n:].reshape(N, M)
        # dynamics equalities, relative to the state scale
        previous = np.vstack([np.zeros(n), dx[:-1]])
        residual = dx - previous @ A.T - (u - u_op) @ B.T - c
        scale = max(1.0, np.abs(dx).max())
        assert np.abs(residual).max() <= DYNAMICS_TOL[backend] * scale
        # friction pyramid and normal-force bounds (world-frame rows of each foot)
        values = np.einsum('irc,kic->kir', contact_rows, u.reshape(N, 4, 3))
        tol = 1e-3 * weight
        assert values[:, :, :4].max() <= tol
        assert (values[:, :, 4] - f_max).max() <= tol
        assert (f_min + values[:, :, 5]).max() <= tol
        swing = f_max == 0.0
        assert np.abs(u.reshape(N, 4, 3)[swing]).max(initial=0.0) <= tol
        reference = reference_solution(*args)
        assert reference is not None
        worst_grf = max(worst_grf, np.abs(z[N * n:N * n + M] - reference[N * n:N * n + M]).max())
    assert worst_grf <= GRF_TOL_N, f'{backend}/{form}: first GRF off by {worst_grf:.3g} N'


def test_condensed_solutions_are_exact(solved):
    for form in FORMULATIONS:
        for args, z, _c in solved[('daqp', form)]:
            N, n = args[8].shape[0], args[0].shape[0]
            swing = np.repeat(args[9] == 0.0, 3, axis=1).ravel()
            u = args[7] + z[N * n:].reshape(N, M)
            assert np.all(u.ravel()[swing] == 0.0)
            reference = reference_solution(*args)
            assert np.abs(z[N * n:] - reference[N * n:]).max() <= 1e-6


def _kkt_stationarity(args, z):
    """Feasibility of z for the sparse QP and the smallest stationarity residual over
    multipliers with the right signs (free on the equalities and on the degenerate rows of a
    swing foot step, which pin u = 0; >= 0 on the other active inequality rows), relative
    to the cost gradient."""
    A, B, c, P_blocks, q, input_diag, rows, u_op, f_min, f_max = args
    N, n = f_min.shape[0], A.shape[0]
    qp = SparseMpcQp(n, N, A != 0, B != 0, np.ones((n, n), dtype=bool))
    qp.set_bounds(c, rows, u_op, f_min, f_max)
    matrix = qp._A_csc.copy()
    matrix.data = qp.constraint_values(A, B, rows)
    matrix = matrix.toarray()
    E, G = matrix[:N * n], matrix[N * n:]
    h = np.empty((N, 4, 6))                     # the six rows' upper bounds, as in eq. 23-24
    base = np.einsum('irc,ic->ir', rows, u_op.reshape(4, 3))
    h[:, :, :4] = -base[None, :, :4]
    h[:, :, 4] = f_max - base[None, :, 4]
    h[:, :, 5] = -f_min - base[None, :, 5]
    h = h.ravel()
    assert np.abs(E @ z - qp.upper[:N * n]).max() <= 1e-8
    assert (G @ z - h).max() <= 1e-7
    active = h - G @ z <= 1e-7
    free_sign = np.repeat((f_max == 0.0).ravel(), 6)[active]
    K = np.vstack([E, G[active]]).T
    lower = np.concatenate([np.full(N * n, -np.inf), np.where(free_sign, -np.inf, 0.0)])
    P = scipy.linalg.block_diag(*P_blocks, np.diag(input_diag))
    gradient = P @ z + q
    fit = scipy.optimize.lsq_linear(K, -gradient, bounds=(lower, np.inf), method='bvls')
    return np.abs(K @ fit.x + gradient).max() / max(1.0, np.abs(gradient).max())


def test_reference_solution_satisfies_the_kkt_conditions(solved):
    """The reference itself is checked: feasible and stationary with signed multipliers."""
    for form in FORMULATIONS:
        for args, _z, _c in solved[('osqp', form)][::9]:
            assert _kkt_stationarity(args, reference_solution(*args)) <= 1e-9


def test_problem_size_at_horizon_7_is_the_papers(solved):
    for backend in BACKENDS:
        qp = solved[(backend, 'vecR')][0][2].qp
        assert (qp.num_vars, qp.num_eq, qp.num_ineq) == (210, 126, 168)
    qp = solved[('osqp', 'vecR')][0][2].qp
    assert qp._A_csc.shape == (126 + 168, 210)


def test_warm_start_reduces_osqp_iterations(segments):
    segment = segments['vecR'][0]
    warm = make_controller(segment, 'osqp')
    cold = make_controller(segment, 'osqp')
    masks = qp_masks(cold)
    cold.qp = RebuiltOsqp(lambda: SparseMpcQp(cold.n, HORIZON, *masks, cold.settings.osqp))
    totals = []
    for controller in (warm, cold):
        controller.reset(0.0)
        totals.append(sum(controller.update(t, inputs).iterations
                          for t, inputs in segment.ticks))
    assert totals[0] < 0.8 * totals[1], totals


@pytest.mark.parametrize('backend', BACKENDS)
def test_infeasible_qp_returns_a_failure_status(solved, backend):
    args, _z, controller = solved[(backend, 'vecR')][3]
    f_max = args[9]
    bad = list(args)
    bad[8] = np.where(f_max > 0, f_max + 10.0, 0.0)            # f_min > f_max on stance feet
    z, status, _iterations = controller.qp.solve_tick(*bad)
    assert z is None and status != 1
    # the next feasible tick solves again
    z, status, _iterations = controller.qp.solve_tick(*args)
    assert z is not None and status == 1


@pytest.mark.parametrize('backend', BACKENDS)
def test_controller_falls_back_to_a_finite_force_on_an_infeasible_qp(segments, backend):
    segment = segments['vecR'][0]
    settings = dataclasses.replace(segment.settings, solver=backend)
    good = MpcController(segment.robot, settings, segment.weights)
    bad = MpcController(segment.robot, dataclasses.replace(settings, fz_min_n=1e3),
                        segment.weights)
    t, inputs = segment.ticks[10]
    out = bad.update(t, inputs)
    assert out.status == STATUS_FALLBACK_REFERENCE and out.solver_status != 1
    assert np.all(np.isfinite(out.forces_world))
    # after a good solve, the fallback is the shifted previous solution
    assert good.update(t, inputs).status == STATUS_SOLVED
    good.settings = dataclasses.replace(settings, fz_min_n=1e3)
    t2, inputs2 = segment.ticks[11]
    out = good.update(t2, inputs2)
    assert out.status == STATUS_FALLBACK_SHIFTED
    assert np.all(np.isfinite(out.forces_world))


@pytest.mark.parametrize('backend', BACKENDS)
def test_a_horizon_entirely_in_flight_calls_no_qp_and_counts_it_apart(backend):
    """The flip's flight phase: no foot can push, so there is nothing to solve. The tick
    says so (STATUS_NO_QP, no solver call, zero forces, 0 ms) instead of "solved", and the
    first tick with a stance foot afterwards solves a QP again."""
    from srbmpc_ros.core import so3
    from srbmpc_ros.core.mpc import STATUS_NO_QP, MpcInputs, MpcReference, MpcSettings
    from srbmpc_ros.core.robot import load_robot
    from srbmpc_ros.core.weights import load_weights
    robot = load_robot('panther')
    controller = MpcController(robot, MpcSettings(horizon=HORIZON, dt_s=0.005, solver=backend),
                               load_weights('flip'))
    state = RigidBodyState(np.array([0.0, 0.0, 0.5]), np.array([-0.8, 0.0, 1.0]),
                           so3.rot_y(2.0), np.array([0.0, 18.0, 3.0]))
    ref = MpcReference(np.tile([0.0, 0.0, 0.5], (HORIZON, 1)), np.zeros((HORIZON, 3)),
                       np.tile(np.eye(3), (HORIZON, 1, 1)), np.zeros((HORIZON, 3)),
                       np.zeros((HORIZON, 12)))
    feet = state.p_world + robot.nominal_feet_body
    for _ in range(3):
        out = controller.update(0.0, MpcInputs(state, feet, np.zeros((HORIZON, 4), bool), ref))
        assert out.status == STATUS_NO_QP and not out.solved and not out.failed
        assert out.iterations == 0 and out.solve_ms == 0.0
        np.testing.assert_array_equal(out.forces_world, np.zeros((4, 3)))
    landing = np.zeros((HORIZON, 4), bool)
    landing[-1] = True                       # the feet touch down at the horizon's end
    out = controller.update(0.005, MpcInputs(state, feet, landing, ref))
    assert out.status == STATUS_SOLVED and out.iterations >= 0
    assert np.all(np.isfinite(out.predicted_forces))


def test_the_grf_horizon_is_the_prediction_with_now_first_or_now_held():
    """What the grf topic carries: the predicted forces with step 0 the applied ones; with no
    finite prediction (a fallback, no QP) the applied forces held over the horizon."""
    now = np.arange(12.0).reshape(4, 3)
    predicted = np.full((5, 12), 7.0)
    out = MpcOutput(now, 0, 0, 3, 0.1, 0.1, predicted_forces=predicted)
    forces = out.force_horizon(5)
    assert forces.shape == (5, 4, 3)
    np.testing.assert_array_equal(forces[0], now)
    np.testing.assert_array_equal(forces[1:], 7.0)
    assert np.all(predicted == 7.0)                 # the output's arrays are not changed
    predicted[2, 4] = np.nan
    for out in (MpcOutput(now, 1, 0, 3, 0.1, 0.1, predicted_forces=predicted),
                MpcOutput(now, -1, 0, 0, 0.0, 0.0)):
        held = out.force_horizon(4)
        assert held.shape == (4, 4, 3) and np.all(held == now[None])
