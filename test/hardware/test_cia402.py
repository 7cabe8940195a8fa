"""12 emulated CiA 402 drives on 4 virtual buses: bring-up, scaling, sign, gear, both ways,
command gains, and the drives' own dead man when the host stops (on the test's time)."""
import math
import time
import types

import numpy as np
import pytest

from srbmpc_ros.errors import HardwareTimeout
from srbmpc_ros.hardware import cia402 as c
from srbmpc_ros.hardware.joint_config import JOINT_NAMES
from srbmpc_ros.hardware.motor_models import ExternalMotor, SimpleMotor
from srbmpc_ros.hardware.safety import RobotState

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
    # a reset requested while the drive's state is not known yet (a bus just reopened, the
    # faulted joint off) waits for it instead of being dropped
    machine.enabled = False
    machine.request_fault_reset()
    assert machine.controlword(c.DriveState.UNKNOWN) == 0x00 and machine.reset_pending
    assert [machine.controlword(c.DriveState.FAULT) for _ in range(2)] == [0x00, 0x80]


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
    r.step(6)
    assert r.hw.backend.missed.max() == 0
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
    r.step(2)           # the command goes out in the next cycle, the drives latch it at SYNC
    assert r.hw.diagnostics()['joints']['HR_knee']['mode'] == 'command'
    for j, joint in enumerate(r.config.joints):
        tau = min(effort[j], joint.torque_limit_nm)            # HR_knee's 40 N m is clamped
        permille = round(1000 * joint.sign * tau / joint.gear_ratio / joint.rated_torque_nm)
        drive = r.drive(joint.name)
        assert drive.od(0x6071) == permille, joint.name
        # tau_motor = s tau_joint / N, within one per mille of the rated torque
        assert drive.commanded_torque_nm == pytest.approx(
            joint.sign * tau / joint.gear_ratio, abs=joint.rated_torque_nm / 1000)
    r.step()            # 0x6077 torque actual comes back as the joint torque
    assert np.allclose(r.hw.read().tau_nm, np.minimum(effort, r.hw.torque_limit), atol=0.01)


def drive_torques_match(r, expected):
    """Every drive's motor torque is s tau_joint / N of `expected`, to one per mille."""
    for j, joint in enumerate(r.config.joints):
        want = joint.sign * expected[j] / joint.gear_ratio
        assert abs(r.drive(joint.name).commanded_torque_nm - want) <= \
            joint.rated_torque_nm / 1000 + 1e-9, joint.name


@pytest.mark.parametrize('with_gains', [False, True])
def test_command_law_with_targets_runs_on_the_host(rig, with_gains):
    """tau = clamp(effort + kp (q_des - q) + kd (qd_des - qd)) with the description gains,
    or with the command's own per-joint gains when it carries them."""
    r = rig('cia402', motor_factory=fixed_motors, edit=with_offsets('velocity'))
    r.enable()
    q, qd = r.hw.read().q_rad.copy(), r.hw.read().qd_radps.copy()
    q_des, qd_des, effort = q + 0.1, np.zeros(12), np.full(12, 0.5)
    kp, kd = (np.linspace(0.0, 60.0, 12), np.linspace(2.0, 0.0, 12)) if with_gains else \
        (r.hw.kp, r.hw.kd)
    assert r.command(effort, q_des, qd_des, gains=(kp, kd) if with_gains else None)[0]
    r.step(2)
    assert r.hw.diagnostics()['joints']['FL_knee']['mode'] == 'command'
    expected = np.clip(effort + kp * (q_des - q) + kd * (qd_des - qd),
                       -r.hw.torque_limit, r.hw.torque_limit)
    if with_gains:       # the command's gains make a difference here, and some clamp
        default = np.clip(effort + r.hw.kp * (q_des - q) + r.hw.kd * (qd_des - qd),
                          -r.hw.torque_limit, r.hw.torque_limit)
        assert np.abs(expected - default).max() > 1.0
    drive_torques_match(r, expected)


def test_compact_layout_differentiates_velocity_on_the_host(rig):
    speeds = {name: 2.0 * (1 if k % 2 else -1) for k, name in enumerate(JOINT_NAMES)}
    r = rig('cia402', edit=with_offsets('compact'),
            motor_factory=lambda j: SimpleMotor(inertia_kgm2=1.0, friction_nms=0.0,
                                                velocity_radps=speeds[j.name]))
    r.step(20)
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


def test_drives_reach_their_safe_state_within_their_timeout_when_the_host_stops(rig):
    """The only protection when the host process dies: 0x1016 + 0x6007 on the drive. The
    host cycles stop (no SYNC, no master heartbeat); on the drives' clock each one must be
    without torque (FAULT 0x8130, torque 0) no later than its consumer time (20 ms, the
    shipped limit) after the last heartbeat, and not before it."""
    r = rig('cia402')
    r.enable()
    assert r.command(np.full(12, 1.0))[0]
    r.step(10)
    assert all(d.commanded_torque_nm != 0.0 for d in r.robot.drives.values())
    last = max(d.last_master_heartbeat_s for d in r.robot.drives.values())
    timeout = r.config.drive_timeout_s
    assert timeout <= 0.02 and all(d.consumer_timeout_s == timeout
                                   for d in r.robot.drives.values())
    r.clock.t = last + timeout - 0.001           # just before: still powered
    assert r.robot.wait_ticked(r.clock.t)
    assert not any(d.safe for d in r.robot.drives.values())
    r.clock.t = last + timeout + 0.001           # just after: every drive safe
    assert r.robot.wait_ticked(r.clock.t)
    for name, drive in r.robot.drives.items():
        assert drive.safe and drive.fsa is c.DriveState.FAULT, name
        assert drive.heartbeat_lost_at_s <= drive.last_master_heartbeat_s + timeout + 1.001e-3
    # and the host, when it comes back, sees the heartbeat EMCY as a drive fault
    r.clock.t += 0.005
    r.step(2)
    assert r.hw.state is RobotState.FAULT and '0x8130' in r.hw.safety.reason


@pytest.mark.parametrize('protocol', ['cia402', 'mit'])
def test_lock_step_on_injected_time_with_an_external_physics_model(rig, protocol):
    """What a simulator does: its joints are the motors, time is its own, and every cycle
    waits for the drives' answers. Joint-side model: J qdd = tau, J = 0.5 kg m^2."""
    from srbmpc_ros.hardware.emulators import external_motor_for_joint
    state = {name: [0.0, 0.0] for name in JOINT_NAMES}
    applied = {name: 0.0 for name in JOINT_NAMES}

    def motor(joint):
        def on_tau(tau, name=joint.name):
            applied[name] = tau
        return external_motor_for_joint(joint, lambda name=joint.name: tuple(state[name]),
                                        on_tau)
    r = rig(protocol, motor_factory=motor, rate_hz=500.0, command_timeout_s=1.0)
    dt = r.period_s
    for step in range(400):
        if step == 5:
            assert r.hw.enable()[0]
        if step >= 5:
            r.command([-0.5] * 12)
        r.step()
        for name in JOINT_NAMES:                         # the simulator's physics step
            state[name][1] += applied[name] / 0.5 * dt
            state[name][0] += state[name][1] * dt
    assert r.hw.state is RobotState.ENABLED, r.hw.safety.reason
    assert r.hw.backend.missed_total.tolist() == [1] * 12     # only the very first cycle
    # -0.5 N m on 0.5 kg m^2 for ~0.78 s: q ~ -0.3 rad, the same on both sides of the bus
    q = r.hw.read().q_rad
    assert np.allclose(q, [state[n][0] for n in JOINT_NAMES], atol=0.02)
    assert all(-0.35 < state[n][0] < -0.25 for n in JOINT_NAMES)
    assert all(abs(applied[n] + 0.5) < 0.02 for n in JOINT_NAMES)


def test_compact_layout_velocity_spans_late_and_skipped_cycles(rig):
    """Joints turning at constant speed (their motors move in the clock's time, as a
    PyBullet joint or a real motor does) read that speed also when cycles come late or are
    skipped: the host differentiates over the time between the SYNCs the positions
    answered, not over one nominal period (which would read 2x after a skipped cycle)."""
    speeds = {name: 2.0 * (1 if k % 2 else -1) for k, name in enumerate(JOINT_NAMES)}
    holder = {}

    def motor(joint):
        v = speeds[joint.name]
        return ExternalMotor(state_fn=lambda: (v * (holder['clock'].t - 100.0), v))
    r = rig('cia402', edit=with_offsets('compact'), motor_factory=motor, start=False)
    holder['clock'] = r.clock
    r.hw.start()
    r.step(5)
    worst = 0.0
    for gap in (3, 1, 2, 1, 1, 4, 1, 2, 2, 1, 1):     # cycles: late, on time, skipped
        r.clock.t += (gap - 1) * r.period_s
        r.step(1)
        sample = r.hw.read()
        for j, joint in enumerate(r.config.joints):
            one_count = math.tau / (joint.counts_per_rev * joint.gear_ratio * r.period_s)
            error = abs(sample.qd_radps[j] - joint.sign * speeds[joint.name] / joint.gear_ratio)
            assert error <= 1.5 * one_count, (gap, joint.name, sample.qd_radps[j])
            worst = max(worst, error)
    print(f'worst velocity error {worst:.4f} rad/s over late and skipped cycles')


def test_lockstep_velocity_does_not_depend_on_the_wall_clock(rig, monkeypatch):
    """Lock-step (every answer waited for): the host labels each answer with the SYNC it
    waited for, not by comparing its SYNC marks with the bus timestamps on the wall clock
    (time.time(), which a clock step moves): a step of the host's marks by 0.5 s, as
    CLOCK_REALTIME stepped between a SYNC and its answers, leaves the differentiated
    velocity as it was (it read 0 or a multiple of the speed when labels were wrong)."""
    speeds = {name: 2.0 * (1 if k % 2 else -1) for k, name in enumerate(JOINT_NAMES)}
    r = rig('cia402', edit=with_offsets('compact'),
            motor_factory=lambda j: SimpleMotor(inertia_kgm2=1.0, friction_nms=0.0,
                                                velocity_radps=speeds[j.name]))
    r.step(20)
    import srbmpc_ros.hardware.drive_backend as drive_backend
    real_time = time.time

    # the marks after the step: 0.5 s ahead of the bus timestamps
    stepped = types.SimpleNamespace(time=lambda: real_time() + 0.5, monotonic=time.monotonic)
    monkeypatch.setattr(drive_backend, 'time', stepped)
    for _ in range(20):
        r.step()
        sample = r.hw.read()
        for j, joint in enumerate(r.config.joints):
            one_count = math.tau / (joint.counts_per_rev * joint.gear_ratio *
                                    r.hw.backend.period_s)
            assert sample.qd_radps[j] == pytest.approx(
                joint.sign * speeds[joint.name] / joint.gear_ratio, abs=1.5 * one_count)
