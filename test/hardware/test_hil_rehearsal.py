"""Hardware-in-the-loop rehearsal (issue 5, item 4): bringup with backend hardware and hil, in
one process: hardware_interface_node on emulated drives over python-can's virtual bus, whose
motors are the PyBullet robot's joints (nodes/hil_plant.py), lock-step on sim time.

Acceptance (issue 5): panther stands and trots at 0.3 m/s with every joint going through the
CAN node and the emulators; no fall = body height above 60 % of nominal and |roll|, |pitch|
within 20 deg; mean forward speed within 10 % of the command; the drives still enabled, no
lock-step or CAN answer timeout. The 10 s acceptance run takes ~50 s wall on a quiet machine
and 190 s at a load average of 8 (more than pytest's 600 s guard at 11 with a CPU burner),
so it is `slow` with the stand-then-trot and MIT runs; the default tier runs the trot's
first second twice through the same checks except the mean speed (the start-up transient
dominates one second) and requires the two runs to be identical. No threshold is a wall
time; the emulated drives keep the plant's time (heartbeats and dead-man timeouts on sim
time).
"""
import numpy as np
import pytest

pytest.importorskip('rclpy')
pytest.importorskip('pybullet')
pytestmark = [pytest.mark.hardware, pytest.mark.ros]

import rclpy  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from srbmpc_ros.errors import ConfigError  # noqa: E402
from srbmpc_ros.nodes.bringup import Stack  # noqa: E402
from srbmpc_ros.tools.hil_demo import run_hil  # noqa: E402

VX = 0.3
SPEED_TOLERANCE = 0.10
#: wall seconds any lock-step wait allows before counting a timeout: a budget for a slow
#: step on a loaded machine (at a CPU burner's load steps took up to 2.3 s), not a threshold;
#: a message that is really lost still shows as a timeout, only later
WAIT_S = 60.0
#: wall budget of a 10 s run (lock-step runs at 0.005-0.2 of real time here)
WALL_LIMIT_S = 3400.0


def _check(run, duration_s, speed_tolerance=SPEED_TOLERANCE):
    """The acceptance checks; speed_tolerance None: all but the mean speed."""
    s, can = run.summary, run.can
    print(s, can)
    assert not s['fell'], s
    assert s['height_min_m'] > 0.6 * 0.2 and s['max_roll_pitch_deg'] < 20.0, s
    assert s['timeouts'] == 0 and s['qp_failures'] == 0 and s['rejected'] == 0, s
    assert can['state'] == 'enabled', can
    assert can['cycle_timeouts'] == 0, can
    assert can['cycles'] == round(duration_s * can['rate_hz']), can
    # every step's command went through the hardware node: the plant moves on only when
    # the command stamped with its step has arrived (no lock-step timeout above) and none
    # was rejected. Counted commands are not exactly the cycles: a resend of a step's
    # sensors may bring its command twice, and the last step's answer may still be on its
    # way when the run stops (after it the plant has nothing to wait for)
    assert can['command_timeouts'] == 0 and can['commands_rejected'] == 0, can
    assert can['commands_accepted'] >= can['cycles'] - 1, can
    # only the very first preroll cycle (before any drive had answered) lacks feedback
    assert can['missed_feedback_total'] == 12, can
    if speed_tolerance is not None:
        assert abs(s['mean_vx_mps'] - VX) < speed_tolerance * VX, s


@pytest.mark.slow
@pytest.mark.timeout(3600)
def test_hil_trot_10s_cia402_acceptance():
    """The acceptance run: from the standing start (drives enabled, robot at rest), 10 s of
    trot at 0.3 m/s through 12 CiA 402 drives at 1 kHz with the shipped configuration."""
    run = run_hil(duration_s=10.0, vx=VX, stand_s=0.0, wait_s=WAIT_S,
                  wall_limit_s=WALL_LIMIT_S)
    _check(run, 10.0)
    assert run.summary['distance_m'] > 0.9 * VX * 10.0


@pytest.mark.slow
@pytest.mark.timeout(3600)
def test_hil_stand_then_trot_10s_at_the_robots_velocity_limit():
    """Stand 1 s (gait stand), then trot 10 s. The switch's first swing reaches ~27 rad/s at
    the knee through the 2-cycle CAN loop delay (13 rad/s in sim_node): above the shipped
    placeholder limit of 25 rad/s (a FAULT), so this run uses the robot description's 30."""
    run = run_hil(duration_s=11.0, vx=VX, stand_s=1.0, velocity_limit_radps=30.0,
                  wait_s=WAIT_S, wall_limit_s=WALL_LIMIT_S)
    _check(run, 11.0, speed_tolerance=1.0)
    assert abs(run.summary['trot_mean_vx_mps'] - VX) < SPEED_TOLERANCE * VX, run.summary


@pytest.mark.slow
@pytest.mark.timeout(3600)
def test_hil_trot_mit_motors():
    _check(run_hil(duration_s=4.0, vx=VX, stand_s=0.0, protocol='mit', wait_s=WAIT_S,
                   wall_limit_s=WALL_LIMIT_S), 4.0, speed_tolerance=0.15)


def test_hil_first_second_of_trot_passes_the_checks_and_repeats_exactly():
    a = run_hil(duration_s=1.0, vx=VX, stand_s=0.0, wait_s=WAIT_S)
    b = run_hil(duration_s=1.0, vx=VX, stand_s=0.0, wait_s=WAIT_S)
    for run in (a, b):
        _check(run, 1.0, speed_tolerance=None)
    assert run.summary['distance_m'] > 0.5 * VX * 1.0, run.summary    # it does walk off
    assert a.record.p.shape == b.record.p.shape and a.record.p.shape[0] >= 100
    np.testing.assert_array_equal(a.record.p, b.record.p)


def test_hil_needs_the_hardware_backend():
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        with pytest.raises(ConfigError, match='hil .* needs backend'):
            Stack('sim', context=context, hil=True)
    finally:
        rclpy.shutdown(context=context)


def test_hardware_lockstep_needs_emulated_drives():
    from srbmpc_ros.nodes.hardware_interface_node import HardwareInterfaceNode
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        with pytest.raises(ConfigError, match='needs emulate_drives'):
            HardwareInterfaceNode(context=context, parameter_overrides=[
                Parameter('interface', Parameter.Type.STRING, 'virtual'),
                Parameter('mode', Parameter.Type.STRING, 'lockstep')])
    finally:
        rclpy.shutdown(context=context)
