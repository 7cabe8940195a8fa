"""bringup: every node of the stack in one process, wired by nodes/wiring.py.

`ros2 run srbmpc_ros bringup --ros-args -p backend:=sim -p robot:=panther [-p mode:=realtime]`.
backend sim: sim_node (PyBullet), lock-step by default; hardware: hardware_interface_node
(CAN; imported only then), realtime on the wall clock. The wiring sets use_sim_time, mode
and robot for every node; other global `-p name:=value` arguments reach every node that
declares them. In realtime every node spins in its own thread (its own executor), and with
the sim the leg loop goes first: while a joint_states sample is unanswered the estimator's,
scheduler's and MPC's callbacks wait (nodes/loop_priority.py), so they do not share the GIL
with the leg controller's answer. Hardware-in-the-loop rehearsal: `-p backend:=hardware
-p hil:=true [-p hil_rate_hz:=500] [-p protocol:=mit] [-p mode:=realtime
-p real_time_factor:=0.1]`: the hardware node on emulated drives over the in-process virtual
CAN bus, whose motors are the joints of the PyBullet robot of nodes/hil_plant.py (lock-step
by default; realtime: everything on the plant's time, paced at real_time_factor).
"""
import sys
import threading
from typing import List, Optional

import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter

from ..errors import ConfigError, SrbMpcError
from . import parameters
from .loop_priority import LoopPriority
from .node_base import make_executor, spin_until_shutdown
from .wiring import Wiring, wiring


def _as_parameters(values: dict) -> List[Parameter]:
    return [Parameter(name, value=value) for name, value in values.items()]


class Stack:
    """The nodes of one process. overrides: {node name: [Parameter, ...]} (tests, demos).
    control False: the backend only (with the hil plant), the control nodes run elsewhere
    (e.g. separate processes with the same wiring)."""

    def __init__(self, backend: str = 'sim', robot: str = 'panther', context=None,
                 overrides: Optional[dict] = None, common: Optional[List[Parameter]] = None,
                 hil: bool = False, hil_rate_hz: float = 1000.0, mode: str = '',
                 control: bool = True):
        from .gait_scheduler_node import GaitSchedulerNode
        from .leg_controller_node import LegControllerNode
        from .mpc_node import MpcNode
        from .state_estimator_node import StateEstimatorNode
        self.wiring: Wiring = wiring(backend, mode, robot, hil)
        overrides = overrides or {}
        common = list(common or [])

        def make(cls, name, **extra):
            wired = _as_parameters(self.wiring.parameters[name])
            return cls(context=context, parameter_overrides=[
                *wired, *common, *overrides.get(name, [])], **extra)

        self.nodes = []
        self.loop_priority = None     # realtime sim: the leg loop first (LoopPriority)
        self.plant = None             # hil: the PyBullet plant driving the CAN cycle
        self.leg_controller = self.estimator = self.scheduler = self.mpc = None
        try:
            if backend == 'sim':
                from .sim_node import SimNode
                self.backend = make(SimNode, 'sim_node')
            else:
                from .hardware_interface_node import HardwareInterfaceNode
                hardware, wiring_kwargs = overrides.get('hardware', []), {}
                if hil:
                    from .hil_plant import HilPlantNode, hil_hardware_parameters
                    self.plant = HilPlantNode(context=context, parameter_overrides=[
                        Parameter('robot', value=robot), Parameter('mode', value=self.wiring.mode),
                        *common, *overrides.get('hil_plant', [])])
                    self.nodes.append(self.plant)
                    hardware = [*hil_hardware_parameters(hil_rate_hz, self.wiring.mode),
                                *hardware]
                    # the drives, the CAN cycle and its timeouts on the plant's time
                    wiring_kwargs = dict(motor_factory=self.plant.motor_for_joint,
                                         clock=self.plant.hw_time_s)
                    if self.realtime:
                        wiring_kwargs.update(time_scale=self.plant.time_scale,
                                             ros_time_ns=self.plant.ros_time_ns,
                                             poll_drives=True)
                wired = [p for p in _as_parameters(
                    self.wiring.parameters['hardware_interface_node'])
                    if p.name in ('robot', 'use_sim_time', 'mode')]
                self.backend = HardwareInterfaceNode(
                    context=context, parameter_overrides=[*wired, *common, *hardware],
                    **wiring_kwargs)
                if hil:
                    self.plant.attach(self.backend)
            self.nodes.append(self.backend)
            if not control:
                return
            # the leg controller first: in realtime it then answers a joint_states sample
            # before the estimator spends its time on the same sample (one executor thread)
            self.leg_controller = make(LegControllerNode, 'leg_controller_node')
            self.estimator = make(StateEstimatorNode, 'state_estimator_node')
            self.scheduler = make(GaitSchedulerNode, 'gait_scheduler_node')
            self.mpc = make(MpcNode, 'mpc_node')
            self.nodes += [self.leg_controller, self.estimator, self.scheduler, self.mpc]
            if self.realtime and backend == 'sim':
                self._leg_loop_first()
        except Exception:
            self.destroy()
            raise

    def _leg_loop_first(self) -> None:
        """Realtime in one process: while a joint_states sample is unanswered, the other
        nodes' callbacks wait (nodes/loop_priority.py), so the leg controller's answer does
        not share the GIL with the estimator, the scheduler and the MPC working on the same
        sample; at most half a sample period, so they still get the other half when the leg
        controller is slow or gone."""
        p = self.backend.params          # half a joint_states period of wall time
        self.loop_priority = LoopPriority(
            0.5 / (p['joint_state_rate_hz'] * p['real_time_factor']))
        self.backend.loop_priority = self.loop_priority     # sample out, command in
        for node in (self.estimator, self.scheduler, self.mpc):
            node.yield_to = self.loop_priority

    @property
    def realtime(self) -> bool:
        return self.wiring.mode == 'realtime'

    def executor_groups(self):
        """The nodes of each executor thread: in realtime one per node, as if each ran in
        its own process (a long MPC tick or estimator update never queues another node's
        callbacks); in lock-step everything in one deterministic thread."""
        if self.realtime:
            return [[node] for node in self.nodes]
        return [self.nodes]

    def destroy(self) -> None:
        for node in self.nodes:
            close = getattr(node, 'close', None)
            if close:
                close()
            node.destroy_node()
        self.nodes = []


class ExecutorThread:
    """Spins some nodes in their own executor and thread until stopped."""

    def __init__(self, nodes, executor_kind: str, context=None) -> None:
        self.executor = make_executor(executor_kind, context)
        for node in nodes:
            self.executor.add_node(node)
        self._context = context
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._spin, name='executor', daemon=True)
        self.error: Optional[BaseException] = None

    def _spin(self) -> None:
        try:
            while not self._stop.is_set() and rclpy.ok(context=self._context):
                try:
                    self.executor.spin_once(timeout_sec=0.05)   # realtime: per callback
                except RuntimeError:
                    if rclpy.ok(context=self._context) and not self._stop.is_set():
                        raise
        except BaseException as err:  # noqa: BLE001  (reported by stop())
            self.error = err

    def start(self) -> 'ExecutorThread':
        self.thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self.thread.join(timeout=5.0)
        self.executor.shutdown(timeout_sec=1.0)
        if self.error is not None:
            raise self.error


def main(args=None) -> int:
    rclpy.init(args=args)
    stack = None
    threads = []
    try:
        settings = Node('bringup')
        values = parameters.declare(settings, parameters.BRINGUP)
        settings.destroy_node()
        try:
            stack = Stack(values['backend'], values['robot'], hil=values['hil'],
                          hil_rate_hz=float(values['hil_rate_hz']), mode=values['mode'])
        except SrbMpcError as err:   # a bad parameter, or no CAN bus for backend:=hardware
            print(f'bringup: cannot start: {err}', file=sys.stderr)
            return 2
        groups = stack.executor_groups()
        threads = [ExecutorThread(group, values['executor']).start() for group in groups[1:]]
        spin_until_shutdown(make_executor(values['executor']), groups[0])
    except ConfigError as err:
        print(f'bringup: cannot start: {err}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:       # Ctrl-C while the stack was still being built
        return 0
    finally:
        for thread in threads:
            thread.stop()
        if stack is not None:
            stack.destroy()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
