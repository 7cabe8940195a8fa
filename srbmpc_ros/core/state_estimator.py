"""Base state estimator: orientation from an AHRS-type IMU, position and velocity from a linear
Kalman filter fusing IMU acceleration (process) with stance-leg kinematics (measurement), as
on MIT Cheetah 3 (Bledt et al., IROS 2018). No ground truth, no mocap.

KF state x (18,), world frame: [p (3) body-frame origin m, v (3) m/s, feet (4 x 3) m, the
foot-sphere centres, LEGS order]. Process over dt = t - t_previous:
    p += v dt + a dt^2 / 2,  v += a dt,  a = R f_imu + g (f_imu the accelerometer's
    specific force in the body frame, g = (0, 0, -gravity)); a stance foot's centre moves
    with its rolling velocity w_shank x (0, 0, foot_radius) (no slip on the sphere), a
    swing foot's is held;
    Q: velocity q_a^2 dt, position q_p^2 dt, foot q_f^2 dt with q_f blended by contact trust
    between the stance and the (large) swing value, so swing feet move freely.
Measurements per leg i (r_i = foot_position_i(q), the foot in the body frame):
    feet_i - p = R r_i                      (all legs; swing feet just follow it),
    v = -R (w x r_i + J_i qd_i) + u_i        (stance: the foot rolls, u_i its rolling
                                             velocity, and does not slide),
    feet_i,z = ground_height + foot_radius   (stance: the foot is on flat ground),
with the last two weighted by the contact trust c_i in [0, 1] (variance / c_i; c_i = 0
drops them; core.contact_trust ramps it at touch-down and lift-off) and dropped for a leg
whose velocity measurement fails a chi-square gate against the prediction (a planned stance
foot that is still moving: late touch-down, early lift-off, slip).
"""
from dataclasses import dataclass
from functools import cached_property
import math
from typing import Optional

import numpy as np
from scipy.linalg import lapack

from ..errors import ConfigError, MessageError
from . import so3
from .leg_kinematics import NUM_JOINTS, LegKinematics
from .legs import NUM_LEGS
from .robot import RobotModel

STATE_DIM = 18
_P, _V = slice(0, 3), slice(3, 6)


def _foot(i: int) -> slice:
    return slice(6 + 3 * i, 9 + 3 * i)


def _measurement_rows() -> tuple:
    """Rows of H: feet_i - p (12 x 18), v (3 x 18), foot i height (4 rows)."""
    relative = np.zeros((3 * NUM_LEGS, STATE_DIM))
    for i in range(NUM_LEGS):
        relative[3 * i:3 * i + 3, _P] = -np.eye(3)
        relative[3 * i:3 * i + 3, _foot(i)] = np.eye(3)
    velocity = np.zeros((3, STATE_DIM))
    velocity[:, _V] = np.eye(3)
    height = np.zeros((NUM_LEGS, STATE_DIM))
    for i in range(NUM_LEGS):
        height[i, 6 + 3 * i + 2] = 1.0
    return relative, velocity, height


_H_RELATIVE, _H_VELOCITY, _H_HEIGHT = _measurement_rows()
_IDENTITY = np.eye(STATE_DIM)
_PV_ENTRIES = np.array([STATE_DIM * j + 3 + j for j in range(3)]        # flat P[p_j, v_j]
                       + [STATE_DIM * (3 + j) + j for j in range(3)])     # and P[v_j, p_j]


def _contact_trust(contact) -> list:
    """The 4 contact values clipped to [0, 1] as plain floats (NaN stays NaN and raises: as
    np.clip, which for 4 values costs five times more)."""
    values = np.asarray(contact, dtype=float)
    if values.shape == (NUM_LEGS,):
        trust = [0.0 if c < 0.0 else 1.0 if c > 1.0 else c for c in values.tolist()]
        if all(map(math.isfinite, trust)):
            return trust
    raise MessageError(f'state estimator: contact must be finite with shape ({NUM_LEGS},),'
                       f' got {np.asarray(contact).tolist()}')


def stance_trust(stance_phase: float, window: float = 0.2) -> float:
    """Contact trust in [0, 1] of a planned stance at stance_phase (0 touch-down, 1 lift-off):
    ramps up over the first `window` of the stance and down over the last, 1 in between,
    0 outside the stance, so touch-down and lift-off timing errors barely enter the filter
    (as on MIT Cheetah 3)."""
    if not 0.0 < window <= 0.5:
        raise ConfigError(f'stance_trust window must be in (0, 0.5], got {window}')
    phase = float(stance_phase)
    if not 0.0 <= phase <= 1.0:
        return 0.0
    return float(min(1.0, phase / window, (1.0 - phase) / window))


@dataclass(frozen=True)
class ImuReading:
    """One IMU sample at t_s: AHRS orientation world <- body as a unit quaternion (x, y, z,
    w); angular velocity (body frame, rad/s); specific force R^T (a - g) (body frame, m/s^2,
    +g along body z when level and at rest)."""

    t_s: float
    quat_xyzw: np.ndarray
    w_body_radps: np.ndarray
    specific_force_body_mps2: np.ndarray

    @cached_property
    def R_world_body(self) -> np.ndarray:
        """The orientation as a rotation matrix (body vectors -> world; computed once per
        reading: the fusion asks for it up to three times)."""
        quat = np.asarray(self.quat_xyzw, dtype=float)
        return so3.matrix_from_quat(quat / np.linalg.norm(quat))


@dataclass(frozen=True)
class EstimatorSettings:
    """KF noise settings (see the module docstring). Densities are per sqrt(Hz): the
    discrete process variance of one update is density^2 dt; measurement values are 1-sigma
    per axis."""

    process_accel_density: float = 0.5         # m s^-2 / sqrt(Hz), velocity random walk
    process_position_density: float = 0.002    # m / sqrt(Hz)
    process_foot_stance_density: float = 0.002  # m / sqrt(Hz): slip of a stance foot
    process_foot_swing_density: float = 10.0   # m / sqrt(Hz): a swing foot goes anywhere
    foot_position_std_m: float = 0.005         # kinematics: encoders, link lengths, AHRS
    foot_velocity_std_mps: float = 0.05        # kinematics: encoder velocity, w noise
    foot_height_std_m: float = 0.01            # flat-ground assumption
    velocity_gate_chi2: float = 16.0           # 3 dof, 99.9 %: reject moving "stance" feet
    contact_trust_ramp_s: float = 0.02         # core.contact_trust: stance trust ramp (s)
    ground_height_m: float = 0.0               # world z of the ground under the feet
    initial_position_std_m: float = 0.01
    initial_velocity_std_mps: float = 0.1

    def __post_init__(self) -> None:
        for name, value in vars(self).items():
            if name != 'ground_height_m' and not (np.isfinite(value) and value > 0.0):
                raise ConfigError(f'estimator setting {name} must be finite and > 0, '
                                  f'got {value!r}')

    @staticmethod
    def from_robot(robot: RobotModel) -> 'EstimatorSettings':
        """The robot description's `estimator` section (missing keys keep the defaults)."""
        section = robot.description.get('estimator', {}) or {}
        known = set(EstimatorSettings.__dataclass_fields__)
        unknown = sorted(set(section) - known)
        if unknown:
            raise ConfigError(f'robot {robot.name!r}: unknown estimator settings {unknown}; '
                              f'known: {sorted(known)}')
        return EstimatorSettings(**{k: float(v) for k, v in section.items()})


@dataclass(frozen=True)
class StateEstimate:
    """The estimate at t_s: body-frame origin position p_world (m) and velocity v_world
    (m/s) in the world (odom) frame; orientation R_world_body / quat_xyzw; body rate w_body
    (rad/s); feet_world (4, 3) foot-sphere centres; 1-sigma of p and v (3,) each."""

    t_s: float
    p_world: np.ndarray
    v_world: np.ndarray
    R_world_body: np.ndarray
    quat_xyzw: np.ndarray
    w_body: np.ndarray
    feet_world: np.ndarray
    position_std_m: np.ndarray
    velocity_std_mps: np.ndarray


class StateEstimator:
    """The filter. Call reset(t) once, then update(t, ...) at the sensor rate."""

    def __init__(self, kinematics: LegKinematics,
                 settings: EstimatorSettings = EstimatorSettings(),
                 foot_radius_m: float = 0.0, gravity_mps2: float = 9.81) -> None:
        if not foot_radius_m >= 0.0:
            raise ConfigError(f'foot_radius_m must be >= 0, got {foot_radius_m}')
        self.kinematics = kinematics
        self.settings = settings
        self.foot_radius_m = float(foot_radius_m)
        self.gravity_world = np.array([0.0, 0.0, -float(gravity_mps2)])
        self.reset(0.0)

    @classmethod
    def from_robot(cls, robot: RobotModel) -> 'StateEstimator':
        """Kinematics, foot radius, gravity and the `estimator` section of a description."""
        return cls(LegKinematics.from_robot(robot), EstimatorSettings.from_robot(robot),
                   float(robot.description.get('foot_radius_m', 0.0)), robot.gravity_mps2)

    def reset(self, t_s: float, p_world: Optional[np.ndarray] = None,
              v_world: Optional[np.ndarray] = None) -> None:
        """Forget the past. p_world: the starting position (default: x = y = 0 and the height
        from the stance feet at the first update); v_world defaults to 0."""
        self._t_s = float(t_s)
        self._initial_p = None if p_world is None else np.asarray(p_world, dtype=float).copy()
        self._initial_v = np.zeros(3) if v_world is None else np.asarray(v_world, float).copy()
        # x and the per-leg inputs of the next predict are plain floats (18 and 12 values:
        # numpy's per-call cost exceeds the arithmetic); P is numpy (18 x 18)
        self._x = [0.0] * STATE_DIM
        self._P = np.eye(STATE_DIM)
        self._rolling_world = [0.0] * (3 * NUM_LEGS)
        self._trust = [1.0] * NUM_LEGS
        self._last_a = np.zeros(3)
        self._initialised = False
        self._H = {}                     # stance legs passing the gate -> (H, H^T)
        self._pending = None             # predicts not yet applied to P: (T, N)

    def set_settings(self, settings: EstimatorSettings) -> None:
        """Live-tunable noise: takes effect at the next predict/correct; the state and its
        covariance are kept."""
        self.settings = settings

    def _initialise(self, R: np.ndarray, feet_body: np.ndarray, trust: list) -> None:
        s = self.settings
        if self._initial_p is not None:
            p = self._initial_p
        else:
            stance = np.array(trust) > 0.5
            relative = (feet_body @ R.T)[stance if stance.any() else slice(None)]
            height = s.ground_height_m + self.foot_radius_m - relative[:, 2].mean()
            p = np.array([0.0, 0.0, height])
        x = np.zeros(STATE_DIM)
        x[_P] = p
        x[_V] = self._initial_v
        for i in range(NUM_LEGS):
            x[_foot(i)] = p + R @ feet_body[i]
        self._x = x.tolist()
        self._P = np.diag(np.concatenate([
            np.full(3, s.initial_position_std_m ** 2), np.full(3, s.initial_velocity_std_mps ** 2),
            np.full(3 * NUM_LEGS, s.initial_position_std_m ** 2 + s.foot_position_std_m ** 2)]))
        self._initialised = True

    @property
    def t_s(self) -> float:
        """Time of the last correction (s)."""
        return self._t_s

    @property
    def initialised(self) -> bool:
        return self._initialised

    def update(self, t_s: float, imu: ImuReading, joint_q: np.ndarray, joint_qd: np.ndarray,
               contact: np.ndarray) -> StateEstimate:
        """One predict + correct at t_s (s, not before the previous update), the IMU sample
        taken at t_s (its acceleration held over the step since the previous update).

        joint_q rad, joint_qd rad/s: (12,) in joint order; contact: (4,) stance trust in
        [0, 1] (bools work), LEGS order. Raises MessageError on non-finite or misshaped input
        and on time going backwards.
        """
        _, w_body, f_body = self._check_imu(imu)
        R = imu.R_world_body
        self.predict(t_s, R @ f_body + self.gravity_world, contact)
        return self.correct(t_s, R, w_body, joint_q, joint_qd, contact)

    @staticmethod
    def _check_imu(imu: ImuReading):
        quat = np.asarray(imu.quat_xyzw, dtype=float)
        w_body = np.asarray(imu.w_body_radps, dtype=float)
        f_body = np.asarray(imu.specific_force_body_mps2, dtype=float)
        for name, value, shape in (('imu quaternion', quat, (4,)),
                                   ('imu angular velocity', w_body, (3,)),
                                   ('imu specific force', f_body, (3,))):
            if value.shape != shape or not np.isfinite(value).all():
                raise MessageError(f'state estimator: {name} must be finite with shape {shape},'
                                   f' got {value.tolist()}')
        if not np.linalg.norm(quat) > 0.5:
            raise MessageError(f'state estimator: imu quaternion {quat.tolist()} is not unit')
        return quat, w_body, f_body

    def predict(self, t_s: float, a_world: np.ndarray, contact=None) -> None:
        """Propagate the filter to t_s (s) with the world-frame acceleration a_world (m/s^2,
        gravity included) held since the last predict or correct; contact (4,) trust for the
        feet's process noise (default: the last correction's). A no-op before the first
        correction (the filter starts there). Raises MessageError when t_s goes back."""
        dt = float(t_s) - self._t_s
        if dt < 0.0:
            raise MessageError(f'state estimator: time went back from {self._t_s} to {t_s} s')
        trust = self._trust if contact is None else _contact_trust(contact)
        if self._initialised and dt > 0.0:
            self._predict(dt, np.asarray(a_world, dtype=float), trust)
        self._t_s = float(t_s)

    def correct(self, t_s: float, R_world_body: np.ndarray, w_body: np.ndarray,
                joint_q: np.ndarray, joint_qd: np.ndarray, contact: np.ndarray
                ) -> StateEstimate:
        """Leg-kinematics correction at t_s (predict to t_s first): orientation R and body
        rate w_body (from the IMU at t_s), joints (12,) rad and rad/s, contact trust (4,)."""
        if float(t_s) != self._t_s:
            self.predict(t_s, np.zeros(3) if not self._initialised else self._last_a)
        q = np.asarray(joint_q, dtype=float)
        qd = np.asarray(joint_qd, dtype=float)
        trust = _contact_trust(contact)
        for name, value, shape in (('joint_q', q, (NUM_JOINTS,)), ('joint_qd', qd, (NUM_JOINTS,))):
            if value.shape != shape or not all(map(math.isfinite, value.tolist())):
                raise MessageError(f'state estimator: {name} must be finite with shape {shape},'
                                   f' got {value.tolist()}')
        R = np.asarray(R_world_body, dtype=float)
        w_body = np.asarray(w_body, dtype=float)
        feet_body, J = self.kinematics.kinematics(q)
        if not self._initialised:
            self._initialise(R, feet_body, trust)
        self._trust = trust
        relative, velocities = self._leg_measurements(R, w_body, q, qd, feet_body, J)
        self._correct(relative, velocities, trust)
        x = np.array(self._x)           # a new array: the estimate's fields are views of it
        std = np.sqrt(self._P.diagonal()[:6])
        return StateEstimate(
            t_s=self._t_s, p_world=x[_P], v_world=x[_V], R_world_body=R,
            quat_xyzw=so3.quat_from_matrix(R), w_body=w_body.copy(),
            feet_world=x[6:].reshape(NUM_LEGS, 3), position_std_m=std[_P],
            velocity_std_mps=std[_V])

    def _leg_measurements(self, R, w_body, q, qd, feet_body, J):
        """Per leg i, in plain floats (r_i the foot centre, body frame; u_i = J_i qd_i its
        velocity relative to the body; w_i = w + the shank's rate relative to the body;
        l = R^T (0, 0, foot_radius)):
            relative (12 floats): R r_i, the measurement of feet_i - p;
            velocities (4 x 3): -R (w x r_i + u_i - w_i x l), the no-slip measurement of v
                (a stance foot rolling with w_i x l on its sphere measures v like a fixed
                one);
        and keeps R (w_i x l) (12 floats), the rolling velocity of each foot centre in the
        world, for the next predict."""
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R.tolist()
        wx, wy, wz = w_body.tolist()
        radius = self.foot_radius_m
        lx, ly, lz = r20 * radius, r21 * radius, r22 * radius
        shank = self.kinematics.shank_angular_velocities(q, qd).tolist()
        qd = qd.tolist()
        relative, velocities, rolling_world = [], [], []
        for i, ((x, y, z), ((j00, j01, j02), (j10, j11, j12), (j20, j21, j22)),
                (sx, sy, sz)) in enumerate(zip(feet_body.tolist(), J.tolist(), shank)):
            q0, q1, q2 = qd[3 * i:3 * i + 3]
            ax, ay, az = wx + sx, wy + sy, wz + sz                  # w_i
            rx, ry, rz = ay * lz - az * ly, az * lx - ax * lz, ax * ly - ay * lx   # w_i x l
            # b = w x r_i + J_i qd_i - w_i x l (body frame)
            bx = wy * z - wz * y + (j00 * q0 + j01 * q1 + j02 * q2) - rx
            by = wz * x - wx * z + (j10 * q0 + j11 * q1 + j12 * q2) - ry
            bz = wx * y - wy * x + (j20 * q0 + j21 * q1 + j22 * q2) - rz
            relative += (r00 * x + r01 * y + r02 * z, r10 * x + r11 * y + r12 * z,
                         r20 * x + r21 * y + r22 * z)
            velocities.append((-(r00 * bx + r01 * by + r02 * bz),
                               -(r10 * bx + r11 * by + r12 * bz),
                               -(r20 * bx + r21 * by + r22 * bz)))
            rolling_world += (r00 * rx + r01 * ry + r02 * rz, r10 * rx + r11 * ry + r12 * rz,
                              r20 * rx + r21 * ry + r22 * rz)
        self._rolling_world = rolling_world
        return relative, velocities

    def _predict(self, dt: float, a_world: np.ndarray, trust: list) -> None:
        """x: p += v dt + a dt^2 / 2, v += a dt, feet_i += c_i u_i dt (u_i the last
        correction's rolling velocity, c_i the trust) in plain floats; P: see
        _propagate_covariance."""
        s = self.settings
        self._last_a = a_world
        ax, ay, az = a_world.tolist()
        x = self._x
        half_dt2 = 0.5 * dt ** 2
        x[0:6] = (x[0] + (dt * x[3] + half_dt2 * ax), x[1] + (dt * x[4] + half_dt2 * ay),
                  x[2] + (dt * x[5] + half_dt2 * az), x[3] + dt * ax, x[4] + dt * ay,
                  x[5] + dt * az)
        x[6:] = [f + dt * (trust[k // 3] * u)
                 for k, (f, u) in enumerate(zip(x[6:], self._rolling_world))]
        # P: accumulated in (T, N) and applied at the next correction (_propagate_covariance)
        stance, swing = s.process_foot_stance_density ** 2, s.process_foot_swing_density ** 2
        T, pp, pv, vv, feet = self._pending or (0.0, 0.0, 0.0, 0.0, (0.0,) * NUM_LEGS)
        self._pending = (
            T + dt, pp + dt * (2.0 * pv + dt * vv) + dt * s.process_position_density ** 2,
            pv + dt * vv, vv + dt * s.process_accel_density ** 2,
            [f + dt * (c * stance + (1.0 - c) * swing) for f, c in zip(feet, trust)])

    def _propagate_covariance(self) -> None:
        """Apply the predicts since the last correction to P. One predict over dt is
        P <- A(dt) P A(dt)^T + Q dt, A(dt) = I + dt E (E maps v into p, E^2 = 0), Q diagonal:
        q_p, q_v per axis, q_f,i = c_i q_stance + (1 - c_i) q_swing per foot. Since
        A(dt2) A(dt1) = A(dt1 + dt2), the predicts over dt_1..dt_n are P <- A(T) P A(T)^T + N
        with T = sum dt_k and N the noise carried along: N <- A(dt) N A(dt)^T + Q dt, which
        keeps N's shape (the same on each axis): its pp, pv (= vp), vv and foot diagonals,
            N_pp += dt (2 N_pv + dt N_vv) + q_p dt,  N_pv += dt N_vv,  N_vv += q_v dt,
            N_f,i += q_f,i dt
        (plain floats in _predict; one A P A^T here instead of one per predict)."""
        if self._pending is None:
            return
        T, pp, pv, vv, feet = self._pending
        self._pending = None
        A = _IDENTITY.copy()
        A.ravel()[_PV_ENTRIES[:3]] = T                  # A[p_j, v_j] = T
        P = self._P = A @ self._P @ A.T
        flat = P.ravel()                                # a view: P is C-contiguous
        diagonal = flat[::STATE_DIM + 1]
        diagonal += [pp] * 3 + [vv] * 3 + [f for f in feet for _ in range(3)]
        flat[_PV_ENTRIES] += pv

    def _correct(self, relative: list, velocities: list, trust: list) -> None:
        """The KF update with the rows of H (z = H x + noise): feet_i - p = relative_i (all
        legs, variance foot_position_std^2), v = velocities_i and feet_i,z = ground + radius
        (the stance legs passing the gate, variances foot_velocity_std^2 / c_i and
        foot_height_std^2 / c_i). H, a selection/difference matrix, is cached per set of
        legs; K^T = S^-1 H P with S = H P H^T + diag(variances) (one Cholesky solve, LU if
        S is not numerically positive definite); x += K (z - H x); P <- sym(P - K H P)."""
        s = self.settings
        self._propagate_covariance()
        legs = self._stance_legs_passing_the_gate(velocities, trust)
        key = tuple(legs)
        cached = self._H.get(key)
        if cached is None:
            H = np.vstack([_H_RELATIVE] + [_H_VELOCITY] * len(legs) + [_H_HEIGHT[legs]])
            cached = self._H[key] = (H, np.ascontiguousarray(H.T))
        H, HT = cached
        x = self._x
        vx, vy, vz = x[3:6]
        feet = x[6:]
        innovation = [r - (f - p) for r, f, p in zip(relative, feet, x[0:3] * NUM_LEGS)]
        height = s.ground_height_m + self.foot_radius_m
        for i in legs:
            ux, uy, uz = velocities[i]
            innovation += (ux - vx, uy - vy, uz - vz)
        innovation += [height - feet[3 * i + 2] for i in legs]
        velocity_variance, height_variance = s.foot_velocity_std_mps ** 2, \
            s.foot_height_std_m ** 2
        variances = [s.foot_position_std_m ** 2] * (3 * NUM_LEGS)
        for i in legs:
            variances += [velocity_variance / trust[i]] * 3
        variances += [height_variance / trust[i] for i in legs]
        PHt = self._P @ HT
        HP = PHt.T
        S = H @ PHt
        diagonal = S.ravel()[::S.shape[0] + 1]          # a view: S is C-contiguous
        diagonal += variances
        # S.T: the Fortran-ordered view LAPACK factors in place (a C-ordered S is copied)
        _, Kt, info = lapack.dposv(S.T, HP, overwrite_a=1)
        if info != 0:                   # not numerically positive definite: LU on S again
            S = H @ PHt
            S.ravel()[::S.shape[0] + 1] += variances
            _, _, Kt, info = lapack.dgesv(S, HP)
            if info != 0:
                raise np.linalg.LinAlgError('state estimator: singular innovation covariance')
        self._x = [a + b for a, b in zip(x, (np.array(innovation) @ Kt).tolist())]
        P = self._P - PHt @ Kt
        P = P + P.T                     # not += P.T: numpy would copy the overlapping P.T
        P *= 0.5
        self._P = P

    def _stance_legs_passing_the_gate(self, velocities: list, trust: list) -> list:
        """Stance legs (trust > 0) whose no-slip velocity measurement u_i is consistent with
        the prediction: (u_i - v)^T (P_vv + foot_velocity_std^2 / c_i I)^-1 (u_i - v) (the
        squared Mahalanobis distance) <= velocity_gate_chi2, in plain floats (3x3 solves by
        Cramer's rule). A foot that the plan says is down but that still moves (late
        touch-down, early lift-off, slip) is left out. The gate cannot lock the filter out:
        while no leg passes, the velocity covariance grows with the process noise and
        widens it."""
        s = self.settings
        candidates = [i for i, c in enumerate(trust) if c > 0.0]
        if not candidates:
            return []
        vx, vy, vz = self._x[3:6]
        (a, b, c), (d, e, f), (g, h, k) = self._P[_V, _V].tolist()
        variance = s.foot_velocity_std_mps ** 2
        systems, differences = [], []
        for i in candidates:
            n = variance / trust[i]
            systems.append(((a + n, b, c), (d, e + n, f), (g, h, k + n)))
            ux, uy, uz = velocities[i]
            differences.append((ux - vx, uy - vy, uz - vz))
        solutions = so3.solve3_rows(systems, differences)
        return [i for j, (i, (dx, dy, dz)) in enumerate(zip(candidates, differences))
                if dx * solutions[3 * j] + dy * solutions[3 * j + 1] + dz * solutions[3 * j + 2]
                <= s.velocity_gate_chi2]
