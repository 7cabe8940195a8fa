"""Recovery in the single-rigid-body simulator (issue 9, item 7), vecR."""
import numpy as np
import pytest

from srbmpc_ros.core.footholds import shoulders_body
from srbmpc_ros.sim.scenario import load_scenario
from srbmpc_ros.sim.srb_output import roll_angles, summarize
from srbmpc_ros.sim.srb_sim import run

ROLLED_DEG = 25.0
SETTLED_ROLL_DEG = 2.0    # within 1.5 s of the rolled start
LATERAL_SPEED_TOL = 0.05  # m/s, from 1 s after the push ends


def test_standing_start_rolled_25_degrees_with_the_feet_under_the_shoulders():
    scenario = load_scenario('stand_rolled')
    result = run(scenario)
    summary = summarize(result)
    assert not summary['fell'] and summary['qp_failures'] == 0
    roll = np.degrees(roll_angles(result))
    assert roll[0] == pytest.approx(ROLLED_DEG)
    # the feet start on the ground, below the shoulders of the rolled body
    from srbmpc_ros.sim.srb_controllers import make_controller
    state = scenario.initial_state(result.robot)
    feet = make_controller(scenario, result.robot).initial_feet(state)
    shoulders = state.p_world + shoulders_body(result.robot) @ state.R_world_body.T
    np.testing.assert_allclose(feet[:, :2], shoulders[:, :2])
    np.testing.assert_allclose(feet[:, 2], 0.0)
    assert np.abs(roll[result.t >= 1.5]).max() <= SETTLED_ROLL_DEG
    assert summary['max_height_error_m'] <= 0.01


@pytest.mark.slow
def test_a_50_newton_lateral_push_mid_bound():
    scenario = load_scenario('bound_push')
    push = scenario.disturbances[0]
    assert np.linalg.norm(push.force_world_n) == 50.0 and push.duration_s == 0.1
    result = run(scenario)
    summary = summarize(result)
    assert not summary['fell'] and summary['qp_failures'] == 0
    during = (result.t >= push.t_s) & (result.t < push.t_s + 0.3)
    assert np.abs(result.x[during, 4]).max() > 0.3             # it was pushed
    after = result.t >= push.t_s + push.duration_s + 1.0
    error = result.x[after, 4] - result.ref_v[after, 1]
    assert np.abs(error).max() < LATERAL_SPEED_TOL, np.abs(error).max()
