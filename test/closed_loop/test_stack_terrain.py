"""Slopes, low friction and recovery through the node stack in PyBullet (issue 9, items 4
and 7), lock-step: the PyBullet half of test/srb/test_terrain.py and test/srb/test_recovery.py,
with their thresholds.

Nothing tells the nodes the ground: sim_node's plane is tilted (`slope_rad`, through the
origin, the robot starting on it) and the gait scheduler and the MPC each fit a plane through
the feet's last contact points (core.ground_plane), which their footholds, height and
attitude references follow.

No fall (issue 9): the body height above the ground vertically below it stays above half the
nominal height, and the body z axis within 45 deg of the ground's normal (the world vertical
on flat ground). Every run ends with zero lock-step timeouts, QP failures and rejected
messages. Runs are `slow` (lock-step runs at ~0.1-0.4 of real time on a loaded machine).
"""
import numpy as np
import pytest

pytest.importorskip('rclpy')
pytest.importorskip('pybullet')
pytestmark = [pytest.mark.ros, pytest.mark.slow]

from rclpy.parameter import Parameter  # noqa: E402

from srbmpc_ros.core.robot import load_robot  # noqa: E402
from srbmpc_ros.tools.run_data import fallen, ground_relative  # noqa: E402
from srbmpc_ros.tools.stack_demo import Scenario, body_z_of, run_stack  # noqa: E402

ROBOT = load_robot('panther')
NOMINAL_M = ROBOT.nominal_height_m
SLOPE_DEG = 10.0
SPEED_TOL = 0.10          # mean x velocity of the last 2 s within 10 % of the command
HEIGHT_TOL_M = 0.02       # height above the ground under the CoM, from 1 s (as the SRB's)
ALONG_GROUND_DEG = 3.0    # mean tilt against the ground normal over the last 2 s
ROLLED_DEG = 25.0
SETTLED_ROLL_DEG = 2.0    # from 1.5 s after the rolled start
ROLLED_HEIGHT_TOL_M = 0.01
STAND_RETURN_M = 0.005    # the pushed stand back at its start (x, y) and height
PUSHED_M = 0.005          # ... after the push moved it at least this far
LATERAL_SPEED_TOL = 0.05  # m/s, from 1 s after the push ends


def _double(name, value):
    return Parameter(name, Parameter.Type.DOUBLE, float(value))


def _run(duration_s, vx=0.0, gait='trot', slope_deg=0.0, friction=None, mpc_mu=None,
         sim=(), **scenario):
    sim = [_double('slope_rad', np.deg2rad(slope_deg)), *sim]
    if friction is not None:
        sim.append(_double('friction', friction))
    overrides = {'mpc_node': [_double('mu', mpc_mu)]} if mpc_mu is not None else {}
    commands = scenario.pop('commands', [(0.0, vx, 0.0, 0.0)])
    record = run_stack(Scenario(duration_s=duration_s, commands=commands,
                                gaits=[(0.0, gait)], sim_overrides=sim, overrides=overrides,
                                **scenario))
    return record, _metrics(record, slope_deg)


def _metrics(record, slope_deg):
    """Outcomes on the ground truth against sim_node's plane z = tan(slope) x."""
    slope = np.deg2rad(slope_deg)
    t, p = record.t_s, record.p
    body_z = body_z_of(record.rpy)
    height, tilt = ground_relative(p, body_z, slope)
    world_tilt = np.degrees(np.arccos(np.clip(body_z[:, 2], -1.0, 1.0)))
    last = t >= t[-1] - 2.0
    c = record.counters
    return {
        'sim_s': float(t[-1]), 'wall_s': record.wall_s,
        'mean_vx_last_2s_mps': float(record.v_world[last, 0].mean()),
        'min_height_m': float(height.min()),
        'max_height_error_after_1s_m': float(np.abs(height[t >= 1.0] - NOMINAL_M).max()),
        'max_tilt_to_normal_deg': float(tilt.max()),
        'mean_tilt_to_normal_last_2s_deg': float(tilt[last].mean()),
        'max_world_tilt_deg': float(world_tilt.max()),
        'climbed_m': float(np.tan(slope) * (p[-1, 0] - p[0, 0])),
        'fell': bool(fallen(height, tilt, NOMINAL_M).any()),
        'timeouts': sum(v.get('timeouts', 0) for v in c.values()),
        'rejected': sum(v.get('rejected', 0) for v in c.values()),
        'qp_failures': c.get('mpc_node', {}).get('qp_failures', 0),
    }


def _clean(m):
    assert m['timeouts'] == 0 and m['qp_failures'] == 0 and m['rejected'] == 0, m
    assert not m['fell'], m


@pytest.mark.parametrize('slope_deg', [SLOPE_DEG, -SLOPE_DEG], ids=['up', 'down'])
def test_trot_up_and_down_a_ten_degree_slope(slope_deg):
    """0.3 m/s for 6 s from rest on the slope: the body follows the ground it walks on."""
    _, m = _run(6.0, vx=0.3, slope_deg=slope_deg)
    print(m)
    _clean(m)
    assert abs(m['mean_vx_last_2s_mps'] - 0.3) <= SPEED_TOL * 0.3, m
    assert abs(m['climbed_m']) > 0.25, m                # it did walk up (down) the slope
    assert m['max_height_error_after_1s_m'] <= HEIGHT_TOL_M, m
    assert m['mean_tilt_to_normal_last_2s_deg'] <= ALONG_GROUND_DEG, m   # level: 10 deg


def test_stand_with_a_push_at_friction_0_4():
    """The stand_push_mu04 check: friction 0.4 in the world and the MPC, 20 N for 0.1 s."""
    record, m = _run(4.0, gait='stand', friction=0.4, mpc_mu=0.4,
                     pushes=[(1.0, (0.0, 20.0, 0.0))])
    print(m)
    _clean(m)
    assert record.counters['sim_node'].get('pushes') == 1
    moved = np.abs(record.p[:, 1] - record.p[0, 1]).max()
    assert moved > PUSHED_M, moved
    final = np.abs(np.append(record.p[-1, :2] - record.p[0, :2], record.p[-1, 2] - NOMINAL_M))
    assert final.max() < STAND_RETURN_M, final


def test_trot_at_friction_0_4():
    _, m = _run(6.0, vx=0.3, friction=0.4, mpc_mu=0.4)
    print(m)
    _clean(m)
    assert abs(m['mean_vx_last_2s_mps'] - 0.3) <= SPEED_TOL * 0.3, m


def test_standing_start_rolled_25_degrees_with_the_feet_on_the_ground():
    """sim_node start: rolled (the feet on the ground below the rolled body's shoulders, as
    PyBulletWorld.reset_rolled puts them; test_pybullet_world checks where) back to level."""
    record, m = _run(3.0, gait='stand', start='rolled',
                     sim=[_double('start_roll_rad', np.deg2rad(ROLLED_DEG))])
    print(m)
    _clean(m)
    roll = np.degrees(record.rpy[:, 0])
    assert roll[0] == pytest.approx(ROLLED_DEG)
    assert np.abs(roll[record.t_s >= 1.5]).max() <= SETTLED_ROLL_DEG, np.abs(
        roll[record.t_s >= 1.5]).max()
    assert np.abs(record.p[:, 2] - NOMINAL_M).max() <= ROLLED_HEIGHT_TOL_M, m


def test_a_50_newton_lateral_push_mid_bound():
    """bound_push: the bound ramping to 1.0 m/s over 1.5 s (the scenario's keyframes are
    interpolated; here a 0.1 s staircase), 50 N sideways for 0.1 s at 3 s. (0.062 m/s at
    1 s after the push, a strict xfail, until the leg controller damped stance legs towards
    the no-slip velocity and the estimator ramped its contact trust: 0.040 m/s.)"""
    push_t, push_s = 3.0, 0.1
    ramp = [(0.1 * k, min(1.0, 0.1 * k / 1.5), 0.0, 0.0) for k in range(16)]
    record, m = _run(5.0, gait='bound', commands=ramp, pushes=[(push_t, (0.0, 50.0, 0.0))])
    print(m)
    assert record.counters['sim_node'].get('pushes') == 1
    _clean(m)
    t, vy = record.t_s, record.v_world[:, 1]
    during = (t >= push_t) & (t < push_t + 0.3)
    assert np.abs(vy[during]).max() > 0.3                  # it was pushed
    after = t >= push_t + push_s + 1.0
    error = np.abs(vy[after]).max()                         # the command's vy is 0
    print('lateral velocity error from 1 s after the push', error)
    assert error < LATERAL_SPEED_TOL, error
