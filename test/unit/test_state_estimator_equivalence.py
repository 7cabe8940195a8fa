"""core.state_estimator: the plain-float / cached-H filter computes what the pre-rewrite
numpy implementation (kept below as the reference) computed: state, covariance and every
StateEstimate field, over random sequences covering each branch."""
from dataclasses import replace

import numpy as np

from srbmpc_ros.core import so3
from srbmpc_ros.core.leg_kinematics import NUM_JOINTS, nominal_joint_angles
from srbmpc_ros.core.legs import NUM_LEGS
from srbmpc_ros.core.robot import load_robot
from srbmpc_ros.core.state_estimator import (_H_HEIGHT, _H_RELATIVE, _H_VELOCITY, _P, _V,
                                             STATE_DIM, ImuReading, StateEstimate,
                                             StateEstimator, _foot)
from srbmpc_ros.errors import MessageError

ROBOT = load_robot('panther')
Q0 = nominal_joint_angles(ROBOT)
P0 = np.array([0.0, 0.0, ROBOT.nominal_height_m])
GRAVITY = np.array([0.0, 0.0, -9.81])
# rewrite vs reference: relative, and absolute times the largest value of the quantity
EQUAL_TOL = 1e-9
SEQUENCES = 150             # 1200 calls
CALLS_PER_SEQUENCE = 8
_DIAG3 = np.arange(3)


def _reference_trust(contact) -> np.ndarray:
    values = np.asarray(contact, dtype=float)
    if values.shape == (NUM_LEGS,):
        trust = np.clip(values, 0.0, 1.0)
        if np.isfinite(trust).all():
            return trust
    raise MessageError(f'state estimator: contact must be finite with shape ({NUM_LEGS},),'
                       f' got {np.asarray(contact).tolist()}')


class _PreRewriteEstimator(StateEstimator):
    """PRE-REWRITE REFERENCE: StateEstimator's filter as it was before the plain-float /
    cached-H rewrite (numpy on the (4, 3) leg arrays, dense H products, np.linalg.solve,
    block covariance predict; main b57bbf7), kept verbatim but for comments to check that
    the rewrite computes the same. Not used by the package. `gates` records (candidates,
    passing) of each correction for the coverage counts."""

    def reset(self, t_s, p_world=None, v_world=None):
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
        self._H = {}
        self._position_variances = np.full(3 * NUM_LEGS, s.foot_position_std_m ** 2)
        self._process_noise = np.concatenate([
            np.full(3, s.process_position_density ** 2),
            np.full(3, s.process_accel_density ** 2), np.zeros(3 * NUM_LEGS)])
        self.gates = []

    def set_settings(self, settings):
        self.settings = settings
        self._position_variances = np.full(3 * NUM_LEGS, settings.foot_position_std_m ** 2)
        self._process_noise[:3] = settings.process_position_density ** 2
        self._process_noise[3:6] = settings.process_accel_density ** 2

    def _initialise(self, R, feet_body, trust):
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

    def predict(self, t_s, a_world, contact=None):
        dt = float(t_s) - self._t_s
        if dt < 0.0:
            raise MessageError(f'state estimator: time went back from {self._t_s} to {t_s} s')
        trust = self._trust if contact is None else _reference_trust(contact)
        if self._initialised and dt > 0.0:
            self._predict(dt, np.asarray(a_world, dtype=float), trust)
        self._t_s = float(t_s)

    def correct(self, t_s, R_world_body, w_body, joint_q, joint_qd, contact):
        if float(t_s) != self._t_s:
            self.predict(t_s, np.zeros(3) if not self._initialised else self._last_a)
        q = np.asarray(joint_q, dtype=float)
        qd = np.asarray(joint_qd, dtype=float)
        trust = _reference_trust(contact)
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

    def _feet_velocity_body(self, q, qd, w_body, R, relative):
        lever_body = R[2] * self.foot_radius_m
        w_shank = w_body + self.kinematics.shank_angular_velocities(q, qd)
        rolling_body = w_shank @ so3.hat(lever_body)
        self._rolling_world = rolling_body @ R.T
        return relative - rolling_body

    def _predict(self, dt, a_world, trust):
        s = self.settings
        self._last_a = a_world
        x, P = self._x, self._P
        x[_P] += dt * x[_V] + 0.5 * dt ** 2 * a_world
        x[_V] += dt * a_world
        x[6:] += dt * (trust[:, None] * self._rolling_world).reshape(-1)
        P[_P, :] += dt * P[_V, :]
        P[:, _P] += dt * P[:, _V]
        noise = self._process_noise
        stance, swing = s.process_foot_stance_density ** 2, s.process_foot_swing_density ** 2
        noise[6:] = [c * stance + (1.0 - c) * swing for c in trust.tolist() for _ in range(3)]
        P.flat[::STATE_DIM + 1] += dt * noise

    def _correct(self, R, w_body, feet_body, feet_velocity_body, trust):
        s = self.settings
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

    def _stance_legs_passing_the_gate(self, velocities, trust):
        s = self.settings
        candidates = [i for i, c in enumerate(trust.tolist()) if c > 0.0]
        if not candidates:
            self.gates.append(([], []))
            return np.zeros(0, dtype=int)
        d = velocities[candidates] - self._x[_V]
        P_vv = self._P[_V, _V]
        S = np.repeat(P_vv[None], len(candidates), axis=0)
        S[:, _DIAG3, _DIAG3] += (s.foot_velocity_std_mps ** 2 / trust[candidates])[:, None]
        distance = np.einsum('ki,ki->k', d, so3.solve3(S, d))
        legs = np.array(candidates)[distance <= s.velocity_gate_chi2]
        self.gates.append((candidates, legs.tolist()))
        return legs


def _close(name, got, want, context):
    got, want = np.asarray(got, dtype=float), np.asarray(want, dtype=float)
    assert got.shape == want.shape, (name, got.shape, want.shape, context)
    scale = float(np.max(np.abs(want))) if want.size else 0.0
    np.testing.assert_allclose(got, want, rtol=EQUAL_TOL, atol=EQUAL_TOL * scale,
                               err_msg=f'{name} {context}')


def _contact(rng):
    """Stance (1), swing (0), ramps in (0, 1), out-of-range values (clipped) and bools."""
    kind = rng.integers(6)
    if kind == 0:
        return np.zeros(4)
    if kind == 1:
        return np.ones(4)
    if kind == 2:
        return rng.integers(0, 2, 4).astype(bool)
    values = rng.choice([0.0, 1.0, rng.uniform(0.01, 1.0), rng.uniform(), -0.2, 1.3], size=4)
    return values


def _inputs(rng, trot_phase: float):
    """IMU and joints near the panther's stand: tilted, turning, legs moving; some joint
    velocities far beyond a stance foot's (those legs fail the gate)."""
    R = so3.exp(rng.normal(0.0, 0.15, 3) + [0.0, 0.0, trot_phase])
    quat = so3.quat_from_matrix(R) * rng.uniform(0.9, 1.1)     # the AHRS's, not unit
    w = rng.normal(0.0, 0.1, 3)
    f = R.T @ (rng.normal(0.0, 1.0, 3) - GRAVITY)
    q = Q0 + rng.normal(0.0, 0.1, 12)
    qd = rng.normal(0.0, 0.05, 12) * np.repeat(rng.choice([1.0, 1.0, 1.0, 1.0, 60.0], 4), 3)
    return quat, w, f, q, qd


def test_filter_equals_the_pre_rewrite_reference_on_random_sequences():
    """Both filters on the same inputs: update(), and 1-3 predict() then correct() (correct
    at its own time predicts with the held acceleration; predict without contact uses the
    last trust); reset with and without an initial position and velocity; time steps of 0;
    settings with a tight gate (legs fail it), a foot radius of 0 and a raised ground. State,
    covariance and the estimate agree to EQUAL_TOL at every call, and the branches occurred."""
    rng = np.random.default_rng(23)
    base = StateEstimator.from_robot(ROBOT)
    counts = dict(no_candidate=0, all_four_pass=0, some_fail=0, ramp=0, zero_dt=0,
                  init_given_p=0, init_from_feet=0, split_predict=0, three_predicts=0,
                  empty_gate_result=0)
    for sequence in range(SEQUENCES):
        settings = base.settings
        if sequence % 3 == 1:
            settings = replace(settings, velocity_gate_chi2=float(rng.uniform(0.5, 4.0)))
        if sequence % 4 == 2:
            settings = replace(settings, ground_height_m=0.05, foot_height_std_m=0.02)
        radius = 0.0 if sequence % 5 == 3 else base.foot_radius_m
        new = StateEstimator(base.kinematics, settings, radius)
        reference = _PreRewriteEstimator(base.kinematics, settings, radius)
        t = float(rng.uniform(0.0, 5.0))
        given_p = sequence % 2 == 0
        p0 = P0 + rng.normal(0.0, 0.02, 3) if given_p else None
        v0 = rng.normal(0.0, 0.3, 3) if sequence % 4 == 0 else None
        for estimator in (new, reference):
            estimator.reset(t, p_world=p0, v_world=v0)
        counts['init_given_p' if given_p else 'init_from_feet'] += 1
        for call in range(CALLS_PER_SEQUENCE):
            dt = float(rng.choice([0.0, 0.001, 0.002, rng.uniform(0.0, 0.01)]))
            counts['zero_dt'] += dt == 0.0
            t += dt
            quat, w, f, q, qd = _inputs(rng, 0.1 * call)
            contact = _contact(rng)
            clipped = np.clip(np.asarray(contact, dtype=float), 0.0, 1.0)
            counts['ramp'] += bool(np.any((clipped > 0.0) & (clipped < 1.0)))
            imu = ImuReading(t, quat, w, f)
            split = call % 3 == 2
            if split:           # 1-3 predicts (as for IMU samples between two joint
                counts['split_predict'] += 1        # states), then correct, maybe later
                predicts = int(rng.integers(1, 4))  # (with the held acceleration)
                counts['three_predicts'] += predicts == 3
                for k in range(predicts):
                    a_world = imu.R_world_body @ f + GRAVITY + rng.normal(0.0, 1.0, 3)
                    t_k = t + 0.0005 * k
                    trust = None if call == 5 else _contact(rng) if k else contact
                    for estimator in (new, reference):
                        estimator.predict(t_k, a_world, trust)
                t_correct = t_k + float(rng.choice([0.0, 0.0005]))
                got, want = (e.correct(t_correct, imu.R_world_body, w, q, qd, contact)
                             for e in (new, reference))
                t = t_correct
            else:
                got, want = (e.update(t, imu, q, qd, contact) for e in (new, reference))
            context = f'sequence {sequence} call {call}'
            for name in ('p_world', 'v_world', 'R_world_body', 'quat_xyzw', 'w_body',
                         'feet_world', 'position_std_m', 'velocity_std_mps'):
                _close(name, getattr(got, name), getattr(want, name), context)
            assert got.t_s == want.t_s
            _close('x', new._x, reference._x, context)
            _close('P', new._P, reference._P, context)
            candidates, passing = reference.gates[-1]
            counts['no_candidate'] += not candidates
            counts['all_four_pass'] += len(passing) == 4
            counts['some_fail'] += len(passing) < len(candidates)
            counts['empty_gate_result'] += bool(candidates) and not passing
    # every branch the test claims to cover occurred
    assert all(n >= 20 for n in counts.values()), counts


def test_bad_input_raises_the_same_message_error_as_the_reference():
    """Non-finite or misshaped joints and contact: the same MessageError text."""
    base = StateEstimator.from_robot(ROBOT)
    imu = ImuReading(1.0, np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(3), -GRAVITY)
    bad_q = Q0.copy()
    bad_q[4] = np.nan
    cases = [(bad_q, np.zeros(12), np.ones(4)), (Q0, np.full(11, 0.1), np.ones(4)),
             (Q0, np.zeros(12), np.array([1.0, np.nan, 1.0, 1.0])),
             (Q0, np.zeros(12), np.ones(3))]
    for q, qd, contact in cases:
        messages = []
        for estimator in (StateEstimator(base.kinematics, base.settings, 0.015),
                          _PreRewriteEstimator(base.kinematics, base.settings, 0.015)):
            try:
                estimator.update(1.0, imu, q, qd, contact)
            except MessageError as error:
                messages.append(str(error))
        assert len(messages) == 2 and messages[0] == messages[1], messages



def test_a_covariance_that_is_not_positive_definite_takes_the_lu_path_as_the_reference(
        monkeypatch):
    """An indefinite innovation covariance (negative velocity variances: only rounding or a
    caller's bad state gives them) fails the Cholesky solve; the LU fallback gives what the
    reference's np.linalg.solve gives."""
    from srbmpc_ros.core import state_estimator
    lu_calls = []
    dgesv = state_estimator.lapack.dgesv
    monkeypatch.setattr(state_estimator.lapack, 'dgesv',
                        lambda *args, **kw: lu_calls.append(1) or dgesv(*args, **kw))
    base = StateEstimator.from_robot(ROBOT)
    imu = ImuReading(1.0, np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(3), -GRAVITY)
    new, reference = (cls(base.kinematics, base.settings, 0.015)
                      for cls in (StateEstimator, _PreRewriteEstimator))
    for estimator in (new, reference):
        estimator.update(1.0, imu, Q0, np.zeros(12), np.ones(4))
        estimator._P[_V, _V] = -np.eye(3)
    got, want = (e.correct(1.0, np.eye(3), np.zeros(3), Q0, np.full(12, 0.01), np.ones(4))
                 for e in (new, reference))
    assert reference.gates[-1][1] == [0, 1, 2, 3]        # every leg in: S is indefinite
    assert lu_calls
    _close('v_world', got.v_world, want.v_world, 'lu')
    _close('P', new._P, reference._P, 'lu')


def test_the_fusion_geodesic_equals_r0_exp_u_log_r0t_r1():
    """so3.geodesic (the attitude between two IMU samples, a slerp in plain
    floats) against so3's R0 exp(u log(R0^T R1)): to 1e-12 up to 3 rad between the samples
    (to 1e-9 at 3.14, where the reference's log loses digits), both quaternion signs, any
    norm, small angles through the series."""
    from srbmpc_ros.core.so3 import geodesic
    rng = np.random.default_rng(3)
    for angle, tol in ((0.0, 1e-12), (1e-9, 1e-12), (1e-5, 1e-12), (0.99e-4, 1e-12),
                       (1.01e-4, 1e-12), (0.01, 1e-12), (1.0, 1e-12), (3.0, 1e-12),
                       (3.14, 1e-9)):
        for _ in range(50):
            q0 = rng.normal(size=4)
            R0 = so3.matrix_from_quat(q0 / np.linalg.norm(q0))
            axis = rng.normal(size=3)
            q1 = so3.quat_from_matrix(R0 @ so3.exp(angle * axis / np.linalg.norm(axis)))
            q1 = q1 * rng.choice([-1.0, 1.0]) * rng.uniform(0.9, 1.1)
            R1 = so3.matrix_from_quat(q1 / np.linalg.norm(q1))
            u = float(rng.choice([0.0, 1.0, rng.uniform()]))
            np.testing.assert_allclose(geodesic(q0, q1, u),
                                       R0 @ so3.exp(u * so3.log(R0.T @ R1)), rtol=0, atol=tol,
                                       err_msg=f'angle {angle} u {u}')
