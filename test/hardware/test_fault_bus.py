"""The fault-injecting bus exercises every error path: dropped frames, delayed frames, a full
transmit queue (ENOBUFS), bus-off and controller error frames; recovery only on reset. On
the rig's injected time (hw_rig.py): delays and loss counts are in cycles of the test's
clock, whatever the machine's speed."""
import numpy as np
import pytest

from srbmpc_ros.hardware import cia402 as c
from srbmpc_ros.hardware.bus import CAN_ERR_BUSOFF, CAN_ERR_CRTL
from srbmpc_ros.hardware.safety import RobotState

pytestmark = pytest.mark.hardware


def bus_of(r, joint_name):
    return next(j.bus for j in r.config.joints if j.name == joint_name)


def joints_on(r, channel):
    return {j.name for j in r.config.joints_on(channel)}


def keep_commanding(r, duration_s):
    """A zero-torque command before every cycle for duration_s (the watchdog stays quiet)."""
    for _ in range(round(duration_s / r.period_s)):
        r.command(np.zeros(12))
        r.step()


@pytest.mark.parametrize('protocol', ['cia402', 'mit'])
def test_dropped_feedback_frames_fault_the_drive(rig, protocol):
    r = rig(protocol)
    r.enable()
    joint = r.config.joints[4]                             # FR_hip_pitch
    fault = r.fault[joint.bus]
    if protocol == 'mit':
        fault.drop_rx_all = True                            # MIT replies share one id
        r.impaired |= joints_on(r, joint.bus)
    else:
        fault.drop_rx_ids.add(c.TPDO_BASE[0] + joint.node_id)
        r.impaired.add(joint.name)
    assert r.until(lambda: r.hw.state is RobotState.FAULT, 1.0)
    # FAULT after exactly feedback_loss_cycles cycles without the frame
    assert r.hw.backend.missed[4] == r.config.feedback_loss_cycles
    assert fault.dropped > 0
    diag = r.hw.diagnostics()
    assert 'no feedback' in diag['joints']['FR_hip_pitch']['fault']
    fault.drop_rx_ids.clear()
    fault.drop_rx_all = False
    r.impaired.clear()
    r.step()
    r.reset_ok()


def test_short_delay_is_tolerated_and_counted_long_delay_faults(rig):
    r = rig('cia402')
    r.enable()
    r.command(np.zeros(12))
    channel = r.config.buses[2]
    fault = r.fault[channel]
    before = int(r.hw.backend.missed_total.sum())
    fault.delay_rx_s = 0.012                      # 2-3 cycles at 200 Hz < 10 (loss limit)
    r.impaired |= joints_on(r, channel)
    keep_commanding(r, 0.3)
    assert fault.delayed > 0 and r.hw.state is RobotState.ENABLED, r.hw.safety.reason
    assert int(r.hw.backend.missed_total.sum()) > before   # counted in diagnostics
    fault.delay_rx_s = 0.5                                 # 100 cycles: feedback lost
    assert r.until(lambda: r.hw.state is RobotState.FAULT, 1.0)
    assert 'no feedback' in r.hw.safety.reason


def test_full_transmit_queue_is_counted_then_faults_the_bus_and_reset_reopens(rig):
    r = rig('cia402')
    r.enable()
    r.command(np.zeros(12))
    channel = bus_of(r, 'HL_knee')
    fault = r.fault[channel]
    fault.enobufs_sends = 3                                # a burst: counted, tolerated
    r.step(2)
    assert r.hw.diagnostics()['buses'][channel]['tx_queue_full'] == 3
    assert r.hw.state is RobotState.ENABLED
    fault.enobufs_sends = -1                               # the queue stays full
    r.impaired |= joints_on(r, channel)
    # nothing reaches that bus's drives: their own dead man (20 ms without the master
    # heartbeat, 4 cycles here) faults them first, before the host's 10-cycle send streak
    assert r.until(lambda: r.hw.state is RobotState.FAULT, 1.0)
    diag = r.hw.diagnostics()
    assert 'EMCY 0x8130' in diag['joints']['HL_knee']['fault']
    assert all(r.drive(n).fsa is c.DriveState.FAULT for n in joints_on(r, channel))
    assert r.until(lambda: r.hw.diagnostics()['buses'][channel]['fault'], 1.0)
    diag = r.hw.diagnostics()
    assert 'transmit queue full' in diag['buses'][channel]['fault']
    assert diag['joints']['FL_knee']['mode'] == 'damp'    # other buses' joints damp
    r.impaired.clear()
    r.reset_ok()                                           # reopens a fresh bus
    assert r.fault[channel] is not fault
    r.enable()


def test_bus_off_error_frame_faults_the_bus_reset_reopens_and_reconfigures(rig):
    r = rig('mit')
    r.enable()
    channel = bus_of(r, 'FL_hip_abad')
    old = r.fault[channel]
    old.inject_error_frame(CAN_ERR_CRTL)                   # controller warning: counted only
    r.step(2)
    assert r.hw.diagnostics()['buses'][channel]['error_passive_or_warning'] == 1
    assert r.hw.state is RobotState.ENABLED
    old.inject_error_frame(CAN_ERR_BUSOFF)
    assert r.until(lambda: r.hw.state is RobotState.FAULT, 0.1)
    diag = r.hw.diagnostics()
    assert f'bus-off on {channel}' in diag['joints']['FL_hip_abad']['fault']
    assert diag['joints']['FL_hip_abad']['mode'] == 'off'
    assert diag['joints']['HR_knee']['mode'] == 'damp'
    r.run(0.1)
    assert r.hw.state is RobotState.FAULT                  # stays until an operator resets
    r.reset_ok()
    assert r.fault[channel] is not old
    r.enable()


def test_duplicated_frames_are_harmless(rig):
    r = rig('cia402')
    r.enable()
    for fault in r.fault.values():
        fault.duplicate_rx = True
    keep_commanding(r, 0.2)
    assert all(f.duplicated > 0 for f in r.fault.values())
    assert r.hw.state is RobotState.ENABLED, r.hw.safety.reason


def test_receive_failure_is_a_bus_fault(rig):
    r = rig('mit')
    r.enable()
    channel = bus_of(r, 'HR_hip_abad')
    r.fault[channel].fail_recv = True
    r.impaired |= joints_on(r, channel)
    assert r.until(lambda: r.hw.state is RobotState.FAULT, 0.1)
    assert 'receive failed' in r.hw.diagnostics()['buses'][channel]['fault']
    r.step()
    assert r.hw.diagnostics()['joints']['HR_hip_abad']['mode'] == 'off'
    r.impaired.clear()
    r.reset_ok()
