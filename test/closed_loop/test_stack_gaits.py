"""Every gait in PyBullet through the ROS nodes, and gait transitions at run time (issue 9,
item 2; item 3's PyBullet half: trot and bound at 1.0 m/s). Slow tier: each run is 3-10 sim
seconds of lock-step (about 10-50 wall seconds each, depending on the load).

Judged on the simulator's ground truth (ground_truth/odom) at every sample:
- no fall: body height above half the nominal and tilt (angle of the body z axis from the
  vertical) under 45 deg;
- speed: mean forward velocity over the last 2 s within 10 % of the command (the command
  ramps from rest at 1 m/s^2, in cmd_vel steps of 0.1 s);
- the gait ran: zero lock-step timeouts, zero QP failures, no recovery stand of the
  scheduler (the body never sank below its recovery height), and the MPC ticked at the
  gait preset's step (its tick count within 2 % of duration / mpc_dt_s);
- the estimate held: RMS error of the estimated velocity under 0.05 m/s (the stack's
  estimator threshold, issue 4; in the bound at 1 m/s, feet touching down late or lifting
  early made its forward part 0.086 m/s after 1 s, 0.42 m/s at worst, before the estimator
  ramped its trust in each planned stance, core.contact_trust).
Speeds: trot and bound 1.0 m/s (issue 9, item 3), the others moderate: pace 0.4, gallop 0.8
(the single-rigid-body test's speeds), pronk and crawl 0.3 m/s.
"""
import pytest

pytest.importorskip('rclpy')
pytest.importorskip('pybullet')
pytestmark = [pytest.mark.ros, pytest.mark.slow]

from srbmpc_ros.core.gait import load_gait  # noqa: E402
from srbmpc_ros.tools.stack_demo import Scenario, run_stack  # noqa: E402

from gait_runs import (NOMINAL_HEIGHT_M, SPEED_TOLERANCE, STANDING_SPEED_MPS,  # noqa: E402
                       TICK_TOLERANCE, assert_clean, assert_no_fall,
                       assert_transitions_followed, judge, ramp, transitions_scenario)


def test_stand_holds_still():
    record = run_stack(Scenario(duration_s=3.0, commands=[(0.0, 0.0, 0.0, 0.0)],
                                gaits=[(0.0, 'stand')]))
    s = judge(record)
    print(s)
    assert_no_fall(s)
    assert_clean(s)
    assert abs(s['mean_vx_last_2s_mps']) < STANDING_SPEED_MPS, s
    assert abs(record.p[-1, 2] - NOMINAL_HEIGHT_M) < 0.01, s


@pytest.mark.parametrize('gait, vx', [('trot', 1.0), ('bound', 1.0), ('pace', 0.4),
                                      ('gallop', 0.8), ('pronk', 0.3), ('crawl', 0.3)])
def test_each_gait_walks_at_its_speed_without_falling(gait, vx):
    duration_s = 5.0
    record = run_stack(Scenario(duration_s=duration_s, commands=ramp(vx),
                                gaits=[(0.0, gait)]))
    s = judge(record)
    print(gait, vx, s)
    assert_no_fall(s)
    assert_clean(s)
    assert abs(s['mean_vx_last_2s_mps'] - vx) < SPEED_TOLERANCE * vx, s
    expected_ticks = duration_s / load_gait(gait).mpc_dt_s
    assert abs(s['mpc_ticks'] - expected_ticks) < TICK_TOLERANCE * expected_ticks, s


def test_stand_trot_bound_trot_stand_while_walking():
    """The gait_scheduler_node `gait` parameter switched at run time while walking (the
    single-rigid-body scenario gait_transitions, gait_runs.transitions_scenario); no fall at
    any sample, standing at the end."""
    record = run_stack(transitions_scenario())
    s = judge(record)
    print(s)
    assert_no_fall(s)
    assert_clean(s)
    assert_transitions_followed(record, s)
