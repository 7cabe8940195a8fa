"""Safety: watchdog damping then disable, drive fault / silent drive -> FAULT with healthy
joints damping and no auto reset, latched e-stop, limits, bad commands rejected, and the
IMU orientation fail-closed (none, stale or invalid: no enable; stale while powered: a tilt
fault). On the rig's injected time (hw_rig.py): no threshold depends on machine speed."""
import math

import numpy as np
import pytest

from srbmpc_ros.errors import MessageError
from srbmpc_ros.hardware import cia402 as c
from srbmpc_ros.hardware.safety import (JointMode, RobotState, SafetyInputs, SafetyLimits,
                                        SafetySupervisor, roll_pitch_from_quaternion)
from srbmpc_ros.hardware.motor_models import ExternalMotor

pytestmark = pytest.mark.hardware

NAMES = ('a', 'b', 'c')
MOTOR_V = 2.0          # rad/s motor side, given to every emulated motor


def supervisor(**kw):
    limits = SafetyLimits(np.full(3, -1.0), np.full(3, 1.0), np.full(3, 10.0),
                          command_timeout_s=0.1, damping_hold_s=0.5, enable_timeout_s=0.2, **kw)
    return SafetySupervisor(NAMES, limits)


LEVEL = (0.0, 0.0)


def inputs(t, faults=(None,) * 3, enabled=True, last=None, q=0.0, qd=0.0, tilt=LEVEL,
           imu_status='no IMU orientation'):
    return SafetyInputs(t, np.full(3, q), np.full(3, qd), list(faults),
                        np.full(3, enabled), last, tilt, imu_status)


def test_supervisor_watchdog_timing_on_injected_time():
    s = supervisor()
    assert s.request_enable(0.0, np.zeros(3), LEVEL)[0]
    assert s.update(inputs(0.01, enabled=True)).state is RobotState.ENABLED
    assert s.update(inputs(0.05, last=0.05)).modes == (JointMode.COMMAND,) * 3
    assert s.update(inputs(0.15, last=0.05)).state is RobotState.ENABLED     # age 0.10
    out = s.update(inputs(0.151, last=0.05))
    assert out.state is RobotState.DAMPING and out.modes == (JointMode.DAMP,) * 3
    assert s.update(inputs(0.65, last=0.05)).state is RobotState.DAMPING
    assert s.entries[RobotState.DAMPING] == 1          # one command timeout, counted once
    out = s.update(inputs(0.652, last=0.05))
    assert out.state is RobotState.DISABLED and out.modes == (JointMode.OFF,) * 3
    assert s.update(inputs(0.7, last=0.69)).state is RobotState.DISABLED     # needs enable


def test_supervisor_fault_latches_and_reset_needs_healthy_drives():
    s = supervisor()
    s.request_enable(0.0, np.zeros(3), LEVEL)
    s.update(inputs(0.01, last=0.01))
    out = s.update(inputs(0.02, faults=(None, 'EMCY 0x2310', None), last=0.02))
    assert out.state is RobotState.FAULT
    assert out.modes == (JointMode.DAMP, JointMode.OFF, JointMode.DAMP)
    assert 'b: EMCY 0x2310' in out.reason
    assert s.update(inputs(5.0, last=5.0)).state is RobotState.FAULT         # no auto reset
    assert not s.request_reset(5.0, [True, False, True])[0]
    assert s.request_reset(5.1, [True, True, True])[0]
    assert s.state is RobotState.DISABLED


def test_supervisor_refuses_enable_outside_limits_and_faults_on_tilt_and_velocity():
    s = supervisor()
    ok, why = s.request_enable(0.0, np.array([0.0, 1.5, 0.0]), LEVEL)
    assert not ok and 'b position 1.500 rad' in why
    assert s.request_enable(0.0, np.zeros(3), LEVEL)[0]
    s.update(inputs(0.01))
    out = s.update(inputs(0.02, tilt=(0.9, 0.0)))
    assert out.state is RobotState.FAULT and 'tilt' in out.reason
    s2 = supervisor()
    s2.request_enable(0.0, np.zeros(3), LEVEL)
    assert 'velocity' in s2.update(inputs(0.01, qd=20.0)).reason
    roll, pitch = roll_pitch_from_quaternion(math.sin(0.2), 0.0, 0.0, math.cos(0.2))
    assert roll == pytest.approx(0.4) and pitch == pytest.approx(0.0)


def test_no_orientation_is_no_level_body():
    """A NaN or all-zero quaternion is no orientation (it used to read as level), and
    without an orientation the supervisor neither enables nor stays powered."""
    for bad in ([math.nan, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 2.0]):
        with pytest.raises(ValueError, match='not a finite unit quaternion'):
            roll_pitch_from_quaternion(*bad)
    s = supervisor()
    ok, why = s.request_enable(0.0, np.zeros(3), None, 'no IMU orientation received')
    assert not ok and 'no IMU orientation received' in why and s.state is RobotState.DISABLED
    assert s.request_enable(0.0, np.zeros(3), LEVEL)[0]
    assert s.update(inputs(0.01, last=0.01)).state is RobotState.ENABLED
    out = s.update(inputs(0.02, last=0.02, tilt=None, imu_status='no valid IMU orientation'))
    assert out.state is RobotState.FAULT and 'tilt unknown: no valid IMU orientation' in \
        out.reason
    assert out.modes == (JointMode.DAMP,) * 3                 # powered: healthy joints damp


def moving_motors(joint):
    return ExternalMotor(velocity_radps=MOTOR_V)


def velocity_layout(data):
    data['feedback_layout'] = 'velocity'


def damping_torque_ok(r, joint):
    """Motor torque of tau_joint = -kd qd, qd = s v / N: tau_motor = -kd v / N^2."""
    want = -joint.damping_kd_nms * MOTOR_V / joint.gear_ratio ** 2
    # one per mille of rated torque (CiA 402); MIT: kd x v quantum + t quantum + kd quantum x v
    tolerance = joint.rated_torque_nm / 1000 if r.config.protocol == 'cia402' else 0.04
    return abs(r.drive(joint.name).commanded_torque_nm - want) <= tolerance


def test_watchdog_damps_within_timeout_then_disables_after_hold(rig):
    r = rig('cia402', edit=velocity_layout, motor_factory=moving_motors,
            command_timeout_s=0.1, damping_hold_s=0.3)
    r.enable()
    for _ in range(20):
        assert r.command(np.full(12, 1.0))[0]
        r.step()
    last = r.hw._command_s
    assert r.until(lambda: r.hw.state is RobotState.DAMPING, 1.0)
    entered = r.hw.safety._since_s
    # decided at the first cycle after the timeout
    timeout = r.hw.settings.command_timeout_s
    assert timeout < entered - last <= timeout + r.period_s + 1e-9
    assert all(damping_torque_ok(r, j) for j in r.config.joints)
    assert all(d.fsa is c.DriveState.OPERATION_ENABLED for d in r.robot.drives.values())
    assert r.until(lambda: r.hw.state is RobotState.DISABLED, 1.0)
    hold = r.hw.settings.damping_hold_s
    assert hold <= r.hw.safety._since_s - entered <= hold + r.period_s + 1e-9
    r.step(2)
    assert all(d.fsa is c.DriveState.SWITCH_ON_DISABLED for d in r.robot.drives.values())


def assert_fault_isolated(r, bad: str, reason_part: str):
    assert r.until(lambda: r.hw.state is RobotState.FAULT, 1.0)
    r.step()                        # the damping torques of the fault's cycle are latched
    diag = r.hw.diagnostics()
    assert diag['state'] == 'fault' and bad in diag['reason'] and reason_part in diag['reason']
    assert reason_part in diag['joints'][bad]['fault']
    for joint in r.config.joints:
        mode = diag['joints'][joint.name]['mode']
        assert mode == ('off' if joint.name == bad else 'damp'), joint.name
    healthy = [j for j in r.config.joints if j.name != bad]
    assert all(damping_torque_ok(r, j) for j in healthy)


@pytest.mark.parametrize('protocol', ['cia402', 'mit'])
def test_silent_drive_faults_robot_healthy_joints_damp_no_auto_reset(rig, protocol):
    r = rig(protocol, edit=velocity_layout if protocol == 'cia402' else None,
            motor_factory=moving_motors)
    r.enable()
    r.command(np.zeros(12))
    r.drive('HL_hip_pitch').silent = True
    r.impaired.add('HL_hip_pitch')
    assert_fault_isolated(r, 'HL_hip_pitch', 'no feedback')
    if protocol == 'mit':       # healthy motors damp on the motor: kd = kd_joint / N^2
        for j in r.config.joints:
            if j.name != 'HL_hip_pitch':
                assert r.drive(j.name).command.kd == pytest.approx(
                    j.damping_kd_nms / j.gear_ratio ** 2, abs=5 / 4095)
    r.drive('HL_hip_pitch').silent = False
    r.impaired.clear()
    r.run(0.2)
    assert r.hw.state is RobotState.FAULT                      # nothing resets by itself
    r.reset_ok()
    r.enable()


def test_emcy_faults_robot_faulted_drive_disabled_reset_only_on_request(rig):
    r = rig('cia402', edit=velocity_layout, motor_factory=moving_motors)
    r.enable()
    r.command(np.zeros(12))
    bad = r.drive('FR_hip_abad')
    bad.inject_fault(0x2310)
    assert_fault_isolated(r, 'FR_hip_abad', 'EMCY 0x2310 (over-current)')
    assert bad.fsa is c.DriveState.FAULT
    assert all(d.fsa is c.DriveState.OPERATION_ENABLED
               for name, d in r.robot.drives.items() if name != 'FR_hip_abad')
    # cause still present: the reset is refused and the robot stays in FAULT
    assert r.hw.reset()[0]
    assert r.until(lambda: r.hw.reset_result is not None, 1.0)
    assert not r.hw.reset_result[0] and 'FR_hip_abad' in r.hw.reset_result[1]
    bad.clear_fault_cause()
    r.run(0.2)
    assert r.hw.state is RobotState.FAULT and bad.fsa is c.DriveState.FAULT   # no auto reset
    r.reset_ok()
    assert bad.fsa is c.DriveState.SWITCH_ON_DISABLED     # rising edge of bit 7 was sent
    r.enable()


def test_estop_latches_until_reset(rig):
    r = rig('cia402', edit=velocity_layout, motor_factory=moving_motors)
    r.enable()
    r.hw.set_estop(True)
    r.step()
    assert r.hw.state is RobotState.ESTOP
    assert all(damping_torque_ok(r, j) for j in r.config.joints)
    r.hw.set_estop(False)                                  # released: still latched
    r.command(np.zeros(12))
    r.run(0.1)
    assert r.hw.state is RobotState.ESTOP and r.hw.safety.estop_latched
    assert r.hw.enable()[0] is False
    r.hw.set_estop(True)
    ok, why = r.hw.reset()
    assert not ok and 'still pressed' in why
    r.hw.set_estop(False)
    r.reset_ok()
    r.enable()


def test_estop_disable_action_turns_drives_off(rig):
    r = rig('cia402', estop_action='disable')
    r.enable()
    r.hw.set_estop(True)
    r.step(2)
    assert all(d.fsa is c.DriveState.SWITCH_ON_DISABLED for d in r.robot.drives.values())


def test_bad_commands_rejected_counted_last_safe_command_stays(rig):
    r = rig('cia402')
    r.enable()
    good = np.full(12, 1.0)
    assert r.command(good)[0]
    nan, inf = good.copy(), good.copy()
    nan[3], inf[7] = math.nan, math.inf
    unknown = list(r.hw.names[:-1]) + ['FL_tail']
    bad = [r.command(nan), r.command(inf), r.command(good, names=unknown),
           r.command(good[:11], names=r.hw.names[:11]), r.command(good, position=[0.1] * 5),
           r.command(good, np.zeros(12), np.zeros(12), gains=(np.full(12, -1.0), np.ones(12)))]
    assert [ok for ok, _ in bad] == [False] * 6
    reasons = ' | '.join(why for _, why in bad)
    for part in ('not finite', 'unknown joint', 'does not name', 'position has 5 entries',
                 'gains must be >= 0'):
        assert part in reasons
    diag = r.hw.diagnostics()
    assert diag['commands_rejected'] == 6 and diag['commands_accepted'] == 1
    assert np.array_equal(r.hw._command.effort_nm, good)
    r.step()
    drive, joint = r.drive('FL_knee'), r.config.joints[2]
    assert abs(drive.commanded_torque_nm - 1.0 / joint.gear_ratio) < 1e-3


def test_tilt_from_imu_faults_robot(rig):
    r = rig('cia402')
    r.enable()
    r.imu = (0.0, 1.0)
    assert r.until(lambda: r.hw.state is RobotState.FAULT, 0.1)
    assert 'tilt' in r.hw.safety.reason and 'pitch 1.00 rad' in r.hw.safety.reason


def test_enable_needs_a_valid_fresh_imu_orientation(rig):
    """No orientation yet, a stale one, or a newest message that was invalid: each blocks
    enable with its reason; a fresh valid one enables."""
    r = rig('cia402')
    r.imu = None
    r.step(3)
    ok, why = r.hw.enable()
    assert not ok and 'no IMU orientation received' in why
    r.hw.set_orientation(0.0, 0.0)
    timeout = r.hw.settings.imu_timeout_s
    r.run(timeout + 2 * r.period_s)
    ok, why = r.hw.enable()
    assert not ok and 'no valid IMU orientation for' in why and 'imu_timeout_s' in why
    r.hw.set_orientation(0.0, 0.0)
    r.hw.reject_orientation('IMU orientation [0.0, 0.0, 0.0, 0.0] is not a unit quaternion')
    ok, why = r.hw.enable()
    assert not ok and 'last IMU message rejected' in why and 'unit quaternion' in why
    with pytest.raises(MessageError):
        r.hw.set_orientation(math.nan, 0.0)                  # counted as rejected too
    diag = r.hw.diagnostics()
    assert diag['imu_rejected'] == 2 and diag['imu_accepted'] == 2
    assert r.hw.state is RobotState.DISABLED
    r.imu = (0.0, 0.0)
    r.enable()


def test_stale_imu_while_enabled_is_a_tilt_fault_after_its_timeout(rig):
    """The IMU stops (or only sends invalid messages): one imu_timeout_s after the last
    valid orientation the robot is in FAULT, healthy joints damping, and not before."""
    r = rig('cia402', edit=velocity_layout, motor_factory=moving_motors)
    r.enable()
    r.command(np.zeros(12))
    r.step()
    r.imu = None
    last = r.clock.t - r.period_s                       # the last cycle's orientation
    r.hw.reject_orientation('IMU orientation is not finite: [nan, 0.0, 0.0, 1.0]')
    timeout = r.hw.settings.imu_timeout_s
    assert r.until(lambda: r.hw.state is RobotState.FAULT, 2 * timeout)
    faulted = r.hw.safety._since_s
    assert timeout < faulted - last <= timeout + r.period_s + 1e-9
    assert 'tilt unknown: no valid IMU orientation' in r.hw.safety.reason
    assert 'rejected' in r.hw.safety.reason
    r.step()
    assert all(m.value == 'damp' for m in r.hw.modes)
    assert all(damping_torque_ok(r, j) for j in r.config.joints)


def test_robot_description_gains_override_and_cannot_raise_the_torque_limit():
    from srbmpc_ros.hardware.interface import command_gains
    from srbmpc_ros.hardware.joint_config import hardware_config_from_dict

    from hw_rig import shipped_config_dict
    config = hardware_config_from_dict(shipped_config_dict('cia402'))
    kp, kd, limit = command_gains(config, {'FL_knee': {'command_kp': 55.0,
                                                       'torque_limit_nm': 999.0},
                                           'HR_knee': {'torque_limit_nm': 3.0}})
    assert kp[2] == 55.0 and kp[0] == config.joints[0].command_kp
    assert limit[2] == config.joints[2].torque_limit_nm and limit[11] == 3.0
    assert kd.tolist() == [j.command_kd for j in config.joints]
