"""srbmpc_plot on a single-rigid-body trajectory.csv: the same RunData and figures as a bag,
and the helpers the figures rest on (friction-cone margin, stamp matching, log-map error)."""
import numpy as np
import pytest
import yaml

from srbmpc_ros.core import so3
from srbmpc_ros.resources import config_path
from srbmpc_ros.sim.srb_output import CSV_COLUMNS
from srbmpc_ros.tools import plot, srb_sim_cli
from srbmpc_ros.tools.run_data import friction_margin, ground_normal, load_srb_csv, nearest
from srbmpc_ros.tools.run_plots import _log_errors_deg

SIM_S = 1.0


@pytest.fixture(scope='module')
def srb_run(tmp_path_factory):
    """`srbmpc_srb_sim --scenario trot` shortened to SIM_S."""
    root = tmp_path_factory.mktemp('srb_plot')
    scenario = yaml.safe_load(config_path('scenarios', 'trot.yaml').read_text())
    scenario['duration_s'] = SIM_S
    path = root / 'trot.yaml'
    path.write_text(yaml.safe_dump(scenario))
    assert srb_sim_cli.main(['--scenario', str(path), '--out', str(root / 'run'),
                             '--no-plots']) == 0
    return root / 'run'


def test_csv_becomes_the_run_structure(srb_run):
    data = load_srb_csv(srb_run / 'trajectory.csv')
    table = np.loadtxt(srb_run / 'trajectory.csv', delimiter=',', skiprows=1)
    assert np.allclose(data.truth.p_world, table[:, 1:4])
    assert np.allclose(data.reference.p_world[:, 0], table[:, CSV_COLUMNS.index('pd_x')])
    assert data.mu == pytest.approx(0.6) and data.mu_source == 'scenario trot'
    # one solve record per MPC tick of 20 ms (the trot's step), at the tick times
    assert data.tick_period_s == pytest.approx(0.02)
    assert len(data.solve.t_s) == round(SIM_S / 0.02)
    assert np.allclose(np.diff(data.solve.t_s), 0.02, atol=1e-6)
    assert np.all(data.solve.qp_status == 0)
    # forces only on scheduled stance feet
    swing = ~data.plan_contact.stance
    assert np.all(data.grf.forces_world[swing] == 0.0)


def test_plot_draws_the_srb_figures_and_notes_the_rest(srb_run, tmp_path, capsys):
    out = tmp_path / 'plots'
    assert plot.main([str(srb_run / 'trajectory.csv'), '--out', str(out)]) == 0
    for name in ('body_pose.png', 'grf.png', 'contacts.png', 'mpc_solve_time.png'):
        data = (out / name).read_bytes()
        assert data[:8] == b'\x89PNG\r\n\x1a\n' and len(data) > 15_000, name
    notes = (out / 'notes.txt').read_text()
    assert 'joint_torques.png skipped: the single-rigid-body simulator has no joints' in notes
    assert 'estimator.png skipped' in notes
    assert not (out / 'joint_torques.png').exists()
    assert 'joint_torques.png skipped' in capsys.readouterr().out
    # the folder holding trajectory.csv is read the same way
    assert plot.load_run(srb_run).source == 'srb_csv'


def test_unreadable_input_exits_one(tmp_path, capsys):
    assert plot.main([str(tmp_path / 'nothing'), '--out', str(tmp_path / 'o')]) == 1
    assert 'does not exist' in capsys.readouterr().err


def test_friction_margin_of_known_forces():
    mu, normal = 0.5, ground_normal(0.0)
    forces = np.array([[[0.0, 0.0, 100.0], [30.0, 40.0, 100.0], [60.0, 0.0, 100.0],
                        [0.0, 0.0, 0.0]]])
    # mu f_n - |f_t|: 50 - 0, 50 - 50, 50 - 60, 0
    assert np.allclose(friction_margin(forces, mu, normal), [[50.0, 0.0, -10.0, 0.0]])
    # on a slope, a force along the tilted normal is fully normal
    slope = 0.3
    n = ground_normal(slope)
    assert n @ np.array([0.0, 0.0, 1.0]) == pytest.approx(np.cos(slope))
    along = 80.0 * n
    assert friction_margin(along[None, None], mu, n)[0, 0] == pytest.approx(40.0)


def test_nearest_matches_stamps_within_tolerance():
    t_from = np.array([0.0, 0.01, 0.02, 0.03])
    index = nearest(t_from, np.array([0.0101, 0.0249, 0.5, -0.0004]), 0.001)
    assert index.tolist() == [1, -1, -1, 0]


def test_log_map_error_is_the_body_rotation_between_reference_and_state():
    rng = np.random.default_rng(3)
    R_ref = np.array([so3.exp(rng.normal(size=3)) for _ in range(5)])
    e = rng.normal(scale=0.2, size=(5, 3))
    R = np.array([a @ so3.exp(x) for a, x in zip(R_ref, e)])
    assert np.allclose(_log_errors_deg(R_ref, R), np.degrees(e), atol=1e-9)


def test_pyramid_margin_is_the_qp_constraint():
    from srbmpc_ros.tools.run_data import pyramid_margin
    forces = np.array([[[30.0, 40.0, 100.0], [50.0, 50.0, 100.0], [-60.0, 0.0, 100.0],
                        [0.0, 0.0, 0.0]]])
    # min(mu f_n - |f_x|, mu f_n - |f_y|) with mu 0.5: 10, 0, -10, 0; the circular margin
    # of the second force is 50 - 70.7 < 0 although the QP's pyramid holds
    assert np.allclose(pyramid_margin(forces, 0.5, ground_normal(0.0)), [[10, 0, -10, 0]])
    assert friction_margin(forces, 0.5, ground_normal(0.0))[0, 1] < -20.0
