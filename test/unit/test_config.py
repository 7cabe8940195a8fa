"""Configuration files load, and bad configuration is refused with a message naming it."""
import numpy as np
import pytest

from srbmpc_ros.core.gait import GAIT_NAMES, load_gait, load_gaits
from srbmpc_ros.core.robot import load_robot, robot_from_dict
from srbmpc_ros.core.weights import load_weights, weights_from_dict
from srbmpc_ros.errors import ConfigError
from srbmpc_ros.resources import config_path
from srbmpc_ros.sim.scenario import load_scenario, scenario_from_dict

TABLE_II = ['table2_sim_bounding', 'table2_sim_trotting', 'table2_acro_maneuver',
            'table2_exp_bounding', 'table2_exp_trotting']


def test_panther_matches_table_one():
    robot = load_robot('panther')
    assert robot.mass_kg == 5.5
    np.testing.assert_allclose(np.diag(robot.inertia_body), [0.026, 0.112, 0.075])
    assert robot.nominal_height_m == 0.2
    assert robot.link_lengths_m['thigh'] == robot.link_lengths_m['shank'] == 0.14


def test_robot_description_errors_name_the_problem():
    data = dict(load_robot('panther').description)
    with pytest.raises(ConfigError, match='mass_kg'):
        robot_from_dict({**data, 'mass_kg': -1.0})
    with pytest.raises(ConfigError, match='hip_positions_m'):
        robot_from_dict({**data, 'hip_positions_m': {'FL': [0, 0, 0]}})
    with pytest.raises(ConfigError, match="unknown robot 'nosuch'"):
        load_robot('nosuch')


def test_all_gaits_exist_and_trot_and_bound_are_the_papers():
    gaits = load_gaits()
    assert set(GAIT_NAMES) <= set(gaits)
    trot, bound = gaits['trot'], gaits['bound']
    assert (trot.stance_s, trot.swing_s) == (0.4, 0.2)
    assert (bound.stance_s, bound.swing_s) == (0.1, 0.2)
    # diagonal pairs in phase for the trot, front/hind pairs for the bound
    for t in np.linspace(0.0, 1.2, 97):
        c = trot.contact(t)
        assert c[0] == c[3] and c[1] == c[2]
        assert c.sum() >= 2
        b = bound.contact(t)
        assert b[0] == b[1] and b[2] == b[3]
    with pytest.raises(ConfigError, match="unknown gait 'moonwalk'"):
        load_gait('moonwalk')


@pytest.mark.parametrize('name', TABLE_II)
def test_table_two_presets_load(name):
    weights = load_weights(name)
    assert weights.input.shape == (3,)


def test_table_two_values():
    trot = load_weights('table2_sim_trotting')
    np.testing.assert_array_equal(trot.stage['p'], [5e4] * 3)
    np.testing.assert_array_equal(trot.terminal['R'], [5e4] * 3)
    exp_trot = load_weights('table2_exp_trotting')
    np.testing.assert_array_equal(exp_trot.input, [0.1, 0.18, 0.2])
    np.testing.assert_array_equal(exp_trot.terminal['p'], [1.2e5, 4e5, 2e5])


def test_bad_weights_are_refused():
    with pytest.raises(ConfigError, match='input weights must be > 0'):
        weights_from_dict({'stage': {'p': 1, 'v': 1, 'R': 1, 'w': 1}, 'input': 0.0})
    with pytest.raises(ConfigError, match='stage.w missing'):
        weights_from_dict({'stage': {'p': 1, 'v': 1, 'R': 1}, 'input': 0.1})


def test_every_shipped_scenario_loads_and_names_its_controller():
    files = sorted(config_path('scenarios').glob('*.yaml'))
    assert len(files) >= 10
    for path in files:
        scenario = load_scenario(str(path))
        assert scenario.controller in ('mpc', 'open_loop')


def test_scenario_errors_name_the_key():
    base = {'name': 'x', 'controller': 'mpc', 'duration_s': 1.0}
    with pytest.raises(ConfigError, match="controller must be 'mpc' or 'open_loop'"):
        scenario_from_dict({**base, 'controller': 'pid'})
    with pytest.raises(ConfigError, match=r"unknown keys \['speed'\]"):
        scenario_from_dict({**base, 'speed': 1})
    with pytest.raises(ConfigError, match='keyframe times must increase'):
        scenario_from_dict({**base, 'command': [{'t': 1.0}, {'t': 0.5}]})


def test_a_robot_that_extends_another_differs_only_where_it_says(tmp_path):
    from srbmpc_ros.core.robot import load_robot
    from srbmpc_ros.errors import ConfigError
    base, variant = load_robot('panther'), load_robot('panther_flip')
    assert variant.name == 'panther_flip' and variant.mass_kg == base.mass_kg
    b, v = base.description['joints'], variant.description['joints']
    assert v['FL_hip_abad']['upper_rad'] == 1.8 and v['FL_hip_abad']['torque_limit_nm'] == 35.0
    assert v['FL_hip_abad']['command_kp'] == b['FL_hip_abad']['command_kp']   # merged
    assert v['FL_knee']['lower_rad'] == b['FL_knee']['lower_rad']
    loop = tmp_path / 'loop.yaml'
    loop.write_text(f'extends: {loop}\nname: loop\n')
    with pytest.raises(ConfigError, match='loops'):
        load_robot(str(loop))
