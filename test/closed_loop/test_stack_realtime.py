"""The node stack in realtime mode: sim_node paced by the wall clock at real_time_factor,
sensors on their own schedules (IMU offset a quarter period, jitter, latency), best-effort
sensor QoS, depth-1 control topics, every node in its own executor thread; nothing waits.

Judged on ground truth with the lock-step thresholds (test_stack_lockstep.py). The factor
is one this machine sustains: SRBMPC_REALTIME_FACTOR (default 0.05 for the short default-
tier run, which must pass on a loaded machine; the slow tier's 20 s trots use
SRBMPC_REALTIME_FACTOR_SLOW, default 0.1: at 0.25 both failed at load 6-10 here, where the
sim itself slipped to 0.18-0.19 of real time; the flight gaits, SRBMPC_REALTIME_FACTOR_GAITS,
default 0.05: the transitions at 0.1 fell at load ~4, 40 % of leg deadlines missed). Missed
deadlines and latency are printed (the benchmark, srbmpc_bench_stack, reports them against
targets; a test does not fail on time).
"""
import os

import pytest

pytest.importorskip('rclpy')
pytest.importorskip('pybullet')
pytestmark = pytest.mark.ros

from srbmpc_ros.core.robot import load_robot  # noqa: E402
from srbmpc_ros.core.gait import load_gait  # noqa: E402
from srbmpc_ros.tools.stack_demo import Scenario, run_stack, summary  # noqa: E402

from gait_runs import (SPEED_TOLERANCE, TICK_TOLERANCE, assert_clean, assert_no_fall,  # noqa: E402
                       assert_transitions_followed, assert_trot_tracked,
                       assert_upright, judge, ramp, transitions_scenario)

FACTOR = float(os.environ.get('SRBMPC_REALTIME_FACTOR', '0.05'))
FACTOR_SLOW = float(os.environ.get('SRBMPC_REALTIME_FACTOR_SLOW', '0.1'))
FACTOR_GAITS = float(os.environ.get('SRBMPC_REALTIME_FACTOR_GAITS', '0.05'))


def _realtime_trot(duration_s, factor, vx=0.3):
    record = run_stack(Scenario(duration_s=duration_s, commands=[(0.0, vx, 0.0, 0.0)],
                                mode='realtime', real_time_factor=factor))
    s = summary(record, load_robot('panther').nominal_height_m)
    print({**s, 'loop': record.loop, 'factor': factor})
    return record, s


def test_realtime_trot_short_run_walks_on_ground_truth():
    """2 s of realtime trot from the standing start at a factor low enough for a loaded
    machine: no fall, forward at the commanded speed, estimates that track the truth."""
    record, s = _realtime_trot(2.0, FACTOR)
    assert_upright(s)
    assert_trot_tracked(s, drift=False)
    sim = record.counters['sim_node']
    assert sim['steps'] >= 1990                     # paced: sim time advanced 2 s
    assert record.loop['samples'] > 900             # 500 Hz encoders, each published


@pytest.mark.slow
def test_realtime_trot_20s_meets_the_lockstep_thresholds():
    record, s = _realtime_trot(20.0, FACTOR_SLOW)
    assert_upright(s)
    assert_trot_tracked(s)


@pytest.mark.slow
def test_realtime_trot_20s_as_separate_processes():
    """The same 20 s realtime trot with each node its own process (`ros2 run` with
    mode:=realtime), judged by the same thresholds."""
    from srbmpc_ros.tools.bench_processes import run_processes
    record = run_processes(20.0, mode='realtime', factor=FACTOR_SLOW)
    s = summary(record, load_robot('panther').nominal_height_m)
    print({**s, 'factor': FACTOR_SLOW})
    assert len(record.counters) == 5, record.counters
    assert_upright(s)
    assert_trot_tracked(s)


@pytest.mark.slow
@pytest.mark.parametrize('gait, vx', [('bound', 1.0), ('pace', 0.4), ('gallop', 0.8),
                                      ('pronk', 0.3)])
def test_realtime_flight_gaits_at_their_speeds(gait, vx):
    """The flight gaits at the lock-step tests' speeds (ramped from rest at 1 m/s^2) on the
    wall clock, judged as test_stack_gaits judges them: no fall, clean, mean speed of the
    last 2 s within 10 %, and the MPC ticked at the preset's step (within 2 %: in realtime
    it ticks on its step grid, on whichever estimate is nearest)."""
    duration_s = 5.0
    record = run_stack(Scenario(duration_s=duration_s, commands=ramp(vx), gaits=[(0.0, gait)],
                                mode='realtime', real_time_factor=FACTOR_GAITS))
    s = judge(record)
    print(gait, vx, {**s, 'loop': record.loop, 'factor': FACTOR_GAITS})
    assert_no_fall(s)
    assert_clean(s)
    assert abs(s['mean_vx_last_2s_mps'] - vx) < SPEED_TOLERANCE * vx, s
    expected_ticks = duration_s / load_gait(gait).mpc_dt_s
    assert abs(s['mpc_ticks'] - expected_ticks) < TICK_TOLERANCE * expected_ticks, s


@pytest.mark.slow
def test_realtime_stand_trot_bound_trot_stand():
    """The lock-step transition run (gait_runs.transitions_scenario: the scheduler's `gait`
    switched at run time while walking) on the wall clock: no fall, clean, each switch
    followed, standing at the end."""
    record = run_stack(transitions_scenario(mode='realtime', real_time_factor=FACTOR_GAITS))
    s = judge(record)
    print({**s, 'loop': record.loop, 'factor': FACTOR_GAITS})
    assert_no_fall(s)
    assert_clean(s)
    assert_transitions_followed(record, s)
