"""srbmpc_record as a user runs it: refusals, recording another process's topics until
SIGTERM or --duration, QoS matching each publisher, the bag readable afterwards."""
import signal

import pytest
import yaml
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from cli_harness import Publishers, tool
from srbmpc_ros.nodes.node_base import RELIABLE
from srbmpc_ros.tools import record

pytestmark = [pytest.mark.ros, pytest.mark.filterwarnings('ignore::DeprecationWarning:lark')]


def test_existing_out_is_refused(tmp_path, capsys):
    assert record.main(['--out', str(tmp_path), '--duration', '1']) == 1
    err = capsys.readouterr().err
    assert 'refused' in err and 'already exists' in err and str(tmp_path) in err


def test_unknown_topic_is_refused_with_the_reason(tmp_path, capsys):
    out = tmp_path / 'bag'
    assert record.main(['--out', str(out), '--topics', 'joint_states', '/no_such/topic',
                        '--discovery-timeout', '0.3']) == 1
    err = capsys.readouterr().err
    assert "unknown topic '/no_such/topic'" in err and 'not in the stack contract' in err
    assert not out.exists()
    assert record.main(['--out', str(out), '--topics', '/x:not_a_type']) == 1
    assert 'pkg/msg/Type' in capsys.readouterr().err


@pytest.fixture
def publishers():
    pub = Publishers()
    joints = pub.node.create_publisher(JointState, 'joint_states', RELIABLE)
    chatter = pub.node.create_publisher(String, '/cli_test/chatter', qos_profile_sensor_data)
    pub.every(0.01, joints, lambda: JointState(name=['a'], position=[1.0], velocity=[0.0]))
    pub.every(0.02, chatter, lambda: String(data='hello'))
    yield pub, joints, chatter
    pub.close()


def _bag_counts(bag):
    from rosbags.rosbag2 import Reader
    with Reader(bag) as reader:
        return {c.topic: c.msgcount for c in reader.connections}


def test_records_until_sigterm_with_each_publishers_qos(tmp_path, publishers):
    pub, joints, chatter = publishers
    bag = tmp_path / 'bag'
    process = tool('record', '--out', str(bag), '--topics', 'joint_states', '/cli_test/chatter',
                   '--discovery-timeout', '10')
    # the recorder matched both publishers (discovery across processes: budget 20 s)
    matched = pub.spin_until(lambda: joints.get_subscription_count() > 0 and
                             chatter.get_subscription_count() > 0, 20.0)
    if not matched:
        pytest.fail(f'recorder never subscribed: {process.finish(0.1)}')
    pub.spin_for(1.0)
    process.send_signal(signal.SIGTERM)
    rc, out, err = pub.wait_exit(process, 20.0)
    assert rc == 0, err
    assert 'stopped (SIGTERM)' in out
    counts = _bag_counts(bag)
    # >= half the messages published in the 1 s after matching (100 Hz and 50 Hz)
    assert counts['/joint_states'] >= 50 and counts['/cli_test/chatter'] >= 25, counts
    recording = yaml.safe_load((bag / 'recording.yaml').read_text())
    assert recording['topics']['/joint_states']['qos'] == 'reliable/volatile'
    assert recording['topics']['/cli_test/chatter']['qos'] == 'best_effort/volatile'
    assert recording['topics']['/cli_test/chatter']['type'] == 'std_msgs/msg/String'
    params = yaml.safe_load((bag / 'parameters.yaml').read_text())
    assert '/cli_test_publisher' in params


def test_duration_stops_the_recording(tmp_path, publishers):
    pub, joints, _ = publishers
    bag = tmp_path / 'bag'
    process = tool('record', '--out', str(bag), '--topics', 'joint_states', '--duration', '3')
    rc, out, err = pub.wait_exit(process, 60.0)
    assert rc == 0, err
    assert 'stopped (duration) after 3.' in out
    assert (bag / 'metadata.yaml').is_file() and (bag / 'version.yaml').is_file()
    assert set(_bag_counts(bag)) <= {'/joint_states'}
