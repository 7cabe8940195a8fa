"""Slopes and low friction in the single-rigid-body simulator (issue 9, item 4), vecR.

The references follow the ground plane estimated from the feet: the robot walks off flat
ground onto a 10 degree ramp (up, and down) at 0.3 m/s.
"""
import numpy as np
import pytest

from srbmpc_ros.sim.scenario import load_scenario
from srbmpc_ros.sim.srb_output import height_errors, summarize
from srbmpc_ros.sim.srb_sim import run

SPEED_TOL = 0.10          # mean speed of the last 2 s within 10 % of the command
HEIGHT_TOL_M = 0.02       # above the ground under the CoM, once on the ramp


@pytest.mark.slow
@pytest.mark.parametrize('name', ['trot_slope_up', 'trot_slope_down'])
def test_trot_up_and_down_a_ten_degree_ramp(name):
    result = run(load_scenario(name))
    summary = summarize(result)
    assert not summary['fell'] and summary['qp_failures'] == 0
    assert abs(summary['mean_velocity_last_2s_mps'][0] - 0.3) <= SPEED_TOL * 0.3, summary
    on_ramp = result.x[:, 0] > 0.5               # the whole body past the foot of the ramp
    assert result.x[-1, 0] > 2.0
    assert np.abs(height_errors(result)[on_ramp]).max() <= HEIGHT_TOL_M


def test_stand_with_a_push_at_friction_0_4():
    result = run(load_scenario('stand_push_mu04'))
    summary = summarize(result)
    assert not summary['fell'] and summary['qp_failures'] == 0
    assert np.abs(result.x[-1, 0:3] - result.ref_p[-1]).max() < 0.005
    assert summary['max_abs_position_error_m'][1] > 0.005       # the push did move it


@pytest.mark.slow
def test_trot_at_friction_0_4():
    summary = summarize(run(load_scenario('trot_mu04')))
    assert not summary['fell'] and summary['qp_failures'] == 0
    assert abs(summary['mean_velocity_last_2s_mps'][0] - 0.3) <= SPEED_TOL * 0.3, summary
