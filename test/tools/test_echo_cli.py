"""srbmpc_echo as a user runs it: YAML of a published message, the receive rate near the
publisher's, exit 0 on Ctrl-C, exit 1 with the reason when the topic never appears."""
import re
import signal

import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from sensor_msgs.msg import JointState

from cli_harness import Publishers, tool
from srbmpc_ros.nodes.node_base import RELIABLE

pytestmark = [pytest.mark.ros, pytest.mark.filterwarnings('ignore::DeprecationWarning:lark')]

RATE_HZ = 50.0


def _joint_state():
    msg = JointState(name=['FL_knee', 'FR_knee'], position=[-1.25, 0.5], velocity=[0.0, 2.0])
    msg.header.stamp.sec, msg.header.frame_id = 7, 'base_link'
    return msg


def _status():
    status = DiagnosticStatus(level=DiagnosticStatus.WARN, name='mpc_node/tick',
                              values=[KeyValue(key='solve_ms', value='0.712')])
    return DiagnosticArray(status=[status])


@pytest.fixture(scope='module')
def publishers():
    pub = Publishers('echo_test_publisher')
    joints = pub.node.create_publisher(JointState, '/echo_test/joint_states', RELIABLE)
    status = pub.node.create_publisher(DiagnosticArray, '/echo_test/status', RELIABLE)
    pub.every(1.0 / RATE_HZ, joints, _joint_state)
    pub.every(0.1, status, _status)
    yield pub
    pub.close()


def test_once_prints_the_message_as_yaml(publishers):
    rc, out, err = publishers.wait_exit(tool('echo', '/echo_test/joint_states', '--once',
                                             '--timeout', '20'), 40.0)
    assert rc == 0, err
    document = yaml.safe_load(out.split('---')[0])
    assert document['header'] == {'stamp': {'sec': 7, 'nanosec': 0}, 'frame_id': 'base_link'}
    assert document['name'] == ['FL_knee', 'FR_knee']
    assert document['position'] == [-1.25, 0.5] and document['velocity'] == [0.0, 2.0]
    assert document['effort'] == []
    assert out.rstrip().endswith('---')


def test_nested_messages_and_byte_fields(publishers):
    rc, out, err = publishers.wait_exit(tool('echo', 'echo_test/status', '--once',
                                             '--timeout', '20'), 40.0)
    assert rc == 0, err
    status = yaml.safe_load(out.split('---')[0])['status'][0]
    assert status['level'] == 1 and status['name'] == 'mpc_node/tick'
    assert status['values'] == [{'key': 'solve_ms', 'value': '0.712'}]


def test_rate_is_near_the_publishers(publishers):
    rc, out, err = publishers.wait_exit(tool('echo', '/echo_test/joint_states', '--rate',
                                             '--once', '--period', '2', '--timeout', '20'),
                                        60.0)
    assert rc == 0, err
    rate = float(re.search(r'average rate: ([0-9.]+)', out).group(1))
    stats = re.search(r'min: ([0-9.]+)s max: ([0-9.]+)s std dev: ([0-9.]+)s window: (\d+)', out)
    assert stats, out
    # the publisher's timer runs at 50 Hz; a loaded machine delays some ticks (+-25 %)
    assert 0.75 * RATE_HZ <= rate <= 1.25 * RATE_HZ, out
    assert float(stats.group(1)) <= 1.0 / rate <= float(stats.group(2))
    assert int(stats.group(4)) >= 20


def test_ctrl_c_exits_zero(publishers):
    process = tool('echo', '/echo_test/joint_states', '--timeout', '20')
    # interrupt once it printed messages (discovery across processes: budget 30 s)
    assert publishers.spin_until(lambda: process.out.count('---') >= 3, 30.0), process.err
    process.send_signal(signal.SIGINT)
    rc, out, err = publishers.wait_exit(process, 20.0)
    assert rc == 0, err
    assert 'Traceback' not in err
    assert yaml.safe_load(out.split('---')[0])['name'] == ['FL_knee', 'FR_knee']


def test_missing_topic_exits_one_with_the_reason(publishers):
    rc, out, err = publishers.wait_exit(tool('echo', '/echo_test/nobody', '--timeout', '1'),
                                        30.0)
    assert rc == 1
    assert "topic '/echo_test/nobody' has no publisher after 1 s" in err
