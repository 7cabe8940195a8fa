"""`ros2 run` works: colcon (from PyPI) builds the package in a temporary copy, every
executable lands in install/srbmpc_ros/lib/srbmpc_ros/, and each node starts with its
defaults and stops on SIGINT. The hardware node (no CAN bus here) exits naming the missing
interface.

Set SRBMPC_TEST_ADD_STACK_SCRIPTS=1 to add the stack's console_scripts to the temporary
copy's setup.py (only while setup.py does not list them yet).
"""
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[2]
STACK_SCRIPTS = {
    'sim_node': 'srbmpc_ros.nodes.sim_node:main',
    'state_estimator_node': 'srbmpc_ros.nodes.state_estimator_node:main',
    'gait_scheduler_node': 'srbmpc_ros.nodes.gait_scheduler_node:main',
    'mpc_node': 'srbmpc_ros.nodes.mpc_node:main',
    'leg_controller_node': 'srbmpc_ros.nodes.leg_controller_node:main',
    'bringup': 'srbmpc_ros.nodes.bringup:main',
    'srbmpc_stack_demo': 'srbmpc_ros.tools.stack_demo:main',
    'srbmpc_bench_stack': 'srbmpc_ros.tools.bench_stack:main',
}
NODES = ('sim_node', 'state_estimator_node', 'gait_scheduler_node', 'mpc_node',
         'leg_controller_node', 'bringup')
HARDWARE_NODE = ROOT / 'srbmpc_ros' / 'nodes' / 'hardware_interface_node.py'


@pytest.fixture(scope='module')
def install(tmp_path_factory):
    colcon = shutil.which('colcon') or str(Path(sys.executable).with_name('colcon'))
    if not Path(colcon).exists():
        pytest.skip('colcon is not installed (pip install colcon-common-extensions)')
    work = tmp_path_factory.mktemp('colcon')
    source = work / 'src' / 'srbmpc_ros'
    shutil.copytree(ROOT, source, ignore=shutil.ignore_patterns(
        '.venv', '.git', 'build', 'install', 'log', '*.egg-info', '__pycache__', 'out',
        '.pytest_cache'))
    setup = source / 'setup.py'
    text = setup.read_text()
    missing = [name for name in STACK_SCRIPTS if not re.search(rf"'{name}\s*=", text)]
    if missing and os.environ.get('SRBMPC_TEST_ADD_STACK_SCRIPTS') == '1':
        lines = ''.join(f"    '{n} = {STACK_SCRIPTS[n]}',\n" for n in missing)
        text = text.replace('CONSOLE_SCRIPTS = [\n', 'CONSOLE_SCRIPTS = [\n' + lines, 1)
        setup.write_text(text)
        missing = []
    assert not missing, f'setup.py lacks console_scripts entries for {missing}'
    result = subprocess.run([colcon, 'build', '--packages-select', 'srbmpc_ros'], cwd=work,
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    return work / 'install'


def _env(install):
    env = dict(os.environ)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    site = next((install / 'srbmpc_ros' / 'lib').glob('python3*/site-packages'))
    env['PYTHONPATH'] = os.pathsep.join([str(site), env.get('PYTHONPATH', '')])
    env['AMENT_PREFIX_PATH'] = os.pathsep.join([str(install / 'srbmpc_ros'),
                                                env.get('AMENT_PREFIX_PATH', '')])
    return env


def test_every_executable_is_installed_where_ros2_run_looks(install):
    lib = install / 'srbmpc_ros' / 'lib' / 'srbmpc_ros'
    for name in STACK_SCRIPTS:
        assert (lib / name).is_file(), f'{name} missing from {lib}'
    assert (install / 'srbmpc_ros' / 'share' / 'ament_index' / 'resource_index' / 'packages'
            / 'srbmpc_ros').is_file()
    assert (install / 'srbmpc_ros' / 'share' / 'srbmpc_ros' / 'launch'
            / 'srbmpc.launch.py').is_file()


#: the longest a node may take to appear on the graph: a budget for a loaded machine (imports
#: of scipy, pybullet and rclpy), not a threshold
STARTUP_BUDGET_S = 120.0


def _appears_on_the_graph(node_name: str, process, budget_s: float) -> bool:
    """Whether node_name shows up on the ROS graph before the process ends or budget_s."""
    import rclpy
    context = rclpy.Context()
    rclpy.init(context=context)
    probe = rclpy.create_node('colcon_build_probe', context=context)
    try:
        deadline = time.monotonic() + budget_s
        while time.monotonic() < deadline and process.poll() is None:
            if node_name in probe.get_node_names():
                return True
            time.sleep(0.1)
        return False
    finally:
        probe.destroy_node()
        rclpy.shutdown(context=context)


@pytest.mark.parametrize('name', NODES)
def test_each_node_starts_with_its_defaults(install, name, tmp_path):
    exe = install / 'srbmpc_ros' / 'lib' / 'srbmpc_ros' / name
    process = subprocess.Popen([str(exe)], env=_env(install), cwd=tmp_path,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        # up = on the ROS graph (bringup: its nodes), however long the imports take on a
        # loaded machine; a SIGINT during the imports would end it with a traceback
        expected = 'mpc_node' if name == 'bringup' else name
        assert _appears_on_the_graph(expected, process, STARTUP_BUDGET_S), \
            f'{name} not on the graph within {STARTUP_BUDGET_S} s (exit {process.poll()})'
        assert process.poll() is None, process.communicate()[1][-2000:]
    finally:
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
        try:
            _, err = process.communicate(timeout=15)
        except subprocess.TimeoutExpired:
            process.kill()
            pytest.fail(f'{name} did not stop on SIGINT')
    assert process.returncode == 0, err[-2000:]


@pytest.mark.skipif(not HARDWARE_NODE.exists(), reason='hardware_interface_node not written')
def test_hardware_backend_names_the_missing_can_interface(install, tmp_path):
    exe = install / 'srbmpc_ros' / 'lib' / 'srbmpc_ros' / 'bringup'
    result = subprocess.run([str(exe), '--ros-args', '-p', 'backend:=hardware'],
                            env=_env(install), cwd=tmp_path, capture_output=True, text=True,
                            timeout=60)
    assert result.returncode != 0
    assert 'CAN interface' in result.stderr and 'can0' in result.stderr, result.stderr[-2000:]
