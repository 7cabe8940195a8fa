"""The state estimator node on a robot's terms (issue 8 acceptance): mode realtime on wall
time, IMU and joint states at 500 Hz on independent stamps (the IMU a quarter period after
the encoders, or on the same stamps; jitter; 1 % of each stream dropped; the IMU on
best-effort sensor-data QoS as drivers publish it), delivered in arrival order, no contact
plan (all feet count as stance). Every joint-state sample after the first IMU sample gets an
estimate stamped with it, every IMU sample is used; the buffers stay bounded; nothing
non-finite is published."""
import math

import numpy as np
import pytest

pytest.importorskip('rclpy')
pytestmark = pytest.mark.ros

from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import qos_profile_sensor_data  # noqa: E402
from sensor_msgs.msg import Imu, JointState  # noqa: E402

from srbmpc_ros.core.leg_kinematics import joint_names, nominal_joint_angles  # noqa: E402
from srbmpc_ros.core.robot import load_robot  # noqa: E402
from srbmpc_ros.nodes import conversions as cv  # noqa: E402
from srbmpc_ros.nodes.state_estimator_node import StateEstimatorNode  # noqa: E402

from ros_harness import Harness  # noqa: E402

PERIOD_NS = 2_000_000                   # 500 Hz, both streams
JITTER_NS = 50_000
JOINT_LATENCY_NS = 200_000
IMU_LATENCY_NS = 500_000
DROP_RATE = 0.01
SAMPLES = 300                           # 0.6 s of stamps
GRAVITY_MPS2 = 9.81
BUFFER_BOUND = 8                        # IMU samples held at any time


def _imu_msg(t_ns, rng):
    msg = Imu()
    msg.header.stamp = cv.to_stamp(t_ns)
    msg.header.frame_id = 'imu_link'
    msg.orientation.w = 1.0
    a = np.array([0.0, 0.0, GRAVITY_MPS2]) + rng.normal(0.0, 0.02, 3)
    msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z = a
    w = rng.normal(0.0, 0.002, 3)
    msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = w
    return msg


def _arrivals(imu_offset_ns, rng):
    """[(arrival ns, 'joints' | 'imu', stamp ns)] of the two streams, dropped samples left
    out, sorted by arrival."""
    events = []
    for k in range(SAMPLES):
        base = k * PERIOD_NS
        for kind, offset, latency in (('joints', 0, JOINT_LATENCY_NS),
                                      ('imu', imu_offset_ns, IMU_LATENCY_NS)):
            if k and rng.uniform() < DROP_RATE:
                continue
            stamp = base + offset + (int(rng.integers(-JITTER_NS, JITTER_NS)) if k else 0)
            events.append((stamp + latency + int(rng.integers(0, JITTER_NS)), kind, stamp))
    return sorted(events)


@pytest.mark.parametrize('imu_offset_ns', [PERIOD_NS // 4, 0])
def test_realtime_estimator_answers_every_joint_state_with_bounded_buffers(imu_offset_ns):
    harness = Harness()
    try:
        est = harness.add(StateEstimatorNode(context=harness.context, parameter_overrides=[
            Parameter('mode', Parameter.Type.STRING, 'realtime'),
            Parameter('use_sim_time', Parameter.Type.BOOL, False)]))
        harness.record(Odometry, 'state_estimate')
        joints = harness.publisher(JointState, 'joint_states')
        imu = harness.probe.create_publisher(Imu, 'imu/data', qos_profile_sensor_data)
        harness.publishers['imu/data'] = imu
        assert harness.wait_matched()
        rng = np.random.default_rng(11)
        q = nominal_joint_angles(load_robot('panther'))
        names = joint_names()
        sent, first_imu, largest = [], None, 0
        for _, kind, stamp in _arrivals(imu_offset_ns, rng):
            key = f'received.{"imu/data" if kind == "imu" else "joint_states"}'
            before = est.rates.counts.get(key, 0)
            if kind == 'imu':
                imu.publish(_imu_msg(stamp, rng))
                first_imu = stamp if first_imu is None else first_imu
            else:
                joints.publish(cv.joint_state_msg(stamp, names, q, np.zeros(12),
                                                  np.zeros(12)))
                if first_imu is not None:
                    sent.append(stamp)
            # one sample at a time, as a driver's stream arrives (nothing lost in transport)
            assert harness.spin_until(lambda: est.rates.counts.get(key, 0) > before)
            largest = max(largest, est.fusion.buffered_imu)
        assert harness.spin_until(
            lambda: len(harness.received['state_estimate']) >= len(sent) - 1)
        harness.spin_until(lambda: False, 0.1)
        stamps = {cv.stamp_ns(m.header.stamp): m for m in harness.received['state_estimate']}
        # the newest sample may still wait for an IMU sample after it
        missing = [s for s in sent[:-1] if s not in stamps]
        print(est.fusion.counters, 'largest IMU buffer', largest)
        assert not missing, (len(missing), len(sent), est.fusion.counters)
        assert largest <= BUFFER_BOUND
        # every IMU sample was used: none dropped as late (each arrived before the next
        # joint state; estimating a joint state before its IMU sample made them all late)
        assert est.fusion.counters['late_imu'] == 0, est.fusion.counters
        for m in stamps.values():
            v = m.twist.twist.linear
            p = m.pose.pose.position
            assert all(math.isfinite(x) for x in (v.x, v.y, v.z, p.x, p.y, p.z))
        final = stamps[max(stamps)].twist.twist.linear
        assert np.linalg.norm([final.x, final.y, final.z]) < 0.05     # standing still
        assert est.counters.get('no_plan', 0) > 0                     # all feet down
    finally:
        harness.close()
