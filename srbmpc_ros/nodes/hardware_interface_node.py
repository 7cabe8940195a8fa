"""hardware_interface_node: the CAN drives as a ROS 2 node (thin adapter over
srbmpc_ros.hardware.interface.HardwareInterface). Parameters: nodes/parameters.HARDWARE.

Topics: sub `joint_commands` (sensor_msgs/JointState: effort, optional position/velocity
targets and `<joint>/gains`), `estop` (std_msgs/Bool, reliable + transient local, latched
until reset), `imu/data` (sensor_msgs/Imu from the IMU driver, validated by
conversions.imu_from_msg, for the tilt limit: needed to enable, stale = a tilt fault); pub
`joint_states` (sensor_msgs/JointState, joint side rad, rad/s, N m, each sample once,
stamped with the time the drives sampled it), `diagnostics` (diagnostic_msgs/
DiagnosticArray). Services `~/enable`, `~/disable`, `~/reset` (std_srvs/Trigger).

mode realtime (default): the control cycle runs in its own thread at rate_hz on the wall
clock; a watchdog declares the node FAULT when the cycle raises or misses
cycle_stall_cycles (default 2) cycles in a row, after which nothing is published on
joint_states and nothing is sent to the drives (their own timeouts, <= 20 ms, take them to
their safe state). mode lockstep (the hardware-in-the-loop
rehearsal only, nodes/hil_plant.py; needs emulate_drives): the simulator calls
`lockstep_cycle(t_s)` on its clock, which is also the emulated drives' clock; the services
then answer without waiting for cycles. The realtime rehearsal runs mode realtime on the
plant's clock instead of the wall clock (constructor: `clock`, `time_scale`, `ros_time_ns`):
the cycle, its watchdog, every timeout and the emulated drives then judge the plant's time,
which runs at time_scale (its real_time_factor) of the wall clock.
"""
import json
import sys
import time
from typing import Callable, Optional

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy,
                       qos_profile_sensor_data)
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Bool
from std_srvs.srv import Trigger

from ..core.robot import load_robot
from ..errors import ConfigError, HardwareError, MessageError
from ..hardware.cycle import CycleRunner
from ..hardware.emulators import EmulatedRobot
from ..hardware.interface import HardwareInterface, InterfaceSettings
from ..hardware.joint_config import load_hardware_config
from ..hardware.safety import RobotState, roll_pitch_from_quaternion
from ..resources import config_path
from . import conversions as cv
from . import parameters


#: realtime: the longest another thread of this process holds the GIL while the cycle
#: thread waits for it (s; Python's default is 5 ms)
SWITCH_INTERVAL_S = 2e-4


class HardwareInterfaceNode(Node):
    """See the module docstring. Raises ConfigError / HardwareError from the constructor
    when the configuration is invalid or a CAN interface is missing."""

    def __init__(self, motor_factory: Optional[Callable] = None,
                 clock: Optional[Callable[[], float]] = None, time_scale: float = 1.0,
                 ros_time_ns: Optional[Callable[[float], int]] = None,
                 poll_drives: bool = False, **node_kwargs):
        """motor_factory(joint) -> motor model of the emulated drives (default SimpleMotor);
        clock: the interface's (and emulated drives') clock in s (default time.monotonic;
        the hardware-in-the-loop plant's otherwise); time_scale: that clock's seconds per
        wall second (realtime cycle pacing; 1 on a robot); ros_time_ns(t_s): the ROS time
        (ns) of an instant of that clock, for joint_states stamps (default: the node
        clock's now minus the sample's age); poll_drives: after the bring-up the emulated
        drives run no threads of their own, the caller polls `emulated.poll()` (the
        hardware-in-the-loop plant, with its physics)."""
        super().__init__('hardware_interface_node', **node_kwargs)
        self._time_scale = float(time_scale)
        self._ros_time_ns = ros_time_ns
        self._poll_drives = poll_drives
        self.emulated: Optional[EmulatedRobot] = None
        self.hardware: Optional[HardwareInterface] = None
        self.runner: Optional[CycleRunner] = None
        #: lockstep: called with (joint_commands stamp ns, accepted) after each command
        self.command_listener: Optional[Callable[[int, bool], None]] = None
        self._last_state: Optional[JointState] = None
        self._published_t_s = -float('inf')    # sample time of the last joint_states
        self.states_published = 0
        self._newest_command_ns = -1            # stamp of the newest accepted command
        self._newest_command_s = -float('inf')  # its arrival (interface clock)
        self.commands_stale = 0
        try:
            self._setup(motor_factory, clock)
        except (ConfigError, HardwareError):
            self._teardown()
            raise

    def _setup(self, motor_factory, clock) -> None:
        p = parameters.declare(self, parameters.HARDWARE)
        self.lockstep = p['mode'] == 'lockstep'
        if self.lockstep and not p['emulate_drives']:
            raise ConfigError(f"{self.get_name()}: mode 'lockstep' is the hardware-in-the-loop "
                              f'rehearsal (a simulator owns the time of emulated drives) and '
                              f"needs emulate_drives; on drives use mode 'realtime'")
        path = p['hardware_config'] or config_path('hardware',
                                                   f"{p['robot']}_{p['protocol']}.yaml")
        config = load_hardware_config(path)
        if config.protocol != p['protocol']:
            raise ConfigError(f"{path} is a {config.protocol} configuration, parameter "
                              f"protocol is {p['protocol']!r}")
        config = config.with_buses(p['channels'])
        settings = InterfaceSettings(
            rate_hz=p['rate_hz'], command_timeout_s=p['command_timeout_s'],
            damping_hold_s=p['damping_hold_s'], enable_timeout_s=p['enable_timeout_s'],
            max_bus_load=p['max_bus_load'], max_tilt_rad=p['max_tilt_rad'],
            imu_timeout_s=p['imu_timeout_s'], estop_action=p['estop_action'])
        clock = clock or time.monotonic
        if p['emulate_drives']:
            if p['interface'] != 'virtual':
                raise ConfigError("emulate_drives needs interface 'virtual' (in-process bus)")
            # the drives keep the host's time: the wall clock, or the simulator's in lockstep
            self.emulated = EmulatedRobot(config, motor_factory=motor_factory, clock=clock)
        robot = load_robot(p['robot'])
        self.hardware = HardwareInterface.open(config, p['interface'], settings, clock=clock,
                                               robot_joints=robot.description.get('joints'))
        self.hardware.start()
        if self._poll_drives and self.emulated is not None:
            self.emulated.stop_threads()
        for channel, load in self.hardware.bus_loads.items():
            self.get_logger().info(f'{channel}: worst-case bus load {100 * load:.1f} % at '
                                   f'{p["rate_hz"]:g} Hz')
        self._enable_timeout_s = p['enable_timeout_s']
        latched = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        commands = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                              reliability=ReliabilityPolicy.BEST_EFFORT)
        self.create_subscription(JointState, 'joint_commands', self._on_command, commands)
        self.create_subscription(Bool, 'estop', self._on_estop, latched)
        self.create_subscription(Imu, 'imu/data', self.on_imu, qos_profile_sensor_data)
        self._state_pub = self.create_publisher(JointState, 'joint_states', 10)
        self._diag_pub = self.create_publisher(DiagnosticArray, 'diagnostics', 10)
        self.create_service(Trigger, '~/enable', self._on_enable)
        self.create_service(Trigger, '~/disable', self._on_disable)
        self.create_service(Trigger, '~/reset', self._on_reset)
        if not self.lockstep:
            self.create_timer(1.0 / p['publish_rate_hz'], self._publish_state)
        self.create_timer(p['diagnostics_period_s'], self._publish_diagnostics)
        if not self.lockstep:                 # last: nothing else of the set-up competes
            # the GIL hands over every 5 ms by default: the cycle thread, woken at its
            # deadline while another thread of this process runs Python, would wait that
            # long for every turn (several cycles at 1 kHz)
            sys.setswitchinterval(min(sys.getswitchinterval(), SWITCH_INTERVAL_S))
            # the interface reads its clock once it holds the cycle's lock (HardwareInterface
            # .cycle), not the runner's wake-up time: see between_cycles
            self.runner = CycleRunner(lambda _t: self.hardware.cycle(), p['rate_hz'],
                                      clock=clock,
                                      on_dead=self._on_cycle_dead,
                                      stall_cycles=p['cycle_stall_cycles'],
                                      time_scale=self._time_scale)
            self.runner.start()

    # --- callbacks -------------------------------------------------------------------------
    def _on_command(self, msg: JointState) -> None:
        """joint_commands: validated by the interface (a rejected one is counted, the last
        valid one stays in force). One stamped before the newest accepted command while that
        one is still in force (arrived within command_timeout_s: a late duplicate, e.g. an
        answer to a lock-step resend) is ignored and counted as stale: an older command never
        replaces a newer one. Equal stamps (or unstamped, 0) pass, and so does any stamp
        after a gap (a restarted sender, a clock that jumped back)."""
        stamp, now = cv.stamp_ns(msg.header.stamp), self.hardware.now()
        in_force = now - self._newest_command_s <= self.hardware.settings.command_timeout_s
        if stamp < self._newest_command_ns and in_force:
            self.commands_stale += 1
            ok = True
        else:
            ok, reason = self.hardware.submit_command(msg.name, msg.position, msg.velocity,
                                                      msg.effort, now)
            if ok:
                self._newest_command_ns, self._newest_command_s = stamp, now
            else:
                self.get_logger().warning(f'joint command rejected: {reason}',
                                          throttle_duration_sec=1.0)
        if self.command_listener is not None:
            self.command_listener(stamp, ok)

    def _on_estop(self, msg: Bool) -> None:
        self.hardware.set_estop(msg.data)
        if msg.data:
            self.get_logger().error('e-stop pressed: latched until ~/reset')

    def on_imu(self, msg: Imu) -> None:
        """imu/data (a simulator in lock-step may call it directly): validated as everywhere
        in the stack (conversions.imu_from_msg); an invalid orientation (NaN, all-zero or
        non-unit quaternion, not provided) is rejected, counted (diagnostics imu_rejected)
        and refreshes nothing. Judged on its arrival time."""
        try:
            reading = cv.imu_from_msg(msg)
            roll, pitch = roll_pitch_from_quaternion(*(float(v) for v in reading.quat_xyzw))
        except (MessageError, ValueError) as err:
            self.hardware.reject_orientation(str(err))
            self.get_logger().warning(f'imu/data rejected: {err}', throttle_duration_sec=1.0)
            return
        try:
            self.hardware.set_orientation(roll, pitch)
        except MessageError as err:                      # counted by the interface
            self.get_logger().warning(f'imu/data rejected: {err}', throttle_duration_sec=1.0)

    def _on_cycle_dead(self, reason: str) -> None:
        """From the CycleRunner (cycle or watchdog thread): FAULT now, and say why."""
        self.hardware.cycle_died(reason)
        self.get_logger().error(f'control cycle dead, robot in FAULT until the node restarts: '
                                f'{reason}')

    def _on_enable(self, _request, response):
        ok, message = self.hardware.enable()
        if ok and not self.lockstep:        # lockstep: the caller's cycles bring them up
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
        if self.lockstep:                   # the caller's cycles finish the reset
            ok, message = self.hardware.reset()
        else:
            with self.runner.held():        # bus recovery blocks the cycle on purpose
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
        """joint_states. With `stamp` (lock-step): the sample read in this cycle, stamped so.
        Realtime: each new sample once, stamped with its sample time converted from the
        interface clock to the ROS clock; nothing before the first sample or once the
        cycle is dead."""
        hardware = self.hardware
        if hardware.cycle_fault:
            return
        sample = hardware.read()
        if stamp is not None:
            t_ns = cv.stamp_ns(stamp)
        else:
            if sample.cycle == 0 or sample.t_s <= self._published_t_s:
                return                                   # nothing new since the last one
            if self._ros_time_ns is not None:
                t_ns = self._ros_time_ns(sample.t_s)
                if t_ns < 0:
                    return                               # before the plant's time 0
            else:
                age = Duration(nanoseconds=cv.seconds_to_ns(max(0.0, hardware.now() -
                                                                sample.t_s)))
                t_ns = (self.get_clock().now() - age).nanoseconds
            if t_ns < 0:
                self.get_logger().warning('joint_states not published: the ROS clock is before '
                                          'the sample (use_sim_time without /clock?)',
                                          throttle_duration_sec=5.0)
                return
        try:
            msg = cv.joint_state_msg(t_ns, sample.names, sample.q_rad, sample.qd_radps,
                                     sample.tau_nm)
        except MessageError as err:                      # nothing NaN is published
            self.get_logger().error(f'joint_states not published: {err}',
                                    throttle_duration_sec=1.0)
            return
        self._published_t_s = sample.t_s
        self._last_state = msg
        self.states_published += 1
        self._state_pub.publish(msg)

    def _publish_diagnostics(self) -> None:
        diag = self.hardware.diagnostics()
        diag['joint_states_published'] = self.states_published
        diag['commands_stale'] = self.commands_stale
        self._diag_pub.publish(diagnostics_message(diag, self.get_clock().now().to_msg(),
                                                   self.get_name()))

    # --- teardown --------------------------------------------------------------------------
    def _teardown(self) -> None:
        """Stop the cycle, disable the drives, close the buses (also after a cycle bug,
        which was reported when it happened)."""
        runner, self.runner = self.runner, None
        try:
            if runner is not None:
                runner.stop(raise_error=False)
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
