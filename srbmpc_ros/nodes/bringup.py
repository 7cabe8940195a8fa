"""bringup: every node of the stack in one process.

`ros2 run srbmpc_ros bringup --ros-args -p backend:=sim -p robot:=panther`. backend sim:
sim_node (PyBullet); hardware: hardware_interface_node (CAN; imported only then). The other
nodes are the same either way. Global `-p name:=value` arguments reach every node.
Hardware-in-the-loop rehearsal: `-p backend:=hardware -p hil:=true [-p hil_rate_hz:=500]
[-p protocol:=mit]`: the hardware node on emulated drives over the in-process virtual CAN bus,
whose motors are the joints of the PyBullet robot of nodes/hil_plant.py (lock-step on sim time).
"""
import sys
from typing import List, Optional

import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter

from ..errors import ConfigError, SrbMpcError
from . import parameters
from .node_base import make_executor, spin_until_shutdown


class Stack:
    """The nodes of one process. overrides: {node name: [Parameter, ...]} (tests, demos)."""

    def __init__(self, backend: str = 'sim', robot: str = 'panther', context=None,
                 overrides: Optional[dict] = None, common: Optional[List[Parameter]] = None,
                 hil: bool = False, hil_rate_hz: float = 1000.0):
        from .gait_scheduler_node import GaitSchedulerNode
        from .leg_controller_node import LegControllerNode
        from .mpc_node import MpcNode
        from .state_estimator_node import StateEstimatorNode
        overrides = overrides or {}
        common = [Parameter('robot', Parameter.Type.STRING, robot), *(common or [])]

        def make(cls, name):
            return cls(context=context, parameter_overrides=[*common, *overrides.get(name, [])])

        self.nodes = []
        self.plant = None             # hil: the PyBullet plant driving the CAN cycle
        try:
            if hil and backend != 'hardware':
                raise ConfigError("hil needs backend 'hardware'")
            if backend == 'sim':
                from .sim_node import SimNode
                self.backend = make(SimNode, 'sim_node')
            elif backend == 'hardware':
                from .hardware_interface_node import HardwareInterfaceNode
                hardware, wiring = overrides.get('hardware', []), {}
                if hil:
                    from .hil_plant import HilPlantNode, hil_hardware_parameters
                    self.plant = make(HilPlantNode, 'hil_plant')
                    self.nodes.append(self.plant)
                    hardware = [*hil_hardware_parameters(hil_rate_hz), *hardware]
                    wiring = dict(motor_factory=self.plant.motor_for_joint,
                                  clock=self.plant.hw_time_s)
                self.backend = HardwareInterfaceNode(
                    context=context, parameter_overrides=[*common, *hardware], **wiring)
                if hil:
                    self.plant.attach(self.backend)
            else:
                raise ConfigError(f"backend must be 'sim' or 'hardware', got {backend!r}")
            self.nodes.append(self.backend)
            self.estimator = make(StateEstimatorNode, 'state_estimator_node')
            self.scheduler = make(GaitSchedulerNode, 'gait_scheduler_node')
            self.mpc = make(MpcNode, 'mpc_node')
            self.leg_controller = make(LegControllerNode, 'leg_controller_node')
            self.nodes += [self.estimator, self.scheduler, self.mpc, self.leg_controller]
        except Exception:
            self.destroy()
            raise

    def destroy(self) -> None:
        for node in self.nodes:
            close = getattr(node, 'close', None)
            if close:
                close()
            node.destroy_node()
        self.nodes = []


def main(args=None) -> int:
    rclpy.init(args=args)
    stack = None
    try:
        settings = Node('bringup')
        values = parameters.declare(settings, parameters.BRINGUP)
        settings.destroy_node()
        try:
            stack = Stack(values['backend'], values['robot'], hil=values['hil'],
                          hil_rate_hz=float(values['hil_rate_hz']))
        except SrbMpcError as err:   # a bad parameter, or no CAN bus for backend:=hardware
            print(f'bringup: cannot start: {err}', file=sys.stderr)
            return 2
        spin_until_shutdown(make_executor(values['executor']), stack.nodes)
    except ConfigError as err:
        print(f'bringup: cannot start: {err}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:       # Ctrl-C while the stack was still being built
        return 0
    finally:
        if stack is not None:
            stack.destroy()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
