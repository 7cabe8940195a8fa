"""srbmpc_bench and srbmpc_bench_stack write the documented JSON (short runs: figures are
not asserted)."""
import json
import subprocess
import sys

import pytest

from srbmpc_ros.core.mpc import MpcSettings

KEYS = {'horizon', 'solver', 'formulation', 'load', 'median_ms', 'p99_ms', 'max_ms',
        'linearize_ms_median', 'solve_ms_median', 'iterations_median', 'max_grf_error_N'}


def test_bench_json_has_one_entry_per_configuration_with_the_default_solver_first(tmp_path):
    out = tmp_path / 'bench.json'
    result = subprocess.run(
        [sys.executable, '-m', 'srbmpc_ros.tools.bench', '--horizons', '7', '--ticks', '20',
         '--repeats', '1', '--loads', 'idle', '--json', str(out)],
        capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-2000:]
    data = json.loads(out.read_text())
    assert 'machine' in data
    entries = data['results']
    assert {(e['formulation'], e['solver']) for e in entries} == {
        (f, s) for f in ('vecR', 'eta') for s in ('osqp', 'daqp', 'osqp_rebuild')}
    for entry in entries:
        assert KEYS <= set(entry), KEYS - set(entry)
        assert entry['horizon'] == 7 and entry['load'] == 'idle'
        assert entry['max_grf_error_N'] < 0.5
    for formulation in ('vecR', 'eta'):
        first = next(e for e in entries if e['formulation'] == formulation)
        assert first['solver'] == MpcSettings().solver
    vecr = next(e for e in entries if e['formulation'] == 'vecR')
    assert vecr['qp_size'] == {'variables': 210, 'equalities': 126, 'inequalities': 168}


SETUP_MODES = {('one_process', 'lockstep'), ('one_process', 'realtime'),
               ('separate_processes', 'lockstep'), ('separate_processes', 'realtime'),
               ('core_only', 'lockstep')}
ROW_FIGURES = ('rtf', 'latency_median_ms', 'latency_p99_ms', 'deadline_miss_fraction')


def _no_nan(name):
    raise ValueError(f'{name} in the JSON')


# Slow tier, not for its length (about 25 s): on a loaded machine its separate-process
# lock-step row can stall at start-up (17 December, CI with a CPU burner: the sim waited
# the 10 s lock-step timeout at t = 0.004 s for a command that did not come, and the row
# timed out with "the sim did not step"; 3 failures in about 9 runs). That is a bug of the
# separate-process lock-step start, open; the schema check must not hide behind it in CI.
@pytest.mark.slow
@pytest.mark.ros
def test_bench_stack_quick_run_writes_the_documented_json(tmp_path):
    """srbmpc_bench_stack --quick (0.3 s runs; the figures are not asserted, the schema is):
    every (setup, mode) of issue 8 item 5, its default row first, finite figures, and the
    target ratios computed from those rows."""
    pytest.importorskip('rclpy')
    pytest.importorskip('pybullet')
    out = tmp_path / 'bench_stack.json'
    result = subprocess.run(
        [sys.executable, '-m', 'srbmpc_ros.tools.bench_stack', '--quick', '--json', str(out)],
        capture_output=True, text=True, timeout=240)
    assert result.returncode == 0, result.stderr[-3000:]
    data = json.loads(out.read_text(), parse_constant=_no_nan)
    assert len(data['load_average']) == 3
    assert isinstance(data['calibration_s'], float) and data['calibration_s'] > 0.0
    rows = data['results']
    assert {(r['setup'], r['mode']) for r in rows} == SETUP_MODES
    for row in rows:
        assert row['design'] == 'working tree'
        assert 'error' not in row, (row['setup'], row['mode'], row.get('error'))
        for name in ROW_FIGURES:
            assert isinstance(row[name], float), (name, row)
        assert row['rtf'] > 0.0 and row['latency_median_ms'] >= 0.0
        assert row['latency_p99_ms'] >= row['latency_median_ms']
        assert 0.0 <= row['deadline_miss_fraction'] <= 1.0
        if row['mode'] == 'lockstep':
            assert row['deadline_miss_fraction'] == 0.0, row   # lock-step answers every sample
        else:
            assert isinstance(row['sustained'], bool)
    for setup, mode in SETUP_MODES:
        first = next(r for r in rows if (r['setup'], r['mode']) == (setup, mode))
        assert 'variant' not in first, first
        if mode == 'realtime':
            assert first['real_time_factor'] == 1.0
            assert setup in data['realtime']
    ratio = next(t for t in data['targets'] if t['target'] ==
                 'one_process lockstep rtf / core_only rtf')
    one = next(r for r in rows if r['setup'] == 'one_process')
    core = next(r for r in rows if r['setup'] == 'core_only')
    assert ratio['value'] == pytest.approx(one['rtf'] / core['rtf'])
    assert ratio['met'] == (ratio['value'] >= 0.5)
    assert 'one_process lockstep rtf / core_only rtf' in result.stdout
