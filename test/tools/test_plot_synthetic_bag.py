"""srbmpc_plot on a bag that also holds the topics the nodes do not publish yet
(/mpc/reference, /ground_truth/foot_forces), written here with rosbags: the reference and
measured-contact paths work, and the numbers behind the figures are the ones put in."""
import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from scipy.spatial.transform import Rotation

from srbmpc_ros.core import so3
from srbmpc_ros.tools import run_plots
from srbmpc_ros.tools.bag_data import load_bag
from srbmpc_ros.tools.bag_types import definition, typestore
from srbmpc_ros.tools.run_data import nearest
from srbmpc_ros.tools.run_plots import _log_errors_deg

STEPS = 50                       # 0.5 s at 100 Hz
OFFSET = np.array([0.02, -0.05, 0.1])   # rad: the reference is R exp(-OFFSET), e_R = OFFSET


def _types():
    t = typestore().types
    return {name.split('/')[-1]: t[name] for name in (
        'builtin_interfaces/msg/Time', 'builtin_interfaces/msg/Duration', 'std_msgs/msg/Header',
        'geometry_msgs/msg/Point', 'geometry_msgs/msg/Quaternion', 'geometry_msgs/msg/Pose',
        'geometry_msgs/msg/Vector3', 'geometry_msgs/msg/Twist',
        'geometry_msgs/msg/PoseWithCovariance', 'geometry_msgs/msg/TwistWithCovariance',
        'nav_msgs/msg/Odometry', 'trajectory_msgs/msg/JointTrajectory',
        'trajectory_msgs/msg/JointTrajectoryPoint')}


def _header(T, k):
    return T['Header'](stamp=T['Time'](sec=0, nanosec=k * 10_000_000), frame_id='odom')


def _odometry(T, k, p, R):
    x, y, z, w = Rotation.from_matrix(R).as_quat()
    pose = T['Pose'](position=T['Point'](x=p[0], y=p[1], z=p[2]),
                     orientation=T['Quaternion'](x=x, y=y, z=z, w=w))
    zero = T['Vector3'](x=0.0, y=0.0, z=0.0)
    return T['Odometry'](
        header=_header(T, k), child_frame_id='base_link',
        pose=T['PoseWithCovariance'](pose=pose, covariance=np.zeros(36)),
        twist=T['TwistWithCovariance'](twist=T['Twist'](linear=zero, angular=zero),
                                       covariance=np.zeros(36)))


def _trajectory(T, k, names, positions, effort):
    empty = np.zeros(0)
    point = T['JointTrajectoryPoint'](
        positions=np.asarray(positions, float), velocities=empty, accelerations=empty,
        effort=np.asarray(effort, float), time_from_start=T['Duration'](sec=0, nanosec=0))
    second = T['JointTrajectoryPoint'](
        positions=np.asarray(positions, float), velocities=empty, accelerations=empty,
        effort=np.asarray(effort, float),
        time_from_start=T['Duration'](sec=0, nanosec=10_000_000))
    return T['JointTrajectory'](header=_header(T, k), joint_names=list(names),
                                points=[point, second])


def _stance(k):
    """Trot-like: FL/HR in stance for k < 25, FR/HL after."""
    return np.array([k < 25, k >= 25, k >= 25, k < 25])


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    path = tmp_path_factory.mktemp('synthetic') / 'bag'
    T = _types()
    store = typestore()
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    connections = {}
    for topic, msgtype in (('/ground_truth/odom', 'nav_msgs/msg/Odometry'),
                           ('/mpc/reference', 'nav_msgs/msg/Odometry'),
                           ('/ground_truth/foot_forces', 'trajectory_msgs/msg/JointTrajectory'),
                           ('/contact_plan', 'trajectory_msgs/msg/JointTrajectory'),
                           ('/grf', 'trajectory_msgs/msg/JointTrajectory')):
        msgdef, digest = definition(msgtype)
        connections[topic] = writer.add_connection(topic, msgtype, msgdef=msgdef, rihs01=digest)
    grf_names = [f'{leg}/{a}' for leg in ('FL', 'FR', 'HL', 'HR') for a in ('fx', 'fy', 'fz')]
    for k in range(STEPS):
        R = so3.exp(np.array([0.0, 0.0, 0.01 * k]))
        p = np.array([0.003 * k, 0.0, 0.2])
        stance = _stance(k)
        # measured contact lags the plan by one step at the switch (k = 25)
        measured = _stance(k - 1) if k == 25 else stance
        forces = np.where(measured[:, None], [[1.0, 0.0, 50.0]], 0.0).ravel()
        messages = {
            '/ground_truth/odom': _odometry(T, k, p, R),
            '/mpc/reference': _odometry(T, k, p + [0.01, 0.0, 0.0], R @ so3.exp(-OFFSET)),
            '/ground_truth/foot_forces': _trajectory(T, k, grf_names, [], forces),
            '/contact_plan': _trajectory(T, k, ['FL', 'FR', 'HL', 'HR'], stance.astype(float),
                                         np.full(4, 0.3)),
            '/grf': _trajectory(T, k, grf_names, [], forces),
        }
        for topic, msg in messages.items():
            data = store.serialize_cdr(msg, connections[topic].msgtype)
            writer.write(connections[topic], k * 10_000_000, data)
    writer.close()
    return path


def test_reference_and_measured_contact_reach_the_run_data(bag):
    data = load_bag(bag)
    assert data.reference is not None and data.measured_contact is not None
    assert 'reference' not in data.missing and 'measured_contact' not in data.missing
    index = nearest(data.truth.t_s, data.reference.t_s, 0.0015)
    assert np.all(index >= 0)
    e_R = _log_errors_deg(data.reference.R_world_body, data.truth.R_world_body[index])
    assert np.allclose(e_R, np.degrees(OFFSET), atol=1e-6)
    assert np.allclose(data.reference.p_world[:, 0] - data.truth.p_world[:, 0], 0.01)
    plan, measured = data.plan_contact.stance, data.measured_contact.stance
    assert np.count_nonzero(plan != measured) == 4      # the lagging step, all four legs
    assert data.measured_forces.forces_world.shape == (STEPS, 4, 3)


def test_figures_with_reference_and_measured_contact_have_no_notes(bag, tmp_path):
    report = run_plots.write_figures(load_bag(bag), tmp_path / 'plots')
    assert [p.name for p in report.written] == ['body_pose.png', 'grf.png', 'contacts.png']
    for path in report.written:
        assert path.stat().st_size > 15_000
    assert not any(note.startswith(('body_pose', 'grf', 'contacts')) for note in report.notes)
    # what this bag lacks is named
    assert report.notes == ['joint_torques.png skipped: /joint_states not in the bag',
                            'mpc_solve_time.png skipped: /mpc/status not in the bag',
                            'estimator.png skipped: /state_estimate not in the bag']
