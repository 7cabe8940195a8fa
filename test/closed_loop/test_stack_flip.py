"""The back flip in PyBullet through the node stack (issue 9, item 6), lock-step.

World: the reference's 45 deg ramp (lower edge at x = 0) and flat ground, friction 0.8; the
robot `panther_flip` (panther with 35 N m joints and wider ranges: the reference needs up to
33 N m and leaves panther's ranges, tools/flip_feasibility.py); the estimator republishes
ground truth (source:=ground_truth: control separated from estimation). The scheduler runs
maneuver:=flip from t = 0 (a robot cannot stand still on 45 deg at mu 0.8), then a stand.
Judged on ground_truth/odom.

What works is asserted (take-off off the ramp, backwards flight, every tick with a stance
foot solved, flight ticks without a QP); the landing is NOT achieved yet and its criteria
are a strict xfail with the measured figures in the reason: when it lands, the xfail fails
and must be turned into a plain test.
"""
import functools

import numpy as np
import pytest

pytest.importorskip('rclpy')
pytest.importorskip('pybullet')
pytestmark = [pytest.mark.ros, pytest.mark.slow]

from rclpy.parameter import Parameter  # noqa: E402

from srbmpc_ros.core import so3  # noqa: E402
from srbmpc_ros.core.flip_reference import FlipReference  # noqa: E402
from srbmpc_ros.resources import config_path  # noqa: E402
from srbmpc_ros.tools.stack_demo import Scenario, run_stack  # noqa: E402

ROBOT = 'panther_flip'
NOMINAL_HEIGHT_M = 0.2
TAKEOFF_S, TOUCHDOWN_S = 0.2, 0.5
# what works (measured at mu 0.8: x(0.5 s) -0.51 m, flight z >= 0.22 m, take-off
# orientation error 25 deg, max |ZYX pitch| 69 deg)
BACKWARDS_AT_TOUCHDOWN_M = -0.3
FLIGHT_MIN_HEIGHT_M = 0.2
TAKEOFF_ORIENTATION_TOL_DEG = 35.0
PITCH_REACHED_DEG = 60.0
# the landing criteria
PITCH_PASSAGE_MIN_DEG = 80.0
TOUCHDOWN_ORIENTATION_TOL_DEG = 15.0
UPRIGHT_TILT_MAX_DEG = 45.0


@functools.lru_cache(maxsize=None)
def flip_run(friction=0.8):
    record = run_stack(Scenario(
        robot=ROBOT, duration_s=1.0, start='flip', gaits=[(0.0, 'stand')],
        commands=[(0.0, 0.0, 0.0, 0.0)],
        sim_overrides=[Parameter('ground_truth_rate_hz', value=500.0),
                       Parameter('friction', value=friction)],
        overrides={'state_estimator_node': [Parameter('source', value='ground_truth')],
                   'gait_scheduler_node': [Parameter('maneuver', value='flip')]}))
    R = np.array([so3.rot_z(y) @ so3.rot_y(p) @ so3.rot_x(r) for r, p, y in record.rpy])
    return record, R


def _at(record, t_s):
    return int(np.argmin(np.abs(record.t_s - t_s)))


def _angle_deg(R_a, R_b):
    return float(np.degrees(np.linalg.norm(so3.log(R_a.T @ R_b))))


def test_flip_takes_off_the_ramp_through_the_nodes():
    record, R = flip_run()
    c = record.counters
    print({k: c[k] for k in ('mpc_node', 'leg_controller_node', 'gait_scheduler_node')})
    for node in c.values():
        assert node.get('timeouts', 0) == 0 and node.get('rejected', 0) == 0, c
    mpc = c['mpc_node']
    assert c['gait_scheduler_node']['flips'] == 1
    assert mpc['qp_failures'] == 0 and mpc['safe_stance'] == 0, mpc
    # stance ticks solved a QP, flight ticks called none (counted apart)
    assert mpc['qp_solved'] > 0 and mpc['no_qp_ticks'] > 0, mpc
    assert mpc['flip_ticks'] >= 0.5 / 0.006, mpc         # 0.6 s at one tick per 5-6 ms
    reference = FlipReference.load(config_path('flip/flip_twist_45.csv'))
    takeoff_error = _angle_deg(reference.at(TAKEOFF_S).R, R[_at(record, TAKEOFF_S)])
    flight = (record.t_s > TAKEOFF_S) & (record.t_s < 0.4)
    max_pitch = float(np.degrees(np.abs(record.rpy[:, 1])).max())
    print(f'take-off orientation error {takeoff_error:.1f} deg, max |pitch| {max_pitch:.1f} '
          f'deg, x(0.5 s) {record.p[_at(record, TOUCHDOWN_S), 0]:.3f} m, flight z min '
          f'{record.p[flight, 2].min():.3f} m')
    assert takeoff_error < TAKEOFF_ORIENTATION_TOL_DEG
    assert record.p[_at(record, TOUCHDOWN_S), 0] < BACKWARDS_AT_TOUCHDOWN_M
    assert record.p[flight, 2].min() > FLIGHT_MIN_HEIGHT_M
    assert max_pitch >= PITCH_REACHED_DEG
    assert np.all(np.isfinite(record.p))


@pytest.mark.xfail(strict=True, reason='does not land yet: at mu 0.8 the feet slip on the '
                   'ramp (take-off speed 1.6 of 2.5 m/s), 25 deg orientation error at '
                   'take-off grows in flight; max |pitch| 89.8 deg, touchdown error 103 deg, '
                   'tilt 90 deg 0.5 s after touchdown')
def test_flip_lands_upright():
    record, R = flip_run()
    max_pitch = float(np.degrees(np.abs(record.rpy[:, 1])).max())
    touchdown_error = _angle_deg(so3.rot_z(np.pi), R[_at(record, TOUCHDOWN_S)])
    after = _at(record, TOUCHDOWN_S + 0.5)
    tilt = float(np.degrees(np.arccos(np.clip(R[after, 2, 2], -1.0, 1.0))))
    print(f'max |pitch| {max_pitch:.1f} deg, touchdown error {touchdown_error:.1f} deg, '
          f'tilt {tilt:.1f} deg and z {record.p[after, 2]:.3f} m 0.5 s after touchdown')
    assert max_pitch >= PITCH_PASSAGE_MIN_DEG
    assert touchdown_error <= TOUCHDOWN_ORIENTATION_TOL_DEG
    assert tilt < UPRIGHT_TILT_MAX_DEG
    assert record.p[after, 2] > 0.5 * NOMINAL_HEIGHT_M
