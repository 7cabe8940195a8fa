"""12 emulated CiA 402 drives on 4 virtual buses: bring-up, scaling, sign, gear, both ways."""
import math

import numpy as np
import pytest

from srbmpc_ros.errors import HardwareTimeout
from srbmpc_ros.hardware import cia402 as c
from srbmpc_ros.hardware.joint_config import JOINT_NAMES
from srbmpc_ros.hardware.motor_models import ExternalMotor, SimpleMotor

from hw_rig import wait_until

pytestmark = pytest.mark.hardware

OFFSETS = {name: 1000 * (k + 1) * (-1) ** k for k, name in enumerate(JOINT_NAMES)}
#: motor-side states given to each emulated motor (rad, rad/s)
MOTOR_P = {name: 0.3 * ((k % 5) - 2) for k, name in enumerate(JOINT_NAMES)}
MOTOR_V = {name: 1.5 * ((k % 3) - 1) for k, name in enumerate(JOINT_NAMES)}


def with_offsets(layout):
    def edit(data):
        data['feedback_layout'] = layout
        for name, offset in OFFSETS.items():
            data['joints'][name]['zero_offset_counts'] = offset
    return edit


def fixed_motors(joint):
    return ExternalMotor(position_rad=MOTOR_P[joint.name], velocity_radps=MOTOR_V[joint.name])


def test_statusword_decoding_and_host_state_machine_reach_operation():
    assert c.decode_statusword(0x0250) is c.DriveState.SWITCH_ON_DISABLED
    assert c.decode_statusword(0x0637) is c.DriveState.OPERATION_ENABLED
    assert c.decode_statusword(0x0218) is c.DriveState.FAULT
    machine = c.HostStateMachine()
    machine.enabled = True
    words = [machine.controlword(s) for s in (c.DriveState.SWITCH_ON_DISABLED,
                                              c.DriveState.READY_TO_SWITCH_ON,
                                              c.DriveState.SWITCHED_ON)]
    assert words == [c.CW_SHUTDOWN, c.CW_SWITCH_ON, c.CW_ENABLE_OPERATION]
    # a fault is reset only on request, as a rising edge of bit 7
    assert machine.controlword(c.DriveState.FAULT) == 0x00
    machine.request_fault_reset()
    assert [machine.controlword(c.DriveState.FAULT) for _ in range(3)] == [0x00, 0x80, 0x00]


def test_twelve_drives_on_four_buses_reach_operation_enabled(rig):
    r = rig('cia402', edit=with_offsets('velocity'), motor_factory=fixed_motors)
    assert len(r.config.buses) == 4 and all(len(r.config.joints_on(b)) == 3
                                            for b in r.config.buses)
    r.enable()
    for joint in r.config.joints:
        drive = r.drive(joint.name)
        assert drive.fsa is c.DriveState.OPERATION_ENABLED, joint.name
        assert drive.nmt == 'operational'
        assert drive.od(0x6061) == c.MODE_CST
        assert drive.od(0x6076) == round(1000 * joint.rated_torque_nm)   # was 0 (Elmo EDS)
        assert drive.od(0x6072) == c.max_torque_permille(joint)
        assert drive.od(0x1401, 1) & c.PDO_DISABLED        # binary interpreter unmapped
        assert drive.od(0x1016, 1) >> 16 == r.config.master_id
        assert drive.od(0x60C2, 1) == 50 and drive.od(0x60C2, 2) == -4   # 5 ms SYNC period
        low, high = drive.od(0x607D, 1), drive.od(0x607D, 2)          # drive-side backstop
        q_ends = sorted(c.joint_position(joint, n) for n in (low, high))
        assert q_ends[0] < joint.position_min_rad < joint.position_max_rad < q_ends[1]


def test_feedback_scaling_sign_gear_and_offset_drive_to_host(rig):
    r = rig('cia402', edit=with_offsets('velocity'), motor_factory=fixed_motors)
    assert wait_until(lambda: r.hw.backend.missed.max() == 0 and r.hw.cycles > 5)
    sample = r.hw.read()
    for j, joint in enumerate(r.config.joints):
        cpr, n, s = joint.counts_per_rev, joint.gear_ratio, joint.sign
        counts = r.drive(joint.name).od(0x6064)
        assert counts == round(OFFSETS[joint.name] + MOTOR_P[joint.name] * cpr / math.tau)
        # HARDWARE.md: q = s (counts - offset) 2 pi / (CPR N)
        assert sample.q_rad[j] == pytest.approx(s * (counts - OFFSETS[joint.name]) * math.tau /
                                                (cpr * n))
        assert sample.q_rad[j] == pytest.approx(s * MOTOR_P[joint.name] / n, abs=1e-3)
        assert sample.qd_radps[j] == pytest.approx(s * MOTOR_V[joint.name] / n, abs=1e-3)


def test_torque_scaling_sign_gear_host_to_drive_and_back(rig):
    r = rig('cia402', edit=with_offsets('compact'))
    r.enable()
    effort = np.array([2.0, -3.0, 4.5, 1.0, -1.0, 6.0, 0.5, 2.5, -7.0, 3.0, -2.0, 40.0])
    assert r.command(effort)[0]
    assert wait_until(lambda: r.hw.diagnostics()['joints']['HR_knee']['mode'] == 'command')
    assert wait_until(lambda: abs(r.drive('FL_hip_abad').commanded_torque_nm - 2.0 / 9) < 1e-3)
    for j, joint in enumerate(r.config.joints):
        tau = min(effort[j], joint.torque_limit_nm)            # HR_knee's 40 N m is clamped
        permille = round(1000 * joint.sign * tau / joint.gear_ratio / joint.rated_torque_nm)
        drive = r.drive(joint.name)
        assert wait_until(lambda d=drive, p=permille: d.od(0x6071) == p), joint.name
        # tau_motor = s tau_joint / N, within one per mille of the rated torque
        assert drive.commanded_torque_nm == pytest.approx(
            joint.sign * tau / joint.gear_ratio, abs=joint.rated_torque_nm / 1000)
    # 0x6077 torque actual comes back as the joint torque
    assert wait_until(lambda: np.allclose(r.hw.read().tau_nm,
                                          np.minimum(effort, r.hw.torque_limit), atol=0.01))


def test_command_law_with_targets_runs_on_the_host(rig):
    from srbmpc_ros.core.joint_command import JointCommand
    r = rig('cia402', motor_factory=fixed_motors, edit=with_offsets('velocity'))
    r.enable()
    q = r.hw.read().q_rad.copy()
    qd = r.hw.read().qd_radps.copy()
    q_des, qd_des, effort = q + 0.1, np.zeros(12), np.full(12, 0.5)
    r.hw.write(JointCommand(effort, q_des, qd_des))       # the backend's write(command)
    expected = np.clip(effort + r.hw.kp * (q_des - q) + r.hw.kd * (qd_des - qd),
                       -r.hw.torque_limit, r.hw.torque_limit)
    assert wait_until(lambda: r.hw.diagnostics()['joints']['FL_knee']['mode'] == 'command')
    for j, joint in enumerate(r.config.joints):
        drive = r.drive(joint.name)
        want = joint.sign * expected[j] / joint.gear_ratio
        tolerance = joint.rated_torque_nm / 1000 + 1e-9
        assert wait_until(lambda d=drive, w=want, e=tolerance:
                          abs(d.commanded_torque_nm - w) <= e), joint.name


def test_compact_layout_differentiates_velocity_on_the_host(rig):
    speeds = {name: 2.0 * (1 if k % 2 else -1) for k, name in enumerate(JOINT_NAMES)}
    r = rig('cia402', edit=with_offsets('compact'),
            motor_factory=lambda j: SimpleMotor(inertia_kgm2=1.0, friction_nms=0.0,
                                                velocity_radps=speeds[j.name]))
    assert wait_until(lambda: r.hw.cycles > 20)
    sample = r.hw.read()
    for j, joint in enumerate(r.config.joints):
        one_count = math.tau / (joint.counts_per_rev * joint.gear_ratio * r.hw.backend.period_s)
        assert sample.qd_radps[j] == pytest.approx(joint.sign * speeds[joint.name] /
                                                   joint.gear_ratio, abs=1.5 * one_count)


def test_missing_drive_at_bring_up_names_the_joint(rig):
    r = rig('cia402', start=False)
    r.drive('HL_knee').silent = True
    with pytest.raises(HardwareTimeout, match=r'HL_knee \(id 3\)'):
        r.hw.start()


def test_drive_reacts_to_lost_master_heartbeat(rig):
    """The only protection when the host process dies: 0x1016 + 0x6007 on the drive."""
    r = rig('cia402')
    r.enable()
    r.runner.stop()                       # the host stops: no SYNC, no master heartbeat
    drive = r.drive('FR_knee')
    assert wait_until(lambda: drive.fsa is c.DriveState.FAULT, 2.0)


@pytest.mark.parametrize('protocol', ['cia402', 'mit'])
def test_lock_step_on_injected_time_with_an_external_physics_model(rig, protocol):
    """What a simulator does: its joints are the motors, time is its own, and every cycle
    waits for the drives' answers. Joint-side model: J qdd = tau, J = 0.5 kg m^2."""
    from srbmpc_ros.hardware.emulators import external_motor_for_joint
    from srbmpc_ros.hardware.safety import RobotState
    state = {name: [0.0, 0.0] for name in JOINT_NAMES}
    applied = {name: 0.0 for name in JOINT_NAMES}

    def motor(joint):
        def on_tau(tau, name=joint.name):
            applied[name] = tau
        return external_motor_for_joint(joint, lambda name=joint.name: tuple(state[name]),
                                        on_tau)
    r = rig(protocol, motor_factory=motor, start=False, command_timeout_s=1.0)
    r.hw.start()
    t, dt = 100.0, 0.002
    for step in range(400):
        if step == 5:
            assert r.hw.enable(t)[0]
        if step >= 5:
            r.hw.submit_command(r.hw.names, [], [], [-0.5] * 12, t)
        r.hw.cycle(t)
        assert r.hw.wait_feedback(1.0), step
        for name in JOINT_NAMES:                         # the simulator's physics step
            state[name][1] += applied[name] / 0.5 * dt
            state[name][0] += state[name][1] * dt
        t += dt
    assert r.hw.state is RobotState.ENABLED, r.hw.safety.reason
    assert r.hw.backend.missed_total.tolist() == [1] * 12     # only the very first cycle
    # -0.5 N m on 0.5 kg m^2 for ~0.78 s: q ~ -0.3 rad, the same on both sides of the bus
    q = r.hw.read().q_rad
    assert np.allclose(q, [state[n][0] for n in JOINT_NAMES], atol=0.02)
    assert all(-0.35 < state[n][0] < -0.25 for n in JOINT_NAMES)
    assert all(abs(applied[n] + 0.5) < 0.02 for n in JOINT_NAMES)
