"""Asynchronous IMU + encoder fusion (core.sensor_fusion) on the synthetic trot of
test_state_estimator: IMU and joint states at 500 Hz on independent stamps (phase offset,
jitter, latency, 1 % drops), delivered in arrival order."""
import numpy as np
import pytest

from srbmpc_ros.core.robot import load_robot
from srbmpc_ros.core.sensor_fusion import FusionSettings, SensorFusion
from srbmpc_ros.core.state_estimator import StateEstimator

from test_state_estimator import (DRIFT_FRACTION, VELOCITY_RMS_TOL_MPS, SyntheticTrot,
                                  imu_sample, sensor_stream)

PERIOD_S = 0.002
IMU_OFFSET_S = 0.25 * PERIOD_S        # the IMU samples a quarter period after the encoders
JITTER_S = 50e-6
IMU_LATENCY_S = 0.6e-3
JOINT_LATENCY_S = 0.2e-3
DROP_RATE = 0.01


@pytest.fixture(scope='module')
def robot():
    return load_robot('panther')


def _joint_samples(robot, trot, seconds, rng):
    """Encoder samples every PERIOD_S (the 1 kHz stream decimated)."""
    return [sample for k, sample in enumerate(sensor_stream(robot, trot, seconds, rng))
            if k % 2 == 0]


def test_identical_stamps_give_exactly_the_synchronous_estimator(robot):
    trot = SyntheticTrot(robot)
    rng = np.random.default_rng(5)
    synchronous, fused = StateEstimator.from_robot(robot), StateEstimator.from_robot(robot)
    fusion = SensorFusion(fused)
    for t, q, qd, contact, _ in _joint_samples(robot, trot, 0.5, rng):
        imu = imu_sample(trot, t, rng)
        a = synchronous.update(t, imu, q, qd, contact)
        fusion.add_imu(imu)
        b = fusion.add_joints(t, q, qd, contact)
        np.testing.assert_array_equal(a.p_world, b.p_world)
        np.testing.assert_array_equal(a.v_world, b.v_world)
    assert fusion.counters['estimates'] == 251


@pytest.mark.parametrize('imu_offset_s, imu_latency_s', [
    (IMU_OFFSET_S, IMU_LATENCY_S),     # the IMU a quarter period after the encoders
    (0.0, JOINT_LATENCY_S)])           # sampled with them, arriving just before or after
def test_independent_stamps_jitter_latency_and_drops_give_an_estimate_per_joint_state(
        robot, imu_offset_s, imu_latency_s):
    """The realtime intake (offer_joints / offer_imu, the node's path) in arrival order: an
    estimate for every joint-state sample after the first IMU sample, accurate, buffers
    bounded. With the IMU on the encoders' stamps and arriving after them half of the time,
    estimating each joint state on arrival (add_joints) dropped every IMU sample as late."""
    trot = SyntheticTrot(robot)
    rng = np.random.default_rng(6)
    seconds = 4.0
    joints = _joint_samples(robot, trot, seconds, rng)
    events = []                                     # (arrival time, kind, payload)
    for t, q, qd, contact, v_true in joints:
        stamp = t + rng.uniform(-JITTER_S, JITTER_S) if t > 0 else t
        events.append((stamp + JOINT_LATENCY_S, 'joints', (stamp, q, qd, contact, v_true)))
    drops = 0
    for k in range(int(seconds / PERIOD_S) + 1):
        if rng.uniform() < DROP_RATE:
            drops += 1
            continue
        stamp = k * PERIOD_S + imu_offset_s + rng.uniform(-JITTER_S, JITTER_S)
        events.append((max(stamp, 0.0) + imu_latency_s + rng.uniform(0.0, JITTER_S), 'imu',
                       imu_sample(trot, max(stamp, 0.0), rng)))
    events.sort(key=lambda e: e[0])
    fusion = SensorFusion(StateEstimator.from_robot(robot),
                          FusionSettings(imu_period_s=PERIOD_S))
    truth = {}
    estimates, largest_buffer = {}, 0
    first = None
    for _, kind, payload in events:
        if kind == 'imu':
            out = fusion.offer_imu(payload)
            first = payload.t_s if first is None else first
            largest_buffer = max(largest_buffer, fusion.buffered_imu)
        else:
            stamp, q, qd, contact, v_true = payload
            truth[stamp] = (v_true, first is not None)
            out = fusion.offer_joints(stamp, stamp, q, qd, contact)
        estimates.update(out)
    print(fusion.counters, 'drops', drops, 'largest buffer', largest_buffer)
    after_start = [stamp for stamp, (_, started) in truth.items() if started]
    missing = [stamp for stamp in after_start[:-1] if estimates.get(stamp) is None]
    assert not missing, (len(missing), fusion.counters)    # the last one may still wait
    errors = [estimates[s].v_world - truth[s][0] for s in after_start[:-1]]
    rms = float(np.sqrt(np.mean(np.sum(np.array(errors) ** 2, axis=1))))
    assert rms < VELOCITY_RMS_TOL_MPS, rms
    stamp = after_start[-2]
    drift = np.linalg.norm(estimates[stamp].p_world[:2] - trot.p(stamp)[:2])
    assert drift < DRIFT_FRACTION * np.linalg.norm(trot.p(stamp)[:2] - trot.p(0.0)[:2])
    assert largest_buffer <= 4            # bounded: samples are consumed as they are used
    assert fusion.counters['imu_gaps'] >= drops - 2
    assert fusion.counters['late_imu'] <= drops + 2


def test_late_and_duplicate_samples_are_counted_and_dropped(robot):
    trot = SyntheticTrot(robot)
    rng = np.random.default_rng(7)
    fusion = SensorFusion(StateEstimator.from_robot(robot), FusionSettings(buffer=8))
    samples = _joint_samples(robot, trot, 0.02, rng)
    for t, q, qd, contact, _ in samples[:5]:
        fusion.add_imu(imu_sample(trot, t, rng))
        assert fusion.add_joints(t, q, qd, contact) is not None
    t, q, qd, contact, _ = samples[2]
    assert fusion.add_joints(t, q, qd, contact) is None          # out of order
    fusion.add_imu(imu_sample(trot, t, rng))                      # older than the filter
    fusion.add_imu(imu_sample(trot, 0.05, rng))
    fusion.add_imu(imu_sample(trot, 0.05, rng))                   # the same stamp twice
    for k in range(20):                                           # no joint states: bounded
        fusion.add_imu(imu_sample(trot, 0.06 + 0.002 * k, rng))
    c = fusion.counters
    assert (c['late_joint_states'], c['late_imu'], c['duplicate_imu']) == (1, 1, 1)
    assert c['imu_overflow'] > 0 and fusion.buffered_imu == 8
    t, q, qd, contact, _ = samples[-1]
    assert fusion.add_joints(0.2, q, qd, contact) is None       # newest IMU 0.098: too old
    assert fusion.counters['stale_imu'] == 1
