"""hardware_interface_node with real rclpy: the missing-interface exit, and a run on
emulated drives over virtual buses (topics, services, e-stop, bad commands)."""
import math
import os
import subprocess
import sys
import time

import pytest
import yaml

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
from std_srvs.srv import Trigger

from srbmpc_ros.hardware.joint_config import JOINT_NAMES
from srbmpc_ros.hardware.safety import RobotState
from srbmpc_ros.nodes.hardware_interface_node import HardwareInterfaceNode

from hw_rig import shipped_config_dict, unique_channels

pytestmark = [pytest.mark.hardware, pytest.mark.ros]

BUDGET_S = 10.0


def test_default_parameters_exit_with_the_missing_interface_named():
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    result = subprocess.run([sys.executable, '-m', 'srbmpc_ros.nodes.hardware_interface_node'],
                            capture_output=True, text=True, timeout=60, env=env)
    assert result.returncode == 1
    assert 'Traceback' not in result.stderr
    assert 'socketcan' in result.stderr and "'can0'" in result.stderr
    assert 'cannot start' in result.stderr


def test_out_of_range_parameter_exits_with_its_name_and_range():
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    result = subprocess.run([sys.executable, '-m', 'srbmpc_ros.nodes.hardware_interface_node',
                             '--ros-args', '-p', 'rate_hz:=5000.0'],
                            capture_output=True, text=True, timeout=60, env=env)
    assert result.returncode == 1 and 'Traceback' not in result.stderr
    assert 'rate_hz' in result.stderr and 'Max: 1000.0' in result.stderr


def spin_until(executor, predicate, timeout_s=BUDGET_S):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        executor.spin_once(timeout_sec=0.02)
    return predicate()


def call(executor, client, timeout_s=BUDGET_S):
    assert client.wait_for_service(timeout_sec=timeout_s)
    future = client.call_async(Trigger.Request())
    assert spin_until(executor, future.done, timeout_s)
    return future.result()


def command(effort, names=JOINT_NAMES):
    msg = JointState()
    msg.name = list(names)
    msg.effort = list(effort)
    return msg


def test_node_on_emulated_drives_publishes_states_obeys_services_and_estop(tmp_path):
    # the shipped config with loss/heartbeat margins for this busy shared host
    data = shipped_config_dict('cia402')
    data['feedback_loss_cycles'] = 20
    data['heartbeat'].update(drive_consumer_timeout_s=0.5, host_timeout_s=0.6)
    config_file = tmp_path / 'panther_cia402.yaml'
    config_file.write_text(yaml.safe_dump(data))
    context = rclpy.Context()
    rclpy.init(context=context)
    node = probe = executor = None
    try:
        node = HardwareInterfaceNode(context=context, parameter_overrides=[
            Parameter('interface', value='virtual'),
            Parameter('hardware_config', value=str(config_file)),
            Parameter('channels', value=unique_channels(4)),
            Parameter('emulate_drives', value=True), Parameter('rate_hz', value=200.0),
            Parameter('publish_rate_hz', value=50.0),
            Parameter('diagnostics_period_s', value=0.1),
            Parameter('command_timeout_s', value=2.0)])
        probe = rclpy.create_node('hardware_probe', context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        executor.add_node(probe)
        states, diagnostics = [], []
        probe.create_subscription(JointState, 'joint_states', states.append, 10)
        probe.create_subscription(DiagnosticArray, 'diagnostics', diagnostics.append, 10)
        commands = probe.create_publisher(JointState, 'joint_commands', 10)
        estop = probe.create_publisher(Bool, 'estop', QoSProfile(
            depth=1, reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL))
        enable = probe.create_client(Trigger, 'hardware_interface/enable')
        reset = probe.create_client(Trigger, 'hardware_interface/reset')

        assert spin_until(executor, lambda: states and diagnostics)
        assert tuple(states[-1].name) == JOINT_NAMES and len(states[-1].position) == 12
        assert states[-1].header.stamp.sec > 0
        robot = diagnostics[-1].status[0]
        assert robot.name.endswith('robot') and robot.message.startswith('disabled')

        answer = call(executor, enable)
        assert answer.success, answer.message
        drive = node.emulated.drives['FL_hip_abad']
        gear = node.hardware.config.joints[0].gear_ratio

        def commanded():
            commands.publish(command([1.0] * 12))
            return abs(drive.commanded_torque_nm - 1.0 / gear) < 1e-3
        assert spin_until(executor, commanded)

        bad = command([1.0] * 12)
        bad.effort[5] = math.nan
        assert spin_until(executor, lambda: commands.publish(bad) or
                          node.hardware.commands_rejected > 0)
        assert abs(drive.commanded_torque_nm - 1.0 / gear) < 1e-3    # last safe command

        estop.publish(Bool(data=True))
        assert spin_until(executor, lambda: node.hardware.state is RobotState.ESTOP)
        answer = call(executor, reset)
        assert not answer.success and 'still pressed' in answer.message
        estop.publish(Bool(data=False))
        assert spin_until(executor, lambda: not node.hardware.safety.estop_input)
        assert node.hardware.state is RobotState.ESTOP               # latched
        answer = call(executor, reset)
        assert answer.success, answer.message
        assert spin_until(executor, lambda: any(
            s.message.startswith('disabled') for s in diagnostics[-1].status[:1]))
    finally:
        if executor is not None:
            executor.shutdown()
        for n in (probe, node):
            if n is not None:
                n.destroy_node()
        context.try_shutdown()
