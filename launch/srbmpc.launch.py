"""Launch the srbmpc_ros node stack as separate processes (needs a full ROS 2 install:
launch and launch_ros are not available from PyPI).

    ros2 launch srbmpc_ros srbmpc.launch.py robot:=panther backend:=sim [mode:=realtime]
                                            [gait:=trot] [gui:=false]

The nodes, their names (the executable names), use_sim_time and mode come from
srbmpc_ros/nodes/wiring.py, the wiring bringup uses in one process: backend sim is
lock-step on sim time by default, backend hardware realtime on the wall clock.
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from srbmpc_ros.nodes.wiring import wiring


def _nodes(context):
    value = {name: LaunchConfiguration(name).perform(context)
             for name in ('robot', 'backend', 'mode', 'gait', 'gui')}
    wired = wiring(value['backend'], value['mode'], value['robot'])
    extra = {'sim_node': {'gui': value['gui'].lower() == 'true'},
             'gait_scheduler_node': {'gait': value['gait']}}
    nodes = []
    for name in wired.nodes:
        parameters = dict(wired.parameters[name])
        parameters.update(extra.get(name, {}))
        nodes.append(Node(package='srbmpc_ros', executable=name, name=name,
                          parameters=[parameters], output='screen'))
    return nodes


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument('robot', default_value='panther'),
        DeclareLaunchArgument('backend', default_value='sim', description='sim or hardware'),
        DeclareLaunchArgument('mode', default_value='',
                              description="lockstep | realtime ('': the backend's default)"),
        DeclareLaunchArgument('gait', default_value='trot'),
        DeclareLaunchArgument('gui', default_value='false'),
        OpaqueFunction(function=_nodes),
    ])
