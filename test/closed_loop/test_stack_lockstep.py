"""The whole node stack closed-loop in PyBullet through real rclpy topics, lock-step.

Thresholds (issue 4): never fall = body height above 60 % of nominal and |roll|, |pitch|
within 20 deg; mean forward velocity within 10 % of the command; mean yaw rate within 15 %;
estimator: final horizontal error < 5 % of the distance, velocity RMS error < 0.05 m/s.
Every run must finish with zero lock-step timeouts and zero QP failures.
Long runs are `slow` (`pytest -m slow test/closed_loop`).
"""
import numpy as np
import pytest

pytest.importorskip('rclpy')
pytest.importorskip('pybullet')
pytestmark = pytest.mark.ros

from rclpy.parameter import Parameter  # noqa: E402

from srbmpc_ros.core.robot import load_robot  # noqa: E402
from srbmpc_ros.tools.stack_demo import Scenario, run_stack, summary  # noqa: E402

from gait_runs import SPEED_TOLERANCE, assert_trot_tracked, assert_upright  # noqa: E402

YAW_RATE_TOLERANCE = 0.15


def _clean(s):
    assert s['timeouts'] == 0, s
    assert s['qp_failures'] == 0, s
    assert s['rejected'] == 0, s
    assert_upright(s)


def _trot(robot='panther', duration_s=20.0, vx=0.3, yaw_rate=0.0):
    record = run_stack(Scenario(robot=robot, duration_s=duration_s,
                                commands=[(0.0, vx, 0.0, yaw_rate)]))
    return record, summary(record, load_robot(robot).nominal_height_m)


def test_trot_5s_tracks_the_command():
    """The default-tier closed-loop trot: 5 s at 0.3 m/s."""
    _, s = _trot(duration_s=5.0)
    print(s)
    _clean(s)
    assert_trot_tracked(s, drift=False)


def test_lockstep_runs_are_deterministic():
    a, _ = _trot(duration_s=1.5)
    b, _ = _trot(duration_s=1.5)
    assert a.p.shape == b.p.shape and a.p.shape[0] >= 150
    np.testing.assert_array_equal(a.p, b.p)
    np.testing.assert_array_equal(a.v_world, b.v_world)
    np.testing.assert_array_equal(a.est_p, b.est_p)


@pytest.mark.slow
def test_trot_20s_and_estimator_accuracy():
    record, s = _trot(duration_s=20.0)
    print(s)
    _clean(s)
    assert_trot_tracked(s)


@pytest.mark.slow
def test_trot_while_turning():
    _, s = _trot(duration_s=10.0, vx=0.2, yaw_rate=0.5)
    print(s)
    _clean(s)
    assert abs(s['mean_yaw_rate_radps'] - 0.5) < YAW_RATE_TOLERANCE * 0.5, s


@pytest.mark.slow
def test_rise_from_crouch_balance_and_survive_a_lateral_push():
    robot = load_robot('panther')
    record = run_stack(Scenario(duration_s=12.0, start='crouch', commands=[(0.0, 0, 0, 0)],
                                gaits=[(0.0, 'stand')], pushes=[(6.0, (0.0, 20.0, 0.0))]))
    s = summary(record, robot.nominal_height_m)
    print(s)
    assert record.counters['sim_node'].get('pushes') == 1
    assert s['timeouts'] == 0 and s['qp_failures'] == 0
    after_rise = record.t_s > 1.5
    assert np.all(record.p[after_rise, 2] > 0.6 * robot.nominal_height_m), s
    assert np.all(np.abs(record.rpy[:, :2]) < np.deg2rad(20.0)), s
    assert abs(record.p[-1, 2] - robot.nominal_height_m) < 0.02, s
    pushed = (record.t_s > 6.0) & (record.t_s < 7.0)
    assert np.ptp(record.p[pushed, 1]) > 1e-3, 'the push did not move the body'


@pytest.mark.slow
def test_mini_cheetah_trots_with_only_the_robot_changed():
    """The same thresholds as panther's 20 s trot, estimator included."""
    _, s = _trot(robot='mini_cheetah', duration_s=20.0)
    print(s)
    _clean(s)
    assert_trot_tracked(s)


def test_gait_switch_through_the_topics():
    """stand -> trot at run time: the scheduler's parameter, carried to the MPC by the plan."""
    record = run_stack(Scenario(duration_s=2.0, commands=[(0.0, 0.0, 0.0, 0.0)],
                                gaits=[(0.0, 'stand'), (0.5, 'trot')],
                                sim_overrides=[Parameter('ground_truth_period_steps',
                                                         Parameter.Type.INTEGER, 20)]))
    s = summary(record, 0.2)
    _clean(s)
    assert record.counters['mpc_node'].get('gait_switches', 0) >= 1


@pytest.mark.slow
def test_trot_with_the_nodes_as_separate_processes():
    """The same trot, each node its own process started with its defaults."""
    from srbmpc_ros.tools.bench_processes import run_processes
    record = run_processes(20.0)
    s = summary(record, load_robot('panther').nominal_height_m)
    print(s)
    assert len(record.counters) == 5, record.counters
    _clean(s)
    assert abs(s['mean_vx_mps'] - 0.3) < SPEED_TOLERANCE * 0.3, s
