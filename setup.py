"""ament_python package srbmpc_ros: also pip-installable (`pip install -e .[ros,dev]`)."""
import os
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'srbmpc_ros'


def tree(folder):
    """data_files entries installing `folder` recursively under share/<package>/."""
    entries = []
    for root, _dirs, files in os.walk(folder):
        paths = [os.path.join(root, f) for f in files if not f.endswith('.pyc')]
        if paths:
            entries.append((os.path.join('share', PACKAGE, root), paths))
    return entries


CONSOLE_SCRIPTS = [
    # ROS 2 nodes (ros2 run srbmpc_ros <name>)
    'sim_node = srbmpc_ros.nodes.sim_node:main',
    'state_estimator_node = srbmpc_ros.nodes.state_estimator_node:main',
    'gait_scheduler_node = srbmpc_ros.nodes.gait_scheduler_node:main',
    'mpc_node = srbmpc_ros.nodes.mpc_node:main',
    'leg_controller_node = srbmpc_ros.nodes.leg_controller_node:main',
    'hardware_interface_node = srbmpc_ros.nodes.hardware_interface_node:main',
    'bringup = srbmpc_ros.nodes.bringup:main',
    # tools
    'srbmpc_srb_sim = srbmpc_ros.tools.srb_sim_cli:main',
    'srbmpc_flip_trajopt = srbmpc_ros.tools.flip_trajopt:main',
    'srbmpc_demo = srbmpc_ros.tools.demo:main',
    'srbmpc_paper_report = srbmpc_ros.tools.paper_report:main',
    'srbmpc_bench = srbmpc_ros.tools.bench:main',
    'srbmpc_bench_hardware = srbmpc_ros.tools.bench_hardware:main',
    'srbmpc_bench_stack = srbmpc_ros.tools.bench_stack:main',
    'srbmpc_stack_demo = srbmpc_ros.tools.stack_demo:main',
    'srbmpc_hil_demo = srbmpc_ros.tools.hil_demo:main',
    'srbmpc_record = srbmpc_ros.tools.record:main',
    'srbmpc_echo = srbmpc_ros.tools.echo:main',
    'srbmpc_plot = srbmpc_ros.tools.plot:main',
    'srbmpc_tune = srbmpc_ros.tools.tune:main',
]

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/launch', glob('launch/*.py')),
        *tree('config'),
        *tree('urdf'),
    ],
    python_requires='>=3.10',
    install_requires=[
        'numpy>=1.24',
        'scipy>=1.10',
        'osqp>=0.6.3',
        'daqp>=0.11',       # the default QP solver (docs/benchmark.md); osqp stays supported
        'pybullet>=3.2.5',
        'python-can>=4.3',
        'pyyaml>=6',
        'matplotlib>=3.7',
        'rosbags>=0.10',    # srbmpc_record / srbmpc_plot: rosbag2 bags (MCAP); tools only
    ],
    extras_require={
        # ROS 2 Jazzy from PyPI wheels, for machines without a ROS install. On a ROS install
        # (/opt/ros/jazzy sourced) rclpy is already there: do not install this extra.
        'ros': [
            'ros-jazzy-rclpy[fastrtps]==7.1.6',
            'ros-jazzy-common-interfaces==5.3.6',
        ],
        'trajopt': ['casadi>=3.6'],
        'dev': [
            'pytest>=7',
            'pytest-timeout>=2.1',
            'casadi>=3.6',
            'colcon-common-extensions',
        ],
    },
    zip_safe=True,
    maintainer='srbmpc_ros developers',
    maintainer_email='dev@srbmpc-ros.invalid',
    description='SO(3) single-rigid-body MPC for quadrupeds (Ding et al. 2019) on ROS 2.',
    license='BSD-3-Clause',
    entry_points={'console_scripts': CONSOLE_SCRIPTS},
)
