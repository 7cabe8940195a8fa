"""The control nodes of the hardware-in-the-loop rehearsal as separate processes.

A robot runs its hardware node in a process of its own: its CAN cycle thread then shares the
interpreter (and the GIL) only with its bus threads, never with the estimator's, the MPC's or
the leg controller's Python. The realtime rehearsal does the same: this process holds the
plant, the emulated drives and hardware_interface_node (the virtual bus is in-process), and
the four control nodes run as `python -m srbmpc_ros.nodes.<node>` children with the
wiring's parameters (tools/processes.NodeProcesses). `RemoteControl` is what the harness
needs of them from here: cmd_vel (republished at TELEOP_PERIOD_S of wall time as a teleop
would, since realtime subscribers are best effort), the scheduler's gait (through its
set_parameters service) and their counters (from their diagnostics).
"""
import time
from typing import Dict, Optional

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.node import Node

from ..errors import ConfigError
from ..nodes import conversions as cv
from ..nodes.node_base import RELIABLE
from ..nodes.wiring import CONTROL_NODES, Wiring
from .processes import NodeProcesses

#: wall seconds between two cmd_vel messages (a teleop's rate)
TELEOP_PERIOD_S = 0.2


class RemoteControl(Node):
    """See the module docstring. extra: {node: {parameter: value}} on top of the wiring's."""

    def __init__(self, context, wired: Wiring, extra: Optional[Dict[str, dict]] = None):
        super().__init__('hil_remote_control', context=context)
        parameters = {name: dict(wired.parameters[name]) for name in CONTROL_NODES}
        for name, values in (extra or {}).items():
            parameters[name].update(values)
        self.processes = NodeProcesses(parameters)
        self.cmd = self.create_publisher(Twist, 'cmd_vel', RELIABLE)
        self._gait = self.create_client(SetParameters, '/gait_scheduler_node/set_parameters')
        self.create_subscription(DiagnosticArray, 'diagnostics', self._on_diagnostics, 50)
        self._counters: Dict[str, dict] = {}
        self.vx: Optional[float] = None
        self._next_cmd = 0.0

    def start(self, executor, budget_s: float = 120.0) -> None:
        """Start the four processes and wait (wall budget) until they subscribe."""
        for name in CONTROL_NODES:
            self.processes.start(name)
        self._spin_until(executor, lambda: self.cmd.get_subscription_count() >= 2 and
                         self._gait.service_is_ready(), budget_s, 'the control nodes to start')

    def _spin_until(self, executor, condition, budget_s: float, what: str) -> None:
        deadline = time.monotonic() + budget_s
        while not condition():
            executor.spin_once(timeout_sec=0.02)
            self.tick()
            if time.monotonic() > deadline:
                raise TimeoutError(f'waited {budget_s:g} s for {what}')

    def command(self, executor, vx: float, settle_s: float = 0.5) -> None:
        """Command vx (m/s) from now on; a few messages go out within settle_s (wall)."""
        self.vx, self._next_cmd = vx, 0.0
        end = time.monotonic() + settle_s
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.02)
            self.tick(period_s=0.05)

    def set_gait(self, executor, name: str, budget_s: float = 30.0) -> None:
        """Set the scheduler's gait parameter (ConfigError if refused)."""
        request = SetParameters.Request(parameters=[ParameterMsg(
            name='gait', value=ParameterValue(type=ParameterType.PARAMETER_STRING,
                                              string_value=name))])
        future = self._gait.call_async(request)
        self._spin_until(executor, future.done, budget_s, f'the gait switch to {name!r}')
        result = future.result().results[0]
        if not result.successful:
            raise ConfigError(f'gait switch to {name!r} refused: {result.reason}')

    def tick(self, period_s: float = TELEOP_PERIOD_S) -> None:
        """Republish cmd_vel when due; raise if a control process died."""
        now = time.monotonic()
        if self.vx is not None and now >= self._next_cmd:
            self.cmd.publish(cv.twist_msg(self.vx))
            self._next_cmd = now + period_s
        self.processes.check()

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name in CONTROL_NODES:
                values = {}
                for kv in status.values:
                    try:
                        values[kv.key] = int(kv.value)
                    except ValueError:
                        continue
                self._counters[status.name] = values

    def counters(self, executor, settle_s: float = 2.5) -> Dict[str, dict]:
        """The newest counters of each control node (from its diagnostics, every wall
        second: spins up to settle_s wall for a fresh report of each)."""
        self._counters = {}
        end = time.monotonic() + settle_s
        while len(self._counters) < len(CONTROL_NODES) and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.02)
        return dict(self._counters)

    def stop(self) -> None:
        self.processes.stop()
