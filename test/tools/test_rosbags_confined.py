"""Only the tools import rosbags: the core and the nodes run without it."""
import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[2] / 'srbmpc_ros'


def _imports(path: Path):
    for node in ast.walk(ast.parse(path.read_text(encoding='utf-8'))):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.module


def test_rosbags_is_imported_by_the_tools_only():
    users = {path.relative_to(PACKAGE).as_posix() for path in PACKAGE.rglob('*.py')
             if any(name.split('.')[0] == 'rosbags' for name in _imports(path))}
    assert users, 'the recorder must use rosbags'
    assert all(user.startswith('tools/') for user in users), sorted(users)
    # the echo tool and the parameter snapshot work without rosbags too
    assert not users & {'tools/echo.py', 'tools/ros_graph.py', 'tools/run_snapshot.py',
                        'tools/msg_yaml.py', 'tools/run_data.py', 'tools/run_plots.py'}
