"""The fault-injecting bus exercises every error path: dropped frames, delayed frames, a full
transmit queue (ENOBUFS), bus-off and controller error frames; recovery only on reset."""
import numpy as np
import pytest

from srbmpc_ros.hardware import cia402 as c
from srbmpc_ros.hardware.bus import CAN_ERR_BUSOFF, CAN_ERR_CRTL
from srbmpc_ros.hardware.safety import RobotState

from hw_rig import WAIT_S, wait_until

pytestmark = pytest.mark.hardware


def bus_of(r, joint_name):
    return next(j.bus for j in r.config.joints if j.name == joint_name)


def keep_commanding(r, duration_s):
    """Send zero-torque commands every 10 ms for duration_s (keeps the watchdog quiet)."""
    for _ in range(int(duration_s / 0.01)):
        r.command(np.zeros(12))
        wait_until(lambda: False, 0.01)


def reset_ok(r):
    ok, why = r.hw.reset()
    assert ok, why
    assert wait_until(lambda: r.hw.reset_result is not None)
    assert r.hw.reset_result[0], r.hw.reset_result
    assert r.hw.state is RobotState.DISABLED


@pytest.mark.parametrize('protocol', ['cia402', 'mit'])
def test_dropped_feedback_frames_fault_the_drive(rig, protocol):
    r = rig(protocol)
    r.enable()
    joint = r.config.joints[4]                             # FR_hip_pitch
    frame_id = c.TPDO_BASE[0] + joint.node_id if protocol == 'cia402' else None
    fault = r.fault[joint.bus]
    if frame_id is None:
        fault.drop_rx_all = True                            # MIT replies share one id
    else:
        fault.drop_rx_ids.add(frame_id)
    assert r.hw.wait_state([RobotState.FAULT], WAIT_S)
    assert fault.dropped > 0
    diag = r.hw.diagnostics()
    assert 'no feedback' in diag['joints']['FR_hip_pitch']['fault']
    fault.drop_rx_ids.clear()
    fault.drop_rx_all = False
    reset_ok(r)


def test_short_delay_is_tolerated_and_counted_long_delay_faults(rig):
    r = rig('cia402')
    r.enable()
    r.command(np.zeros(12))
    fault = r.fault[r.config.buses[2]]
    before = int(r.hw.backend.missed_total.sum())
    fault.delay_rx_s = 0.012                               # 2-3 cycles at 200 Hz < 20 cycles
    keep_commanding(r, 0.3)
    assert fault.delayed > 0 and r.hw.state is RobotState.ENABLED
    assert int(r.hw.backend.missed_total.sum()) > before   # counted in diagnostics
    fault.delay_rx_s = 0.5                                 # 100 cycles: feedback lost
    assert r.hw.wait_state([RobotState.FAULT], WAIT_S)
    assert 'no feedback' in r.hw.safety.reason


def test_full_transmit_queue_is_counted_then_faults_the_bus_and_reset_reopens(rig):
    r = rig('cia402')
    r.enable()
    r.command(np.zeros(12))
    channel = bus_of(r, 'HL_knee')
    fault = r.fault[channel]
    fault.enobufs_sends = 3                                # a burst: counted, tolerated
    assert wait_until(lambda: r.hw.diagnostics()['buses'][channel]['tx_queue_full'] == 3)
    assert r.hw.state is RobotState.ENABLED
    fault.enobufs_sends = -1                               # the queue stays full
    assert r.hw.wait_state([RobotState.FAULT], WAIT_S)
    diag = r.hw.diagnostics()
    assert 'transmit queue full' in diag['buses'][channel]['fault']
    assert 'transmit queue full' in diag['joints']['HL_knee']['fault']
    assert diag['joints']['FL_knee']['mode'] == 'damp'    # other buses' joints damp
    reset_ok(r)                                            # reopens a fresh bus
    assert r.fault[channel] is not fault
    r.enable()


def test_bus_off_error_frame_faults_the_bus_reset_reopens_and_reconfigures(rig):
    r = rig('mit')
    r.enable()
    channel = bus_of(r, 'FL_hip_abad')
    old = r.fault[channel]
    old.inject_error_frame(CAN_ERR_CRTL)                   # controller warning: counted only
    assert wait_until(lambda: r.hw.diagnostics()['buses'][channel]
                      ['error_passive_or_warning'] == 1)
    assert r.hw.state is RobotState.ENABLED
    old.inject_error_frame(CAN_ERR_BUSOFF)
    assert r.hw.wait_state([RobotState.FAULT], WAIT_S)
    diag = r.hw.diagnostics()
    assert f'bus-off on {channel}' in diag['joints']['FL_hip_abad']['fault']
    assert diag['joints']['FL_hip_abad']['mode'] == 'off'
    assert diag['joints']['HR_knee']['mode'] == 'damp'
    wait_until(lambda: False, 0.1)
    assert r.hw.state is RobotState.FAULT                  # stays until an operator resets
    reset_ok(r)
    assert r.fault[channel] is not old
    r.enable()


def test_duplicated_frames_are_harmless(rig):
    r = rig('cia402')
    r.enable()
    for fault in r.fault.values():
        fault.duplicate_rx = True
    keep_commanding(r, 0.2)
    assert all(f.duplicated > 0 for f in r.fault.values())
    assert r.hw.state is RobotState.ENABLED


def test_receive_failure_is_a_bus_fault(rig):
    r = rig('mit')
    r.enable()
    channel = bus_of(r, 'HR_hip_abad')
    r.fault[channel].fail_recv = True
    assert r.hw.wait_state([RobotState.FAULT], WAIT_S)
    assert 'receive failed' in r.hw.diagnostics()['buses'][channel]['fault']
    assert r.hw.diagnostics()['joints']['HR_hip_abad']['mode'] == 'off'
    reset_ok(r)
