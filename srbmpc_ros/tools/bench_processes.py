"""The `separate_processes` rows of srbmpc_bench_stack, and the environment and process
hygiene every child of the benchmark gets.

One process per node, `python -m srbmpc_ros.nodes.<node>` (what `ros2 run srbmpc_ros <node>`
starts), with their defaults: lock-step passes nothing but the sim's stop_after_s; realtime
passes `mode:=realtime` to every node and the sim's real_time_factor. The control nodes and
the sim start together, the sim paused at t = 0 (stop_after_s); once every node is up and
matched, cmd_vel goes out and the pause moves to the run's end (the sim's parameter
service). rtf from the ground truth's stamps and arrival times here (the first
physics step on); latency and deadline misses from the sim's own loop summary in its
diagnostics. `run_processes` (a stack_demo Record) is the closed-loop tests' harness.
"""
import time
from typing import Optional

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rcl_interfaces.srv import SetParameters
from rclpy.node import Node
from rclpy.parameter import Parameter

from ..nodes import conversions as cv
from ..nodes.node_base import RELIABLE, make_executor
from ..nodes.wiring import CONTROL_NODES
from .processes import Children, child_environment, node_command, tail
from .stack_demo import Probe, Record, _record

PAUSE_AT_START_S = 1e-6


def _ros_args(*pairs: str) -> dict:
    """['-p', 'a:=1', ...] -> {'a': '1'} (processes.node_command's parameters)."""
    return dict(arg.split(':=', 1) for arg in pairs[1::2])


class TimedProbe(Probe):
    """stack_demo's probe (ground truth and estimates; the lock-step harness, as the
    baseline's), also keeping the arrival time of every ground-truth message."""

    def __init__(self, context, latency: bool = False) -> None:
        self.truth_wall = {}
        super().__init__(context, latency)

    def _on_truth(self, data: bytes) -> None:
        self.truth_wall.setdefault(cv.stamp_of(data), time.monotonic())
        super()._on_truth(data)

    def record(self, wall_s: float, counters: dict) -> Record:
        return _record(self, wall_s, counters)


class TruthProbe(Node):
    """The realtime harness's probe: publishes cmd_vel, takes nothing but the ground truth
    (100 Hz, serialized, decoded after the run), so it takes as little as possible from the
    stack it times. truth: {stamp ns: bytes}; truth_wall: {stamp ns: arrival (monotonic s)}."""

    def __init__(self, context, latency: bool = False) -> None:
        super().__init__('stack_probe', context=context)
        self.truth, self.truth_wall = {}, {}
        self.cmd = self.create_publisher(Twist, 'cmd_vel', RELIABLE)
        self.create_subscription(Odometry, 'ground_truth/odom', self._on_truth, RELIABLE,
                                 raw=True)

    def _on_truth(self, data: bytes) -> None:
        stamp = cv.stamp_of(data)
        self.truth_wall.setdefault(stamp, time.monotonic())
        self.truth[stamp] = data

    def record(self, wall_s: float, counters: dict) -> Record:
        """A stack_demo Record of the ground truth (no estimates: NaN)."""
        from .stack_demo import rpy_of
        stamps = sorted(self.truth)
        states = [cv.odometry_from_bytes(self.truth[s]) for s in stamps]
        nan = np.full((len(stamps), 3), np.nan)
        return Record(t_s=np.array(stamps) / 1e9, p=np.array([s.p_world for s in states]),
                      v_world=np.array([s.v_world for s in states]),
                      rpy=np.array([rpy_of(s.R_world_body) for s in states]), est_p=nan,
                      est_v=nan.copy(), wall_s=wall_s, counters=counters)


class _Diagnostics(Node):
    def __init__(self, context):
        super().__init__('stack_diagnostics_probe', context=context)
        self.latest = {}
        self.create_subscription(DiagnosticArray, 'diagnostics', self._on, 50)

    def _on(self, msg):
        for status in msg.status:
            self.latest[status.name] = {kv.key: kv.value for kv in status.values}


def number(text: str):
    """A diagnostics value as int or float when it is one."""
    try:
        return int(text)
    except ValueError:
        try:
            return float(text)
        except ValueError:
            return text


def _run(mode: str, duration_s: float, factor: float, vx: float, yaw_rate: float,
         robot: Optional[str], wall_limit_s: float, env: Optional[dict], latency: bool,
         full_probe: bool = False):
    """(probe, diagnostics counters, figures) of one separate-process trot; figures: rtf,
    wall_s, sim_s from the ground truth, cpu_s of the node processes over that time."""
    began = time.monotonic()
    env = child_environment(env, fresh_domain=True)
    domain = int(env['ROS_DOMAIN_ID'])
    common = ['-p', f'robot:={robot}'] if robot else []
    if mode == 'realtime':
        common += ['-p', 'mode:=realtime']
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    children = Children()
    executor = None
    try:
        probe = (TruthProbe if mode == 'realtime' and not full_probe else TimedProbe)(
            context, latency)
        diagnostics = _Diagnostics(context)
        executor = make_executor('events', context)
        executor.add_node(probe)
        executor.add_node(diagnostics)

        def spin_until(condition, what, budget_s=30.0):
            deadline = min(time.monotonic() + budget_s, began + wall_limit_s)
            while not condition():
                executor.spin_once(timeout_sec=0.05)
                children.check()
                if time.monotonic() > deadline:
                    ends = '; '.join(f'{p.args[2]}: {tail(p, 300)!r}'
                                     for p in children.processes)
                    raise TimeoutError(f'{what} (children stderr: {ends})')

        sim_args = list(common) + ['-p', f'stop_after_s:={PAUSE_AT_START_S:.9f}']
        if mode == 'realtime':
            sim_args += ['-p', f'real_time_factor:={float(factor)!r}']
        for name in CONTROL_NODES:
            children.start(node_command(name, _ros_args(*common)), env)
        children.start(node_command('sim_node', _ros_args(*sim_args)), env)

        def matched():
            return (probe.cmd.get_subscription_count() >= 2
                    and probe.count_publishers('joint_commands') >= 1
                    and probe.count_subscribers('joint_commands') >= 1
                    and probe.count_publishers('joint_states') >= 1
                    and probe.count_subscribers('joint_states') >= 3
                    and probe.count_publishers('contact_plan') >= 1
                    and probe.count_publishers('grf') >= 1
                    and probe.count_publishers('state_estimate') >= 1)
        spin_until(matched, 'the nodes did not come up and match')
        settle = time.monotonic() + 0.5           # the nodes match each other too
        spin_until(lambda: time.monotonic() > settle, 'settle')
        for _ in range(10):
            probe.cmd.publish(cv.twist_msg(vx, 0.0, yaw_rate))
            executor.spin_once(timeout_sec=0.02)
        _release(probe, executor, duration_s, spin_until)
        spin_until(lambda: probe.truth and max(probe.truth) > 0, 'the sim did not step')
        cpu0 = children.cpu_s()
        stop_ns = cv.seconds_to_ns(duration_s) - 5_000_000
        spin_until(lambda: max(probe.truth) >= stop_ns,
                   f'the sim did not reach {duration_s} s within {wall_limit_s:g} s of wall '
                   'time', budget_s=wall_limit_s)
        cpu = children.cpu_s() - cpu0
        stamps = sorted(s for s in probe.truth_wall if s > 0)
        first, last = stamps[0], stamps[-1]
        wall = probe.truth_wall[last] - probe.truth_wall[first]
        sim_s = (last - first) / cv.NS_PER_S
        # the sim's loop summary after its end, and one diagnostics round from every node
        diagnostics.latest.clear()
        spin_until(lambda: len(diagnostics.latest) >= 5 and number(
            diagnostics.latest.get('sim_node', {}).get('t_s', '-1')) >= duration_s - 0.01,
            'no diagnostics from every node after the run', budget_s=5.0)
        counters = {name: {k: number(v) for k, v in values.items()}
                    for name, values in diagnostics.latest.items()}
        return probe, counters, {'rtf': sim_s / wall, 'wall_s': wall, 'sim_s': sim_s,
                                 'cpu_s': cpu}
    finally:
        if executor is not None:
            executor.shutdown(timeout_sec=1.0)
        children.stop()
        rclpy.shutdown(context=context)


def _release(probe: Node, executor, duration_s: float, spin_until) -> None:
    """Move the sim's pause point from t = 0 to the run's end (its parameter service)."""
    client = probe.create_client(SetParameters, '/sim_node/set_parameters')
    spin_until(client.service_is_ready, 'the sim parameter service did not come up')
    request = SetParameters.Request()
    request.parameters = [Parameter('stop_after_s', value=float(duration_s)).to_parameter_msg()]
    future = client.call_async(request)
    spin_until(future.done, 'the sim did not answer set_parameters', budget_s=10.0)
    if not future.result().results[0].successful:
        raise RuntimeError(f'sim_node refused stop_after_s: {future.result().results[0].reason}')


def run_separate(mode: str = 'lockstep', duration_s: float = 3.0, factor: float = 1.0,
                 vx: float = 0.3, robot: Optional[str] = None,
                 wall_limit_s: float = 600.0) -> dict:
    """One separate-process trot; the row's figures."""
    from ..core.robot import load_robot
    probe, counters, figures = _run(mode, duration_s, factor, vx, 0.0, robot, wall_limit_s,
                                    None, False)
    from .stack_demo import summary
    s = summary(probe.record(figures['wall_s'], counters),
                load_robot(robot or 'panther').nominal_height_m)
    sim = counters['sim_node']
    return {**figures, 'latency_median_ms': sim.get('latency_median_ms'),
            'latency_p99_ms': sim.get('latency_p99_ms'),
            'deadline_miss_fraction': sim.get('deadline_miss_fraction'),
            'samples': sim.get('samples'), 'distance_m': s['distance_m'],
            'mean_vx_mps': s['mean_vx_mps'], 'fell': s['fell'], 'timeouts': s['timeouts'],
            'damping': s['damping'], 'safe_stance': s['safe_stance'],
            'overruns': sim.get('overruns', 0), 'command_timeouts': sim.get('command_timeouts', 0)}


def run_processes(duration_s: float, vx: float = 0.3, yaw_rate: float = 0.0,
                  robot: Optional[str] = None, wall_limit_s: float = 900.0,
                  env: Optional[dict] = None, latency: bool = False,
                  mode: str = 'lockstep', factor: float = 1.0) -> Record:
    """Start the five node processes, trot for duration_s sim seconds, stop them; the
    stack_demo Record (counters from each node's diagnostics)."""
    probe, counters, figures = _run(mode, duration_s, factor, vx, yaw_rate, robot,
                                    wall_limit_s, env, latency, full_probe=True)
    return probe.record(figures['wall_s'], counters)
