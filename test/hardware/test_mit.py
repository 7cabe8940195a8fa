"""MIT motor protocol: golden frame, clamping, both reply lengths, 12 motors round trip, the
command's own gains on the motor, and the firmware's timeout when the host stops."""
import numpy as np
import pytest

from srbmpc_ros.errors import MessageError
from srbmpc_ros.hardware import mit_motor as mit
from srbmpc_ros.hardware.joint_config import JOINT_NAMES, MitRanges
from srbmpc_ros.hardware.motor_models import ExternalMotor

pytestmark = pytest.mark.hardware

P_QUANTUM, V_QUANTUM, KP_QUANTUM, KD_QUANTUM, T_QUANTUM = \
    25 / 65535, 130 / 4095, 500 / 4095, 5 / 4095, 36 / 4095
MOTOR_P = {name: 0.25 * ((k % 5) - 2) for k, name in enumerate(JOINT_NAMES)}
MOTOR_V = {name: 1.2 * ((k % 3) - 1) for k, name in enumerate(JOINT_NAMES)}
OFFSETS = {name: 0.05 * ((k % 4) - 1.5) for k, name in enumerate(JOINT_NAMES)}


def with_offsets(data):
    for name, offset in OFFSETS.items():
        data['joints'][name]['zero_offset_rad'] = offset


def fixed_motors(joint):
    return ExternalMotor(position_rad=MOTOR_P[joint.name], velocity_radps=MOTOR_V[joint.name])


def test_golden_frame():
    frame = mit.pack_command(mit.MitCommand(1.234, -3.21, 40.0, 1.5, 2.5))
    assert frame.hex(' ') == '8c a2 79 a1 47 4c c9 1b'


def test_host_clamps_before_packing_so_v_cannot_spill_into_kp():
    over = mit.unpack_command(mit.pack_command(mit.MitCommand(0.0, 500.0, 10.0, 0.0, 99.0)))
    assert over.v_des_radps == pytest.approx(65.0)
    assert over.kp == pytest.approx(10.0, abs=KP_QUANTUM)
    assert over.t_ff_nm == pytest.approx(18.0)


def test_six_and_seven_byte_replies_and_zero_torque_quantum():
    ranges = MitRanges()
    for extra in (None, 0x18):
        data = mit.pack_reply(7, 1.0, -2.0, 3.0, ranges, extra)
        assert len(data) == (6 if extra is None else 7)
        reply = mit.unpack_reply(data, ranges)
        assert reply.motor_id == 7
        assert reply.position_rad == pytest.approx(1.0, abs=P_QUANTUM)
        assert reply.velocity_radps == pytest.approx(-2.0, abs=V_QUANTUM)
        assert reply.torque_nm == pytest.approx(3.0, abs=T_QUANTUM)
    assert mit.unpack_reply(mit.pack_reply(1, 0, 0, 0)).torque_nm == pytest.approx(-0.0044,
                                                                                    abs=1e-4)
    with pytest.raises(MessageError):
        mit.unpack_reply(bytes(5))


@pytest.mark.parametrize('reply_bytes', [6, 7])
def test_twelve_motors_feedback_round_trip(rig, reply_bytes):
    r = rig('mit', edit=with_offsets, motor_factory=fixed_motors)
    for drive in r.robot.drives.values():
        drive.reply_bytes = reply_bytes
    r.step(6)
    assert r.hw.backend.missed.max() == 0
    sample = r.hw.read()
    for j, joint in enumerate(r.config.joints):
        n, s = joint.gear_ratio, joint.sign
        assert r.hw.backend.reply_bytes[j] == reply_bytes
        # q = s (p - offset) / N, qd = s v / N
        assert sample.q_rad[j] == pytest.approx(s * (MOTOR_P[joint.name] - OFFSETS[joint.name])
                                                / n, abs=P_QUANTUM)
        assert sample.qd_radps[j] == pytest.approx(s * MOTOR_V[joint.name] / n, abs=V_QUANTUM)


def standing_motors(joint):
    """Every joint at q = -0.2 rad (inside all limits): p = offset + s N q."""
    return ExternalMotor(position_rad=OFFSETS[joint.name] - 0.2 * joint.sign * joint.gear_ratio)


def assert_motor_commands(r, q_des, qd_des, effort, kp, kd):
    """Each motor got p = offset + s N q_des (where kp > 0: without kp the backend holds p
    at the motor's position), v = s N qd_des (0 where kd = 0), kp/N^2 and kd/N^2 clamped to
    its firmware ranges, t = s effort / N, to within one quantum of each field."""
    for j, joint in enumerate(r.config.joints):
        n, s = joint.gear_ratio, joint.sign
        ranges = joint.mit_ranges
        got = r.drive(joint.name).command
        if kp[j] > 0:
            assert got.p_des_rad == pytest.approx(OFFSETS[joint.name] + s * n * q_des[j],
                                                  abs=P_QUANTUM), joint.name
        assert got.v_des_radps == pytest.approx(s * n * qd_des[j] if kd[j] > 0 else 0.0,
                                                abs=V_QUANTUM), joint.name
        assert got.kp == pytest.approx(np.clip(kp[j] / n ** 2, *ranges.kp),
                                       abs=KP_QUANTUM), joint.name
        assert got.kd == pytest.approx(np.clip(kd[j] / n ** 2, *ranges.kd),
                                       abs=KD_QUANTUM), joint.name
        assert got.t_ff_nm == pytest.approx(s * effort[j] / n, abs=T_QUANTUM), joint.name


def test_twelve_motors_enter_motor_mode_and_commands_round_trip(rig):
    r = rig('mit', edit=with_offsets, motor_factory=standing_motors)
    r.enable()
    assert all(d.motor_mode for d in r.robot.drives.values())
    effort = np.linspace(-6.0, 6.0, 12)
    q_des = np.linspace(-0.4, 0.1, 12)
    qd_des = np.linspace(-1.0, 1.0, 12)
    assert r.command(effort, q_des, qd_des)[0]
    r.step()
    assert r.hw.diagnostics()['joints']['HR_knee']['mode'] == 'command'
    kp = [j.command_kp for j in r.config.joints]           # the description's gains
    kd = [j.command_kd for j in r.config.joints]
    assert_motor_commands(r, q_des, qd_des, effort, kp, kd)
    r.hw.disable()
    r.step()
    assert not any(d.motor_mode for d in r.robot.drives.values())
    assert all(d.last_frame == mit.EXIT_MOTOR_MODE for d in r.robot.drives.values())


def test_command_gains_go_to_the_motor_clamped_to_its_ranges(rig):
    """A command carrying its own per-joint gains: the motors run those (kp/N^2, kd/N^2),
    not the description's; gains beyond a firmware range arrive clamped to it."""
    r = rig('mit', edit=with_offsets, motor_factory=standing_motors)
    r.enable()
    effort = np.linspace(-3.0, 3.0, 12)
    q_des = np.linspace(-0.3, 0.0, 12)
    qd_des = np.linspace(0.5, -0.5, 12)
    kp = np.linspace(0.0, 55.0, 12)
    kd = np.linspace(1.5, 0.1, 12)
    kp[3], kd[7] = 1e4, 50.0           # beyond the 500 / 5 motor-side ranges (N = 1 there)
    assert r.command(effort, q_des, qd_des, gains=(kp, kd))[0]
    r.step()
    assert_motor_commands(r, q_des, qd_des, effort, kp, kd)
    assert r.drive('FR_hip_abad').command.kp == pytest.approx(500.0, abs=KP_QUANTUM)
    assert r.drive('HL_hip_pitch').command.kd == pytest.approx(5.0, abs=KD_QUANTUM)
    described = [j.command_kp / j.gear_ratio ** 2 for j in r.config.joints]
    assert any(abs(r.drive(j.name).command.kp - described[k]) > 1.0
               for k, j in enumerate(r.config.joints))


def test_motors_go_limp_within_their_timeout_when_the_host_stops(rig):
    """The firmware's CAN timeout (can_timeout_s, 20 ms shipped): on the motors' clock, no
    command for longer than it leaves every motor limp (kp = kd = t = 0, no torque), and
    not before."""
    r = rig('mit', edit=with_offsets, motor_factory=standing_motors)
    r.enable()
    assert r.command(np.full(12, 2.0), np.zeros(12), np.zeros(12))[0]
    r.step(5)
    assert all(d.commanded_torque_nm != 0.0 for d in r.robot.drives.values())
    last = max(d.last_command_s for d in r.robot.drives.values())
    timeout = r.config.drive_timeout_s
    assert timeout <= 0.02 and all(d.timeout_s == timeout for d in r.robot.drives.values())
    r.clock.t = last + timeout - 0.001
    assert r.robot.wait_ticked(r.clock.t)
    assert not any(d.limp for d in r.robot.drives.values())
    r.clock.t = last + timeout + 0.001
    assert r.robot.wait_ticked(r.clock.t)
    for name, drive in r.robot.drives.items():
        assert drive.safe and drive.limp, name
        assert drive.command.kp == drive.command.kd == drive.command.t_ff_nm == 0.0
        assert drive.limp_at_s <= drive.last_command_s + timeout + 1.001e-3
