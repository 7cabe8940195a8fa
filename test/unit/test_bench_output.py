"""srbmpc_bench writes the documented JSON (a short run: figures are not asserted)."""
import json
import subprocess
import sys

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
