"""State estimator on synthetic, noisy sensor data of a trotting body (no simulator)."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from srbmpc_ros.core.leg_kinematics import LegKinematics, nominal_joint_angles
from srbmpc_ros.core.robot import load_robot
from srbmpc_ros.core.so3 import exp, log
from srbmpc_ros.core.state_estimator import ImuReading, StateEstimator, stance_trust
from srbmpc_ros.core.swing import SwingTrajectory
from srbmpc_ros.errors import MessageError

DT_S = 0.001
GRAVITY = np.array([0.0, 0.0, -9.81])
# Sensor noise (1 sigma): the sim's default IMU, encoder levels of a QDD drive.
ORIENTATION_NOISE_RAD = np.deg2rad(0.5)
GYRO_NOISE_RADPS = 0.01
ACCEL_NOISE_MPS2 = 0.05
ENCODER_NOISE_RAD = 2e-4
ENCODER_VELOCITY_NOISE_RADPS = 0.05
# Thresholds (the acceptance figures for the closed loop, tighter on clean data).
VELOCITY_RMS_TOL_MPS = 0.05
DRIFT_FRACTION = 0.05
HEIGHT_TOL_M = 0.01


class SyntheticTrot:
    """A body moving forward at speed_mps with bobbing, swaying, rolling and a yaw rate,
    diagonal leg pairs alternating stance (period_s, duty 0.5), stance feet fixed."""

    def __init__(self, robot, speed_mps=0.3, yaw_rate_radps=0.1, period_s=0.4):
        self.robot, self.speed, self.yaw_rate, self.period = robot, speed_mps, yaw_rate_radps, \
            period_s
        self.height = robot.nominal_height_m
        self.radius = robot.description['foot_radius_m']

    def p(self, t):
        return np.array([self.speed * t, 0.01 * np.sin(2 * np.pi * t),
                         self.height + 0.005 * np.sin(4 * np.pi * t)])

    def a(self, t):
        return np.array([0.0, -0.01 * (2 * np.pi) ** 2 * np.sin(2 * np.pi * t),
                         -0.005 * (4 * np.pi) ** 2 * np.sin(4 * np.pi * t)])

    def R(self, t):
        tilt = exp(np.array([0.03 * np.sin(3 * t), 0.02 * np.sin(2 * t + 1.0), 0.0]))
        return exp(np.array([0.0, 0.0, self.yaw_rate * t])) @ tilt

    def w_body(self, t):
        h = 1e-5
        return log(self.R(t - h).T @ self.R(t + h)) / (2 * h)

    def foothold(self, leg, t_mid):
        """World foothold of a stance centred at t_mid: the nominal foot under the body."""
        yaw = exp(np.array([0.0, 0.0, self.yaw_rate * t_mid]))
        foot = self.p(t_mid) + yaw @ self.robot.nominal_feet_body[leg]
        foot[2] = self.radius
        return foot

    def stance(self, leg, t):
        """(in stance, start of the current half period)."""
        half = self.period / 2
        k = np.floor(t / half)
        pair = 0 if leg in (0, 3) else 1
        return (int(k) % 2 == pair), k * half

    def swing_target(self, leg, t):
        """Foothold the swing in progress at t lands on."""
        start = self.stance(leg, t)[1]
        return self.foothold(leg, start + 3 * self.period / 4)


def sensor_stream(robot, trot, seconds, rng, late_touch_down=0.0):
    """Noisy encoder samples of `trot` every DT_S: yields (t, q, qd, contact, v_true). Stance
    feet roll without slip on their spheres (as in the sim); late_touch_down: fraction of a
    swing at its end the contact input already claims stance for (a planned stance foot
    that still moves). The IMU is analytic: imu_sample(trot, t, rng)."""
    kinematics = LegKinematics.from_robot(robot)
    radius = robot.description['foot_radius_m']
    half = trot.period / 2
    feet = np.zeros((4, 3))
    lift_off = np.zeros((4, 3))
    rolling = np.zeros((4, 3))
    was_stance = [None] * 4
    q_previous = None
    for k in range(int(round(seconds / DT_S)) + 1):
        t = k * DT_S
        R, p = trot.R(t), trot.p(t)
        contact = np.zeros(4)
        for i in range(4):
            in_stance, start = trot.stance(i, t)
            if in_stance:
                feet[i] = trot.foothold(i, start + half / 2) if not was_stance[i] else \
                    feet[i] + DT_S * rolling[i]
                contact[i] = 1.0
            else:
                if was_stance[i] is None:
                    lift_off[i] = trot.foothold(i, start - half / 2)
                elif was_stance[i]:
                    lift_off[i] = feet[i]
                phase = (t - start) / half
                swing = SwingTrajectory(lift_off[i], trot.swing_target(i, t), 0.04, half)
                feet[i] = swing.sample(phase).p_world
                contact[i] = 1.0 if phase > 1.0 - late_touch_down else 0.0
            was_stance[i] = in_stance
        q = kinematics.inverse_all((feet - p) @ R)
        qd = np.zeros(12) if q_previous is None else (q - q_previous) / DT_S
        q_previous = q
        w_body = trot.w_body(t)
        for i in range(4):
            w_shank = R @ (w_body + kinematics.shank_angular_velocity(i, q[3 * i:3 * i + 3],
                                                                      qd[3 * i:3 * i + 3]))
            rolling[i] = np.cross(w_shank, [0.0, 0.0, radius])
        v_true = (trot.p(t + 1e-6) - trot.p(t - 1e-6)) / 2e-6
        yield (t, q + rng.normal(0.0, ENCODER_NOISE_RAD, 12),
               qd + rng.normal(0.0, ENCODER_VELOCITY_NOISE_RADPS, 12), contact, v_true)


def imu_sample(trot, t, rng):
    """The AHRS-type IMU at time t (any t: the motion is analytic), with noise."""
    R = trot.R(t)
    R_measured = R @ exp(rng.normal(0.0, ORIENTATION_NOISE_RAD, 3))
    return ImuReading(t, Rotation.from_matrix(R_measured).as_quat(),
                      trot.w_body(t) + rng.normal(0.0, GYRO_NOISE_RADPS, 3),
                      R.T @ (trot.a(t) - GRAVITY) + rng.normal(0.0, ACCEL_NOISE_MPS2, 3))


def run(robot, trot, seconds, estimator, rng, p0_offset=None, v0=None, late_touch_down=0.0):
    """Feed the estimator noisy sensor data of `trot` at 1 kHz; returns the velocity errors
    (n, 3) and the estimates."""
    offset = np.zeros(3) if p0_offset is None else p0_offset
    estimator.reset(0.0, p_world=trot.p(0.0) + offset, v_world=v0)
    errors_v, estimates = [], []
    for t, q, qd, contact, v_true in sensor_stream(robot, trot, seconds, rng, late_touch_down):
        estimate = estimator.update(t, imu_sample(trot, t, rng), q, qd, contact)
        errors_v.append(estimate.v_world - v_true)
        estimates.append(estimate)
    return np.array(errors_v), estimates


@pytest.fixture(scope='module')
def robot():
    return load_robot('panther')


def test_trot_velocity_and_position_track_the_truth(robot):
    trot = SyntheticTrot(robot)
    estimator = StateEstimator.from_robot(robot)
    seconds = 3.0
    errors_v, estimates = run(robot, trot, seconds, estimator, np.random.default_rng(0))
    rms = np.sqrt(np.mean(np.sum(errors_v[200:] ** 2, axis=1)))
    assert rms < VELOCITY_RMS_TOL_MPS, f'velocity RMS error {rms:.4f} m/s'
    final = estimates[-1]
    travelled = trot.speed * seconds
    drift = np.linalg.norm(final.p_world[:2] - trot.p(seconds)[:2])
    assert drift < DRIFT_FRACTION * travelled, f'drift {drift:.4f} m over {travelled} m'
    assert abs(final.p_world[2] - trot.p(seconds)[2]) < HEIGHT_TOL_M
    assert np.isfinite(final.position_std_m).all() and (final.velocity_std_mps < 0.1).all()


def test_converges_from_a_wrong_initial_velocity_and_height(robot):
    trot = SyntheticTrot(robot)
    estimator = StateEstimator.from_robot(robot)
    errors_v, estimates = run(robot, trot, 1.0, estimator, np.random.default_rng(1),
                              p0_offset=np.array([0.0, 0.0, 0.03]), v0=np.array([-0.3, 0.2, 0.1]))
    assert np.linalg.norm(errors_v[0]) > 0.3
    late = errors_v[500:]
    assert np.sqrt(np.mean(np.sum(late ** 2, axis=1))) < VELOCITY_RMS_TOL_MPS
    assert abs(estimates[-1].p_world[2] - trot.p(1.0)[2]) < HEIGHT_TOL_M


def test_a_late_touch_down_does_not_corrupt_the_velocity(robot):
    """The plan says stance for the last 15 % of each swing, while the foot still moves."""
    trot = SyntheticTrot(robot)
    estimator = StateEstimator.from_robot(robot)
    errors_v, _ = run(robot, trot, 2.0, estimator, np.random.default_rng(4),
                      late_touch_down=0.15)
    rms = np.sqrt(np.mean(np.sum(errors_v[200:] ** 2, axis=1)))
    assert rms < VELOCITY_RMS_TOL_MPS, f'velocity RMS error {rms:.4f} m/s'


def test_standing_still_drifts_less_than_a_centimetre(robot):
    trot = SyntheticTrot(robot, speed_mps=0.0, yaw_rate_radps=0.0, period_s=1e9)
    trot.p = lambda t: np.array([0.0, 0.0, trot.height])
    trot.a = lambda t: np.zeros(3)
    trot.R = lambda t: np.eye(3)
    trot.stance = lambda leg, t: (True, 0.0)
    estimator = StateEstimator.from_robot(robot)
    _, estimates = run(robot, trot, 2.0, estimator, np.random.default_rng(2))
    assert np.linalg.norm(estimates[-1].p_world - trot.p(2.0)) < 0.01


def test_initial_height_comes_from_the_stance_feet(robot):
    estimator = StateEstimator.from_robot(robot)
    q = nominal_joint_angles(robot)
    imu = ImuReading(0.0, np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(3), -GRAVITY)
    estimate = estimator.update(0.0, imu, q, np.zeros(12), np.ones(4))
    assert estimate.p_world == pytest.approx([0.0, 0.0, robot.nominal_height_m], abs=1e-3)


def test_stance_trust_ramps_at_touch_down_and_lift_off():
    assert stance_trust(0.0) == 0.0 and stance_trust(1.0) == 0.0
    assert stance_trust(0.1) == pytest.approx(0.5)
    assert stance_trust(0.5) == 1.0
    assert stance_trust(0.95) == pytest.approx(0.25)
    assert stance_trust(-0.1) == 0.0 and stance_trust(1.2) == 0.0


@pytest.mark.parametrize('field', ['q', 'contact', 'time'])
def test_bad_input_raises_message_error(robot, field):
    estimator = StateEstimator.from_robot(robot)
    q = nominal_joint_angles(robot)
    imu = ImuReading(1.0, np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(3), -GRAVITY)
    estimator.update(1.0, imu, q, np.zeros(12), np.ones(4))
    with pytest.raises(MessageError):
        if field == 'q':
            estimator.update(1.001, imu, np.full(12, np.nan), np.zeros(12), np.ones(4))
        elif field == 'contact':
            estimator.update(1.001, imu, q, np.zeros(12), np.ones(3))
        else:
            estimator.update(0.5, imu, q, np.zeros(12), np.ones(4))


def test_live_noise_settings_change_the_filter_and_keep_its_state(robot):
    """set_settings (the estimator node's live noise parameters): less trust in the leg
    kinematics gives a wider velocity estimate; the running filter keeps its state."""
    from dataclasses import replace
    trot = SyntheticTrot(robot)
    default = StateEstimator.from_robot(robot)
    _, base = run(robot, trot, 0.5, default, np.random.default_rng(7))
    distrust = StateEstimator.from_robot(robot)
    distrust.set_settings(replace(distrust.settings, foot_velocity_std_mps=0.5))
    _, wide = run(robot, trot, 0.5, distrust, np.random.default_rng(7))
    assert (wide[-1].velocity_std_mps > 2.0 * base[-1].velocity_std_mps).all()
    t_s = default.t_s
    default.set_settings(replace(default.settings, process_accel_density=5.0))
    assert default.initialised and default.t_s == t_s
    assert default.settings.process_accel_density == 5.0
