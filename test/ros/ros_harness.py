"""Test harness: nodes in their own rclpy Context, bounded spin loops, topic recorders."""
import time

import numpy as np
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from srbmpc_ros.core.leg_kinematics import joint_names, nominal_joint_angles
from srbmpc_ros.core.robot import load_robot
from srbmpc_ros.nodes import conversions as cv
from srbmpc_ros.nodes.node_base import RELIABLE

#: a node's parameter override for realtime mode
REALTIME = [Parameter('mode', Parameter.Type.STRING, 'realtime')]


def standing_joints(t_ns, qd=None):
    """panther's joint_states at its standing angles (qd: joint velocities, default 0)."""
    q = nominal_joint_angles(load_robot('panther'))
    return cv.joint_state_msg(t_ns, joint_names(), q, np.zeros(12) if qd is None else qd,
                              np.zeros(12))


class Harness:
    """A context, an executor and a probe node that publishes and records."""

    def __init__(self):
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.probe = Node('test_probe', context=self.context)
        self.executor.add_node(self.probe)
        self.nodes = []
        self.received = {}
        self.publishers = {}

    def add(self, node):
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def record(self, msg_type, topic):
        self.received[topic] = []
        self.probe.create_subscription(msg_type, topic, self.received[topic].append, RELIABLE)

    def publisher(self, msg_type, topic):
        self.publishers[topic] = self.probe.create_publisher(msg_type, topic, RELIABLE)
        return self.publishers[topic]

    def spin_until(self, condition, timeout_s=5.0):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if condition():
                return True
            self.executor.spin_once(timeout_sec=0.01)
        return condition()

    def wait_matched(self, timeout_s=5.0):
        return self.spin_until(lambda: all(p.get_subscription_count() > 0
                                           for p in self.publishers.values()), timeout_s)

    def close(self):
        for node in self.nodes:
            close = getattr(node, 'close', None)
            if close:
                close()
            node.destroy_node()
        self.probe.destroy_node()
        rclpy.shutdown(context=self.context)
