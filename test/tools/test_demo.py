"""The demo's code path (what `make demo` runs, 1 s instead of 8): a trot, then a switch to
stand, recorded into a readable MCAP rosbag2 bag, plotted into PNGs, summarized in one line;
an earlier demo's outputs are not overwritten without --overwrite."""
import contextlib
import io
import json

import pytest
import yaml

from srbmpc_ros.tools import demo_stack

pytestmark = [pytest.mark.ros, pytest.mark.filterwarnings('ignore::DeprecationWarning:lark')]

SIM_S = 1.0
SWITCH_S = 0.6
FIGURES = ('body_pose.png', 'grf.png', 'contacts.png', 'joint_torques.png',
           'mpc_solve_time.png', 'estimator.png')


@pytest.fixture(scope='module')
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp('demo') / 'demo'
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        code = demo_stack.main(['--record', str(out), '--duration', str(SIM_S),
                                '--switch-at', str(SWITCH_S), '--progress-s', '2'])
    return {'out': out, 'code': code, 'lines': stdout.getvalue().splitlines()}


def test_demo_prints_calibration_progress_and_one_summary_line(demo):
    lines = demo['lines']
    assert demo['code'] == 0, lines
    assert lines[0].startswith('stack demo: calibration_s ')
    progress = [line for line in lines if line.strip().startswith('sim ')]
    assert progress and progress[-1].split()[1] == f'{SIM_S:.2f}'   # the last: the end
    summary = [line for line in lines if line.startswith('demo: ')]
    assert len(summary) == 1
    for part in ('m in 1.0 s', 'falls: none', 'QP failures: 0', 'estimator error',
                 'real-time factor'):
        assert part in summary[0], part


def test_demo_bag_is_a_readable_mcap_rosbag2_with_the_gait_switch(demo):
    from rosbags.rosbag2 import Reader
    from srbmpc_ros.tools.bag_types import typestore
    bag = demo['out'] / 'bag'
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['storage_identifier'] == 'mcap' and (bag / 'bag.mcap').is_file()
    store = typestore()
    plans = []
    with Reader(bag) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        wanted = [c for c in reader.connections if c.topic == '/contact_plan']
        for connection, _t, raw in reader.messages(connections=wanted):
            msg = store.deserialize_cdr(raw, connection.msgtype)
            t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
            plans.append((t, list(msg.points[0].positions)))
    # every signal of the figures is there, at 100 Hz (ground truth) .. 500 Hz (sensors)
    for topic, rate in (('/joint_states', 500), ('/ground_truth/odom', 100), ('/grf', 50),
                        ('/mpc/status', 50), ('/contact_plan', 50), ('/state_estimate', 500)):
        assert counts.get(topic, 0) >= 0.9 * rate * SIM_S, (topic, counts.get(topic))
    # trot before the switch (a diagonal pair in swing at some point), all four feet in
    # stance at the end
    before = [p for t, p in plans if t < SWITCH_S]
    assert any(sum(p) == 2 for p in before)
    assert max(plans)[1] == [1.0, 1.0, 1.0, 1.0]
    recording = yaml.safe_load((bag / 'recording.yaml').read_text())
    assert any(c['name'] == 'gait' and c['value'] == 'stand'
               for c in recording['parameter_changes'])


def test_demo_leaves_the_pngs_and_a_summary(demo):
    for name in FIGURES:
        data = (demo['out'] / name).read_bytes()
        assert data[:8] == b'\x89PNG\r\n\x1a\n' and len(data) > 10_000, name
    summary = json.loads((demo['out'] / 'summary.json').read_text())
    metrics = summary['metrics']
    assert metrics['fell'] is False and metrics['timeouts'] == 0
    assert metrics['distance_m'] > 0.05            # it walked before it stopped
    assert summary['calibration_s'] > 0 and summary['real_time_factor'] > 0


def test_an_earlier_demo_is_not_overwritten_without_the_flag(demo, capsys):
    before = (demo['out'] / 'bag' / 'metadata.yaml').read_bytes()
    assert demo_stack.main(['--record', str(demo['out'])]) == 1
    assert '--overwrite' in capsys.readouterr().err
    assert (demo['out'] / 'bag' / 'metadata.yaml').read_bytes() == before
