"""SO(3) tools: hat/vee, exp/log maps, the configuration error function of the paper.

Conventions: R maps body-frame vectors to the world frame; vec() stacks columns
(Fortran order), as the Kronecker identities of the paper's eq. (15) assume.
"""
import math
import warnings

import numpy as np

_SMALL_ANGLE = 1e-6


def cross(a, b) -> np.ndarray:
    """a x b of two 3-vectors in plain floats (np.cross costs ~50-100 us here, this ~2)."""
    a0, a1, a2 = (float(v) for v in a)
    b0, b1, b2 = (float(v) for v in b)
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise a x b of (k, 3) arrays."""
    out = np.empty_like(b, dtype=float)
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def hat(w: np.ndarray) -> np.ndarray:
    """Skew matrix of a 3-vector: hat(w) @ v == cross(w, v)."""
    return np.array([[0.0, -w[2], w[1]],
                     [w[2], 0.0, -w[0]],
                     [-w[1], w[0], 0.0]])


def vee(S: np.ndarray) -> np.ndarray:
    """Inverse of hat (of the skew part of S)."""
    return 0.5 * np.array([S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1]])


def vec(M: np.ndarray) -> np.ndarray:
    """Column-stacking vectorization of a matrix (shape (9,) for 3x3)."""
    return np.asarray(M).reshape(-1, order='F')


def unvec(v: np.ndarray) -> np.ndarray:
    """Inverse of vec for a 3x3 matrix."""
    return np.asarray(v).reshape(3, 3, order='F')


def exp(w: np.ndarray) -> np.ndarray:
    """Exponential map so(3) -> SO(3) (Rodrigues), exact to rounding near 0."""
    w = np.asarray(w, dtype=float)
    theta = float(np.linalg.norm(w))
    W = hat(w)
    if theta < _SMALL_ANGLE:
        return np.eye(3) + W + 0.5 * W @ W
    return (np.eye(3) + np.sin(theta) / theta * W
            + (1.0 - np.cos(theta)) / theta**2 * W @ W)


def log(R: np.ndarray) -> np.ndarray:
    """Logarithm map SO(3) -> R^3 (the vee of log R), angle in [0, pi].

    Robust at 0 (series) and near pi (axis from the symmetric part, sign from the skew part).
    """
    R = np.asarray(R, dtype=float)
    cos_theta = np.clip(0.5 * (np.trace(R) - 1.0), -1.0, 1.0)
    skew = vee(R)  # = sin(theta) * axis
    # atan2 keeps full precision near 0 and pi, where arccos loses half the digits
    theta = float(np.arctan2(np.linalg.norm(skew), cos_theta))
    if theta < _SMALL_ANGLE:
        return skew * (1.0 + theta**2 / 6.0)
    if np.pi - theta > 1e-3:
        return skew * (theta / np.sin(theta))
    # Near pi: R + R^T = 2 cos(theta) I + 2 (1 - cos(theta)) a a^T.
    B = (R + R.T - 2.0 * cos_theta * np.eye(3)) / (2.0 * (1.0 - cos_theta))
    i = int(np.argmax(np.diag(B)))
    axis = B[:, i] / np.sqrt(max(B[i, i], 1e-300))
    if axis @ skew < 0.0:
        axis = -axis
    return theta * axis


def right_jacobian_inverse(e: np.ndarray) -> np.ndarray:
    """J_r^-1(e): log(exp(e) exp(d)) = e + J_r^-1(e) d + O(|d|^2)."""
    theta = float(np.linalg.norm(e))
    E = hat(e)
    if theta < 1e-4:
        return np.eye(3) + 0.5 * E + E @ E / 12.0
    coeff = 1.0 / theta**2 - (1.0 + np.cos(theta)) / (2.0 * theta * np.sin(theta))
    return np.eye(3) + 0.5 * E + coeff * E @ E


def rot_x(angle: float) -> np.ndarray:
    """Rotation about the x axis by angle (rad)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(angle: float) -> np.ndarray:
    """Rotation about the y axis by angle (rad)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(angle: float) -> np.ndarray:
    """Rotation about the z axis by angle (rad)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def project(M: np.ndarray) -> np.ndarray:
    """Nearest rotation matrix to M (polar decomposition by SVD)."""
    U, _s, Vt = np.linalg.svd(M)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
    return U @ D @ Vt


def angle_between(R_a: np.ndarray, R_b: np.ndarray) -> float:
    """Geodesic distance |log(R_a^T R_b)| in rad."""
    return float(np.linalg.norm(log(R_a.T @ R_b)))


def yaw_of(R: np.ndarray) -> float:
    """Heading of the body x axis projected on the ground plane (rad)."""
    return float(np.arctan2(R[1, 0], R[0, 0]))


def kp_from_qr(Q_R: np.ndarray, warn: bool = True) -> np.ndarray:
    """K_p from Q_R by eq. (22): 1/4 (tr(K_p) I + K_p) = Q_R  =>  K_p = 4 Q_R - tr(Q_R) I.

    Warns (RuntimeWarning) when K_p is not positive definite: the configuration error
    function (20) is then not a valid orientation cost (e.g. Q_R = diag(1e3, 0, 0)).
    """
    Q_R = np.asarray(Q_R, dtype=float)
    K_p = 4.0 * Q_R - np.trace(Q_R) * np.eye(3)
    eigenvalues = np.linalg.eigvalsh(0.5 * (K_p + K_p.T))
    if warn and eigenvalues.min() <= 0.0:
        warnings.warn(
            f'K_p = 4 Q_R - tr(Q_R) I from Q_R diagonal {np.diag(Q_R).tolist()} is not positive '
            f'definite (eigenvalues {np.round(eigenvalues, 6).tolist()}): the orientation cost '
            f'Psi (eq. 20) is indefinite; use balanced Q_R weights (each more than a third of '
            f'the sum of the other two) or the eta formulation', RuntimeWarning, stacklevel=2)
    return K_p


def g_p_from_kp(K_p: np.ndarray) -> np.ndarray:
    """G_p = tr(K_p) I - K_p (eq. 20)."""
    return np.trace(K_p) * np.eye(3) - K_p


def psi(R_d: np.ndarray, R: np.ndarray, G_p: np.ndarray) -> float:
    """Configuration error function Psi(R_d^T R) = 1/2 tr(G_p (I - R_d^T R)) (eq. 20)."""
    return 0.5 * float(np.trace(G_p @ (np.eye(3) - R_d.T @ R)))


def matrix_from_quat(q_xyzw) -> np.ndarray:
    """Rotation matrix of a unit quaternion (x, y, z, w), as geometry_msgs and PyBullet order
    it. Plain arithmetic (scipy's Rotation costs ~0.1 ms for one quaternion)."""
    x, y, z, w = q_xyzw.tolist() if isinstance(q_xyzw, np.ndarray) else map(float, q_xyzw)
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz, wx, wy, wz = x * y, x * z, y * z, w * x, w * y, w * z
    return np.array([[1.0 - 2.0 * (yy + zz), 2.0 * (xy - wz), 2.0 * (xz + wy)],
                     [2.0 * (xy + wz), 1.0 - 2.0 * (xx + zz), 2.0 * (yz - wx)],
                     [2.0 * (xz - wy), 2.0 * (yz + wx), 1.0 - 2.0 * (xx + yy)]])


def quat_from_matrix(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (x, y, z, w) with w >= 0 of a rotation matrix (Shepperd's method:
    the largest of the four squared components sets the branch, so it is exact near pi)."""
    R = np.asarray(R, dtype=float)
    m00, m11, m22 = R[0, 0], R[1, 1], R[2, 2]
    trace = m00 + m11 + m22
    if trace > max(m00, m11, m22):
        s = 2.0 * np.sqrt(1.0 + trace)
        q = [(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, 0.25 * s]
    elif m00 >= m11 and m00 >= m22:
        s = 2.0 * np.sqrt(max(1.0 + m00 - m11 - m22, 0.0))
        q = [0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s, (R[2, 1] - R[1, 2]) / s]
    elif m11 >= m22:
        s = 2.0 * np.sqrt(max(1.0 + m11 - m00 - m22, 0.0))
        q = [(R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s, (R[0, 2] - R[2, 0]) / s]
    else:
        s = 2.0 * np.sqrt(max(1.0 + m22 - m00 - m11, 0.0))
        q = [(R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s, (R[1, 0] - R[0, 1]) / s]
    q = np.array(q)
    q /= np.linalg.norm(q)
    return -q if q[3] < 0.0 else q


def solve3(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x with A x = b for a batch of 3x3 systems, A (k, 3, 3), b (k, 3), by Cramer's rule in
    plain floats (numpy's batched solve costs ~15 us for two systems). A singular system
    (|det| < 1e-12) gives x = 0."""
    out = solve3_rows(np.asarray(A, dtype=float).tolist(), np.asarray(b, dtype=float).tolist())
    return np.array(out).reshape(-1, 3)


def solve3_rows(A: list, b: list) -> list:
    """solve3 on plain floats: A k nested 3x3 row sequences, b k 3-sequences; returns the k
    solutions flat (3 k floats). For callers that already hold floats (the leg controller:
    numpy's conversions cost more than the arithmetic here)."""
    out = []
    for ((a, b_, c), (d, e, f), (g, h, i)), (p, q, r) in zip(A, b):
        co0, co1, co2 = e * i - f * h, f * g - d * i, d * h - e * g
        det = a * co0 + b_ * co1 + c * co2
        if abs(det) < 1e-12:
            out += (0.0, 0.0, 0.0)
            continue
        out += ((p * co0 + q * (c * h - b_ * i) + r * (b_ * f - c * e)) / det,
                (p * co1 + q * (a * i - c * g) + r * (c * d - a * f)) / det,
                (p * co2 + q * (b_ * g - a * h) + r * (a * e - b_ * d)) / det)
    return out


def geodesic(quat0_xyzw, quat1_xyzw, u: float) -> np.ndarray:
    """R0 exp(u log(R0^T R1)) (3, 3), R0 and R1 the rotations of two quaternions (x, y, z,
    w; normalised here), u in [0, 1]: the slerp on the short arc, in plain floats (log
    and exp on 3x3 arrays cost ~15 numpy calls). r = conj(q0) q1 = (sin(phi) a,
    cos(phi)), sign-flipped to cos(phi) >= 0 (R0^T R1 turns by 2 phi in [0, pi] about a);
    q = q0 r^u with r^u = (sin(u phi) a, cos(u phi)); R = matrix_from_quat(q)."""
    x0, y0, z0, w0 = _unit(quat0_xyzw)
    x1, y1, z1, w1 = _unit(quat1_xyzw)
    rw = w0 * w1 + x0 * x1 + y0 * y1 + z0 * z1                  # conj(q0) q1
    rx = w0 * x1 - w1 * x0 - (y0 * z1 - z0 * y1)
    ry = w0 * y1 - w1 * y0 - (z0 * x1 - x0 * z1)
    rz = w0 * z1 - w1 * z0 - (x0 * y1 - y0 * x1)
    if rw < 0.0:
        rw, rx, ry, rz = -rw, -rx, -ry, -rz
    sin_phi = math.sqrt(rx * rx + ry * ry + rz * rz)
    phi = math.atan2(sin_phi, rw)
    # sin(u phi) / sin(phi); its series below 1e-4 rad (error ~phi^4 / 100)
    k = math.sin(u * phi) / sin_phi if phi > 1e-4 else u * (1.0 + (1.0 - u * u) * phi * phi / 6.0)
    vx, vy, vz, vw = k * rx, k * ry, k * rz, math.cos(u * phi)  # r^u
    return matrix_from_quat((                               # q0 r^u
        w0 * vx + vw * x0 + (y0 * vz - z0 * vy), w0 * vy + vw * y0 + (z0 * vx - x0 * vz),
        w0 * vz + vw * z0 + (x0 * vy - y0 * vx), w0 * vw - (x0 * vx + y0 * vy + z0 * vz)))


def _unit(quat) -> list:
    x, y, z, w = np.asarray(quat, dtype=float).tolist()
    n = math.sqrt(x * x + y * y + z * z + w * w)
    return [x / n, y / n, z / n, w / n]
