"""config/plotjuggler/srbmpc.xml names only real signals: every curve is a topic of the
stack contract and a field path of its message type (PlotJuggler's naming)."""
import importlib
import re
import xml.etree.ElementTree as ElementTree

import pytest

from srbmpc_ros.core.robot import load_robot
from srbmpc_ros.nodes import topics
from srbmpc_ros.resources import config_path

pytestmark = pytest.mark.ros

LAYOUT = config_path('plotjuggler', 'srbmpc.xml')
# values of the per-tick mpc/status entry (mpc_node._publish_status, README topic table)
MPC_STATUS_KEYS = {'status', 'solve_ms', 'iterations', 'safe_stance', 'plan_stamp_ns', 'gait'}
ARRAY_SIZES = {('/grf', 'effort'): 12, ('/ground_truth/foot_forces', 'effort'): 12,
               ('/contact_plan', 'positions'): 4}


def _class(type_name):
    package, name = type_name.split('/')[0], type_name.split('/')[-1]
    return getattr(importlib.import_module(f'{package}.msg'), name)


def _resolve(topic, msg_class, segments):
    """Walk the segments through the message fields; raise AssertionError if one is not."""
    current = msg_class
    for depth, segment in enumerate(segments):
        match = re.fullmatch(r'(\w+)(?:\[(\d+)\])?', segment)
        assert match, segment
        name, index = match.group(1), match.group(2)
        if current is not None and current.__name__ == 'Quaternion' and \
                depth == len(segments) - 1 and name in ('roll', 'pitch', 'yaw'):
            return
        fields = current.get_fields_and_field_types()
        assert name in fields, f'{topic}: no field {name!r} in {current.__name__}'
        kind = fields[name]
        is_array = kind.startswith('sequence<') or kind.endswith(']')
        assert (index is not None) == is_array, f'{topic}: {segment} vs {kind}'
        if index is not None and (topic, name) in ARRAY_SIZES:
            assert int(index) < ARRAY_SIZES[(topic, name)], f'{topic}: {segment}'
        inner = re.sub(r'^sequence<(.*)>$', r'\1', kind).split('[')[0]
        current = _class(inner) if '/' in inner else None
    assert current is None, f'{topic}: {"/".join(segments)} ends on a message'


def test_every_curve_is_a_field_of_a_stack_topic():
    root = ElementTree.parse(LAYOUT).getroot()
    curves = [c.get('name') for c in root.iter('curve')]
    contract = {topics.fully_qualified(t.name): t.type for t in topics.TOPICS}
    joints = set(load_robot('panther').description['joints'])
    used = set()
    for curve in curves:
        topic = max((t for t in contract if curve.startswith(t + '/')), key=len, default=None)
        assert topic, f'{curve} is not on a stack topic'
        used.add(topic)
        rest = curve[len(topic) + 1:].split('/')
        type_name = contract[topic]
        if type_name == 'sensor_msgs/msg/JointState':
            assert rest[0] in joints and rest[1] in ('position', 'velocity', 'effort'), curve
        elif type_name == 'diagnostic_msgs/msg/DiagnosticArray':
            assert '/'.join(rest[:-1]) == 'mpc_node/tick' and rest[-1] in MPC_STATUS_KEYS, curve
        else:
            _resolve(topic, _class(type_name), rest)
    # the signals of srbmpc_plot are all there
    assert {'/grf', '/ground_truth/odom', '/mpc/reference', '/joint_states', '/mpc/status',
            '/state_estimate', '/contact_plan'} <= used
    tabs = [t.get('tab_name') for t in root.iter('Tab')]
    assert tabs == ['GRF', 'Body', 'Joint torques', 'MPC', 'Estimator']
