"""SO(3) tools: maps, robustness at 0 and near pi, the configuration error function."""
import warnings

import numpy as np
import pytest

from srbmpc_ros.core import so3

RNG = np.random.default_rng(3)


def random_axes(count):
    axes = RNG.normal(size=(count, 3))
    return axes / np.linalg.norm(axes, axis=1, keepdims=True)


def test_hat_vee_are_inverse_and_hat_is_the_cross_product():
    for w, v in zip(RNG.normal(size=(20, 3)), RNG.normal(size=(20, 3))):
        np.testing.assert_allclose(so3.hat(w) @ v, np.cross(w, v), atol=1e-14)
        np.testing.assert_allclose(so3.vee(so3.hat(w)), w, atol=1e-15)


@pytest.mark.parametrize('angle', [0.0, 1e-9, 1e-5, 0.3, 2.0, np.pi - 1e-2, np.pi - 1e-4,
                                   np.pi - 1e-7])
def test_log_inverts_exp_from_zero_to_near_pi(angle):
    for axis in random_axes(10):
        R = so3.exp(angle * axis)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-12)
        e = so3.log(R)
        assert np.linalg.norm(e) == pytest.approx(angle, abs=1e-9)
        np.testing.assert_allclose(so3.exp(e), R, atol=1e-9)


def test_log_at_exactly_pi_returns_a_valid_rotation_vector():
    for axis in random_axes(10):
        R = so3.exp(np.pi * axis)
        e = so3.log(R)
        assert np.linalg.norm(e) == pytest.approx(np.pi, abs=1e-9)
        np.testing.assert_allclose(so3.exp(e), R, atol=1e-7)


def test_right_jacobian_inverse_matches_finite_differences():
    for e in RNG.normal(size=(10, 3)):
        e *= 2.5 / max(np.linalg.norm(e), 1.0)
        J = so3.right_jacobian_inverse(e)
        h = 1e-6
        numeric = np.column_stack([(so3.log(so3.exp(e) @ so3.exp(h * d))
                                    - so3.log(so3.exp(e) @ so3.exp(-h * d))) / (2 * h)
                                   for d in np.eye(3)])
        np.testing.assert_allclose(J, numeric, atol=1e-6)


def test_kp_from_qr_satisfies_eq22_and_psi_matches_the_quadratic_cost_near_identity():
    Q_R = np.diag([3e3, 4e3, 2.5e3])   # balanced: 3 Q_i > Q_j + Q_k
    K_p = so3.kp_from_qr(Q_R)
    np.testing.assert_allclose(0.25 * (np.trace(K_p) * np.eye(3) + K_p), Q_R, rtol=1e-14)
    G_p = so3.g_p_from_kp(K_p)
    R_d = so3.exp(RNG.normal(size=3))
    for e in RNG.normal(size=(10, 3)) * 1e-3:
        R = R_d @ so3.exp(e)
        assert so3.psi(R_d, R, G_p) == pytest.approx(e @ Q_R @ e, rel=1e-4)   # eq. (21)
    assert so3.psi(R_d, R_d, G_p) == pytest.approx(0.0, abs=1e-9)


def test_indefinite_kp_warns_with_the_weights_in_the_message():
    with pytest.warns(RuntimeWarning, match='not positive definite'):
        so3.kp_from_qr(np.diag([1e3, 0.0, 0.0]))     # Table II, Exp. Bounding
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        so3.kp_from_qr(np.diag([1e3, 1e3, 1e3]))     # balanced: no warning


def test_project_returns_the_nearest_rotation():
    R = so3.exp(RNG.normal(size=3))
    noisy = R + 1e-3 * RNG.normal(size=(3, 3))
    P = so3.project(noisy)
    np.testing.assert_allclose(P.T @ P, np.eye(3), atol=1e-12)
    assert np.linalg.norm(P - R) < 2e-3


def test_quaternion_conversions_agree_with_scipy_everywhere_including_near_pi():
    from scipy.spatial.transform import Rotation
    rng = np.random.default_rng(11)
    rotations = [rng.normal(size=3) for _ in range(200)]
    rotations += [np.pi * a / np.linalg.norm(a) * (1 - 1e-9) for a in rng.normal(size=(20, 3))]
    rotations += [np.array([np.pi, 0, 0]), np.array([0, np.pi, 0]), np.zeros(3)]
    for rotvec in rotations:
        R = Rotation.from_rotvec(rotvec).as_matrix()
        q = so3.quat_from_matrix(R)
        assert q[3] >= 0.0 and abs(np.linalg.norm(q) - 1.0) < 1e-12
        np.testing.assert_allclose(so3.matrix_from_quat(q), R, atol=1e-12)
        reference = Rotation.from_matrix(R).as_quat()
        reference = -reference if reference[3] < 0 else reference
        if reference[3] > 1e-6:          # at w = 0, q and -q are both valid
            np.testing.assert_allclose(q, reference, atol=1e-9)


def test_solve3_matches_numpy_and_returns_zero_when_singular():
    rng = np.random.default_rng(2)
    A = rng.normal(size=(20, 3, 3))
    b = rng.normal(size=(20, 3))
    np.testing.assert_allclose(so3.solve3(A, b), np.linalg.solve(A, b[..., None])[..., 0],
                               rtol=1e-9, atol=1e-12)
    singular = np.array([[[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 1.0, 1.0]]])
    np.testing.assert_array_equal(so3.solve3(singular, np.ones((1, 3))), np.zeros((1, 3)))
