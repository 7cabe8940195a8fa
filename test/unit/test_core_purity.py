"""The core stays pure: importing every core module works with rclpy, pybullet and can blocked."""
import subprocess
import sys
from pathlib import Path

import srbmpc_ros.core

CORE = Path(srbmpc_ros.core.__file__).parent
BLOCKER = """
import sys, importlib.abc
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name.split('.')[0] in ('rclpy', 'pybullet', 'pybullet_data', 'can', 'casadi'):
            raise ImportError('blocked in the pure core: ' + name)
        return None
sys.meta_path.insert(0, Block())
import importlib
for module in MODULES:
    importlib.import_module(module)
print('ok', len(MODULES))
"""


def test_core_modules_import_without_ros_pybullet_can_or_casadi():
    modules = [f'srbmpc_ros.core.{p.stem}' for p in sorted(CORE.glob('*.py'))
               if p.stem != '__init__']
    assert len(modules) >= 10
    code = f'MODULES = {modules!r}\n' + BLOCKER
    result = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == f'ok {len(modules)}'
