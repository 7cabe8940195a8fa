"""Record about 1 s of simulated lock-step trot with the Recorder next to the stack nodes,
read the bag back with rosbags, and plot it with srbmpc_plot."""
import re
import time

import numpy as np
import pytest
import rclpy
import yaml
from geometry_msgs.msg import Twist
from rclpy.node import Node
from rclpy.parameter import Parameter

import srbmpc_ros
from srbmpc_ros.core.gait import load_gait
from srbmpc_ros.nodes import conversions as cv
from srbmpc_ros.nodes import topics
from srbmpc_ros.nodes.bringup import Stack
from srbmpc_ros.nodes.node_base import RELIABLE, make_executor
from srbmpc_ros.tools import plot
from srbmpc_ros.tools.recorder import Recorder

pytestmark = [pytest.mark.ros, pytest.mark.filterwarnings('ignore::DeprecationWarning:lark')]

SIM_S = 1.0
WALL_LIMIT_S = 240.0
SUBSET = ['/joint_states', '/contact_plan']

def _default(table, name):
    from srbmpc_ros.nodes import parameters
    return next(p.default for p in getattr(parameters, table) if p.name == name)


# Expected rates of the published stack topics (Hz of simulated time) from the declared
# defaults (docs/parameters.md): sensors, ground truth, /clock, the plan and the MPC step.
SENSOR_HZ = _default('SIM', 'joint_state_rate_hz')
PLAN_HZ = 1.0 / _default('SCHEDULER', 'plan_step_s')
# mpc_node dt_s 0: the gait preset's step (the run trots)
MPC_HZ = 1.0 / (_default('MPC', 'dt_s') or load_gait(_default('SCHEDULER', 'gait')).mpc_dt_s)
RATES_HZ = {'/joint_states': SENSOR_HZ, '/imu/data': _default('SIM', 'imu_rate_hz'),
            '/joint_commands': SENSOR_HZ, '/state_estimate': SENSOR_HZ,
            '/clock': _default('SIM', 'clock_rate_hz'), '/contact_plan': PLAN_HZ,
            '/footholds': PLAN_HZ, '/ground_truth/odom': _default('SIM', 'ground_truth_rate_hz'),
            '/ground_truth/foot_forces': _default('SIM', 'ground_truth_rate_hz'),
            '/grf': MPC_HZ, '/mpc/status': MPC_HZ, '/mpc/reference': MPC_HZ}


@pytest.fixture(scope='module')
def recorded(tmp_path_factory):
    """Run the stack for SIM_S with two recorders (every topic; a subset) in its executor."""
    root = tmp_path_factory.mktemp('record_stack')
    context = rclpy.Context()
    rclpy.init(context=context)
    stack = full = subset = probe = None
    published = set()
    try:
        stack = Stack('sim', 'panther', context=context, overrides={
            'sim_node': [Parameter('stop_after_s', Parameter.Type.DOUBLE, SIM_S)]})
        full = Recorder(root / 'bag', context=context)
        subset = Recorder(root / 'subset', SUBSET, context=context, node_name='subset_recorder')
        probe = Node('record_probe', context=context)
        cmd = probe.create_publisher(Twist, 'cmd_vel', RELIABLE)
        executor = make_executor('events', context)
        for node in [*stack.nodes, full, subset, probe]:
            executor.add_node(node)
        full.start()
        subset.start()
        deadline = time.monotonic() + 10.0
        while not (full.ready() and subset.ready() and cmd.get_subscription_count() >= 3) \
                and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.02)
        for _ in range(5):
            cmd.publish(cv.twist_msg(0.3, 0.0, 0.0))
            executor.spin_once(timeout_sec=0.01)
        sim = stack.backend
        start = time.monotonic()
        sim.advance()
        while sim.t_ns < cv.seconds_to_ns(SIM_S) - sim.dt_ns // 2:
            executor.spin_once(timeout_sec=0.05)
            assert time.monotonic() - start < WALL_LIMIT_S, 'the stack run did not finish'
        for _ in range(20):
            executor.spin_once(timeout_sec=0.01)
        published = {name for name, _types in probe.get_topic_names_and_types()
                     if probe.count_publishers(name) > 0}
        # a live parameter change (sim paused) reaches the snapshot through /parameter_events
        stack.scheduler.set_parameters([Parameter('gait', Parameter.Type.STRING, 'bound')])
        deadline = time.monotonic() + 10.0
        while not full._snapshot.changes and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.02)
        assert full.settle(executor, 5.0) and subset.settle(executor, 5.0)
        summaries = full.stop(), subset.stop()
    finally:
        for node in (full, subset, probe):
            if node is not None:
                node.destroy_node()
        if stack is not None:
            stack.destroy()
        rclpy.shutdown(context=context)
    return {'root': root, 'bag': root / 'bag', 'subset': root / 'subset',
            'published': published, 'summaries': summaries}


def _read(bag):
    from rosbags.rosbag2 import Reader
    with Reader(bag) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        types = {c.topic: c.msgtype for c in reader.connections}
    return counts, types


def test_bag_holds_every_published_stack_topic_with_plausible_counts(recorded):
    counts, types = _read(recorded['bag'])
    contract = {topics.fully_qualified(t.name): t.type for t in topics.TOPICS}
    published = contract.keys() & recorded['published']
    # Everything the stack publishes (at least the topics of RATES_HZ) is in the bag under
    # its fully qualified name, with the contract's type.
    assert set(RATES_HZ) <= published
    for name in published:
        assert counts.get(name, 0) > 0, f'{name} is published but not recorded'
        assert types[name] == contract[name]
    # Counts within 10 % of rate x simulated time (a resend at start-up adds a few).
    for name, rate in RATES_HZ.items():
        expected = rate * SIM_S
        assert 0.9 * expected <= counts[name] <= 1.1 * expected + 5, (name, counts[name])
    assert counts['/cmd_vel'] >= 1
    assert set(counts) <= set(contract)


def test_bag_is_mcap_rosbag2_format_9_with_qos(recorded):
    meta = yaml.safe_load((recorded['bag'] / 'metadata.yaml').read_text())
    info = meta['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    assert (recorded['bag'] / info['relative_file_paths'][0]).suffix == '.mcap'
    joint_states = next(t for t in info['topics_with_message_count']
                        if t['topic_metadata']['name'] == '/joint_states')
    qos = joint_states['topic_metadata']['offered_qos_profiles']
    assert qos and qos[0]['reliability'] == 'reliable'
    assert joint_states['topic_metadata']['type_description_hash'].startswith('RIHS01_')


def test_messages_deserialize_to_the_stack_layout(recorded):
    from rosbags.rosbag2 import Reader
    from srbmpc_ros.tools.bag_types import typestore
    store = typestore()
    seen = {}
    with Reader(recorded['bag']) as reader:
        for connection, _t, raw in reader.messages():
            if connection.topic not in seen:
                seen[connection.topic] = store.deserialize_cdr(raw, connection.msgtype)
    assert len(seen['/joint_states'].name) == 12
    assert len(seen['/grf'].points[0].effort) == 12
    assert list(seen['/contact_plan'].joint_names) == ['FL', 'FR', 'HL', 'HR']
    status = seen['/mpc/status'].status[0]
    assert status.name == 'mpc_node/tick'
    assert {'solve_ms', 'safe_stance'} <= {kv.key for kv in status.values}


def test_parameters_robot_and_version_beside_the_bag(recorded):
    bag = recorded['bag']
    params = yaml.safe_load((bag / 'parameters.yaml').read_text())
    for node in ('/sim_node', '/state_estimator_node', '/gait_scheduler_node', '/mpc_node',
                 '/leg_controller_node'):
        assert params[node]['ros__parameters']['robot'] == 'panther', node
    mpc = params['/mpc_node']['ros__parameters']
    assert mpc['mu'] == pytest.approx(0.6) and mpc['dt_s'] == 0.0      # 0: the gait's step
    assert params['/sim_node']['ros__parameters']['stop_after_s'] == pytest.approx(SIM_S)
    robot = yaml.safe_load((bag / 'robot.yaml').read_text())
    assert robot['name'] == 'panther' and len(robot['joints']) == 12
    assert all(j['torque_limit_nm'] > 0 for j in robot['joints'].values())
    version = yaml.safe_load((bag / 'version.yaml').read_text())
    assert version['version'] == srbmpc_ros.__version__
    assert version['git_commit'] == 'unknown' or re.fullmatch('[0-9a-f]{40}',
                                                               version['git_commit'])
    recording = yaml.safe_load((bag / 'recording.yaml').read_text())
    contract = {topics.fully_qualified(t.name) for t in topics.TOPICS}
    assert set(recording['not_published']) == contract - recorded['published']
    # the gait switched after the run: parameters.yaml holds the value at the end, and the
    # change is listed with its node
    assert params['/gait_scheduler_node']['ros__parameters']['gait'] == 'bound'
    assert {'node': '/gait_scheduler_node', 'name': 'gait', 'value': 'bound'}.items() <= \
        recording['parameter_changes'][0].items()
    # every parameter has a value (the nodes show the weights and gains in force), so the
    # snapshot is complete: nothing is listed as uninitialized
    assert not recording.get('parameters_uninitialized', {}).get('/mpc_node')
    assert len(mpc['weights.stage.R']) == 3 and mpc['weights.stage.R'][0] > 0
    assert recorded['summaries'][0].parameters_missing == []


def test_subset_recorder_records_only_its_topics(recorded):
    counts, _ = _read(recorded['subset'])
    assert set(counts) == set(SUBSET)
    full, _ = _read(recorded['bag'])
    # both recorders were matched before the sim stepped: the same messages
    assert counts['/joint_states'] == full['/joint_states']


def _is_png(path, min_bytes=15_000):
    data = path.read_bytes()
    return data[:8] == b'\x89PNG\r\n\x1a\n' and len(data) >= min_bytes


def test_plot_draws_every_figure_from_the_stack_bag(recorded, tmp_path, capsys):
    out = tmp_path / 'plots'
    assert plot.main([str(recorded['bag']), '--out', str(out)]) == 0
    for name in ('body_pose.png', 'grf.png', 'contacts.png', 'joint_torques.png',
                 'mpc_solve_time.png', 'estimator.png'):
        assert _is_png(out / name), name
    # every input of the figures is in a stack bag: nothing is noted as missing
    notes = (out / 'notes.txt').read_text() if (out / 'notes.txt').exists() else ''
    assert '/mpc/reference' not in notes and '/ground_truth/foot_forces' not in notes


def test_plot_reads_the_mcap_file_too(recorded, tmp_path):
    mcap = next(recorded['bag'].glob('*.mcap'))
    from srbmpc_ros.tools.bag_data import load_bag
    data = load_bag(mcap)
    assert data.mu_source == 'mpc_node parameter mu'
    assert data.tick_period_s == pytest.approx(0.02)
    assert len(data.grf.t_s) == pytest.approx(50 * SIM_S, rel=0.1)
    # the body moved forward under cmd_vel 0.3 m/s and the estimate follows the truth
    assert data.truth.p_world[-1, 0] - data.truth.p_world[0, 0] > 0.1
    assert np.abs(data.estimate.p_world[-1] - data.truth.p_world[-1]).max() < 0.02


def test_plot_skips_figures_whose_topics_are_missing(recorded, tmp_path):
    out = tmp_path / 'subset_plots'
    assert plot.main([str(recorded['subset']), '--out', str(out)]) == 0
    assert _is_png(out / 'contacts.png') and _is_png(out / 'joint_torques.png', 10_000)
    notes = (out / 'notes.txt').read_text().splitlines()
    skipped = {line.split()[0]: line for line in notes if ' skipped: ' in line}
    assert set(skipped) == {'body_pose.png', 'grf.png', 'mpc_solve_time.png', 'estimator.png'}
    assert '/ground_truth/odom' in skipped['body_pose.png']
    assert '/grf' in skipped['grf.png'] and '/mpc/status' in skipped['mpc_solve_time.png']
    assert '/state_estimate' in skipped['estimator.png']
    for name in skipped:
        assert not (out / name).exists()
