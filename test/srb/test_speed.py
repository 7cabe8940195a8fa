"""Trot speed in the single-rigid-body simulator (issue 9, item 3), default formulation vecR.

Runs ramp from rest at 1 m/s^2. Errors are maxima over t >= 1 s: attitude = angle of
R_d^T R with R_d the commanded heading, level; height against the commanded height.
"""
import pytest

from srbmpc_ros.sim.scenario import load_scenario
from srbmpc_ros.sim.srb_output import summarize
from srbmpc_ros.sim.srb_sim import run

ATTITUDE_TOL_DEG = 3.0
HEIGHT_TOL_M = 0.01
SPEED_TOL = 0.10          # mean speed of the last 2 s within 10 % of the command


def test_trot_at_one_metre_per_second_holds_attitude_and_height():
    summary = summarize(run(load_scenario('trot_speed_1_0')))
    assert not summary['fell'] and summary['qp_failures'] == 0
    assert summary['max_attitude_error_deg'] <= ATTITUDE_TOL_DEG, summary
    assert summary['max_height_error_m'] <= HEIGHT_TOL_M, summary
    assert abs(summary['mean_velocity_last_2s_mps'][0] - 1.0) <= SPEED_TOL * 1.0, summary


@pytest.mark.slow
@pytest.mark.parametrize('name, speed', [('trot_speed_1_5', 1.5), ('trot_speed_2_0', 2.0)])
def test_fast_trots_do_not_fall_and_keep_their_speed(name, speed):
    summary = summarize(run(load_scenario(name)))
    assert not summary['fell'] and summary['qp_failures'] == 0
    assert abs(summary['mean_velocity_last_2s_mps'][0] - speed) <= SPEED_TOL * speed, summary
