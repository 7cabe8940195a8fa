"""srbmpc_tune: a 2-trial lock-step sweep writes both tables with a row per trial and each
trial's bag carries its own parameter value; bad configs are refused with the reason before
anything runs; the commanded path the tracking errors are measured against is exact for
straight and circular commands."""
import contextlib
import csv
import io
import math

import numpy as np
import pytest
import yaml

from srbmpc_ros.tools import tune
from srbmpc_ros.tools.run_metrics import COLUMNS, commanded_path

pytestmark = pytest.mark.filterwarnings('ignore::DeprecationWarning:lark')

SIM_S = 0.5
WEIGHTS = ([300.0, 300.0, 300.0], [3000.0, 3000.0, 3000.0])


def _config(path, **sections):
    base = {'scenario': {'duration_s': SIM_S, 'commands': [[0.0, 0.3, 0.0, 0.0]]},
            'grid': {'mpc_node': {'weights.stage.R': [list(w) for w in WEIGHTS]}}}
    base.update(sections)
    path.write_text(yaml.safe_dump(base), encoding='utf-8')
    return str(path)


# ---- the commanded path ------------------------------------------------------------------
def test_commanded_path_straight_then_circle():
    t = np.linspace(0.0, 3.0, 301)
    # 0.3 m/s along +x (yaw 0) for 1 s, then 0.2 m/s forward turning at 0.5 rad/s
    xy, yaw = commanded_path(t, [(0.0, 0.3, 0.0, 0.0), (1.0, 0.2, 0.0, 0.5)], [1.0, 2.0], 0.0)
    straight = t <= 1.0
    assert np.allclose(xy[straight, 0], 1.0 + 0.3 * t[straight], atol=1e-9)
    assert np.allclose(xy[straight, 1], 2.0, atol=1e-9)
    tc = t[~straight] - 1.0       # a circle of radius 0.4 m about (1.3, 2.4)
    centre = np.array([1.3, 2.0 + 0.4])
    expected = centre + 0.4 * np.stack([np.sin(0.5 * tc), -np.cos(0.5 * tc)], axis=1)
    assert np.abs(xy[~straight] - expected).max() < 1e-6      # midpoint steps of 1 ms
    assert np.allclose(yaw[~straight], 0.5 * tc, atol=1e-9)


def test_commanded_path_lateral_command_in_the_body_frame():
    t = np.linspace(0.0, 1.0, 11)
    xy, _ = commanded_path(t, [(0.0, 0.0, 0.2, 0.0)], [0.0, 0.0], math.pi / 2)
    # body +y with yaw 90 deg is world -x
    assert np.allclose(xy[-1], [-0.2, 0.0], atol=1e-9)


# ---- refusals ------------------------------------------------------------------------------
@pytest.mark.parametrize('sections, reason', [
    ({'grid': {'planner_node': {'gait': ['trot']}}}, "unknown node 'planner_node'"),
    ({'grid': {'mpc_node': {'weights.stage.Q': [[1.0, 1.0, 1.0]]}}},
     "mpc_node has no parameter 'weights.stage.Q'"),
    ({'grid': {'mpc_node': {'mu': [0.6, 9.0]}}}, "outside mpc_node mu's range [0.05, 3]"),
    ({'grid': {'gait_scheduler_node': {'gait': ['trot', 'moonwalk']}}},
     "'moonwalk' is not one of"),
    ({'grid': {'mpc_node': {'horizon': [7.5]}}}, 'expected an integer'),
    ({'grid': {'mpc_node': {'weights.stage.R': [1000.0, 1000.0, 1000.0]}}},
     'a grid of arrays is a list of lists'),
    ({'parameters': {'sim_node': {'stop_after_s': 1.0}}}, 'not a trial'),
    ({'parameters': {'mpc_node': {'mode': 'realtime'}}}, 'not a trial'),
    ({'scenario': {'duration_s': 1.0, 'commands': [[0.5, 0.3, 0.0, 0.0]]}},
     'the first at t_s 0'),
    ({'scenario': {'duration_s': 1.0, 'commands': [[0.0, 0.3, 0.0, 0.0]],
                   'gaits': [[2.0, 'stand']]}}, 'in [0, duration_s'),
    ({'extra': 1}, "unknown key(s) ['extra']"),
    ({'topics': ['/joint_states', '/odom']}, "unknown topic '/odom'"),
])
def test_bad_config_is_refused_with_the_reason(tmp_path, capsys, sections, reason):
    out = tmp_path / 'out'
    assert tune.main(['--config', _config(tmp_path / 'bad.yaml', **sections),
                      '--out', str(out)]) == 1
    assert reason in capsys.readouterr().err
    assert not out.exists()                          # nothing ran


@pytest.mark.ros
def test_what_only_the_node_refuses_is_refused_before_any_trial(tmp_path, capsys):
    """Two weights instead of three pass the table's type check; the mpc_node refuses them
    when the first trial's Stack is built (the preflight), naming the trial."""
    out = tmp_path / 'out'
    grid = {'mpc_node': {'weights.stage.R': [[1000.0, 1000.0]]}}
    assert tune.main(['--config', _config(tmp_path / 'bad.yaml', grid=grid),
                      '--out', str(out)]) == 1
    err = capsys.readouterr().err
    assert 'trial 1 (weights.stage.R=[1000, 1000])' in err and 'weight R' in err
    assert not out.exists()


def test_existing_output_folder_is_refused(tmp_path, capsys):
    out = tmp_path / 'out'
    out.mkdir()
    (out / 'results.csv').write_text('earlier sweep\n')
    assert tune.main(['--config', _config(tmp_path / 'ok.yaml'), '--out', str(out)]) == 1
    assert 'already exists and is not empty' in capsys.readouterr().err
    assert (out / 'results.csv').read_text() == 'earlier sweep\n'


def test_shipped_example_is_valid_six_trials():
    from srbmpc_ros.tools.tune_config import load_config
    config = load_config('example')
    assert len(config.trials) == 6
    assert {name for _node, name, _values in config.grid} == {'weights.stage.R', 'gait'}


# ---- a 2-trial sweep ---------------------------------------------------------------------
@pytest.fixture(scope='module')
def sweep(tmp_path_factory):
    """srbmpc_tune on 2 trials of SIM_S (its stdout captured)."""
    root = tmp_path_factory.mktemp('tune')
    out = root / 'out'
    config = _config(root / 'sweep.yaml', parameters={'gait_scheduler_node': {'gait': 'trot'}})
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        code = tune.main(['--config', config, '--out', str(out)])
    return {'out': out, 'code': code, 'lines': stdout.getvalue().splitlines()}


@pytest.mark.ros
def test_sweep_writes_a_row_per_trial_with_numbers(sweep):
    assert sweep['code'] == 0, sweep['lines']
    with open(sweep['out'] / 'results.csv', newline='') as stream:
        rows = list(csv.DictReader(stream))
    assert [row['trial'] for row in rows] == ['1', '2']
    assert [row['weights.stage.R'] for row in rows] == ['[300, 300, 300]', '[3000, 3000, 3000]']
    for row in rows:
        # every figure the run produces data for is a number (never NaN, never empty)
        for name, _meaning in COLUMNS:
            if name in ('fell', 'fell_at_s'):
                continue
            value = float(row[name])
            assert math.isfinite(value), (name, row[name])
        assert row['fell'] == 'no' and row['fell_at_s'] == '' and row['error'] == ''
        assert abs(float(row['sim_s']) - SIM_S) <= 0.02
        assert int(row['timeouts']) == 0 and int(row['qp_failures']) == 0
        assert 0.0 < float(row['solve_median_ms']) <= float(row['solve_p99_ms'])
        assert float(row['rtf']) > 0 and float(row['wall_s']) > 0
        assert float(row['cmd_speed_mps']) == pytest.approx(0.3, abs=0.01)
        # 0.5 s of trot from a stand: the body is up and moving forward
        assert 0.3 * 0.2 < float(row['speed_mps']) < 0.3 * 1.5
        assert float(row['min_height_m']) > 0.15


@pytest.mark.ros
def test_markdown_table_has_both_rows(sweep):
    text = (sweep['out'] / 'results.md').read_text()
    rows = [line for line in text.splitlines() if line.startswith('| ') and
            line.split('|')[1].strip().isdigit()]
    assert len(rows) == 2
    assert '| 1 | [300, 300, 300] |' in rows[0] and '| 2 | [3000, 3000, 3000] |' in rows[1]
    assert 'nan' not in text.lower()
    assert 'calibration_s' in text and 'Sweep wall time' in text


@pytest.mark.ros
def test_each_trial_is_recorded_with_its_own_parameter_value(sweep):
    from rosbags.rosbag2 import Reader
    for number, weights in zip((1, 2), WEIGHTS):
        bag = sweep['out'] / f'trial_{number:02d}' / 'bag'
        with Reader(bag) as reader:
            counts = {c.topic: c.msgcount for c in reader.connections}
        assert counts['/ground_truth/odom'] > 0 and counts['/mpc/status'] > 0
        params = yaml.safe_load((bag / 'parameters.yaml').read_text())
        assert params['/mpc_node']['ros__parameters']['weights.stage.R'] == weights


@pytest.mark.ros
def test_progress_line_per_trial(sweep):
    progress = [line for line in sweep['lines'] if line.startswith('trial ')]
    assert len(progress) == 2
    assert progress[0].startswith('trial 1/2: weights.stage.R=[300, 300, 300]: speed ')
    assert progress[1].startswith('trial 2/2: weights.stage.R=[3000, 3000, 3000]: speed ')
    assert all(line.endswith(' s') for line in progress)
