"""The paper's Sec. III-A simulations, closed loop in the single-rigid-body simulator.

Thresholds are the issue's acceptance criteria, for the default formulation (vecR).
"""
import csv
import json
import functools

import numpy as np
import pytest

from srbmpc_ros.sim.scenario import load_scenario
from srbmpc_ros.sim.srb_output import CSV_COLUMNS, summarize
from srbmpc_ros.sim.srb_sim import run
from srbmpc_ros.tools.srb_sim_cli import main as srb_sim_main

LATERAL_HEIGHT_TOL_M = 0.01
TROT_ORIENTATION_TOL_DEG = 2.0
TROT_SPEED_TOL = 0.03
BOUND_SPEED_TOL = 0.05
BOUND_TOUCHDOWN_PITCH_TOL_RAD = 0.01


@functools.lru_cache(maxsize=None)
def outcome(name, **overrides):
    result = run(load_scenario(name, **overrides))
    return result, summarize(result)


def test_trot_tracks_within_a_centimetre_and_two_degrees():
    result, summary = outcome('trot')
    assert not summary['fell'] and summary['qp_failures'] == 0
    _, lateral, height = summary['max_abs_position_error_m']
    assert lateral <= LATERAL_HEIGHT_TOL_M, summary
    assert height <= LATERAL_HEIGHT_TOL_M, summary
    assert summary['max_orientation_error_deg'] <= TROT_ORIENTATION_TOL_DEG, summary
    vx = summary['mean_velocity_last_2s_mps'][0]
    assert abs(vx - 0.3) <= TROT_SPEED_TOL * 0.3, summary
    assert np.all(np.isfinite(result.u))


def test_trot_with_the_eta_formulation_meets_the_same_thresholds():
    _, summary = outcome('trot', formulation='eta')
    assert not summary['fell'] and summary['qp_failures'] == 0
    assert max(summary['max_abs_position_error_m'][1:]) <= LATERAL_HEIGHT_TOL_M
    assert summary['max_orientation_error_deg'] <= TROT_ORIENTATION_TOL_DEG
    assert abs(summary['mean_velocity_last_2s_mps'][0] - 0.3) <= TROT_SPEED_TOL * 0.3


def test_trot_with_table_two_weights_walks():
    _, summary = outcome('trot_table2')
    assert not summary['fell'] and summary['qp_failures'] == 0
    assert abs(summary['mean_velocity_last_2s_mps'][0] - 0.3) <= TROT_SPEED_TOL * 0.3


def test_bound_settles_on_a_periodic_pitch_orbit_at_one_metre_per_second():
    result, summary = outcome('bound')
    assert not summary['fell'] and summary['qp_failures'] == 0
    assert len(summary['front_touchdown_pitch_rad']) >= 5
    assert summary['touchdown_pitch_max_step_rad'] < BOUND_TOUCHDOWN_PITCH_TOL_RAD, summary
    vx = summary['mean_velocity_last_2s_mps'][0]
    assert abs(vx - 1.0) <= BOUND_SPEED_TOL, summary
    # the body does pitch: this is a bound, not a trot
    assert summary['pitch_amplitude_rad'] > 0.1


def test_stand_recovers_from_a_lateral_push():
    result, summary = outcome('stand_push')
    assert not summary['fell'] and summary['qp_failures'] == 0
    final_error = np.abs(result.x[-1, 0:3] - result.ref_p[-1])
    assert final_error.max() < 0.005
    # the push did move the body
    assert summary['max_abs_position_error_m'][1] > 0.005


@pytest.mark.parametrize('name, speed', [('pace', 0.4), ('gallop', 0.8), ('pronk', 0.3)])
def test_other_gaits_run_at_moderate_speed_without_falling(name, speed):
    _, summary = outcome(name)
    assert not summary['fell'] and summary['qp_failures'] == 0
    assert abs(summary['mean_velocity_last_2s_mps'][0] - speed) <= 0.1 * speed


def test_cli_writes_the_documented_outputs(tmp_path):
    assert srb_sim_main(['--scenario', 'stand_push', '--out', str(tmp_path)]) == 0
    with open(tmp_path / 'trajectory.csv', newline='') as stream:
        header = stream.readline().strip()
        assert header == ','.join(CSV_COLUMNS)
        assert ' ' not in header
        rows = list(csv.reader(stream))
    t = np.array([float(r[0]) for r in rows])
    np.testing.assert_allclose(np.diff(t), 1e-3, atol=1e-9)      # fixed 1 kHz
    assert t[0] == 0.0 and t[-1] == pytest.approx(4.0)
    summary = json.loads((tmp_path / 'summary.json').read_text())
    for key in ('max_abs_position_error_m', 'rms_position_error_m',
                'max_orientation_error_deg', 'rms_orientation_error_deg',
                'mean_velocity_last_2s_mps', 'solve_ms_median', 'solve_ms_p99',
                'qp_failures', 'fell'):
        assert key in summary
    assert list(tmp_path.glob('*.png'))


def test_cli_refuses_a_bad_scenario_with_a_message(tmp_path, capsys):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('name: bad\ncontroller: pid\nduration_s: 1\n')
    assert srb_sim_main(['--scenario', str(bad), '--out', str(tmp_path / 'o')]) == 2
    assert "controller must be 'mpc' or 'open_loop'" in capsys.readouterr().err
