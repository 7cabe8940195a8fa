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
import numpy as np
import pytest

pytest.importorskip('rclpy')
pytest.importorskip('pybullet')
pytestmark = [pytest.mark.ros, pytest.mark.slow]

from srbmpc_ros.core.gait import load_gait  # noqa: E402
from srbmpc_ros.core.robot import load_robot  # noqa: E402
from srbmpc_ros.tools.stack_demo import Scenario, run_stack, summary  # noqa: E402

NOMINAL_HEIGHT_M = load_robot('panther').nominal_height_m
MIN_HEIGHT_FRACTION = 0.5
MAX_TILT_DEG = 45.0
SPEED_TOLERANCE = 0.10
RAMP_MPS2 = 1.0
RAMP_STEP_S = 0.1
TICK_TOLERANCE = 0.02
STANDING_SPEED_MPS = 0.02       # "standing": mean speed of the last 0.5 s below this
ESTIMATOR_VELOCITY_RMS_MPS = 0.05


def ramp(vx: float, start_s: float = 0.0):
    """cmd_vel steps from rest to vx at RAMP_MPS2, starting at start_s."""
    steps = int(round(vx / (RAMP_MPS2 * RAMP_STEP_S)))
    return [(0.0, 0.0, 0.0, 0.0)] + [
        (round(start_s + k * RAMP_STEP_S, 6), min(vx, k * RAMP_MPS2 * RAMP_STEP_S), 0.0, 0.0)
        for k in range(1, steps + 1)]


def judge(record) -> dict:
    """No-fall figures over every ground-truth sample, the mean speed of the last 2 s and
    the counters the tests check."""
    t, p = record.t_s, record.p
    roll, pitch = record.rpy[:, 0], record.rpy[:, 1]
    tilt = np.degrees(np.arccos(np.clip(np.cos(roll) * np.cos(pitch), -1.0, 1.0)))
    last = t >= t[-1] - 2.0
    c = record.counters
    return {
        'sim_s': float(t[-1]), 'wall_s': round(record.wall_s, 1),
        'min_height_m': float(p[:, 2].min()), 'max_tilt_deg': float(tilt.max()),
        'mean_vx_last_2s_mps': float((p[last][-1, 0] - p[last][0, 0])
                                     / (t[last][-1] - t[last][0])),
        'timeouts': sum(v.get('timeouts', 0) for v in c.values()),
        'qp_failures': c['mpc_node'].get('qp_failures', 0),
        'recovery_stands': c['gait_scheduler_node'].get('recovery_stands', 0),
        'mpc_ticks': c['mpc_node'].get('ticks', 0),
        'estimator_velocity_rms_mps': summary(record, NOMINAL_HEIGHT_M)[
            'estimator_velocity_rms_mps'],
    }


def assert_no_fall(s: dict) -> None:
    assert s['min_height_m'] > MIN_HEIGHT_FRACTION * NOMINAL_HEIGHT_M, s
    assert s['max_tilt_deg'] < MAX_TILT_DEG, s


def assert_clean(s: dict) -> None:
    assert s['timeouts'] == 0 and s['qp_failures'] == 0, s
    assert s['recovery_stands'] == 0, s
    assert s['estimator_velocity_rms_mps'] < ESTIMATOR_VELOCITY_RMS_MPS, s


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
    single-rigid-body scenario gait_transitions): stand, trot from 1 s (walking from 1.5 s,
    0.5 m/s at 2.5 s), bound from 3 s (1.0 m/s at 4.5 s), trot from 6 s (slowing to 0.3 m/s
    at 7.5 s, 0 at 8 s), stand from 8.5 s; no fall at any sample, standing at the end."""
    schedule = [(0.0, 0.0), (1.5, 0.0), (2.5, 0.5), (3.5, 0.5), (4.5, 1.0), (5.5, 1.0),
                (6.5, 0.5), (7.5, 0.3), (8.0, 0.0)]
    commands, last = [], None
    for t in np.arange(0.0, 8.0 + 1e-9, RAMP_STEP_S):
        vx = round(float(np.interp(t, *zip(*schedule))), 6)
        if vx != last:
            commands.append((round(float(t), 6), vx, 0.0, 0.0))
            last = vx
    gaits = [(0.0, 'stand'), (1.0, 'trot'), (3.0, 'bound'), (6.0, 'trot'), (8.5, 'stand')]
    record = run_stack(Scenario(duration_s=10.0, commands=commands, gaits=gaits))
    s = judge(record)
    print(s)
    assert_no_fall(s)
    assert_clean(s)
    counters = record.counters
    assert counters['gait_scheduler_node']['gait_switches'] == 4, counters
    assert counters['mpc_node']['gait_switches'] >= 4, counters   # the plan carried each
    # the MPC step followed the presets: 0.01 s while bounding (about 3 s), 0.02 s else
    expected = 3.0 / load_gait('bound').mpc_dt_s + 7.0 / load_gait('trot').mpc_dt_s
    assert abs(s['mpc_ticks'] - expected) < 0.05 * expected, s
    end = record.t_s >= record.t_s[-1] - 0.5
    speed = np.linalg.norm(record.p[end][-1, :2] - record.p[end][0, :2]) / 0.5
    assert speed < STANDING_SPEED_MPS, speed
    assert abs(record.p[-1, 2] - NOMINAL_HEIGHT_M) < 0.01, s
