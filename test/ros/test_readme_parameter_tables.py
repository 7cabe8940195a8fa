"""The README's parameter tables are the contract: they list exactly what the nodes declare,
with the declared defaults and read-only flags."""
import re
from pathlib import Path

import pytest

pytest.importorskip('rclpy', reason='the parameter tables import rcl_interfaces')
from srbmpc_ros.nodes import parameters as P  # noqa: E402

README = Path(__file__).resolve().parents[2] / 'README.md'
TABLES = {'sim_node': P.SIM, 'state_estimator_node': P.ESTIMATOR,
          'gait_scheduler_node': P.SCHEDULER, 'mpc_node': P.MPC,
          'leg_controller_node': P.LEG_CONTROLLER, 'bringup': P.BRINGUP,
          'hardware_interface_node': P.HARDWARE}


def readme_rows(node):
    text = README.read_text(encoding='utf-8')
    match = re.search(rf'^#### {node}\n(.*?)(?=^#|\Z)', text, re.M | re.S)
    assert match, f'README has no parameter table for {node}'
    rows = {}
    for line in match.group(1).splitlines():
        cells = [c.strip() for c in line.strip().strip('|').split('|')]
        if len(cells) >= 6 and cells[0].startswith('`'):
            rows[cells[0].strip('`')] = cells
    return rows


@pytest.mark.parametrize('node', sorted(TABLES))
def test_readme_table_lists_every_declared_parameter_with_its_default(node):
    rows = readme_rows(node)
    declared = {p.name: p for p in TABLES[node]}
    assert set(rows) == set(declared), (sorted(set(rows) ^ set(declared)))
    for name, param in declared.items():
        cells = rows[name]
        assert cells[2] == repr(param.default) or cells[2] == str(param.default), (name, cells)
        assert cells[4] == ('yes' if param.read_only else 'no'), (name, cells)
