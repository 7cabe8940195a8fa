"""The linearizations (eq. 9-19 and the eta form) against finite differences of the model.

vec(R) has 9 entries but R only 3 degrees of freedom: A is judged along the 12 tangent
directions (p, v, w and R = R_op exp(hat(s))), where a Jacobian means something.
"""
import numpy as np
import pytest

from srbmpc_ros.core import so3
from srbmpc_ros.core.linearization import linearize_eta, linearize_vecr
from srbmpc_ros.core.robot import load_robot
from srbmpc_ros.core.srb_dynamics import euler_step, exp_step

ROBOT = load_robot('panther')
DT = 0.01
FD_STEP = 1e-6
JACOBIAN_TOL = 1e-6      # relative to max(|entry|, 1)
AFFINE_TOL = 1e-9
NUM_POINTS = 60


def operating_points(seed=7, count=NUM_POINTS):
    """Random states incl. pitch beyond 90 deg, rotation angles near 180 deg, |w| <= 5 rad/s."""
    rng = np.random.default_rng(seed)
    points = []
    for i in range(count):
        if i % 3 == 0:      # pitch beyond 90 degrees
            R = so3.rot_z(rng.uniform(-np.pi, np.pi)) @ so3.rot_y(rng.uniform(1.6, 3.0))
        elif i % 3 == 1:    # total rotation angle near 180 degrees
            axis = rng.normal(size=3)
            R = so3.exp(axis / np.linalg.norm(axis) * rng.uniform(np.pi - 0.05, np.pi))
        else:
            R = so3.exp(rng.normal(size=3))
        w = rng.normal(size=3)
        w *= rng.uniform(0.0, 5.0) / np.linalg.norm(w)
        p = rng.normal(scale=0.3, size=3) + [0, 0, 0.2]
        v = rng.normal(scale=1.0, size=3)
        x = np.concatenate([p, v, so3.vec(R), w])
        feet = p + rng.normal(scale=0.2, size=(4, 3))
        u = rng.normal(scale=15.0, size=12) + np.tile([0, 0, 13.5], 4)
        points.append((x, u, feet))
    return points


def tangent_directions(x):
    """The 12 tangent directions as functions s -> x(s) through x at s = 0."""
    R = so3.unvec(x[6:15])

    def along(index):
        def move(s):
            y = x.copy()
            if index < 6:
                y[index] += s
            elif index < 9:
                y[6:15] = so3.vec(R @ so3.exp(s * np.eye(3)[index - 6]))
            else:
                y[15 + index - 9] += s
            return y
        return move
    return [along(i) for i in range(12)]


def tangent_vector(x, index):
    """d x(s) / ds at s = 0 in the 18-dim coordinates."""
    R = so3.unvec(x[6:15])
    t = np.zeros(18)
    if index < 6:
        t[index] = 1.0
    elif index < 9:
        t[6:15] = so3.vec(R @ so3.hat(np.eye(3)[index - 6]))
    else:
        t[15 + index - 9] = 1.0
    return t


def assert_close_relative(numeric, analytic, tol, what):
    err = np.abs(numeric - analytic) / np.maximum(np.abs(analytic), 1.0)
    assert err.max() <= tol, f'{what}: max relative error {err.max():.3e} > {tol}'


@pytest.mark.parametrize('variant', ['exact', 'paper'])
def test_affine_term_reproduces_the_euler_step_at_the_operating_point(variant):
    for x, u, feet in operating_points():
        model = linearize_vecr(x, u, feet, ROBOT, DT, variant)
        np.testing.assert_allclose(model.A @ x + model.d, euler_step(x, u, feet, ROBOT, DT),
                                   rtol=0, atol=AFFINE_TOL)


def test_input_matrix_matches_finite_differences():
    for x, u, feet in operating_points():
        model = linearize_vecr(x, u, feet, ROBOT, DT)
        for j in range(12):
            du = np.zeros(12)
            du[j] = FD_STEP
            fd = (euler_step(x, u + du, feet, ROBOT, DT)
                  - euler_step(x, u - du, feet, ROBOT, DT)) / (2 * FD_STEP)
            assert_close_relative(fd, model.B[:, j], JACOBIAN_TOL, f'B column {j}')


def test_exact_state_matrix_matches_finite_differences_along_tangent_directions():
    for x, u, feet in operating_points():
        model = linearize_vecr(x, u, feet, ROBOT, DT)
        for index, move in enumerate(tangent_directions(x)):
            fd = (euler_step(move(FD_STEP), u, feet, ROBOT, DT)
                  - euler_step(move(-FD_STEP), u, feet, ROBOT, DT)) / (2 * FD_STEP)
            assert_close_relative(fd, model.A @ tangent_vector(x, index), JACOBIAN_TOL,
                                  f'A along tangent direction {index}')


def test_paper_variant_differs_by_the_predicted_w_squared_term():
    """Eq. (11)'s variation adds -dt D_w hat(w_op) s to the w row along R_op exp(hat(s))."""
    largest = 0.0
    for x, u, feet in operating_points():
        exact = linearize_vecr(x, u, feet, ROBOT, DT, 'exact')
        paper = linearize_vecr(x, u, feet, ROBOT, DT, 'paper')
        w = x[15:18]
        inertia = ROBOT.inertia_body
        D_w = ROBOT.inertia_inv @ (so3.hat(inertia @ w) - so3.hat(w) @ inertia)
        for axis in range(3):
            t = tangent_vector(x, 6 + axis)
            difference = (paper.A - exact.A) @ t
            predicted = np.zeros(18)
            predicted[15:18] = -DT * D_w @ so3.hat(w) @ np.eye(3)[axis]
            np.testing.assert_allclose(difference, predicted, atol=1e-12)
            largest = max(largest, np.abs(difference).max())
        # the p, v, w columns are identical
        np.testing.assert_array_equal(paper.A[:, :6], exact.A[:, :6])
        np.testing.assert_array_equal(paper.A[:, 15:], exact.A[:, 15:])
    assert largest > 1e-3, 'the paper variant should differ at |w| of a few rad/s'
    # ... and not at all when the body does not rotate
    x, u, feet = operating_points()[0]
    x = x.copy()
    x[15:18] = 0.0
    np.testing.assert_allclose(linearize_vecr(x, u, feet, ROBOT, DT, 'paper').A,
                               linearize_vecr(x, u, feet, ROBOT, DT, 'exact').A, atol=1e-15)


def test_prediction_error_against_the_exponential_update_shrinks_as_dt_squared():
    for x, u, feet in operating_points(count=20):
        errors = []
        for dt in (DT, DT / 2):
            model = linearize_vecr(x, u, feet, ROBOT, dt)
            errors.append(np.linalg.norm(model.A @ x + model.d - exp_step(x, u, feet, ROBOT, dt)))
        if errors[0] > 1e-12:
            assert 3.5 < errors[0] / errors[1] < 4.5, f'ratio {errors[0] / errors[1]:.3f}'


def _eta_step(x, u, feet, dt, R_op):
    """The discrete model in error coordinates: Euler in p, v, w; R' = R exp(hat(w) dt)."""
    y = exp_step(x, u, feet, ROBOT, dt)
    return np.concatenate([y[0:6], so3.log(R_op.T @ so3.unvec(y[6:15])), y[15:18]])


def test_eta_form_is_exact_at_the_operating_point_and_first_order_in_dt():
    for x, u, feet in operating_points(count=30):
        R_op = so3.unvec(x[6:15])
        worst = []
        for dt in (DT, DT / 2):
            model = linearize_eta(x, u, feet, ROBOT, dt)
            np.testing.assert_allclose(model.A @ model.x_op + model.d,
                                       _eta_step(x, u, feet, dt, R_op), atol=1e-9)
            errors = []
            for index in range(12):
                def at(s):
                    y = x.copy()
                    if 6 <= index < 9:
                        y[6:15] = so3.vec(R_op @ so3.exp(s * np.eye(3)[index - 6]))
                    else:
                        y[index if index < 6 else 15 + index - 9] += s
                    return _eta_step(y, u, feet, dt, R_op)
                fd = (at(FD_STEP) - at(-FD_STEP)) / (2 * FD_STEP)
                errors.append(np.abs(fd - model.A[:, index]).max())
            worst.append(max(errors))
        # the eta row drops O(dt^2 |w|^2) terms of the BCH series: the error is second order
        assert worst[0] < 1e-6 or 3.0 < worst[0] / worst[1] < 5.0, worst
        assert worst[0] <= 2.0 * DT**2 * (1.0 + np.linalg.norm(x[15:18]) ** 2)
