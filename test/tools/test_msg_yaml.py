"""Message -> YAML without rosidl_runtime_py, and the rate statistics of srbmpc_echo."""
import math

import numpy as np
import pytest
import yaml

from srbmpc_ros.tools.echo import RateMonitor, format_rate

pytestmark = pytest.mark.ros


def test_nested_arrays_and_numbers_round_trip_through_yaml():
    from nav_msgs.msg import Odometry
    from std_msgs.msg import UInt8MultiArray
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    from srbmpc_ros.tools.msg_yaml import to_plain, to_yaml
    odom = Odometry(child_frame_id='base_link')
    odom.pose.pose.position.x = 1.5
    odom.pose.covariance = np.arange(36, dtype=float)     # numpy into a fixed array
    plain = yaml.safe_load(to_yaml(odom))
    assert plain['child_frame_id'] == 'base_link'
    assert plain['pose']['pose']['position'] == {'x': 1.5, 'y': 0.0, 'z': 0.0}
    assert plain['pose']['pose']['orientation']['w'] == 1.0
    assert plain['pose']['covariance'] == list(range(36))
    assert list(plain) == list(Odometry.get_fields_and_field_types())
    trajectory = JointTrajectory(joint_names=['FL', 'FR'], points=[
        JointTrajectoryPoint(positions=[1.0, 0.0], effort=[0.25, 0.5])])
    plain = yaml.safe_load(to_yaml(trajectory))
    assert plain['points'][0]['positions'] == [1.0, 0.0]
    assert plain['points'][0]['time_from_start'] == {'sec': 0, 'nanosec': 0}
    assert yaml.safe_load(to_yaml(UInt8MultiArray(data=[1, 2, 255])))['data'] == [1, 2, 255]
    assert to_plain(trajectory) == plain
    # floats keep a decimal point, as ros2 topic echo prints them
    assert 'x: 1.5' in to_yaml(odom) and 'y: 0.0' in to_yaml(odom)


def test_rate_statistics_over_the_window():
    monitor = RateMonitor(window=5)
    assert monitor.stats() is None
    for t in (0.0, 0.1, 0.2, 0.4, 0.5, 0.6, 0.7):       # the window keeps the last 5
        monitor.add(t)
    stats = monitor.stats()
    periods = [0.2, 0.1, 0.1, 0.1]
    mean = sum(periods) / 4
    assert stats['rate_hz'] == pytest.approx(1.0 / mean)
    assert stats['min_s'] == pytest.approx(0.1) and stats['max_s'] == pytest.approx(0.2)
    assert stats['std_s'] == pytest.approx(math.sqrt(sum((p - mean) ** 2 for p in periods) / 4))
    assert stats['window'] == 5 and monitor.total == 7
    assert format_rate(stats).startswith('average rate: 8.000\n\tmin: 0.100s max: 0.200s')
    with pytest.raises(ValueError):
        RateMonitor(window=1)
