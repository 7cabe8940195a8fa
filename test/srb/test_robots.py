"""Every shipped robot walks with only `robot` changed (issue 9, item 5), vecR.

The command height, the footholds (about the robot's shoulders) and the foothold limit
come from the robot's description; trot.yaml names no height.
"""
import numpy as np
import pytest

from srbmpc_ros.resources import config_path
from srbmpc_ros.sim.scenario import load_scenario
from srbmpc_ros.sim.srb_output import height_errors, summarize
from srbmpc_ros.sim.srb_sim import run

ROBOTS = sorted(p.stem for p in config_path('robots').glob('*.yaml'))
LATERAL_TOL_M = 0.01      # mini_cheetah: from the commanded line, after 1 s
ROLL_TOL_DEG = 2.0


@pytest.mark.slow
@pytest.mark.parametrize('robot', ROBOTS)
def test_every_robot_trots_with_only_the_robot_changed(robot):
    result = run(load_scenario('trot', robot=robot, duration_s=3.0))
    summary = summarize(result)
    assert not summary['fell'] and summary['qp_failures'] == 0
    assert abs(summary['mean_velocity_last_2s_mps'][0] - 0.3) <= 0.05 * 0.3, summary
    # at its own nominal height, not panther's 0.2 m
    assert np.abs(height_errors(result)[result.t >= 1.0]).max() <= 0.01, summary


@pytest.mark.slow
def test_mini_cheetah_trots_on_its_line_without_rolling():
    summary = summarize(run(load_scenario('trot_mini_cheetah')))
    assert not summary['fell'] and summary['qp_failures'] == 0
    assert summary['max_abs_position_error_m'][1] <= LATERAL_TOL_M, summary
    assert summary['max_abs_roll_deg'] <= ROLL_TOL_DEG, summary
