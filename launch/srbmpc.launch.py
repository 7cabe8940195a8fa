"""Launch the srbmpc_ros node stack as separate processes (needs a full ROS 2 install:
launch and launch_ros are not available from PyPI).

    ros2 launch srbmpc_ros srbmpc.launch.py robot:=panther backend:=sim gait:=trot

backend:=hardware starts hardware_interface_node (CAN) instead of sim_node; every other node
is the same. use_sim_time follows the backend (true with the sim's /clock).
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition, UnlessCondition
from launch.substitutions import LaunchConfiguration, PythonExpression
from launch_ros.actions import Node


def generate_launch_description():
    robot = LaunchConfiguration('robot')
    backend = LaunchConfiguration('backend')
    gait = LaunchConfiguration('gait')
    is_sim = PythonExpression(["'", backend, "' == 'sim'"])
    common = {'robot': robot, 'use_sim_time': is_sim}
    nodes = [
        Node(package='srbmpc_ros', executable='sim_node', name='sim_node',
             parameters=[common, {'gui': LaunchConfiguration('gui')}],
             condition=IfCondition(is_sim), output='screen'),
        Node(package='srbmpc_ros', executable='hardware_interface_node',
             name='hardware_interface_node', parameters=[{'robot': robot}],
             condition=UnlessCondition(is_sim), output='screen'),
        Node(package='srbmpc_ros', executable='state_estimator_node',
             name='state_estimator_node', parameters=[common], output='screen'),
        Node(package='srbmpc_ros', executable='gait_scheduler_node',
             name='gait_scheduler_node', parameters=[common, {'gait': gait}], output='screen'),
        Node(package='srbmpc_ros', executable='mpc_node', name='mpc_node',
             parameters=[common], output='screen'),
        Node(package='srbmpc_ros', executable='leg_controller_node',
             name='leg_controller_node', parameters=[common], output='screen'),
    ]
    return LaunchDescription([
        DeclareLaunchArgument('robot', default_value='panther'),
        DeclareLaunchArgument('backend', default_value='sim', description='sim or hardware'),
        DeclareLaunchArgument('gait', default_value='trot'),
        DeclareLaunchArgument('gui', default_value='false'),
        *nodes,
    ])
