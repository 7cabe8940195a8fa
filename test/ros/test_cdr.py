"""The byte path of the hot topics (nodes/cdr.py + conversions *_bytes / *_from_bytes)
against rclpy's own serializer, in both directions, with frame ids of every length (they move
the 8-byte alignment of what follows) and with garbage in the padding (rclpy leaves it)."""
import numpy as np
import pytest

pytest.importorskip('rclpy')
pytestmark = pytest.mark.ros

from geometry_msgs.msg import Pose, PoseArray  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from sensor_msgs.msg import Imu, JointState  # noqa: E402

from srbmpc_ros.core.leg_kinematics import joint_names  # noqa: E402
from srbmpc_ros.core.state_estimator import ImuReading  # noqa: E402
from srbmpc_ros.errors import MessageError  # noqa: E402
from srbmpc_ros.nodes import cdr  # noqa: E402
from srbmpc_ros.nodes import conversions as cv  # noqa: E402

RNG = np.random.default_rng(8)
NAMES = joint_names()
FRAMES = ['', 'a', 'ab', 'abc', 'odom', 'odom_', 'base_link', 'a_much_longer_frame_id']


@pytest.mark.parametrize('frame', FRAMES)
def test_joint_state_bytes_are_what_rclpy_reads_and_writes(frame):
    q, qd, tau = RNG.normal(size=(3, 12))
    codec = cv.JointCodec(NAMES)
    typed = deserialize_message(codec.state_bytes(123_456_789_012, q, qd, tau, frame),
                                JointState)
    assert typed.header.frame_id == frame and list(typed.name) == NAMES
    assert typed.header.stamp.sec == 123 and typed.header.stamp.nanosec == 456_789_012
    np.testing.assert_array_equal(typed.position, q)
    np.testing.assert_array_equal(typed.effort, tau)
    # rclpy's bytes (another order, padding not zeroed) decode to the same arrays
    msg = JointState()
    msg.header.frame_id = frame
    msg.name = list(reversed(NAMES))
    msg.position, msg.velocity, msg.effort = q[::-1].tolist(), qd[::-1].tolist(), []
    back = codec.state_from_bytes(serialize_message(msg))
    np.testing.assert_array_equal(back.q_rad, q)
    np.testing.assert_array_equal(back.qd_radps, qd)
    np.testing.assert_array_equal(back.tau_nm, np.zeros(12))


@pytest.mark.parametrize('frame', FRAMES)
def test_imu_and_odometry_bytes_match_rclpy(frame):
    quat = RNG.normal(size=4)
    quat /= np.linalg.norm(quat)
    reading = ImuReading(0.0, quat, RNG.normal(size=3), RNG.normal(size=3))
    imu = deserialize_message(cv.imu_bytes(5, reading, frame), Imu)
    assert imu.header.frame_id == frame and imu.orientation.z == quat[2]
    assert imu.linear_acceleration.y == reading.specific_force_body_mps2[1]
    msg = Imu()
    msg.header.frame_id = frame
    msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w = quat
    msg.angular_velocity.z = 0.5
    back = cv.imu_from_bytes(serialize_message(msg))
    np.testing.assert_allclose(back.quat_xyzw, quat)
    assert back.w_body_radps[2] == 0.5

    p, v, w = RNG.normal(size=(3, 3))
    odom = deserialize_message(cv.odometry_bytes(9, p, quat, v, w, [0.1] * 3, [0.2] * 3,
                                                 frame_id=frame, child_frame_id=frame + 'x'),
                               Odometry)
    assert odom.child_frame_id == frame + 'x' and odom.pose.pose.position.z == p[2]
    assert odom.twist.covariance[7] == pytest.approx(0.04)
    state = cv.odometry_from_bytes(serialize_message(odom))
    np.testing.assert_allclose(state.v_world, v, atol=1e-12)
    np.testing.assert_allclose(state.w_body, w)


def test_footholds_bytes_match_rclpy():
    points = RNG.normal(size=(4, 3))
    typed = deserialize_message(cv.footholds_bytes(3, points), PoseArray)
    assert [p.position.y for p in typed.poses] == points[:, 1].tolist()
    msg = PoseArray()
    msg.header.frame_id = 'odom'
    for point in points:
        pose = Pose()
        pose.position.x, pose.position.y, pose.position.z = point
        msg.poses.append(pose)
    t, back = cv.footholds_from_bytes(serialize_message(msg))
    np.testing.assert_array_equal(back, points)


def test_foot_forces_and_stamp_peek():
    forces = RNG.normal(size=(4, 3))
    data = cv.foot_forces_bytes(77_000_001, forces)
    assert cv.stamp_of(data) == 77_000_001
    t, back = cv.foot_forces_from_bytes(data)
    assert t == 77_000_001
    np.testing.assert_array_equal(back, forces)


def test_malformed_bytes_are_refused_with_a_reason():
    good = cv.JointCodec(NAMES).state_bytes(1, *RNG.normal(size=(3, 12)))
    with pytest.raises(MessageError, match='truncated'):
        cv.JointCodec(NAMES).state_from_bytes(good[:-9])
    with pytest.raises(MessageError, match='little-endian'):
        cv.JointCodec(NAMES).state_from_bytes(b'\x00\x00\x00\x00' + good[4:])
    with pytest.raises(MessageError, match='little-endian'):
        cdr.stamp_of(b'\x00')
    level = bytearray(cv.imu_bytes(1, ImuReading(0.0, np.array([0, 0, 0, 1.0]), np.zeros(3),
                                               np.zeros(3))))
    zero = bytes(level).replace(np.float64(1.0).tobytes(), np.float64(0.0).tobytes(), 1)
    with pytest.raises(MessageError, match='unit quaternion'):
        cv.imu_from_bytes(zero)
    with pytest.raises(MessageError, match='refusing to publish'):
        cv.JointCodec(NAMES).state_bytes(1, np.full(12, np.nan), np.zeros(12), np.zeros(12))


def test_a_message_is_decoded_once_per_process_and_shared_read_only():
    """Every subscriber in one process gets its own copy of a message's bytes: the second
    decode of equal bytes is the first one's value, whose arrays nobody can write into; a
    malformed message is refused on every decode."""
    odometry = cv.odometry_bytes(5, [1.0, 2.0, 3.0], [0.0, 0.0, 0.0, 1.0], [0.1, 0.0, 0.0],
                                 np.zeros(3))
    first, second = cv.odometry_from_bytes(odometry), cv.odometry_from_bytes(bytes(odometry))
    assert second is first
    np.testing.assert_allclose(first.p_world, [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match='read-only'):
        first.p_world[0] = 0.0
    joints = cv.JointCodec(NAMES).state_bytes(7, *RNG.normal(size=(3, 12)))
    state = cv.JointCodec(NAMES).state_from_bytes(joints)
    assert cv.JointCodec(NAMES).state_from_bytes(bytes(joints)) is state
    assert not state.q_rad.flags.writeable
    for _ in range(2):
        with pytest.raises(MessageError, match='truncated'):
            cv.JointCodec(NAMES).state_from_bytes(joints[:-9])
    # more distinct messages than the store keeps: each still decodes to its own values
    stamps = [cv.odometry_from_bytes(cv.odometry_bytes(t, [t, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0],
                                                       np.zeros(3), np.zeros(3))).t_ns
              for t in range(20)]
    assert stamps == list(range(20))
