"""Hardware-in-the-loop rehearsal in realtime (issue 8 item 6): the PyBullet plant paced by
the wall clock at real_time_factor f and never waiting; hardware_interface_node in mode
realtime, its CAN cycle thread at 1 kHz, the cycle watchdog at its default
(cycle_stall_cycles 2) and the emulated CiA 402 drives all on the plant's time
(nodes/hil_realtime.py); joint_states at 500 Hz, the leg controller and the estimator on
them, the MPC at its gait's 50 Hz; the shipped config/hardware/panther_cia402.yaml limits.

This process holds the plant, the drives and the hardware node (python-can's virtual bus is
in-process); the four control nodes run as separate processes, as on a robot, where the
hardware node has its own process. In one process the CAN cycle shares the GIL with the
MPC's, the estimator's and the leg controller's Python: on this 2-core machine it then
missed two cycles in a row within the first 0.1 s even at f = 0.05 and the node faulted
(tools/hil_demo.py --one-process shows it); as separate processes it holds.

The emulated robot keeps its CAN cycle (nodes/hil_realtime.py): the plant steps on from a
reading of its clock once the cycle has run at it and the host has filed the drives'
answers (at most 1 s of wall time, counted), as on a robot whose cycle thread has a core of
its own; the control nodes are never waited for. Without that, a thread of this process
left unscheduled for 100-150 ms (load average 8-10 here, nice 10) tripped the 2-cycle
watchdog or the 10-cycle feedback-loss check within the first second even at f = 0.02.

Judged as the lock-step rehearsal where its checks apply, on ground truth: no fall (body
above 60 % of the nominal height, |roll|, |pitch| within 20 deg), no QP failure, no
rejected message or command, the drives still enabled and the cycle alive at the end (no
safety fault: no command timeout, velocity or position limit, tilt, feedback loss or
heartbeat loss; no stall), the fastest joint the host read below the shipped 25 rad/s
limit, mean forward speed within 10 % of the command over 10 s. The factor is one this
machine sustains at load average ~10: SRBMPC_HIL_REALTIME_FACTOR (default 0.03, the
default tier's 1 s run, which must pass on a loaded machine) and
SRBMPC_HIL_REALTIME_FACTOR_SLOW (default 0.02, the 10 s trots; measured in docs/hardware.md,
"Realtime hardware-in-the-loop"). The pace, the cycle's periods on plant time, its steps'
wall time and the fastest joint are printed; no threshold is a wall time.
"""
import os

import pytest

pytest.importorskip('rclpy')
pytest.importorskip('pybullet')
pytestmark = [pytest.mark.hardware, pytest.mark.ros]

from srbmpc_ros.tools.hil_demo import report, run_hil  # noqa: E402

VX = 0.3
SPEED_TOLERANCE = 0.10
NOMINAL_HEIGHT_M = 0.2
FACTOR = float(os.environ.get('SRBMPC_HIL_REALTIME_FACTOR', '0.03'))
FACTOR_SLOW = float(os.environ.get('SRBMPC_HIL_REALTIME_FACTOR_SLOW', '0.02'))
#: the shipped joint velocity limit (config/hardware/panther_cia402.yaml), rad/s
SHIPPED_VELOCITY_LIMIT_RADPS = 25.0
#: the robot description's (config/robots/panther.yaml), rad/s
ROBOT_VELOCITY_LIMIT_RADPS = 30.0


def _realtime(duration_s, factor, stand_s=0.0, velocity_limit_radps=None):
    run = run_hil(duration_s=duration_s, vx=VX, stand_s=stand_s, mode='realtime',
                  real_time_factor=factor, processes=True,
                  velocity_limit_radps=velocity_limit_radps,
                  wall_limit_s=600.0 + 3.0 * duration_s / factor)
    print(f'realtime factor {factor}\n' + report(run, VX))
    return run


def _check(run, duration_s, limit_radps=SHIPPED_VELOCITY_LIMIT_RADPS):
    s, c = run.summary, run.can
    assert s['sim_s'] >= duration_s - 0.011, s          # the plant's time got there
    assert not s['fell'], s
    assert s['height_min_m'] > 0.6 * NOMINAL_HEIGHT_M and s['max_roll_pitch_deg'] < 20.0, s
    assert s['qp_failures'] == 0 and s['rejected'] == 0, s
    assert c['cycle_fault'] == '', c                     # the watchdog (2 cycles) held
    assert c['state'] == 'enabled', c                    # no safety fault
    assert c['damping_entries'] == 0, c                  # no command timeout
    assert c['commands_rejected'] == 0, c
    # the fastest joint (as the host read it, which the limit judges, and in PyBullet)
    # stayed within the shipped limit, or the node would have faulted
    assert c['max_host_speed_radps'] < limit_radps, c
    assert c['max_joint_speed_radps'] < limit_radps, c


def test_hil_realtime_first_second_of_trot_on_ground_truth():
    """1 s of trot from the standing start at a low factor: it walks off, nothing faults."""
    run = _realtime(1.0, FACTOR)
    _check(run, 1.0)
    assert run.summary['distance_m'] > 0.5 * VX * 1.0, run.summary


@pytest.mark.slow
@pytest.mark.timeout(3600)
def test_hil_realtime_trot_10s_at_the_robots_limits():
    """The acceptance run: 10 s of trot at 0.3 m/s from the standing start, with the robot
    description's joint velocity limit (30 rad/s; see the stand -> trot test for 25)."""
    run = _realtime(10.0, FACTOR_SLOW, velocity_limit_radps=ROBOT_VELOCITY_LIMIT_RADPS)
    _check(run, 10.0, ROBOT_VELOCITY_LIMIT_RADPS)
    assert abs(run.summary['mean_vx_mps'] - VX) < SPEED_TOLERANCE * VX, run.summary
    assert run.summary['distance_m'] > 0.9 * VX * 10.0, run.summary


@pytest.mark.slow
@pytest.mark.timeout(3600)
def test_hil_realtime_stand_then_trot_10s_with_the_shipped_limits():
    """Stand 1 s, then trot 10 s, with the shipped 25 rad/s joint velocity limit. In
    lock-step the switch now peaks at 17.6 rad/s (FR_hip_pitch; the leg controller's swing
    as joint PD targets that the host applies at 1 kHz), not the 26-27 rad/s of the earlier
    torque-only swing; in realtime what comes near the limit is the step after the leg
    controller damped because its inputs came late (docs/hardware.md)."""
    run = _realtime(11.0, FACTOR_SLOW, stand_s=1.0)
    _check(run, 11.0)
    assert abs(run.summary['trot_mean_vx_mps'] - VX) < SPEED_TOLERANCE * VX, run.summary
