"""hardware_interface_node with real rclpy: the missing-interface exit, its parameters, a
run on emulated drives over virtual buses in lock-step on the test's time (topics, services,
e-stop, bad commands, the IMU fail-closed), and a realtime run (joint_states stamped with
their sample time; a dead cycle faults the node, stops joint_states, and the drives stop on
their own). Wall-clock waits here are budgets for messages to arrive, never thresholds."""
import dataclasses
import math
import os
import subprocess
import sys
import time

import pytest

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Bool
from std_srvs.srv import Trigger

from srbmpc_ros.errors import ConfigError
from srbmpc_ros.hardware import cia402 as c
from srbmpc_ros.hardware.interface import InterfaceSettings
from srbmpc_ros.hardware.joint_config import JOINT_NAMES
from srbmpc_ros.hardware.safety import RobotState
from srbmpc_ros.nodes import conversions as cv
from srbmpc_ros.nodes import parameters as P
from srbmpc_ros.nodes.hardware_interface_node import HardwareInterfaceNode

from hw_rig import WAIT_S, InjectedClock, unique_channels, wait_until

pytestmark = [pytest.mark.hardware, pytest.mark.ros]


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
    assert 'rate_hz' in result.stderr and '1000.0' in result.stderr


def test_parameter_defaults_are_the_interface_defaults():
    """One source of defaults: the HARDWARE table agrees with InterfaceSettings."""
    table = {p.name: p.default for p in P.HARDWARE}
    for field in dataclasses.fields(InterfaceSettings):
        if field.name in table:
            assert table[field.name] == field.default, field.name
    assert {'rate_hz', 'command_timeout_s', 'imu_timeout_s', 'estop_action'} <= set(table)


def node_parameters(mode='lockstep', **extra):
    values = dict(interface='virtual', channels=unique_channels(4), emulate_drives=True,
                  rate_hz=200.0, mode=mode, diagnostics_period_s=0.1, **extra)
    return [Parameter(name, value=value) for name, value in values.items()]


class Bench:
    """A node, a probe node, one executor, and (lock-step) the test's clock."""

    def __init__(self, context, mode='lockstep', **extra):
        self.clock = InjectedClock() if mode == 'lockstep' else None
        self.node = HardwareInterfaceNode(context=context, clock=self.clock,
                                          parameter_overrides=node_parameters(mode, **extra))
        self.probe = rclpy.create_node('hardware_probe', context=context)
        self.executor = SingleThreadedExecutor(context=context)
        for n in (self.node, self.probe):
            self.executor.add_node(n)
        self.states, self.diagnostics = [], []
        self.probe.create_subscription(JointState, 'joint_states', self.states.append, 50)
        self.probe.create_subscription(DiagnosticArray, 'diagnostics', self.diagnostics.append,
                                       10)
        self.commands = self.probe.create_publisher(JointState, 'joint_commands', 10)
        self.imu = self.probe.create_publisher(Imu, 'imu/data', 10)
        self.estop = self.probe.create_publisher(Bool, 'estop', QoSProfile(
            depth=1, reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.clients = {name: self.probe.create_client(Trigger, f'hardware_interface_node/{name}')
                        for name in ('enable', 'reset')}
        self.period_s = 1.0 / 200.0

    def spin_until(self, predicate, timeout_s=WAIT_S):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if predicate():
                return True
            self.executor.spin_once(timeout_sec=0.01)
        return predicate()

    def cycle(self, n=1):
        """lock-step: n CAN cycles on the test's clock, joint_states stamped with it."""
        for _ in range(n):
            stamp = cv.to_stamp(cv.seconds_to_ns(self.clock.t))
            assert self.node.lockstep_cycle(self.clock.t, stamp, WAIT_S)
            self.clock.t += self.period_s
            self.executor.spin_once(timeout_sec=0.0)

    def call(self, name):
        client = self.clients[name]
        assert client.wait_for_service(timeout_sec=WAIT_S)
        future = client.call_async(Trigger.Request())
        assert self.spin_until(future.done)
        return future.result()

    def send_imu(self, quat_xyzw, covariance0=0.0):
        """Publish an IMU message until the node has judged it (best effort: a copy may be
        lost, and copies may arrive later too; counts are checked as increases)."""
        hw = self.node.hardware.orientation
        before = hw.accepted + hw.rejected
        msg = Imu()
        msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w = quat_xyzw
        msg.orientation_covariance[0] = covariance0
        assert self.spin_until(lambda: self.imu.publish(msg) or
                               hw.accepted + hw.rejected > before)

    def robot_values(self):
        status = self.diagnostics[-1].status[0]
        return {kv.key: kv.value for kv in status.values}

    def close(self):
        self.executor.shutdown()
        for n in (self.probe, self.node):
            n.destroy_node()


def command(effort, names=JOINT_NAMES):
    msg = JointState()
    msg.name = list(names)
    msg.effort = list(effort)
    return msg


@pytest.fixture
def context():
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    yield ctx
    ctx.try_shutdown()


def test_lockstep_needs_emulated_drives(context):
    with pytest.raises(ConfigError, match="mode 'lockstep' is the hardware-in-the-loop"):
        HardwareInterfaceNode(context=context, parameter_overrides=[
            Parameter('interface', value='virtual'), Parameter('mode', value='lockstep')])
    with pytest.raises(ConfigError, match="parameter 'mode' is 'sim'"):
        HardwareInterfaceNode(context=context, parameter_overrides=[
            Parameter('interface', value='virtual'), Parameter('mode', value='sim')])


def test_node_obeys_services_estop_and_refuses_bad_commands_and_bad_imu(context):
    bench = Bench(context, command_timeout_s=2.0)
    try:
        node, hw = bench.node, bench.node.hardware
        bench.cycle(3)
        # lock-step: joint_states carry the stamp of the cycle that read them
        last = cv.seconds_to_ns(bench.clock.t - bench.period_s)
        assert bench.spin_until(lambda: bench.diagnostics and bench.states and
                                cv.stamp_ns(bench.states[-1].header.stamp) == last)
        state = bench.states[-1]
        assert tuple(state.name) == JOINT_NAMES and len(state.position) == 12
        assert bench.diagnostics[-1].status[0].message.startswith('disabled')

        answer = bench.call('enable')                       # no IMU yet
        assert not answer.success and 'no IMU orientation received' in answer.message
        for quat, cov0, why in (((math.nan, 0.0, 0.0, 1.0), 0.0, 'not finite'),   # NaN
                                ((0.0, 0.0, 0.0, 0.0), 0.0, 'not a unit quaternion'),
                                ((0.0, 0.0, 0.0, 1.0), -1.0, 'not provided')):
            before = hw.orientation.rejected
            bench.send_imu(quat, cov0)
            assert hw.orientation.rejected > before and hw.orientation.accepted == 0
            answer = bench.call('enable')
            assert not answer.success and 'last IMU message rejected' in answer.message
            assert why in answer.message, answer.message
        assert hw.state is RobotState.DISABLED
        bench.cycle(1)
        # the count of rejections is in the node's diagnostics
        assert bench.spin_until(lambda: bench.robot_values().get('imu_rejected') ==
                                str(hw.orientation.rejected))
        assert int(bench.robot_values()['imu_rejected']) >= 3
        assert bench.robot_values()['imu_accepted'] == '0'

        bench.send_imu((0.0, 0.0, 0.0, 1.0))
        answer = bench.call('enable')
        assert answer.success, answer.message
        bench.cycle(5)
        assert hw.state is RobotState.ENABLED, hw.safety.reason
        drive = node.emulated.drives['FL_hip_abad']
        gear = hw.config.joints[0].gear_ratio

        def commanded():
            bench.commands.publish(command([1.0] * 12))
            bench.send_imu((0.0, 0.0, 0.0, 1.0))
            bench.cycle(1)
            return abs(drive.commanded_torque_nm - 1.0 / gear) < 1e-3
        assert bench.spin_until(commanded)

        # a late command stamped before the newest one is ignored (counted as stale)
        fresh, late = command([1.0] * 12), command([3.0] * 12)
        fresh.header.stamp, late.header.stamp = cv.to_stamp(2_000), cv.to_stamp(1_000)
        assert bench.spin_until(lambda: bench.commands.publish(fresh) or
                                node._newest_command_ns == 2_000)
        assert bench.spin_until(lambda: bench.commands.publish(late) or node.commands_stale)
        bench.send_imu((0.0, 0.0, 0.0, 1.0))
        bench.cycle(1)
        assert abs(drive.commanded_torque_nm - 1.0 / gear) < 1e-3
        assert node.commands_stale >= 1

        bad = command([1.0] * 12)
        bad.header.stamp = cv.to_stamp(3_000)
        bad.effort[5] = math.nan
        assert bench.spin_until(lambda: bench.commands.publish(bad) or hw.commands_rejected > 0)
        bench.send_imu((0.0, 0.0, 0.0, 1.0))
        bench.cycle(1)
        assert abs(drive.commanded_torque_nm - 1.0 / gear) < 1e-3    # last safe command

        bench.estop.publish(Bool(data=True))
        assert bench.spin_until(lambda: hw.state is RobotState.ESTOP)
        answer = bench.call('reset')
        assert not answer.success and 'still pressed' in answer.message
        bench.estop.publish(Bool(data=False))
        assert bench.spin_until(lambda: not hw.safety.estop_input)
        assert hw.state is RobotState.ESTOP                          # latched
        assert bench.call('reset').success
        bench.cycle(3)
        assert hw.state is RobotState.DISABLED and hw.reset_result[0], hw.reset_result
    finally:
        bench.close()


def test_stale_imu_is_a_tilt_fault_after_imu_timeout_s(context):
    """Enabled, then the IMU stops: at the first cycle more than imu_timeout_s after the
    last valid orientation (on the node's clock) the robot is in FAULT, and not before."""
    bench = Bench(context, command_timeout_s=5.0, imu_timeout_s=0.05)
    try:
        hw = bench.node.hardware
        bench.cycle(3)
        bench.send_imu((0.0, 0.0, 0.0, 1.0))
        assert bench.call('enable').success
        cycles = 0
        while hw.state is not RobotState.FAULT and cycles < 40:
            bench.cycle(1)
            cycles += 1
        assert hw.state is RobotState.FAULT
        assert 'tilt unknown: no valid IMU orientation' in hw.safety.reason
        faulted, last = hw.safety._since_s, hw.orientation.last_valid_s
        assert 0.05 < faulted - last <= 0.05 + bench.period_s + 1e-9
    finally:
        bench.close()


def test_realtime_states_carry_their_sample_time_and_a_dead_cycle_faults_the_node(context):
    """Realtime (wall clock): joint_states come once per sample, stamped before they were
    received; an exception in the control cycle faults the node in that very cycle,
    nothing more is published, and the emulated drives, without the host's heartbeat, go
    to their safe state on their own."""
    # (the stall watchdog is test_cycle.py's subject; on this shared machine a healthy
    # cycle with 12 in-process emulators misses 2 periods many times a second, so here it
    # only catches a stall of 1 s: what this test checks is the same for either value)
    bench = Bench(context, mode='realtime', publish_rate_hz=100.0, cycle_stall_cycles=200)
    try:
        node, hw = bench.node, bench.node.hardware
        received = []
        bench.probe.create_subscription(
            JointState, 'joint_states',
            lambda m: received.append((cv.stamp_ns(m.header.stamp),
                                       node.get_clock().now().nanoseconds)), 50)
        assert bench.spin_until(lambda: len(received) >= 10)
        stamps = [s for s, _ in received]
        assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)   # each once
        assert all(stamp <= arrival for stamp, arrival in received)
        assert wait_until(lambda: all(d.last_master_heartbeat_s is not None
                                      for d in node.emulated.drives.values()))

        def broken_read(t_s):
            raise RuntimeError('injected fault in the control cycle')
        hw.backend.read = broken_read
        assert bench.spin_until(lambda: hw.cycle_fault is not None)   # set by on_dead
        assert node.runner.dead and hw.state is RobotState.FAULT
        assert 'RuntimeError: injected' in hw.cycle_fault
        assert hw.cycles == node.runner.completed + 1       # faulted in the failing cycle
        published = node.states_published
        assert bench.spin_until(lambda: bench.diagnostics and 'control cycle dead' in
                                bench.diagnostics[-1].status[0].message)
        bench.spin_until(lambda: False, 0.3)                 # a budget for any stray one
        assert node.states_published == published
        assert not hw.enable()[0] and 'control cycle is dead' in hw.enable()[1]
        assert 'restart the node' in bench.call('reset').message
        assert wait_until(lambda: all(d.fsa is c.DriveState.FAULT and d.safe
                                      for d in node.emulated.drives.values()))
    finally:
        bench.close()
