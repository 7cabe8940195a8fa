"""MIT motor protocol: golden frame, clamping, both reply lengths, 12 motors round trip."""
import numpy as np
import pytest

from srbmpc_ros.errors import MessageError
from srbmpc_ros.hardware import mit_motor as mit
from srbmpc_ros.hardware.joint_config import JOINT_NAMES, MitRanges
from srbmpc_ros.hardware.motor_models import ExternalMotor

from hw_rig import wait_until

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
    assert wait_until(lambda: r.hw.cycles > 5 and r.hw.backend.missed.max() == 0)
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


def test_twelve_motors_enter_motor_mode_and_commands_round_trip(rig):
    r = rig('mit', edit=with_offsets, motor_factory=standing_motors)
    r.enable()
    assert all(d.motor_mode for d in r.robot.drives.values())
    effort = np.linspace(-6.0, 6.0, 12)
    q_des = np.linspace(-0.4, 0.1, 12)
    qd_des = np.linspace(-1.0, 1.0, 12)
    assert r.command(effort, q_des, qd_des)[0]
    assert wait_until(lambda: r.hw.diagnostics()['joints']['HR_knee']['mode'] == 'command')
    for j, joint in enumerate(r.config.joints):
        n, s = joint.gear_ratio, joint.sign
        drive = r.drive(joint.name)
        want = mit.MitCommand(OFFSETS[joint.name] + s * n * q_des[j], s * n * qd_des[j],
                              joint.command_kp / n ** 2, joint.command_kd / n ** 2,
                              s * effort[j] / n)
        assert wait_until(lambda d=drive, w=want: abs(d.command.t_ff_nm - w.t_ff_nm) <=
                          T_QUANTUM), joint.name
        got = drive.command
        assert got.p_des_rad == pytest.approx(want.p_des_rad, abs=P_QUANTUM)
        assert got.v_des_radps == pytest.approx(want.v_des_radps, abs=V_QUANTUM)
        assert got.kp == pytest.approx(want.kp, abs=KP_QUANTUM)
        assert got.kd == pytest.approx(want.kd, abs=KD_QUANTUM)
    r.hw.disable()
    assert wait_until(lambda: not any(d.motor_mode for d in r.robot.drives.values()))
    assert all(d.last_frame == mit.EXIT_MOTOR_MODE or not d.motor_mode
               for d in r.robot.drives.values())


def test_motor_firmware_goes_limp_without_commands(rig):
    r = rig('mit')
    r.enable()
    drive = r.drive('FL_knee')
    r.runner.stop()
    assert wait_until(lambda: drive.limp, 1.0)
    assert drive.command.kp == drive.command.kd == drive.command.t_ff_nm == 0.0
