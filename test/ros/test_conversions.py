"""Round trips and validation of the message conversions (no spinning needed)."""
import dataclasses
import math

import numpy as np
import pytest

pytest.importorskip('rclpy')
pytestmark = pytest.mark.ros

from srbmpc_ros.core.gait import load_gait  # noqa: E402
from srbmpc_ros.core.leg_kinematics import joint_names  # noqa: E402
from srbmpc_ros.core.state_estimator import ImuReading  # noqa: E402
from srbmpc_ros.errors import MessageError  # noqa: E402
from srbmpc_ros.nodes import conversions as cv  # noqa: E402
from srbmpc_ros.core.gait_schedule import sample_gait  # noqa: E402

RNG = np.random.default_rng(4)
NAMES = joint_names()


def test_stamp_round_trip():
    for t in (0, 1, 999_999_999, 1_000_000_000, 123_456_789_012):
        assert cv.stamp_ns(cv.to_stamp(t)) == t
    with pytest.raises(MessageError):
        cv.to_stamp(-1)


def test_joint_state_round_trip_and_reorder():
    q, qd, tau = RNG.normal(size=(3, 12))
    msg = cv.joint_state_msg(5_000_000, NAMES, q, qd, tau)
    order = list(reversed(NAMES))
    back = cv.joint_state_from_msg(msg, order)
    assert back.t_ns == 5_000_000
    np.testing.assert_array_equal(back.q_rad, q[::-1])
    np.testing.assert_array_equal(back.tau_nm, tau[::-1])


@pytest.mark.parametrize('mutate', [
    lambda m: m.position.__setitem__(0, math.nan),
    lambda m: setattr(m, 'velocity', m.velocity[:5]),
    lambda m: m.name.__setitem__(0, 'nope'),
])
def test_joint_state_rejects(mutate):
    msg = cv.joint_state_msg(0, NAMES, *RNG.normal(size=(3, 12)))
    mutate(msg)
    with pytest.raises(MessageError):
        cv.joint_state_from_msg(msg, NAMES)


def test_joint_command_round_trip_optional_targets():
    effort, q = RNG.normal(size=(2, 12))
    t, cmd = cv.joint_command_from_msg(cv.joint_command_msg(7, NAMES, effort, q), NAMES)
    assert t == 7 and cmd.qd_des_radps is None
    np.testing.assert_array_equal(cmd.effort_nm, effort)
    np.testing.assert_array_equal(cmd.q_des_rad, q)
    with pytest.raises(MessageError):
        cv.joint_command_msg(7, NAMES, np.full(12, np.nan))


def test_imu_round_trip_quaternion_order_xyzw():
    quat = np.array([0.1, -0.2, 0.3, 0.9])
    quat /= np.linalg.norm(quat)
    reading = ImuReading(0.25, quat, np.array([0.1, 0.2, 0.3]), np.array([0.0, 0.1, 9.8]))
    msg = cv.imu_msg(250_000_000, reading)
    assert msg.orientation.w == pytest.approx(quat[3])
    back = cv.imu_from_msg(msg)
    np.testing.assert_allclose(back.quat_xyzw, quat)
    np.testing.assert_allclose(back.specific_force_body_mps2, reading.specific_force_body_mps2)
    assert back.t_s == 0.25
    msg.orientation.w = 3.0
    with pytest.raises(MessageError):
        cv.imu_from_msg(msg)


def test_odometry_round_trip_twist_in_body_frame():
    from scipy.spatial.transform import Rotation
    quat = Rotation.from_euler('z', 0.7).as_quat()
    p, v, w = np.array([1.0, 2.0, 0.2]), np.array([0.3, 0.0, 0.0]), np.array([0, 0, 0.5])
    msg = cv.odometry_msg(10, p, quat, v, w, [0.01] * 3, [0.02] * 3)
    assert msg.header.frame_id == 'odom' and msg.child_frame_id == 'base_link'
    assert msg.twist.twist.linear.y == pytest.approx(-0.3 * math.sin(0.7))
    back = cv.odometry_from_msg(msg)
    np.testing.assert_allclose(back.v_world, v, atol=1e-12)
    np.testing.assert_allclose(back.position_std_m, 0.01)
    msg.pose.pose.position.x = math.inf
    with pytest.raises(MessageError):
        cv.odometry_from_msg(msg)


def test_contact_plan_round_trip_and_lookup():
    gait = load_gait('trot')
    plan = sample_gait(gait, 1_230_000_000, 10_000_000, 60)
    msg = cv.contact_plan_msg(plan)
    assert msg.joint_names == ['FL', 'FR', 'HL', 'HR'] and msg.header.frame_id == 'trot'
    back = cv.contact_plan_from_msg(msg)
    np.testing.assert_array_equal(back.stance, plan.stance)
    assert back.step_ns == 10_000_000 and back.next_plan_ns == 1_240_000_000
    for t in np.arange(1.23, 1.80, 0.0037):
        state = back.at(int(round(t * 1e9)))
        np.testing.assert_array_equal(state.contact, gait.contact(t))
        np.testing.assert_allclose(state.swing_progress, gait.swing_progress(t), atol=1e-6)
    msg.points[3].positions[0] = 0.5
    with pytest.raises(MessageError):
        cv.contact_plan_from_msg(msg)


def test_footholds_and_grf_round_trip():
    points = RNG.normal(size=(4, 3))
    t, back = cv.footholds_from_msg(cv.footholds_msg(3, points))
    assert t == 3
    np.testing.assert_array_equal(back, points)
    forces = RNG.normal(size=(7, 4, 3))
    grf = cv.grf_from_msg(cv.grf_msg(cv.GrfPlan(20_000_000, 20_000_000, forces)))
    np.testing.assert_array_equal(grf.forces_world, forces)
    assert grf.next_tick_ns == 40_000_000
    bad = cv.grf_msg(cv.GrfPlan(0, 1, forces))
    bad.points[2].effort = bad.points[2].effort[:11]
    with pytest.raises(MessageError):
        cv.grf_from_msg(bad)
    with pytest.raises(MessageError):
        cv.grf_msg(cv.GrfPlan(0, 1, np.full((2, 4, 3), np.nan)))


def test_twist_and_push():
    command = cv.command_from_twist(cv.twist_msg(0.3, 0.1, 0.5), 0.2)
    assert (command.vx, command.vy, command.yaw_rate, command.height_m) == (0.3, 0.1, 0.5, 0.2)
    np.testing.assert_array_equal(cv.push_from_msg(cv.push_msg(0, [0, 20, 0])), [0, 20, 0])
    msg = cv.twist_msg()
    msg.linear.x = math.nan
    with pytest.raises(MessageError):
        cv.command_from_twist(msg, 0.2)


def test_joint_command_gains_travel_per_joint_and_are_validated():
    """A command with its own gains (a stance leg 0, a swing leg its PD) round-trips through
    the `<joint>/gains` entries; partial, negative or target-less gains are refused."""
    from srbmpc_ros.core.joint_command import command_torque
    names = [f'j{i}' for i in range(12)]
    rng = np.random.default_rng(3)
    effort, q, qd = rng.normal(size=12), rng.normal(size=12), rng.normal(size=12)
    kp = np.r_[np.zeros(3), np.full(9, 5.0)]
    kd = np.r_[np.zeros(3), np.full(9, 0.2)]
    msg = cv.joint_command_msg(7, names, effort, q, qd, kp, kd)
    assert len(msg.name) == 24 and msg.name[12] == 'j0/gains'
    t_ns, command = cv.joint_command_from_msg(msg, names)
    assert t_ns == 7
    np.testing.assert_array_equal(command.kp, kp)
    np.testing.assert_array_equal(command.kd, kd)
    q_now, qd_now = q + 0.1, qd - 0.2
    tau = command_torque(command, q_now, qd_now, np.full(12, 99.0), np.full(12, 99.0),
                         np.full(12, 1e3))
    np.testing.assert_allclose(tau, effort + kp * (q - q_now) + kd * (qd - qd_now))
    np.testing.assert_allclose(tau[:3], effort[:3])      # gains 0: feed-forward only
    bad = cv.joint_command_msg(7, names, effort, q, qd, kp, kd)
    bad.name = bad.name[:-1]
    bad.position, bad.velocity, bad.effort = (list(a)[:-1] for a in (bad.position,
                                                                         bad.velocity,
                                                                         bad.effort))
    with pytest.raises(MessageError, match='every joint or none'):
        cv.joint_command_from_msg(bad, names)
    negative = cv.joint_command_msg(7, names, effort, q, qd, -kp - 1.0, kd)
    with pytest.raises(MessageError, match='>= 0'):
        cv.joint_command_from_msg(negative, names)
    with pytest.raises(MessageError, match='need position and velocity'):
        validate = cv.joint_command_msg(7, names, effort, q, qd, kp, kd)
        validate.velocity = []
        cv.joint_command_from_msg(validate, names)


def _sequential_trajectory(t_ns, frame_id, names, points, step_ns):
    """The field-by-field CDR of a JointTrajectory (the reference for the one-pass layout):
    points = [(positions, velocities, accelerations, efforts), ...]."""
    from srbmpc_ros.nodes import cdr
    w = cdr.Writer()
    w.header(t_ns, frame_id)
    w.strings(names)
    w.u32(len(points))
    for k, sequences in enumerate(points):
        for values in sequences:
            w.f64_seq(np.asarray(values, dtype=float))
        w.time_ns(k * step_ns)
    return bytes(w)


@pytest.mark.parametrize('gait', ['trot', 'bound', 'stand', 'pronk', 'gallop', 'crawl'])
@pytest.mark.parametrize('points', [2, 7, 60])
def test_contact_plan_layout_is_the_field_by_field_cdr_both_ways(gait, points):
    """The one-pass plan encoding is byte for byte the sequential CDR (gait names of every
    length shift the 8-byte alignment of the values), it decodes to the same plan, and a
    plan serialized by rclpy (laid out differently) decodes the same through the reader."""
    from rclpy.serialization import serialize_message
    plan = sample_gait(load_gait(gait), 1_234_567_891, 10_000_000, points)
    reference = _sequential_trajectory(
        plan.t_ns, plan.gait, cv.LEGS,
        [(plan.stance[k].astype(float), plan.progress[k], [], plan.duration_s[k])
         for k in range(points)], plan.step_ns)
    data = cv.contact_plan_bytes(plan)
    assert data == reference
    for encoded in (data, serialize_message(cv.contact_plan_msg(plan))):
        back = cv.contact_plan_from_bytes.uncached(encoded)
        assert (back.t_ns, back.gait, back.step_ns) == (plan.t_ns, plan.gait, plan.step_ns)
        np.testing.assert_array_equal(back.stance, plan.stance)
        np.testing.assert_array_equal(back.progress, plan.progress)
        np.testing.assert_array_equal(back.duration_s, plan.duration_s)


@pytest.mark.parametrize('frame_id', ['', 'odom', 'map', 'a_longer_frame'])
def test_grf_layout_is_the_field_by_field_cdr_both_ways(frame_id):
    from rclpy.serialization import serialize_message
    rng = np.random.default_rng(3)
    grf = cv.GrfPlan(2_000_000_000, 20_000_000, rng.normal(0, 50, (7, 4, 3)))
    reference = _sequential_trajectory(grf.t_ns, frame_id, cv.GRF_NAMES,
                                       [([], [], [], f.reshape(-1)) for f in grf.forces_world],
                                       grf.step_ns)
    assert cv.grf_bytes(grf, frame_id) == reference
    for encoded in (reference, serialize_message(cv.grf_msg(grf, frame_id))):
        back = cv.grf_from_bytes.uncached(encoded)
        assert (back.t_ns, back.step_ns) == (grf.t_ns, grf.step_ns)
        np.testing.assert_array_equal(back.forces_world, grf.forces_world)
    t_ns, forces = cv.foot_forces_from_bytes(cv.foot_forces_bytes(5, grf.forces_world[0]))
    assert t_ns == 5 and np.array_equal(forces, grf.forces_world[0])


def test_malformed_trajectories_are_rejected_not_misread():
    """A layout is only used when every count and name matches; otherwise the sequential
    reader judges the message (a clear MessageError), also for absurd point counts."""
    import struct
    plan = sample_gait(load_gait('trot'), 1_000_000_000, 10_000_000, 10)
    data = bytearray(cv.contact_plan_bytes(plan))
    layout = cv._PLAN_CODEC.layout(len(plan.gait), 10)
    at = layout.names_offset + len(layout.names.serialized)
    at += (-(at - 4)) % 4                     # the point count, then the first stance count
    assert struct.unpack_from('<I', data, at)[0] == 10
    bad = bytearray(data)
    struct.pack_into('<I', bad, at + 4, 3)  # point 0 claims 3 stance flags
    assert cv._PLAN_CODEC.decode(bytes(bad)) is None
    with pytest.raises(MessageError):
        cv.contact_plan_from_bytes.uncached(bytes(bad))
    for count in (0, 1, 2 ** 31):
        bad = bytearray(data)
        struct.pack_into('<I', bad, at, count)
        with pytest.raises(MessageError):
            cv.contact_plan_from_bytes.uncached(bytes(bad))
    with pytest.raises(MessageError):
        cv.contact_plan_from_bytes.uncached(bytes(data[:-9]))
    one_point = sample_gait(load_gait('trot'), 1_000_000_000, 10_000_000, 2)
    one_point = cv.contact_plan_bytes(dataclasses.replace(
        one_point, stance=one_point.stance[:1], progress=one_point.progress[:1],
        duration_s=one_point.duration_s[:1]))
    with pytest.raises(MessageError, match='1 points'):
        cv.contact_plan_from_bytes.uncached(one_point)
    bad = bytearray(data)
    struct.pack_into('<d', bad, layout.size - 8 - 8, math.nan)   # the last duration
    with pytest.raises(MessageError, match='not finite'):
        cv.contact_plan_from_bytes.uncached(bytes(bad))
