"""hardware_interface_node: the CAN drives as a ROS 2 node (thin adapter over
srbmpc_ros.hardware.interface.HardwareInterface).

Topics: sub `joint_commands` (sensor_msgs/JointState: effort, optional position/velocity
targets), `estop` (std_msgs/Bool, reliable + transient local, latched until reset),
`imu/data` (sensor_msgs/Imu from the IMU driver, for the tilt limit); pub `joint_states`
(sensor_msgs/JointState, stamped, joint side rad, rad/s, N m), `diagnostics`
(diagnostic_msgs/DiagnosticArray). Services `~/enable`, `~/disable`, `~/reset`
(std_srvs/Trigger). The control cycle runs in its own thread at rate_hz on the wall clock,
or, with `lockstep` (hardware-in-the-loop rehearsal, nodes/hil_plant.py), whenever the
simulator calls `lockstep_cycle(t_s)` on its clock.
"""
import dataclasses
import json
import sys
import time
from typing import Callable, Optional

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, ParameterType
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy,
                       qos_profile_sensor_data)
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Bool
from std_srvs.srv import Trigger

from ..core.robot import load_robot
from ..errors import ConfigError, HardwareError
from ..hardware.cycle import CycleRunner
from ..hardware.emulators import EmulatedRobot
from ..hardware.interface import HardwareInterface, InterfaceSettings
from ..hardware.joint_config import PROTOCOLS, load_hardware_config
from ..hardware.safety import RobotState, roll_pitch_from_quaternion
from ..resources import config_path

_D, _S, _B, _SA = (ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_STRING,
                   ParameterType.PARAMETER_BOOL, ParameterType.PARAMETER_STRING_ARRAY)
#: name, type, default, description, (min, max) or None. All read-only: they shape the
#: bring-up and the safety limits, which do not change while drives are powered.
PARAMETERS = (
    ('robot', _S, 'panther', 'robot name (config/hardware/<robot>_<protocol>.yaml)', None),
    ('protocol', _S, 'cia402', "drive protocol: 'cia402' or 'mit'", None),
    ('hardware_config', _S, '', 'hardware YAML path; empty: the robot/protocol default', None),
    ('interface', _S, 'socketcan', "python-can interface ('socketcan', 'virtual', ...)", None),
    ('channels', _SA, ['can0', 'can1', 'can2', 'can3'],
     "CAN channels, one per bus of the config, in the config's bus order", None),
    ('rate_hz', _D, 500.0, 'control cycle rate (Hz)', (10.0, 1000.0)),
    ('command_timeout_s', _D, 0.1, 'command age (s, judged on arrival) before damping',
     (0.005, 5.0)),
    ('damping_hold_s', _D, 2.0, 'damping time (s) after a command timeout before disabling',
     (0.01, 60.0)),
    ('enable_timeout_s', _D, 1.0, 'time (s) for every drive to reach operation', (0.05, 10.0)),
    ('max_bus_load', _D, 0.8, 'refuse a configuration whose worst-case bus load exceeds this '
     'share', (0.05, 1.0)),
    ('max_tilt_rad', _D, 0.8, 'body roll/pitch limit (rad) from imu/data', (0.05, 1.57)),
    ('estop_action', _S, 'damp', "what the e-stop does: 'damp' or 'disable'", None),
    ('publish_rate_hz', _D, 250.0, 'joint_states publication rate (Hz)', (1.0, 1000.0)),
    ('diagnostics_period_s', _D, 1.0, 'diagnostics publication period (s)', (0.05, 10.0)),
    ('emulate_drives', _B, False, 'run the drive emulators in this process (interface '
     "'virtual' only): a rehearsal without hardware", None),
    ('lockstep', _B, False, 'the CAN cycle is driven by lockstep_cycle() calls on a simulator '
     'clock (needs emulate_drives): no cycle thread, joint_states stamped by the caller', None),
)
#: lockstep: the emulated drives consume the master heartbeat on the wall clock while the
#: host pauses for the stack between cycles; their consumer timeout is widened to this (s).
LOCKSTEP_DRIVE_CONSUMER_TIMEOUT_S = 60.0


class HardwareInterfaceNode(Node):
    """See the module docstring. Raises ConfigError / HardwareError from the constructor
    when the configuration is invalid or a CAN interface is missing."""

    def __init__(self, motor_factory: Optional[Callable] = None,
                 clock: Optional[Callable[[], float]] = None, **node_kwargs):
        """motor_factory(joint) -> motor model of the emulated drives (default SimpleMotor);
        clock: the interface's clock in s (default time.monotonic; lockstep: the simulator's).
        """
        super().__init__('hardware_interface', **node_kwargs)
        self.emulated: Optional[EmulatedRobot] = None
        self.hardware: Optional[HardwareInterface] = None
        self.runner: Optional[CycleRunner] = None
        #: lockstep: called with (joint_commands stamp ns, accepted) after each command
        self.command_listener: Optional[Callable[[int, bool], None]] = None
        self._last_state: Optional[JointState] = None
        try:
            self._setup(motor_factory, clock)
        except (ConfigError, HardwareError):
            self._teardown()
            raise

    def _declare(self) -> dict:
        values = {}
        for name, kind, default, text, bounds in PARAMETERS:
            descriptor = ParameterDescriptor(type=kind, description=text, read_only=True)
            if bounds:
                descriptor.floating_point_range = [FloatingPointRange(
                    from_value=bounds[0], to_value=bounds[1], step=0.0)]
            try:
                values[name] = self.declare_parameter(name, default, descriptor).value
            except ParameterException as err:      # out of range, wrong type
                raise ConfigError(f'parameter {name}: {err}') from err
        return values

    def _setup(self, motor_factory, clock) -> None:
        p = self._declare()
        if p['protocol'] not in PROTOCOLS:
            raise ConfigError(f"parameter protocol must be one of {PROTOCOLS}, got "
                              f"{p['protocol']!r}")
        path = p['hardware_config'] or config_path('hardware',
                                                   f"{p['robot']}_{p['protocol']}.yaml")
        config = load_hardware_config(path)
        if config.protocol != p['protocol']:
            raise ConfigError(f"{path} is a {config.protocol} configuration, parameter "
                              f"protocol is {p['protocol']!r}")
        config = config.with_buses(p['channels'])
        self.lockstep = p['lockstep']
        if self.lockstep:
            if not p['emulate_drives']:
                raise ConfigError('lockstep needs emulate_drives (a simulator owns the time)')
            config = dataclasses.replace(config, drive_consumer_timeout_s=max(
                config.drive_consumer_timeout_s, LOCKSTEP_DRIVE_CONSUMER_TIMEOUT_S))
        settings = InterfaceSettings(
            rate_hz=p['rate_hz'], command_timeout_s=p['command_timeout_s'],
            damping_hold_s=p['damping_hold_s'], enable_timeout_s=p['enable_timeout_s'],
            max_bus_load=p['max_bus_load'], max_tilt_rad=p['max_tilt_rad'],
            estop_action=p['estop_action'])
        if p['emulate_drives']:
            if p['interface'] != 'virtual':
                raise ConfigError("emulate_drives needs interface 'virtual' (in-process bus)")
            self.emulated = EmulatedRobot(config, motor_factory=motor_factory)
        robot = load_robot(p['robot'])
        self.hardware = HardwareInterface.open(config, p['interface'], settings,
                                               clock=clock or time.monotonic,
                                               robot_joints=robot.description.get('joints'))
        self.hardware.start()
        for channel, load in self.hardware.bus_loads.items():
            self.get_logger().info(f'{channel}: worst-case bus load {100 * load:.1f} % at '
                                   f'{p["rate_hz"]:g} Hz')
        if not self.lockstep:
            self.runner = CycleRunner(self.hardware.cycle, p['rate_hz'])
            self.runner.start()
        self._enable_timeout_s = p['enable_timeout_s']
        latched = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        commands = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                              reliability=ReliabilityPolicy.BEST_EFFORT)
        self.create_subscription(JointState, 'joint_commands', self._on_command, commands)
        self.create_subscription(Bool, 'estop', self._on_estop, latched)
        self.create_subscription(Imu, 'imu/data', self._on_imu, qos_profile_sensor_data)
        self._state_pub = self.create_publisher(JointState, 'joint_states', 10)
        self._diag_pub = self.create_publisher(DiagnosticArray, 'diagnostics', 10)
        self.create_service(Trigger, '~/enable', self._on_enable)
        self.create_service(Trigger, '~/disable', self._on_disable)
        self.create_service(Trigger, '~/reset', self._on_reset)
        if not self.lockstep:
            self.create_timer(1.0 / p['publish_rate_hz'], self._publish_state)
        self.create_timer(p['diagnostics_period_s'], self._publish_diagnostics)

    # --- callbacks -------------------------------------------------------------------------
    def _on_command(self, msg: JointState) -> None:
        ok, reason = self.hardware.submit_command(msg.name, msg.position, msg.velocity,
                                                  msg.effort)
        if not ok:
            self.get_logger().warning(f'joint command rejected: {reason}',
                                      throttle_duration_sec=1.0)
        if self.command_listener is not None:
            stamp = msg.header.stamp
            self.command_listener(int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec), ok)

    def _on_estop(self, msg: Bool) -> None:
        self.hardware.set_estop(msg.data)
        if msg.data:
            self.get_logger().error('e-stop pressed: latched until ~/reset')

    def _on_imu(self, msg: Imu) -> None:
        q = msg.orientation
        self.hardware.set_orientation(*roll_pitch_from_quaternion(q.x, q.y, q.z, q.w))

    def _on_enable(self, _request, response):
        ok, message = self.hardware.enable()
        if ok:
            ok = self.hardware.wait_state([RobotState.ENABLED, RobotState.FAULT],
                                          self._enable_timeout_s + 0.2) and \
                self.hardware.state is RobotState.ENABLED
            message = self.hardware.safety.reason
        response.success, response.message = ok, message
        return response

    def _on_disable(self, _request, response):
        self.hardware.disable()
        response.success, response.message = True, 'disabled'
        return response

    def _on_reset(self, _request, response):
        ok, message = self.hardware.reset()
        if ok:
            ok, message = self.hardware.wait_reset(1.0)
        response.success, response.message = ok, message
        return response

    def lockstep_cycle(self, t_s: float, stamp=None, timeout_s: float = 1.0) -> bool:
        """lockstep: one CAN cycle at t_s (interface clock), then wait (wall clock, up to
        timeout_s) for every drive's answer; with `stamp` (builtin_interfaces/Time) publish
        the joint_states read in this cycle with that stamp. False: an answer is missing."""
        self.hardware.cycle(t_s)
        answered = self.hardware.wait_feedback(timeout_s)
        if stamp is not None:
            self._publish_state(stamp)
        return answered

    def republish_state(self) -> None:
        """Publish the last joint_states again (lock-step resend for late subscribers)."""
        if self._last_state is not None:
            self._state_pub.publish(self._last_state)

    def _publish_state(self, stamp=None) -> None:
        sample = self.hardware.read()
        msg = JointState()
        msg.header.stamp = stamp if stamp is not None else self.get_clock().now().to_msg()
        msg.name = list(sample.names)
        msg.position = sample.q_rad.tolist()
        msg.velocity = sample.qd_radps.tolist()
        msg.effort = sample.tau_nm.tolist()
        self._last_state = msg
        self._state_pub.publish(msg)

    def _publish_diagnostics(self) -> None:
        self._diag_pub.publish(diagnostics_message(self.hardware.diagnostics(),
                                                   self.get_clock().now().to_msg(),
                                                   self.get_name()))
        if self.runner is not None and self.runner.error is not None:
            raise self.runner.error              # a bug in the cycle: crash loudly

    # --- teardown --------------------------------------------------------------------------
    def _teardown(self) -> None:
        """Stop the cycle, disable the drives, close the buses (also after a cycle bug,
        which stop() re-raises once everything is closed)."""
        runner, self.runner = self.runner, None
        try:
            if runner is not None:
                runner.stop()
        finally:
            if self.hardware is not None:
                self.hardware.close()
                self.hardware = None
            if self.emulated is not None:
                self.emulated.close()
                self.emulated = None

    def close(self) -> None:
        """Stop the cycle and release the drives and buses (idempotent; bringup calls it)."""
        self._teardown()

    def destroy_node(self) -> None:
        self._teardown()
        super().destroy_node()


_LEVEL = {'enabled': DiagnosticStatus.OK, 'disabled': DiagnosticStatus.OK,
          'enabling': DiagnosticStatus.OK, 'damping': DiagnosticStatus.WARN,
          'estop': DiagnosticStatus.ERROR, 'fault': DiagnosticStatus.ERROR}


def _values(table: dict):
    return [KeyValue(key=str(k), value=v if isinstance(v, str) else json.dumps(v))
            for k, v in table.items()]


def diagnostics_message(diag: dict, stamp, node_name: str) -> DiagnosticArray:
    """DiagnosticArray: one status for the robot (state, reason, loop and command counts),
    one per bus (load, errors), one per joint (mode, fault, drive state)."""
    array = DiagnosticArray()
    array.header.stamp = stamp
    robot = {k: v for k, v in diag.items() if k not in ('buses', 'joints')}
    array.status.append(DiagnosticStatus(
        level=_LEVEL.get(diag['state'], DiagnosticStatus.ERROR), name=f'{node_name}: robot',
        message=f"{diag['state']}: {diag['reason']}", hardware_id=diag['protocol'],
        values=_values(robot)))
    for channel, bus in diag['buses'].items():
        level = DiagnosticStatus.ERROR if bus['fault'] else (
            DiagnosticStatus.WARN if bus['tx_queue_full'] or bus['error_frames']
            else DiagnosticStatus.OK)
        array.status.append(DiagnosticStatus(
            level=level, name=f'{node_name}: bus {channel}', hardware_id=channel,
            message=bus['fault'] or f"load {100 * bus['load']:.1f} %", values=_values(bus)))
    for name, joint in diag['joints'].items():
        level = DiagnosticStatus.ERROR if joint['fault'] else DiagnosticStatus.OK
        array.status.append(DiagnosticStatus(
            level=level, name=f'{node_name}: joint {name}',
            hardware_id=f"{joint['bus']}/{joint['node_id']}",
            message=joint['fault'] or f"{joint['mode']}, drive {joint['drive_state']}",
            values=_values(joint)))
    return array


def main(args=None) -> int:
    """Entry point. Returns 1 (with a one-line reason on stderr) when the configuration is
    invalid or the CAN interface is missing, 0 after a clean shutdown."""
    rclpy.init(args=args)
    try:
        node = HardwareInterfaceNode()
    except (ConfigError, HardwareError) as err:
        print(f'hardware_interface_node: cannot start: {err}', file=sys.stderr)
        rclpy.try_shutdown()
        return 1
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
