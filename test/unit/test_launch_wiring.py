"""The launch file (separate processes) and bringup (one process) take their wiring from one
place: with stand-ins for launch / launch_ros (not installable here), the launch file's nodes,
names and parameters are exactly nodes/wiring.py's for each backend and mode."""
import importlib.util
import sys
import types
from pathlib import Path

import pytest

from srbmpc_ros.errors import ConfigError
from srbmpc_ros.nodes.wiring import wiring

LAUNCH = Path(__file__).resolve().parents[2] / 'launch' / 'srbmpc.launch.py'


class _Config:
    values = {}

    def __init__(self, name):
        self.name = name

    def perform(self, context):
        return context[self.name]


class _Node:
    def __init__(self, **kwargs):
        self.kwargs = kwargs


def _launch_module(monkeypatch):
    fakes = {
        'launch': types.SimpleNamespace(LaunchDescription=list),
        'launch.actions': types.SimpleNamespace(
            DeclareLaunchArgument=lambda name, **kw: (name, kw.get('default_value')),
            OpaqueFunction=lambda function: function),
        'launch.substitutions': types.SimpleNamespace(LaunchConfiguration=_Config),
        'launch_ros': types.SimpleNamespace(),
        'launch_ros.actions': types.SimpleNamespace(Node=_Node),
    }
    for name, module in fakes.items():
        monkeypatch.setitem(sys.modules, name, module)
    spec = importlib.util.spec_from_file_location('srbmpc_launch', LAUNCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize('backend, mode', [('sim', ''), ('sim', 'realtime'),
                                           ('hardware', '')])
def test_launch_nodes_are_the_wiring(monkeypatch, backend, mode):
    module = _launch_module(monkeypatch)
    description = module.generate_launch_description()
    defaults = dict(item for item in description if isinstance(item, tuple))
    assert defaults == {'robot': 'panther', 'backend': 'sim', 'mode': '', 'gait': 'trot',
                        'gui': 'false'}
    context = {**defaults, 'backend': backend, 'mode': mode}
    nodes = module._nodes(context)
    wired = wiring(backend, mode, 'panther')
    assert [n.kwargs['name'] for n in nodes] == list(wired.nodes)
    assert [n.kwargs['executable'] for n in nodes] == list(wired.nodes)
    for node in nodes:
        name = node.kwargs['name']
        params = node.kwargs['parameters'][0]
        assert params['use_sim_time'] == wired.parameters[name]['use_sim_time']
        assert params['robot'] == 'panther'
        assert params['mode'] == wired.mode
    assert wired.use_sim_time == (backend == 'sim')


def test_hardware_in_lockstep_is_refused_with_the_reason():
    with pytest.raises(ConfigError, match='does not wait'):
        wiring('hardware', 'lockstep')
    assert wiring('hardware', '', hil=True).mode == 'lockstep'      # the rehearsal
    assert wiring('sim').mode == 'lockstep' and wiring('hardware').mode == 'realtime'
    with pytest.raises(ConfigError, match='backend'):
        wiring('moon')
