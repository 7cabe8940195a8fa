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
_DIAG3 = np.arange(3)


def _contact_trust(contact) -> np.ndarray:
    """(4,) contact clipped to [0, 1] (NaN stays NaN and raises: as np.clip, in plain
    floats, which for 4 values costs a fifth of numpy's)."""
    values = np.asarray(contact, dtype=float)
    if values.shape == (NUM_LEGS,):
        trust = [0.0 if c < 0.0 else 1.0 if c > 1.0 else c for c in values.tolist()]
        if all(map(math.isfinite, trust)):
            return np.array(trust)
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
        self._x = np.zeros(STATE_DIM)
        self._P = np.eye(STATE_DIM)
        self._rolling_world = np.zeros((NUM_LEGS, 3))
        self._trust = np.ones(NUM_LEGS)
        self._last_a = np.zeros(3)
        self._initialised = False
        s = self.settings
        self._H = {}                     # stance legs passing the gate -> measurement rows
        self._position_variances = np.full(3 * NUM_LEGS, s.foot_position_std_m ** 2)
        self._process_noise = np.concatenate([
            np.full(3, s.process_position_density ** 2),
            np.full(3, s.process_accel_density ** 2), np.zeros(3 * NUM_LEGS)])

    def set_settings(self, settings: EstimatorSettings) -> None:
        """Live-tunable noise: takes effect at the next predict/correct; the state and its
        covariance are kept."""
        self.settings = settings
        self._position_variances = np.full(3 * NUM_LEGS, settings.foot_position_std_m ** 2)
        self._process_noise[:3] = settings.process_position_density ** 2
        self._process_noise[3:6] = settings.process_accel_density ** 2

    def _initialise(self, R: np.ndarray, feet_body: np.ndarray, trust: np.ndarray) -> None:
        s = self.settings
        if self._initial_p is not None:
            p = self._initial_p
        else:
            stance = trust > 0.5
            relative = (feet_body @ R.T)[stance if stance.any() else slice(None)]
            height = s.ground_height_m + self.foot_radius_m - relative[:, 2].mean()
            p = np.array([0.0, 0.0, height])
        self._x[_P] = p
        self._x[_V] = self._initial_v
        for i in range(NUM_LEGS):
            self._x[_foot(i)] = p + R @ feet_body[i]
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
            if value.shape != shape or not np.isfinite(value).all():
                raise MessageError(f'state estimator: {name} must be finite with shape {shape},'
                                   f' got {value.tolist()}')
        R = np.asarray(R_world_body, dtype=float)
        w_body = np.asarray(w_body, dtype=float)
        feet_body, J = self.kinematics.kinematics(q)
        if not self._initialised:
            self._initialise(R, feet_body, trust)
        self._trust = trust
        relative_velocity = np.einsum('lij,lj->li', J, qd.reshape(NUM_LEGS, 3))
        self._correct(R, w_body, feet_body, self._feet_velocity_body(q, qd, w_body, R,
                                                                     relative_velocity), trust)
        std = np.sqrt(np.diag(self._P))
        return StateEstimate(
            t_s=self._t_s, p_world=self._x[_P].copy(), v_world=self._x[_V].copy(),
            R_world_body=R, quat_xyzw=so3.quat_from_matrix(R), w_body=w_body.copy(),
            feet_world=self._x[6:].reshape(NUM_LEGS, 3).copy(), position_std_m=std[_P],
            velocity_std_mps=std[_V])

    def _feet_velocity_body(self, q, qd, w_body, R, relative) -> np.ndarray:
        """(4, 3) velocity of each foot-sphere centre relative to the body (body frame)
        minus the velocity it has when rolling without slip on the ground (so a rolling
        stance foot measures v like a fixed one): J qd - R^T (w_shank x r n_world)."""
        lever_body = R[2] * self.foot_radius_m          # R^T (0, 0, r)
        w_shank = w_body + self.kinematics.shank_angular_velocities(q, qd)
        rolling_body = w_shank @ so3.hat(lever_body)    # rows: w_shank_i x lever
        self._rolling_world = rolling_body @ R.T
        return relative - rolling_body

    def _predict(self, dt: float, a_world: np.ndarray, trust: np.ndarray) -> None:
        s = self.settings
        self._last_a = a_world
        x, P = self._x, self._P
        x[_P] += dt * x[_V] + 0.5 * dt ** 2 * a_world
        x[_V] += dt * a_world
        # A stance foot's sphere centre rolls with the shank (last correction's rate).
        x[6:] += dt * (trust[:, None] * self._rolling_world).reshape(-1)
        # P <- A P A^T with A = I + dt E (E maps v into p): two block updates
        P[_P, :] += dt * P[_V, :]
        P[:, _P] += dt * P[:, _V]
        noise = self._process_noise
        stance, swing = s.process_foot_stance_density ** 2, s.process_foot_swing_density ** 2
        noise[6:] = [c * stance + (1.0 - c) * swing for c in trust.tolist() for _ in range(3)]
        P.flat[::STATE_DIM + 1] += dt * noise                  # the diagonal

    def _correct(self, R, w_body, feet_body, feet_velocity_body, trust) -> None:
        s = self.settings
        # v = -R (w x r_i + J_i qd_i) per leg (rows)
        velocities = -(feet_body @ so3.hat(w_body).T + feet_velocity_body) @ R.T
        legs = self._stance_legs_passing_the_gate(velocities, trust)
        key = tuple(legs.tolist())
        H = self._H.get(key)
        if H is None:
            H = self._H[key] = np.vstack([_H_RELATIVE] + [_H_VELOCITY] * len(legs)
                                         + [_H_HEIGHT[legs]])
        values = np.concatenate([(feet_body @ R.T).reshape(-1), velocities[legs].reshape(-1),
                                 np.full(len(legs), s.ground_height_m + self.foot_radius_m)])
        variances = np.concatenate([self._position_variances,
                                    np.repeat(s.foot_velocity_std_mps ** 2 / trust[legs], 3),
                                    s.foot_height_std_m ** 2 / trust[legs]])
        innovation = values - H @ self._x
        PHt = self._P @ H.T
        S = H @ PHt
        S.flat[::S.shape[0] + 1] += variances
        K = np.linalg.solve(S, PHt.T).T
        self._x += K @ innovation
        P = self._P - K @ PHt.T
        self._P = 0.5 * (P + P.T)

    def _stance_legs_passing_the_gate(self, velocities, trust) -> np.ndarray:
        """Stance legs (trust > 0) whose no-slip velocity measurement is consistent with the
        prediction (squared Mahalanobis distance below velocity_gate_chi2): a foot that the
        plan says is down but that still moves (late touch-down, early lift-off, slip) is
        left out. The gate cannot lock the filter out: while no leg passes, the velocity
        covariance grows with the process noise and widens it."""
        s = self.settings
        candidates = [i for i, c in enumerate(trust.tolist()) if c > 0.0]
        if not candidates:
            return np.zeros(0, dtype=int)
        d = velocities[candidates] - self._x[_V]                              # (k, 3)
        P_vv = self._P[_V, _V]
        S = np.repeat(P_vv[None], len(candidates), axis=0)
        S[:, _DIAG3, _DIAG3] += (s.foot_velocity_std_mps ** 2 / trust[candidates])[:, None]
        distance = np.einsum('ki,ki->k', d, so3.solve3(S, d))
        return np.array(candidates)[distance <= s.velocity_gate_chi2]
