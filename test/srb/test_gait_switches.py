"""Run-time gait switches in the single-rigid-body simulator (issue 9, item 1), vecR: the
scenario switches stand -> trot -> bound -> trot -> stand while walking; each switch loads
the gait's preset (MPC step and horizon change with it) and the legs are handed over at
lift-off / touchdown."""
import numpy as np
import pytest

from srbmpc_ros.core.gait import load_gait
from srbmpc_ros.sim.scenario import load_scenario
from srbmpc_ros.sim.srb_output import summarize
from srbmpc_ros.sim.srb_sim import run
from srbmpc_ros.errors import ConfigError

MIN_HEIGHT_FRACTION = 0.5    # no fall: height above half the nominal, tilt under 45 deg
MAX_TILT_DEG = 45.0


def _tilt_deg(result):
    R33 = result.x[:, 14]                     # vec(R) stacks columns: R33 is its last entry
    return np.degrees(np.arccos(np.clip(R33, -1.0, 1.0)))


def _check(result, nominal_height):
    summary = summarize(result)
    assert not summary['fell'] and summary['qp_failures'] == 0
    assert result.x[:, 2].min() > MIN_HEIGHT_FRACTION * nominal_height
    assert _tilt_deg(result).max() < MAX_TILT_DEG
    return summary


def test_stand_trot_stand_switches_at_run_time():
    scenario = load_scenario('gait_transitions', duration_s=4.0, gait_switches=[
        {'t': 0.5, 'gait': 'trot'}, {'t': 3.0, 'gait': 'stand'}],
        command=[{'t': 0.0, 'vx': 0.0}, {'t': 1.0, 'vx': 0.3}, {'t': 2.5, 'vx': 0.0}])
    result = run(scenario)
    _check(result, result.robot.nominal_height_m)
    walking = (result.t > 0.6) & (result.t < 2.9)
    assert (~result.contact[walking]).any()              # legs did swing
    assert result.contact[result.t > 3.5].all()          # and stand again at the end
    assert result.x[-1, 0] > 0.2


@pytest.mark.slow
def test_stand_trot_bound_trot_stand_while_walking():
    scenario = load_scenario('gait_transitions')
    result = run(scenario)
    _check(result, result.robot.nominal_height_m)
    ticks = np.diff(result.tick_times)
    bound = (result.tick_times[1:] > 4.0) & (result.tick_times[1:] < 5.5)
    trot = (result.tick_times[1:] > 7.0) & (result.tick_times[1:] < 8.0)
    # the MPC step follows the gait's preset
    np.testing.assert_allclose(ticks[bound], load_gait('bound').mpc_dt_s, atol=1e-9)
    np.testing.assert_allclose(ticks[trot], load_gait('trot').mpc_dt_s, atol=1e-9)
    during_bound = (result.t > 4.0) & (result.t < 5.5)
    pairs = result.contact[during_bound]
    assert np.array_equal(pairs[:, 0], pairs[:, 1]) and np.array_equal(pairs[:, 2], pairs[:, 3])
    assert result.contact[result.t > 9.5].all()
    assert abs(result.x[-1, 3]) < 0.05


def test_an_unknown_gait_in_a_scenario_is_refused_with_its_reason():
    with pytest.raises(ConfigError, match="gait_switches: unknown gait 'moonwalk'"):
        load_scenario('gait_transitions', gait_switches=[{'t': 1.0, 'gait': 'moonwalk'}])
